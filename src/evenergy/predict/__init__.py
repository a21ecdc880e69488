"""Trip energy, range, road segments and parameter sweeps.

``trip`` (:func:`predict_trip`), ``range`` (:func:`predict_range`, :func:`range_table`), ``segments``
(:func:`predict_segments`), ``route`` (trips and the style, congestion and wind knobs), ``conditions``
(road surfaces, the prediction interval), ``sweeps``.
"""

from evenergy.predict.conditions import (
    CALIBRATION_SUFFIX,
    DEFAULT_SIGMA_PCT,
    SURFACES,
    EnergyInterval,
    calibration_path,
    calibration_residuals,
    energy_interval,
    resolve_crr,
)
from evenergy.predict.range import (
    RangeResult,
    plot_range_table,
    predict_range,
    range_table,
)
from evenergy.predict.route import (
    CONGESTION_IDLE_S,
    CONGESTION_STOPS_PER_KM,
    STYLE_RANGE,
    WIND_QUANTUM_MPS,
    WIND_SMOOTH_M,
    Trip,
    apply_congestion,
    apply_style,
    load_trip,
    wind_runs,
)
from evenergy.predict.segments import (
    SEGMENT_COLUMNS,
    SEGMENT_OPTIONAL,
    TABLE_GRADES_PCT,
    TABLE_SPEEDS_KMH,
    TABLE_TEMPS_C,
    interpolate_segment_energy,
    predict_segments,
    segment_energy_table,
    segment_trace,
    segments_summary,
    write_segment_energy_table,
)
from evenergy.predict.sweeps import (
    parse_param,
    plot_sweep,
    sweep,
    vary,
)
from evenergy.predict.trip import (
    TripPrediction,
    plot_trip,
    predict_trip,
)

__all__ = [
    "SURFACES",
    "resolve_crr",
    "CALIBRATION_SUFFIX",
    "DEFAULT_SIGMA_PCT",
    "calibration_path",
    "calibration_residuals",
    "EnergyInterval",
    "energy_interval",
    "Trip",
    "load_trip",
    "STYLE_RANGE",
    "apply_style",
    "CONGESTION_STOPS_PER_KM",
    "CONGESTION_IDLE_S",
    "apply_congestion",
    "WIND_QUANTUM_MPS",
    "WIND_SMOOTH_M",
    "wind_runs",
    "TripPrediction",
    "predict_trip",
    "plot_trip",
    "RangeResult",
    "predict_range",
    "range_table",
    "plot_range_table",
    "SEGMENT_COLUMNS",
    "SEGMENT_OPTIONAL",
    "TABLE_GRADES_PCT",
    "TABLE_SPEEDS_KMH",
    "TABLE_TEMPS_C",
    "interpolate_segment_energy",
    "predict_segments",
    "segment_energy_table",
    "segment_trace",
    "segments_summary",
    "write_segment_energy_table",
    "parse_param",
    "vary",
    "sweep",
    "plot_sweep",
]

from evenergy.predict.charging import (  # noqa: E402
    ChargeSession,
    ChargingError,
    charge_session,
    cost_of,
    plug_energy,
)
from evenergy.predict.plan import (  # noqa: E402
    Charger,
    ChargerFileError,
    InfeasibleRouteError,
    Route,
    RoutePlan,
    plan_route,
    read_chargers,
    route_from_gpx,
    route_from_table,
    segment_energy,
)

__all__ += [
    "ChargeSession",
    "ChargingError",
    "charge_session",
    "cost_of",
    "plug_energy",
    "Charger",
    "ChargerFileError",
    "InfeasibleRouteError",
    "Route",
    "RoutePlan",
    "plan_route",
    "read_chargers",
    "route_from_gpx",
    "route_from_table",
    "segment_energy",
]
