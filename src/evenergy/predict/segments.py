"""Energy of road segments in one vectorized, compiled call (the kernels are in
:mod:`evenergy.predict.segment_kernels`), and the trace that drives one segment as they model it.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from evenergy import bounds as B
from evenergy.errors import SimulationError
from evenergy.predict.conditions import (
    energy_interval,
    resolve_crr,
)

# ------------------------------------------------------------------------------------------------
# road segments

SEGMENT_COLUMNS = ("length_m", "speed_kmh", "grade_pct")
SEGMENT_OPTIONAL = ("temp_c", "stops", "idle_s")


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
        (ambient, per segment; else ``temp_c``), ``stops`` [-] (count of stops inside the segment,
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

    Returns
    -------
    pandas.DataFrame
        ``energy_wh`` [Wh], ``consumption_wh_per_km`` [Wh/km], ``duration_s`` [s] (and
        ``energy_low_wh``, ``energy_high_wh`` [Wh] with ``interval=True``), one row per segment, same
        index.

    Examples
    --------
    >>> import pandas as pd
    >>> from evenergy import predict_segments
    >>> road = pd.DataFrame({"length_m": [1000.0, 2000.0], "speed_kmh": [50.0, 90.0], "grade_pct": [0.0, 2.0]})
    >>> predict_segments(road, "renault-zoe-q210").round(1)
       energy_wh  consumption_wh_per_km  duration_s
    0       93.7                   93.7        72.0
    1      472.7                  236.3        80.0
    """
    from evenergy.engine.simulation import compile_vehicle
    from evenergy.predict import segment_kernels as SK
    from evenergy.vehicle.spec import load_vehicle

    if not isinstance(segments, pd.DataFrame):
        raise SimulationError(f"segments: expected a table (DataFrame), found {type(segments).__name__}")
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
    for name, val in (
        ("payload_kg", payload_kg),
        ("accel_mps2", accel_mps2),
        ("decel_mps2", decel_mps2),
        ("stop_idle_s", stop_idle_s),
        ("wind_mps", wind_mps),
        ("temp_c", temp_c),
    ):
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
        return pd.DataFrame({"energy_wh": [], "consumption_wh_per_km": [], "duration_s": []})
    empty = np.zeros(0)
    code, row, gmin, gmax, vmax = SK.validate(
        L,
        V,
        Gp,
        T if T is not None else empty,
        S if S is not None else empty,
        I if I is not None else empty,
        B.limits([name for name, _ in SK.ERRORS.values()]),
    )
    if code:
        cname = SK.ERRORS[code][0]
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
        ]
    )
    tbl, tg = _stop_table(cv, sc, vmax, gmin, gmax)
    res = SK.segments(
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
        SK.battery_state(cv),
    )
    out = {"energy_wh": res[0], "consumption_wh_per_km": res[1], "duration_s": res[2]}
    if interval:
        iv = energy_interval(spec, confidence, calibration)
        out["energy_low_wh"], out["energy_high_wh"] = iv.apply(res[0])
    return pd.DataFrame(out, index=segments.index, copy=False)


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


def _stop_table(cv, sc, vmax_kmh, gmin, gmax):
    """The stop-energy table of a call, kept for calls with the same vehicle, conditions and ranges
    (ranges widened to whole 10 km/h and 1 % steps so that calls on similar data share it)."""
    from evenergy.predict import segment_kernels as SK

    vmax = math.ceil(vmax_kmh / 10.0 + 1e-9) * 10.0
    g0 = math.floor(gmin * 100.0 - 1e-9) / 100.0
    g1 = math.ceil(gmax * 100.0 + 1e-9) / 100.0
    key = (id(cv), cv.vp.tobytes(), sc.tobytes(), vmax, g0, g1)
    hit = _TABLES.get(key)
    if hit is None:
        if len(_TABLES) > 16:
            _TABLES.clear()
        hit = _TABLES[key] = SK.stop_table(cv.vp, sc, cv.loss_map.loss_w, vmax / 3.6, g0, g1, SK.battery_state(cv))
    return hit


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
    "predict_segments",
    "segments_summary",
    "segment_trace",
]
