"""Signals derived from a normalized log: 1 s resampling, acceleration, grade, driving modes, summary.

Methods
-------
**Energy-preserving resampling** (:func:`resample_1hz`). Every numeric column is taken as the
piecewise-linear function through its samples (the same function the trapezoid rule integrates).
A bin ``[t_k, t_k + dt_k)`` gets the exact mean of that function over the bin, computed from its
running integral evaluated at the bin edges. Hence ``sum(p_batt_w * dt_s)`` over the bins equals the
trapezoid integral of ``p_batt_w`` over the log, and ``sum(speed_mps * dt_s)`` its distance, to
rounding. Bins are ``period_s`` long from ``t = 0``; the last one ends at the last sample (its
``dt_s`` is shorter). ``time_s`` is the bin start.

**Energy-consistent acceleration**. With ``v0``, ``v1`` the speed at the edges of a bin and
``dx = speed_mps * dt_s`` the distance covered in it, ``accel_mps2 = (v1**2 - v0**2) / (2 dx)``,
the derivative of ``v**2 / 2`` over distance. It is the acceleration whose inertial power, taken
with the bin's mean speed, integrates to the change of kinetic energy:
``m * accel_mps2 * speed_mps * dt_s = m (v1**2 - v0**2) / 2`` exactly, so the sum over a trip is
``m (v_end**2 - v_start**2) / 2``. Bins that do not move (``dx`` below 1 mm) use ``(v1 - v0) / dt``.

**Grade** (:func:`grade_from_elevation`, the one algorithm of :mod:`evenergy.cycles.grade`).
Elevation is taken as a function of the distance travelled: cell medians over ``step_m`` of road, a
running median against GPS spikes, the least-squares slope over ``window_m`` of road, limited to
``max_grade``, in radians, and 0 where the car stands still.

**Driving modes** (:func:`segment_modes`). ``standstill`` below ``v_stop_mps``; otherwise the
sample regenerates when the motor torque is negative (where logged), else when the battery power
net of the logged auxiliaries is negative, else when the car decelerates faster than its coasting
losses explain; a regenerating sample is ``regen_braking`` when the brake is pressed (a logged brake
signal, else the log's own regenerative-braking flag, else a deceleration beyond ``a_brake_mps2``)
and ``regen_coasting`` otherwise (pedals released); every other moving sample is ``traction``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from evenergy.cycles.grade import grade_from_elevation
from evenergy.errors import LogFormatError
from evenergy.realworld.logs._common import STATIONARY_M

MODES = ("traction", "regen_braking", "regen_coasting", "standstill")


# ---------------------------------------------------------------------------------------------
# integration helpers


def _fill_inside(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear fill of NaN (holding the end values); returns the filled copy and the NaN mask."""
    nan = np.isnan(y)
    if not nan.any():
        return y, nan
    if nan.all():
        return np.zeros_like(y), nan
    return np.interp(t, t[~nan], y[~nan]), nan


def integral_at(t: np.ndarray, y: np.ndarray, te: np.ndarray) -> np.ndarray:
    """Integral from ``t[0]`` to each ``te`` of the piecewise-linear function through ``(t, y)``."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    te = np.asarray(te, dtype=float)
    if t.size == 1:
        return y[0] * (te - t[0])
    dt = np.diff(t)
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * dt)))
    k = np.clip(np.searchsorted(t, te, side="right") - 1, 0, t.size - 2)
    tau = te - t[k]
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = np.where(dt[k] > 0, (y[k + 1] - y[k]) / dt[k], 0.0)
    return cum[k] + y[k] * tau + 0.5 * slope * tau * tau


def trapezoid(t, y) -> float:
    """Trapezoid integral of ``y(t)`` over the intervals where both ends are finite."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 2:
        return 0.0
    seg = 0.5 * (y[1:] + y[:-1]) * np.diff(t)
    return float(np.nansum(seg))


def _integrate(df: pd.DataFrame, y: np.ndarray) -> float:
    """Integral over time of a column: bin sums for resampled tables, trapezoid otherwise."""
    if "dt_s" in df.columns:
        return float(np.nansum(np.asarray(y, dtype=float) * df["dt_s"].to_numpy(dtype=float)))
    return trapezoid(df["time_s"].to_numpy(dtype=float), y)


def cumulative_distance(df: pd.DataFrame) -> np.ndarray:
    """Distance travelled at each sample, m (trapezoid of speed; bin sums for resampled tables)."""
    v = np.nan_to_num(df["speed_mps"].to_numpy(dtype=float))
    if "dt_s" in df.columns:
        return np.concatenate(([0.0], np.cumsum(v * df["dt_s"].to_numpy(dtype=float))[:-1]))
    t = df["time_s"].to_numpy(dtype=float)
    return np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))


# ---------------------------------------------------------------------------------------------
# resampling and acceleration


def resample_1hz(df: pd.DataFrame, period_s: float = 1.0) -> pd.DataFrame:
    """Energy-preserving resampling onto bins of ``period_s`` (see the module docstring).

    Adds ``dt_s`` (bin length), ``accel_mps2`` (energy-consistent acceleration) and
    ``distance_m`` (distance at the bin start). Text columns take the value at the bin start.
    """
    if not (np.isfinite(period_s) and period_s > 0):
        raise LogFormatError(f"resample: expected a positive period, found {period_s} s")
    t = df["time_s"].to_numpy(dtype=float)
    if t.size < 2:
        raise LogFormatError(f"{df.attrs.get('source_file', 'log')}: expected at least two samples to resample")
    t_end = t[-1]
    from evenergy.bounds import check_size

    check_size(
        "resampled_rows",
        (t_end - t[0]) / period_s + 1,
        f"{df.attrs.get('source_file', 'log')}: resampling {t_end - t[0]:g} s on {period_s:g} s bins",
        LogFormatError,
    )
    edges = np.arange(t[0], t_end, period_s)
    if t_end - edges[-1] > 1e-9 * max(1.0, abs(t_end)):
        edges = np.append(edges, t_end)
    else:
        edges[-1] = t_end
    if edges.size < 2:
        edges = np.array([t[0], t_end])
    dt = np.diff(edges)
    out: dict[str, np.ndarray] = {"time_s": edges[:-1], "dt_s": dt}
    bin_of_sample = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, dt.size - 1)
    for c in df.columns:
        if c in ("time_s", "dt_s", "accel_mps2", "distance_m", "mode"):
            continue
        col = df[c]
        if col.dtype.kind in "fiub":
            y = col.to_numpy(dtype=float)
            yf, nan = _fill_inside(t, y)
            mean = np.diff(integral_at(t, yf, edges)) / dt
            if nan.any():
                bad = np.zeros(dt.size, dtype=bool)
                bad[bin_of_sample[nan]] = True
                mean[bad] = np.nan
            out[c] = mean
        else:
            out[c] = col.to_numpy()[np.searchsorted(t, edges[:-1], side="right") - 1]
    v = np.nan_to_num(df["speed_mps"].to_numpy(dtype=float))
    v_edges = np.interp(edges, t, v)
    dx = np.nan_to_num(out["speed_mps"]) * dt
    out["accel_mps2"] = energy_consistent_acceleration(v_edges, dx, dt)
    out["distance_m"] = np.concatenate(([0.0], np.cumsum(dx)[:-1]))
    res = pd.DataFrame(out)
    res.attrs = dict(df.attrs)
    res.attrs["resampled_s"] = period_s
    return res


def energy_consistent_acceleration(v_edges: np.ndarray, dx: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """``(v1**2 - v0**2) / (2 dx)`` per bin; ``(v1 - v0) / dt`` where the bin does not move."""
    v0, v1 = v_edges[:-1], v_edges[1:]
    moving = dx > 1e-3
    a = np.empty_like(dx, dtype=float)
    a[moving] = (v1[moving] ** 2 - v0[moving] ** 2) / (2.0 * dx[moving])
    a[~moving] = (v1[~moving] - v0[~moving]) / dt[~moving]
    return a


def speed_acceleration(df: pd.DataFrame, smooth_s: float = 1.0) -> np.ndarray:
    """Acceleration of a raw (not resampled) log: centred differences of the speed smoothed with a
    centred running mean of ``smooth_s``. For energy bookkeeping use :func:`resample_1hz`."""
    t = df["time_s"].to_numpy(dtype=float)
    v = np.nan_to_num(df["speed_mps"].to_numpy(dtype=float))
    if t.size < 3:
        return np.zeros_like(v)
    step = float(np.median(np.diff(t)))
    w = max(1, int(round(smooth_s / step))) if step > 0 else 1
    vs = pd.Series(v).rolling(w, center=True, min_periods=1).mean().to_numpy() if w > 1 else v
    return np.gradient(vs, t)


# ---------------------------------------------------------------------------------------------
# grade: one algorithm for logs, cycle files and GPX tracks (evenergy.cycles.grade)


# ---------------------------------------------------------------------------------------------
# driving modes


def segment_modes(
    df: pd.DataFrame,
    v_stop_mps: float = 0.5,
    a_brake_mps2: float = -1.0,
    torque_eps_nm: float = 2.0,
    p_regen_w: float = 200.0,
    accel=None,
) -> pd.Series:
    """Driving mode of each sample: traction, regen_braking, regen_coasting or standstill."""
    v = np.nan_to_num(df["speed_mps"].to_numpy(dtype=float))
    if accel is None:
        accel = df["accel_mps2"].to_numpy(dtype=float) if "accel_mps2" in df.columns else speed_acceleration(df)
    a = np.nan_to_num(np.asarray(accel, dtype=float))
    if "motor_torque_nm" in df.columns and np.isfinite(df["motor_torque_nm"]).any():
        tq = df["motor_torque_nm"].to_numpy(dtype=float)
        regen = tq < -torque_eps_nm
        how_regen = "motor torque < 0"
    elif "p_batt_w" in df.columns and np.isfinite(df["p_batt_w"]).any():
        p = df["p_batt_w"].to_numpy(dtype=float).copy()
        for aux in ("p_aux_w", "p_lv_aux_w"):
            if aux in df.columns:
                p = p - np.nan_to_num(df[aux].to_numpy(dtype=float))
        regen = p < -p_regen_w
        how_regen = "battery power net of auxiliaries < 0"
    else:
        regen = a < -0.3
        how_regen = "deceleration"
    if "brake" in df.columns and np.isfinite(df["brake"]).any():
        braking = np.nan_to_num(df["brake"].to_numpy(dtype=float)) > 0.5
        how_brake = "brake signal"
    elif "regen_signal" in df.columns and np.isfinite(df["regen_signal"]).any():
        braking = np.nan_to_num(df["regen_signal"].to_numpy(dtype=float)) > 0.5
        how_brake = "regenerative braking signal"
    else:
        braking = a < a_brake_mps2
        how_brake = f"deceleration < {a_brake_mps2} m/s^2"
    mode = np.where(regen, np.where(braking, "regen_braking", "regen_coasting"), "traction")
    mode = np.where(v < v_stop_mps, "standstill", mode)
    s = pd.Series(pd.Categorical(mode, categories=list(MODES)), index=df.index, name="mode")
    s.attrs = {"regen_from": how_regen, "braking_from": how_brake}
    return s


def add_derived(df: pd.DataFrame, window_m: float = 200.0) -> pd.DataFrame:
    """A copy with ``distance_m``, ``accel_mps2`` (when absent), ``grade_rad`` (with elevation) and
    ``mode`` added."""
    out = df.copy()
    out["distance_m"] = cumulative_distance(out)
    if "accel_mps2" not in out.columns:
        out["accel_mps2"] = speed_acceleration(out)
    if "elevation_m" in out.columns and np.isfinite(out["elevation_m"]).sum() > 1:
        out["grade_rad"] = grade_from_elevation(
            out["distance_m"], out["elevation_m"], out["speed_mps"], window_m=window_m
        )
    m = segment_modes(out)
    out["mode"] = m
    out.attrs = dict(df.attrs)
    out.attrs["modes"] = dict(m.attrs)
    return out


# ---------------------------------------------------------------------------------------------
# summary


def summary(df: pd.DataFrame) -> dict:
    """Per-trip figures: duration, distance, battery energy from V*I, regenerated energy, ...

    ``stationary`` is True for a log that moves less than 100 m (charging, parked): its
    ``kwh_per_100km`` is None, never a division by a distance of zero. ``warnings`` lists the repairs
    the reader made (short gaps interpolated, ...), when there are any.
    """
    t = df["time_s"].to_numpy(dtype=float)
    duration = float(t[-1] - t[0] + (df["dt_s"].iloc[-1] if "dt_s" in df.columns else 0.0))
    dist = _integrate(df, np.nan_to_num(df["speed_mps"].to_numpy(dtype=float)))
    out = {
        "trip": df.attrs.get("trip"),
        "format": df.attrs.get("format"),
        "vehicle_hint": df.attrs.get("vehicle_hint"),
        "start_datetime": df.attrs.get("start_datetime"),
        "n_samples": int(len(df)),
        "duration_s": duration,
        "distance_km": dist / 1000.0,
        "stationary": bool(not dist > STATIONARY_M),
    }
    if "p_batt_w" in df.columns:
        p = df["p_batt_w"].to_numpy(dtype=float)
        e = _integrate(df, p) / 3.6e6
        out["energy_kwh"] = e
        out["traction_kwh"] = _integrate(df, np.clip(p, 0.0, None)) / 3.6e6
        out["regen_kwh"] = _integrate(df, np.clip(-p, 0.0, None)) / 3.6e6
        out["kwh_per_100km"] = e / (dist / 1e5) if dist > STATIONARY_M else None
    if "p_aux_w" in df.columns:
        out["aux_kwh"] = _integrate(df, df["p_aux_w"].to_numpy(dtype=float)) / 3.6e6
    for c, key in (("ambient_temp_c", "ambient_temp_mean_c"), ("batt_temp_c", "batt_temp_mean_c")):
        if c in df.columns and np.isfinite(df[c]).any():
            out[key] = float(np.nanmean(df[c].to_numpy(dtype=float)))
    if "soc" in df.columns and np.isfinite(df["soc"]).any():
        s = df["soc"].to_numpy(dtype=float)
        fin = s[np.isfinite(s)]
        out["soc_start"] = float(fin[0])
        out["soc_end"] = float(fin[-1])
    if df.attrs.get("warnings"):
        out["warnings"] = list(df.attrs["warnings"])
    return out


def trip_groups(table: pd.DataFrame, where: object = "table"):
    """``(name, rows)`` of each trip of a table with a ``trip`` column, in order of appearance; a row
    without a trip name is an error naming it (grouping would drop it silently)."""
    missing = table["trip"].isna().to_numpy()
    if missing.any():
        i = int(np.flatnonzero(missing)[0])
        raise LogFormatError(
            f"{where}, row {i + 1}, column 'trip': expected a trip name, found none "
            f"({int(missing.sum())} row(s) without one)"
        )
    return table.groupby("trip", sort=False)


def split_trips(long: pd.DataFrame) -> list[pd.DataFrame]:
    """The trips of a long table with a ``trip`` column (as ``read_logs(..., concat=True)`` makes),
    each with its own metadata back in ``attrs``."""
    trips = long.attrs.get("trips", {})
    out = []
    for name, g in trip_groups(long, long.attrs.get("source_file", "table")):
        g = g.drop(columns="trip").reset_index(drop=True)
        g.attrs = dict(trips.get(name, {}), trip=name)
        out.append(g)
    return out


def summary_table(logs) -> pd.DataFrame:
    """One summary row per trip, from a list of logs or a long table with a ``trip`` column."""
    if isinstance(logs, pd.DataFrame):
        if "trip" in logs.columns:
            return pd.DataFrame([summary(g) for g in split_trips(logs)])
        return pd.DataFrame([summary(logs)])
    return pd.DataFrame([summary(d) for d in logs])


__all__ = [
    "MODES",
    "integral_at",
    "trapezoid",
    "cumulative_distance",
    "resample_1hz",
    "energy_consistent_acceleration",
    "speed_acceleration",
    "segment_modes",
    "add_derived",
    "summary",
    "split_trips",
    "summary_table",
    "trip_groups",
]
