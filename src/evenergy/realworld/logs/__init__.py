"""Real-world driving logs: importers to one normalized time series, derived signals, driving modes.

Every reader returns a pandas DataFrame, one row per sample, in SI units and the project's sign
convention:

``time_s`` (from 0), ``speed_mps``, and where the source has them ``elevation_m``, ``voltage_v``,
``current_a`` (positive while the battery discharges), ``p_batt_w`` (= ``voltage_v * current_a``,
positive in discharge), ``soc`` (0-1), ``batt_temp_c``, ``ambient_temp_c``, ``cabin_temp_c``,
``p_aux_w`` (logged heater + A/C power), ``p_lv_aux_w`` (12 V auxiliaries), ``motor_torque_nm``,
``throttle_pct``, ``brake``, ``regen_signal``, ``latitude_deg``, ``longitude_deg``,
``accel_logged_mps2`` (a logged accelerometer, kept apart from the kinematic acceleration),
``odometer_m``, ``soh`` (0-1), plus a few source-specific extras.

``df.attrs`` holds ``source_file``, ``format``, ``vehicle_hint`` (a preset-style name such as
``bmw-i3-60ah``, ``peugeot-e208``, ``nissan-leaf-40kwh``, ``renault-zoe-q210``, or None), ``trip``,
``start_datetime`` (ISO 8601, local time of the log, where known) and reader notes (gaps filled,
sign of the source current, ...): ``warnings`` (one line per repair the reader made),
``signal_gaps`` (short gaps of speed, voltage, current or power interpolated) and ``stationary``
(the log moves less than 100 m).

Hostile input never gives a traceback or a silent wrong number: a file that is empty, binary,
header-only, has a repeated column, an infinite or out-of-range value, a broken time base, a long gap
in a signal the energy depends on, or a current sign the energy contradicts raises
:class:`~evenergy.errors.LogFormatError` naming the file, the row and the column (the rules are in
:mod:`evenergy.realworld.logs._common`).

Formats: ``tum`` (TUM BMW i3 campaign, DOI 10.21227/6jr9-5235), ``carscanner`` (Car Scanner CSV
export), ``leafspy`` (Leaf Spy CSV export), ``canze`` (CanZE data log), ``csv`` (any CSV or Parquet
with a column map).
"""

from evenergy.realworld.logs.derive import (
    MODES,
    add_derived,
    cumulative_distance,
    energy_consistent_acceleration,
    grade_from_elevation,
    resample_1hz,
    segment_modes,
    speed_acceleration,
    summary,
    summary_table,
)
from evenergy.realworld.logs.generic import parse_column_map
from evenergy.realworld.logs.io import FORMATS, detect_format, import_logs, read_log, read_logs
from evenergy.realworld.logs.simulated import simulated_log

__all__ = [
    "FORMATS",
    "MODES",
    "add_derived",
    "cumulative_distance",
    "detect_format",
    "energy_consistent_acceleration",
    "grade_from_elevation",
    "import_logs",
    "parse_column_map",
    "read_log",
    "read_logs",
    "resample_1hz",
    "segment_modes",
    "simulated_log",
    "speed_acceleration",
    "summary",
    "summary_table",
]
