"""Energy of road segments in one vectorized, compiled call (the kernels are in
:mod:`evenergy.predict.segment_kernels`), and the trace that drives one segment as they model it.
"""

from __future__ import annotations

import math
import sys
from types import ModuleType
from typing import Any

import numpy as np
import pandas as pd

from evenergy import bounds as B
from evenergy.errors import EvEnergyError, SimulationError
from evenergy.predict.conditions import (
    energy_interval,
    resolve_crr,
)
from evenergy.vehicle.temperature import TemperatureModel

# ------------------------------------------------------------------------------------------------
# road segments

SEGMENT_COLUMNS = ("length_m", "speed_kmh", "grade_pct")
SEGMENT_OPTIONAL = ("temp_c", "stops", "idle_s")
ROUTE_COLUMNS = ("route_id", "seq")
"""A route: the rows sharing a ``route_id``, driven in the order of ``seq`` (else in row order)."""

MILE_M = 1609.344  # international mile (exact by definition)

#: declared units: unit name -> (canonical column, factor to the canonical unit)
UNITS = {
    "length": {"m": 1.0, "km": 1000.0, "mi": MILE_M, "miles": MILE_M},
    "speed": {"km/h": 1.0, "kmh": 1.0, "m/s": 3.6, "mps": 3.6, "mph": MILE_M / 1000.0},
    "grade": {"%": 1.0, "percent": 1.0, "pct": 1.0, "decimal": 100.0, "dec": 100.0, "fraction": 100.0},
}
_CANON = {"length": "length_m", "speed": "speed_kmh", "grade": "grade_pct"}

#: column aliases (RouteE Powertrain's link features among them) -> (quantity, unit)
COLUMN_ALIASES = {
    "length_m": ("length", "m"),
    "length_km": ("length", "km"),
    "miles": ("length", "miles"),
    "length_mi": ("length", "mi"),
    "distance_m": ("length", "m"),
    "speed_kmh": ("speed", "km/h"),
    "speed_mps": ("speed", "m/s"),
    "speed_mph": ("speed", "mph"),
    "mph": ("speed", "mph"),
    "gpsspeed": ("speed", "mph"),
    "grade_pct": ("grade", "%"),
    "grade_percent": ("grade", "%"),
    "grade": ("grade", "decimal"),
    "grade_dec": ("grade", "decimal"),
}

#: units of the result columns
RESULT_UNITS = {
    "energy_wh": "Wh",
    "consumption_wh_per_km": "Wh/km",
    "duration_s": "s",
    "energy_low_wh": "Wh",
    "energy_high_wh": "Wh",
    "energy_limited_wh": "Wh",
    "feasible": "-",
    "flag_motor": "-",
    "flag_battery": "-",
    "flag_adhesion": "-",
    "soc_start": "- (displayed SOC, 0-1)",
    "soc_end": "- (displayed SOC, 0-1)",
    "below_empty": "-",
}


def normalize_segments(segments: pd.DataFrame, units: dict | None = None) -> tuple[pd.DataFrame, dict]:
    """The segment table with its length, speed and grade in ``length_m``, ``speed_kmh``, ``grade_pct``,
    and the input units it read them in.

    A column is recognised by name (``COLUMN_ALIASES``: ``miles``, ``speed_mph``, ``grade`` as a
    decimal, ...); ``units`` declares the unit of the canonical or aliased column of a quantity, e.g.
    ``{"length": "miles", "speed": "mph", "grade": "decimal"}`` (names in ``UNITS``). Two columns
    for one quantity, or an unknown unit, are an error."""
    units = dict(units or {})
    for q, u in units.items():
        if q not in UNITS:
            raise SimulationError(f"segments: unknown quantity '{q}' in units, expected one of {', '.join(UNITS)}")
        if u not in UNITS[q]:
            raise SimulationError(f"segments: unknown {q} unit '{u}', expected one of {', '.join(UNITS[q])}")
    found: dict[str, str] = {}
    for c in segments.columns:
        a = COLUMN_ALIASES.get(str(c))
        if a is None:
            continue
        if a[0] in found:
            raise SimulationError(f"segments: columns '{found[a[0]]}' and '{c}' both give the {a[0]}; keep one")
        found[a[0]] = str(c)
    if all(found.get(q) == _CANON[q] for q in _CANON) and not any(
        units.get(q) not in (None, "m", "km/h", "%") for q in _CANON
    ):
        return segments, {_CANON[q]: COLUMN_ALIASES[_CANON[q]][1] for q in _CANON}
    out = segments.copy(deep=False)
    used = {}
    for q, canon in _CANON.items():
        c = found.get(q)
        if c is None:
            continue
        unit = units.get(q, COLUMN_ALIASES[c][1])
        f = UNITS[q][unit]
        col = out[c]
        if f != 1.0:
            num = pd.to_numeric(col, errors="coerce")
            bad = (num.isna() & col.notna()).to_numpy()
            if bad.any():
                i = int(np.argmax(bad))
                raise SimulationError(f"segments, row {i + 1}, column '{c}': expected a number, found {col.iloc[i]!r}")
            col = num * f
        if c != canon:
            out = out.drop(columns=[c])
        out[canon] = col
        used[canon] = f"{unit} (column '{c}')"
    return out, used


def _check_segment_columns(segments: pd.DataFrame) -> None:
    if not isinstance(segments, pd.DataFrame):
        raise SimulationError(f"segments: expected a table (DataFrame), found {type(segments).__name__}")


def predict_segments(
    segments: pd.DataFrame,
    vehicle,
    *,
    temp_c: float = 20.0,
    payload_kg: float = 0.0,
    wind_mps: float = 0.0,
    surface: str | float | None = None,
    hvac: bool = True,
    accel_mps2: float = 1.0,
    decel_mps2: float = 1.5,
    stop_idle_s: float = 0.0,
    interval: bool = False,
    confidence: float = 0.9,
    calibration=None,
    units: dict | None = None,
    flags: bool = True,
    soc0: float = 1.0,
    battery_temp_c: float | None = None,
    table_range: tuple[float, float, float] | None = None,
) -> pd.DataFrame:
    """Energy of each road segment in one vectorized, compiled call.

    A segment without stops is driven at constant speed; one with n stops is n times: start from rest
    at ``accel_mps2``, cruise, brake to rest at ``decel_mps2`` (where the stops are too close to reach
    the speed, the peak speed falls to what the length allows).

    Physics, as in the engines: steady road load (drag on the relative airspeed, rolling resistance
    and its coast-down B term, grade) at the cruise speed; the stops' start and stop energy integrated
    over speed by Gauss-Legendre quadrature (split at the regeneration fade speeds) with the same motor
    loss map, driveline efficiency, regenerative limits and low-speed fade, tabulated once per call
    over speed and grade; the auxiliaries and HVAC at the segment's temperature over its time.
    Energies are at the battery terminals (what ``energy_kwh`` of a simulation counts).

    Parameters
    ----------
    segments : pandas.DataFrame
        One row per segment: ``length_m`` [m] (> 0 ... >= 0), ``speed_kmh`` [km/h] (the travel speed
        between stops, > 0), ``grade_pct`` [%] (rise over run x 100), optional ``temp_c`` [degC]
        (ambient, per segment; else ``temp_c``: the HVAC, the air density and, for a calibrated vehicle, the
        rolling resistance of the segment's cruise follow it, :class:`~evenergy.vehicle.temperature.TemperatureModel`;
        its stops are at ``temp_c``), ``stops`` [-] (count of stops inside the segment,
        >= 0) and ``idle_s`` [s] (standstill time; else ``stops x stop_idle_s``).
    vehicle : VehicleSpec or str
        A vehicle, a preset name or a vehicle file.
    temp_c : float
        Ambient temperature [degC] where the table has none.
    payload_kg : float
        Mass carried beyond the curb mass [kg].
    wind_mps : float
        Signed head-wind component [m/s].
    surface : str or float, optional
        A road surface of :data:`SURFACES` or a rolling-resistance coefficient [-].
    hvac : bool
        Cabin heating and cooling model on or off.
    accel_mps2, decel_mps2 : float
        Acceleration from and deceleration to the stops [m/s^2], both > 0.
    stop_idle_s : float
        Standstill time per stop [s] where the table has no ``idle_s``.
    interval : bool
        Also give the energy interval per segment.
    confidence : float
        Level of that interval [-].
    calibration : str or pathlib.Path, optional
        A calibration sidecar whose residuals give the interval.
    units : dict, optional
        Declared units of the length, speed and grade columns, e.g. ``{"length": "miles", "speed":
        "mph", "grade": "decimal"}`` (``UNITS``). Aliased columns (``COLUMN_ALIASES``: ``miles``,
        ``speed_mph``, ``grade`` as a decimal, ...) carry their unit in their name. The units read are in
        ``result.attrs["units"]``, with those of the result columns.
    flags : bool
        Also give the feasibility flags (``feasible``, ``flag_motor``, ``flag_battery``,
        ``flag_adhesion``) and the limited energy ``energy_limited_wh`` [Wh] (``segment_flags``).
    soc0 : float
        Displayed SOC [-] at the start of each route (a table with a ``route_id`` column).
    battery_temp_c : float, optional
        Battery temperature [degC] of the battery state (default 25 degC; for routes the ambient).
    table_range : (float, float, float), optional
        (max speed [km/h], min grade [%], max grade [%]) the stop-energy table must span: a call on one
        part of a table gives the energies of the call on the whole when given the whole's range.

    A ``vehicle`` column names the vehicle of each row (presets or vehicle files; ``vehicle`` is then the
    default for empty cells). A ``route_id`` column chains the SOC along each route in the order of its
    ``seq`` column (else row order) from ``soc0``: each segment is evaluated at the battery state where it
    starts (OCV, resistance, charge acceptance with its taper near a full battery) and the result gains
    ``soc_start``, ``soc_end`` [-] (displayed SOC) and ``below_empty``. The stop-energy table stays at the
    call's battery state (the middle of the usable window).

    Returns
    -------
    pandas.DataFrame
        ``energy_wh`` [Wh], ``consumption_wh_per_km`` [Wh/km], ``duration_s`` [s] (and
        ``energy_low_wh``, ``energy_high_wh`` [Wh] with ``interval=True``; the flags and
        ``energy_limited_wh`` [Wh] with ``flags=True``; ``soc_start``, ``soc_end``, ``below_empty`` for
        routes), one row per segment, same index.

    Examples
    --------
    >>> import pandas as pd
    >>> from evenergy import predict_segments
    >>> road = pd.DataFrame({"length_m": [1000.0, 2000.0], "speed_kmh": [50.0, 90.0], "grade_pct": [0.0, 2.0]})
    >>> res = predict_segments(road, "renault-zoe-q210")
    >>> res[["energy_wh", "consumption_wh_per_km", "duration_s"]].round(1)
       energy_wh  consumption_wh_per_km  duration_s
    0       93.7                   93.7        72.0
    1      472.7                  236.3        80.0
    >>> bool(res["feasible"].all()), res.attrs["units"]["input"]["speed_kmh"]
    (True, 'km/h')
    """
    _check_segment_columns(segments)
    segments, in_units = normalize_segments(segments, units)
    kw = dict(
        temp_c=temp_c,
        payload_kg=payload_kg,
        wind_mps=wind_mps,
        surface=surface,
        hvac=hvac,
        accel_mps2=accel_mps2,
        decel_mps2=decel_mps2,
        stop_idle_s=stop_idle_s,
        interval=interval,
        confidence=confidence,
        calibration=calibration,
        flags=flags,
        soc0=soc0,
        battery_temp_c=battery_temp_c,
        table_range=table_range,
    )
    if "vehicle" in segments.columns:
        res = _by_vehicle(segments, vehicle, kw)
    else:
        res = _predict_one(segments, vehicle, **kw)
    res.attrs["units"] = {"input": in_units, "output": {c: RESULT_UNITS[c] for c in res.columns if c in RESULT_UNITS}}
    return res


def _by_vehicle(segments: pd.DataFrame, default, kw) -> pd.DataFrame:
    """One call per vehicle of the ``vehicle`` column, the results put back in row order."""
    veh = segments["vehicle"]
    names = veh.where(veh.notna() & (veh.astype(str) != ""), None)
    if default is None and names.isna().any():
        bad = int(np.argmax(names.isna().to_numpy()))
        raise SimulationError(f"segments, row {bad + 1}, column 'vehicle': expected a vehicle name, found nothing")
    names = names.fillna(default if isinstance(default, str) else "").astype(str).to_numpy()
    pos = np.arange(len(segments))
    parts = []
    for name in pd.unique(names):
        rows = pos[names == name]
        sub = segments.iloc[rows].drop(columns=["vehicle"])
        v = default if name == "" else name
        try:
            r = _predict_one(sub, v, **kw)
        except EvEnergyError as e:
            if name == "":
                raise
            raise SimulationError(f"segments, row {rows[0] + 1}, column 'vehicle' ({name}): {e}") from None
        r = r.reset_index(drop=True)
        r.index = rows
        parts.append(r)
    out = pd.concat(parts).sort_index()
    out.index = segments.index
    return out


def _predict_one(
    segments,
    vehicle,
    *,
    temp_c,
    payload_kg,
    wind_mps,
    surface,
    hvac,
    accel_mps2,
    decel_mps2,
    stop_idle_s,
    interval,
    confidence,
    calibration,
    flags,
    soc0,
    battery_temp_c,
    table_range,
) -> pd.DataFrame:
    from evenergy.engine.simulation import compile_vehicle
    from evenergy.predict import segment_layout as SL
    from evenergy.vehicle.spec import load_vehicle

    missing = [c for c in SEGMENT_COLUMNS if c not in segments.columns]
    if missing:
        raise SimulationError(
            f"segments: missing column '{missing[0]}', expected columns "
            f"{', '.join(SEGMENT_COLUMNS)} (optional {', '.join(SEGMENT_OPTIONAL)}); found "
            f"{', '.join(map(str, segments.columns)) or 'none'}"
        )
    spec = load_vehicle(vehicle)
    cv = compile_vehicle(spec)
    crr = resolve_crr(spec, surface)
    # the road load at each segment's ambient temperature, as calibrate and validate model it: the air
    # density by the ideal-gas law, a calibrated vehicle's rolling-resistance coefficient (a surface given
    # keeps its own)
    tm = TemperatureModel.for_vehicle(spec)
    crr_k = tm.crr_temp_coeff_per_k if crr is None else 0.0
    for name, val in (
        ("payload_kg", payload_kg),
        ("accel_mps2", accel_mps2),
        ("decel_mps2", decel_mps2),
        ("stop_idle_s", stop_idle_s),
        ("wind_mps", wind_mps),
        ("temp_c", temp_c),
    ):
        if name not in segments.columns:  # a column, checked row by row below, replaces the default
            B.check(name, val, where="segments")

    def col(name, default=None):
        if name not in segments.columns:
            return None if default is None else default
        c = segments[name]
        try:
            return np.ascontiguousarray(c.to_numpy(dtype=np.float64))
        except (TypeError, ValueError):
            vals = pd.to_numeric(c, errors="coerce").to_numpy(dtype=np.float64)
            bad = int(np.argmax(~np.isfinite(vals)))
            raise SimulationError(
                f"segments, row {bad + 1}, column '{name}': expected a number, found {c.iloc[bad]!r}"
            ) from None

    L, V, Gp = col("length_m"), col("speed_kmh"), col("grade_pct")
    T, S, I = col("temp_c"), col("stops"), col("idle_s")
    n = len(L)
    if n == 0:
        return pd.DataFrame({"energy_wh": [], "consumption_wh_per_km": [], "duration_s": []}, index=segments.index)
    empty = np.zeros(0)
    routes = "route_id" in segments.columns
    K = kernels(n, routes=routes)  # the precompiled kernels or numba's
    code, row, gmin, gmax, vmax = SL.validate(
        K,
        L,
        V,
        Gp,
        T if T is not None else empty,
        S if S is not None else empty,
        I if I is not None else empty,
        B.limits([name for name, _ in SL.ERRORS.values()]),
    )
    if code:
        cname = SL.ERRORS[code][0]
        arr = {"length_m": L, "speed_kmh": V, "grade_pct": Gp, "temp_c": T, "stops": S, "idle_s": I}[cname]
        raise SimulationError(
            f"segments, row {row + 1}, column '{cname}': expected {B.BOUNDS[cname].expected}, "
            f"found {B.BOUNDS[cname].found(arr[row])}"
        )
    s = spec
    mass = s.mass_kg + payload_kg
    sc = np.array(
        [
            mass,
            wind_mps,
            s.crr if crr is None else crr,
            accel_mps2,
            decel_mps2,
            float(cv.aux_power_w(0.0, False, 0.0)),
            stop_idle_s,
            s.hvac_comfort_low_c,
            s.hvac_comfort_high_c,
            s.hvac_heating_w_per_k,
            s.hvac_cooling_w_per_k,
            s.hvac_max_heating_w,
            s.hvac_max_cooling_w,
            1.0 if hvac else 0.0,
            float(temp_c),
            1.0 if tm.air_density_from_temp else 0.0,
            crr_k,
        ]
    )
    if table_range is not None:
        vmax = max(vmax, float(table_range[0]))
        gmin = min(gmin, float(table_range[1]) * 0.01)
        gmax = max(gmax, float(table_range[2]) * 0.01)
    tbl, tg = _stop_table(K, cv, sc, vmax, gmin, gmax)
    t_batt = 25.0 if battery_temp_c is None else float(battery_temp_c)
    bat = SL.battery_state(K, cv, t_batt_c=t_batt)
    args = (
        L,
        V,
        Gp,
        T if T is not None else empty,
        S if S is not None else empty,
        I if I is not None else empty,
        cv.vp,
        sc,
        cv.loss_map.loss_w,
        tbl,
        tg,
    )
    res, fl = SL.segments(K, *args, bat, flags=flags)
    out = {"energy_wh": res[0], "consumption_wh_per_km": res[1], "duration_s": res[2]}
    if routes:
        from evenergy.engine import chain as C

        B.check("soc0", soc0, where="segments")
        order, starts = _route_order(segments)
        t_r = float(temp_c) if battery_temp_c is None else t_batt
        bats = C.battery_rows(cv.vp, t_r, cv.ocv_tbl, cv.r_tbl).reshape((1, 2, -1))
        soc_c = np.full(len(starts) - 1, float(cv.cell_soc(soc0)))
        rr = K.routes(order, starts, *args, bats, soc_c)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = {
                "energy_wh": rr[0],
                "consumption_wh_per_km": np.where(L > 0, rr[0] * 1000.0 / L, np.nan),
                "duration_s": res[2],
            }
        out["soc_start"] = cv.displayed_soc(rr[1])
        out["soc_end"] = cv.displayed_soc(rr[2])
        out["below_empty"] = out["soc_end"] < 0.0
    if flags:
        e_lim = res[3]
        out["feasible"] = fl == 0
        out["flag_motor"] = (fl & SL.FLAG_MOTOR) != 0
        out["flag_battery"] = (fl & SL.FLAG_BATTERY) != 0
        out["flag_adhesion"] = (fl & SL.FLAG_ADHESION) != 0
        out["energy_limited_wh"] = e_lim if "route_id" not in segments.columns else e_lim - res[0] + out["energy_wh"]
    if interval:
        iv = energy_interval(spec, confidence, calibration)
        out["energy_low_wh"], out["energy_high_wh"] = iv.apply(out["energy_wh"])
    return pd.DataFrame(out, index=segments.index, copy=False)


def kernels(rows: int, routes: bool = False) -> ModuleType:
    """The kernel set for a call of ``rows`` segments: the precompiled module where it is built and current,
    the call has at most :data:`evenergy.predict.segment_layout.AOT_MAX_ROWS` rows and no route chain, and numba's kernels are not loaded
    in this process yet; else :mod:`evenergy.predict.segment_kernels`."""
    from evenergy.predict import segment_layout as SL

    if not routes and rows <= SL.AOT_MAX_ROWS and "evenergy.predict.segment_kernels" not in sys.modules:
        from evenergy.engine import aot

        module = aot.load(unit=SL.SEGMENTS)
        if module is not None:
            return module
    from evenergy.predict import segment_kernels

    return segment_kernels


def _route_order(segments: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Row numbers route by route (routes in order of appearance, each in the order of ``seq`` or of the
    rows) and where each route starts in them."""
    rid = pd.factorize(segments["route_id"], use_na_sentinel=False)[0]
    if "seq" in segments.columns:
        seq = pd.to_numeric(segments["seq"], errors="coerce").to_numpy(dtype=np.float64)
        if not np.isfinite(seq).all():
            bad = int(np.argmax(~np.isfinite(seq)))
            raise SimulationError(
                f"segments, row {bad + 1}, column 'seq': expected a number, found {segments['seq'].iloc[bad]!r}"
            )
        order = np.lexsort((seq, rid))
    else:
        order = np.argsort(rid, kind="stable")
    counts = np.bincount(rid)
    starts = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return order.astype(np.int64), starts


def segments_summary(segments: pd.DataFrame, result: pd.DataFrame) -> dict:
    """Totals of a :func:`predict_segments` call: count, length (km), energy (kWh), consumption
    (Wh/km), duration (s), and the interval (kWh) where the result has one."""
    total_wh = float(result["energy_wh"].sum())
    length_km = float(segments["length_m"].sum()) / 1000.0
    info: dict[str, Any] = {
        "segments": len(result),
        "length_km": length_km,
        "energy_kwh": total_wh / 1000.0,
        "consumption_wh_per_km": total_wh / length_km if length_km > 0 else None,
    }
    if "energy_low_wh" in result.columns:
        info["interval_kwh"] = [
            float(result["energy_low_wh"].sum()) / 1000.0,
            float(result["energy_high_wh"].sum()) / 1000.0,
        ]
    info["duration_s"] = float(result["duration_s"].sum())
    return info


_TABLES: dict = {}


def _stop_table(K, cv, sc, vmax_kmh, gmin, gmax):
    """The stop-energy table of a call (on the kernel set ``K``), kept for calls with the same vehicle,
    conditions and ranges (ranges widened to whole 10 km/h and 1 % steps so that calls on similar data
    share it)."""
    from evenergy.predict import segment_layout as SL

    vmax = math.ceil(vmax_kmh / 10.0 + 1e-9) * 10.0
    g0 = math.floor(gmin * 100.0 - 1e-9) / 100.0
    g1 = math.ceil(gmax * 100.0 + 1e-9) / 100.0
    key = (id(cv), cv.vp.tobytes(), sc.tobytes(), vmax, g0, g1)
    hit = _TABLES.get(key)
    if hit is None:
        if len(_TABLES) > 16:
            _TABLES.clear()
        bat = SL.battery_state(K, cv)
        hit = _TABLES[key] = SL.stop_table(K, cv.vp, sc, cv.loss_map.loss_w, vmax / 3.6, g0, g1, bat)
    return hit


# ------------------------------------------------------------------------------------------------
# a lookup table for routers

TABLE_SPEEDS_KMH = tuple(float(round(5.0 * 1.05**k, 6)) for k in range(72))  # 5 ... 165 km/h, 5 % steps
TABLE_GRADES_PCT = tuple(float(x) for x in np.round(np.arange(-20.0, 20.0 + 1e-9, 0.25), 6))
TABLE_TEMPS_C = tuple(float(x) for x in np.arange(-30.0, 45.0 + 1e-9, 1.0))


def segment_energy_table(
    vehicle,
    *,
    speeds_kmh=TABLE_SPEEDS_KMH,
    grades_pct=TABLE_GRADES_PCT,
    temps_c=TABLE_TEMPS_C,
    **conditions,
) -> pd.DataFrame:
    """A vehicle's segment consumption as a lookup table over speed x grade x temperature, for routers.

    One row per grid node: ``speed_kmh`` [km/h], ``grade_pct`` [%], ``temp_c`` [degC] and
    ``consumption_wh_per_km`` [Wh/km] at the battery terminals of a segment driven at constant speed
    without stops (:func:`predict_segments` on 1 km; ``conditions`` are its keywords: payload_kg,
    wind_mps, surface, hvac, ...). A router (RouteE Compass-like: an energy cost per link from the link's
    speed, grade and the ambient temperature) interpolates it trilinearly (:func:`interpolate_segment_energy`)
    and multiplies by the link length; on the default grid (speeds in 5 % steps, grades in 0.25 %, 1 degC)
    that stays within 1 % of :func:`predict_segments` (tests/predict/test_segment_api.py). Stops and SOC
    are not in the table: a router that needs them calls :func:`predict_segments`.

    Examples
    --------
    >>> t = segment_energy_table("renault-zoe-q210", speeds_kmh=[50.0, 90.0], grades_pct=[0.0], temps_c=[20.0])
    >>> t.round(1)
       speed_kmh  grade_pct  temp_c  consumption_wh_per_km
    0       50.0        0.0    20.0                   93.7
    1       90.0        0.0    20.0                  153.4
    """
    s = np.asarray(speeds_kmh, dtype=float)
    g = np.asarray(grades_pct, dtype=float)
    t = np.asarray(temps_c, dtype=float)
    for name, a in (("speeds_kmh", s), ("grades_pct", g), ("temps_c", t)):
        if a.ndim != 1 or len(a) == 0 or np.any(np.diff(a) <= 0):
            raise SimulationError(f"segment table: {name} must be a non-empty increasing list of numbers")
    ss, gg, tt = np.meshgrid(s, g, t, indexing="ij")
    seg = pd.DataFrame({"length_m": 1000.0, "speed_kmh": ss.ravel(), "grade_pct": gg.ravel(), "temp_c": tt.ravel()})
    res = predict_segments(seg, vehicle, flags=False, **conditions)
    out = seg.drop(columns=["length_m"])
    out["consumption_wh_per_km"] = res["consumption_wh_per_km"].to_numpy()
    out.attrs["units"] = {"speed_kmh": "km/h", "grade_pct": "%", "temp_c": "degC", "consumption_wh_per_km": "Wh/km"}
    return out


def write_segment_energy_table(vehicle, path, **kwargs) -> pd.DataFrame:
    """:func:`segment_energy_table` written to Parquet, its schema metadata naming the vehicle, the
    units, the grid and the interpolation (``evenergy.segment_table`` key, JSON); or, to a ``.onnx``
    path, as an ONNX model that does the interpolation (:mod:`evenergy.predict.table_onnx`; the same
    metadata in its properties)."""
    import json
    from pathlib import Path

    import pyarrow as pa
    import pyarrow.parquet as pq

    from evenergy._util.io import atomic_path
    from evenergy.vehicle.spec import load_vehicle

    path = Path(path)
    if path.suffix.lower() not in (".parquet", ".onnx"):
        raise SimulationError(
            f"{path}: expected a .parquet or .onnx file for the segment table, found '{path.suffix or 'no suffix'}'"
        )
    if path.suffix.lower() == ".onnx":
        from evenergy.predict.table_onnx import _onnx

        _onnx()  # the package is there before the table is computed
    spec = load_vehicle(vehicle)
    t = segment_energy_table(spec, **kwargs)
    meta = {
        "vehicle": spec.name,
        "units": t.attrs["units"],
        "axes": ["speed_kmh", "grade_pct", "temp_c"],
        "interpolation": "trilinear on the grid, clamped at its edges",
        "energy": "battery terminals, constant speed, no stops; Wh = consumption_wh_per_km x length_km",
        "conditions": {k: v for k, v in kwargs.items() if k not in ("speeds_kmh", "grades_pct", "temps_c")},
    }
    if path.suffix.lower() == ".onnx":
        from evenergy.predict.table_onnx import segment_table_model

        data = segment_table_model(t, meta).SerializeToString()
        with atomic_path(path) as tmp:
            Path(tmp).write_bytes(data)
        return t
    tbl = pa.Table.from_pandas(t, preserve_index=False)
    tbl = tbl.replace_schema_metadata(
        {**(tbl.schema.metadata or {}), b"evenergy.segment_table": json.dumps(meta, default=str).encode()}
    )
    with atomic_path(path) as tmp:
        pq.write_table(tbl, tmp)
    return t


def interpolate_segment_energy(table: pd.DataFrame, speed_kmh, grade_pct, temp_c) -> np.ndarray:
    """Consumption [Wh/km] at (speed [km/h], grade [%], temperature [degC]) by trilinear interpolation
    of a :func:`segment_energy_table` (clamped at the grid's edges)."""
    axes = [np.unique(table[c].to_numpy()) for c in ("speed_kmh", "grade_pct", "temp_c")]
    cube = (
        table.sort_values(["speed_kmh", "grade_pct", "temp_c"])["consumption_wh_per_km"]
        .to_numpy()
        .reshape(tuple(len(a) for a in axes))
    )
    pts = [np.atleast_1d(np.asarray(x, dtype=float)) for x in (speed_kmh, grade_pct, temp_c)]
    idx, frac = [], []
    for a, x in zip(axes, pts):
        x = np.clip(x, a[0], a[-1])
        if len(a) == 1:
            idx.append(np.zeros(len(x), dtype=int))
            frac.append(np.zeros(len(x)))
            continue
        i = np.clip(np.searchsorted(a, x, side="right") - 1, 0, len(a) - 2)
        idx.append(i)
        frac.append((x - a[i]) / (a[i + 1] - a[i]))
    out = np.zeros(np.broadcast_shapes(*(p.shape for p in pts)))
    for di in (0, 1):
        for dj in (0, 1):
            for dk in (0, 1):
                w = (
                    (frac[0] if di else 1 - frac[0])
                    * (frac[1] if dj else 1 - frac[1])
                    * (frac[2] if dk else 1 - frac[2])
                )
                ii = [np.minimum(idx[m] + d, cube.shape[m] - 1) for m, d in enumerate((di, dj, dk))]
                out = out + w * cube[ii[0], ii[1], ii[2]]
    return out


def segment_trace(
    length_m: float,
    speed_kmh: float,
    stops: int = 0,
    accel_mps2: float = 1.0,
    decel_mps2: float = 1.5,
    grade_pct: float = 0.0,
    dt: float = 0.1,
    idle_s: float = 0.0,
):
    """A trace that drives one segment as :func:`predict_segments` models it (for checks and plots)."""
    from evenergy.engine.simulation import Trace

    v = speed_kmh / 3.6
    g = math.atan(grade_pct / 100.0)
    if stops == 0:
        n = max(2, int(math.ceil(length_m / v / dt)) + 1)
        t = np.linspace(0.0, length_m / v, n)
        return Trace("segment", t, np.full(n, v), np.full(n, g))
    k = 1 / (2 * accel_mps2) + 1 / (2 * decel_mps2)
    vp = min(v, math.sqrt(length_m / (stops * k)))
    cruise = (length_m - stops * vp * vp * k) / stops / vp
    ta, tb = vp / accel_mps2, vp / decel_mps2
    per = ta + cruise + tb + idle_s / stops
    t_parts, v_parts = [], []
    for j in range(stops):
        t0 = j * per
        tt = np.concatenate(
            [
                np.arange(0, ta, dt),
                [ta],
                ta + np.arange(dt, cruise, dt) if cruise > dt else [],
                [ta + cruise],
                ta + cruise + np.arange(dt, tb, dt),
                [ta + cruise + tb],
            ]
        )
        tt = np.unique(np.asarray(tt, float))
        vv = np.where(
            tt <= ta,
            accel_mps2 * tt,
            np.where(tt <= ta + cruise, vp, np.maximum(vp - decel_mps2 * (tt - ta - cruise), 0.0)),
        )
        if idle_s > 0:
            tt = np.append(tt, ta + cruise + tb + idle_s / stops)
            vv = np.append(vv, 0.0)
        if j:
            tt, vv = tt[1:], vv[1:]
        t_parts.append(t0 + tt)
        v_parts.append(vv)
    t = np.concatenate(t_parts)
    vv = np.concatenate(v_parts)
    return Trace("segment", t, vv, np.full(len(t), g))


__all__ = [
    "SEGMENT_COLUMNS",
    "SEGMENT_OPTIONAL",
    "ROUTE_COLUMNS",
    "UNITS",
    "COLUMN_ALIASES",
    "RESULT_UNITS",
    "MILE_M",
    "normalize_segments",
    "predict_segments",
    "kernels",
    "segments_summary",
    "TABLE_SPEEDS_KMH",
    "TABLE_GRADES_PCT",
    "TABLE_TEMPS_C",
    "segment_energy_table",
    "write_segment_energy_table",
    "interpolate_segment_energy",
    "segment_trace",
]
