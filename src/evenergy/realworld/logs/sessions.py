"""Charging sessions and repeated drives in logs: what a log holds besides the drives to learn from.

A log recorded by an app while the car charges has a stretch at standstill with the battery taking
energy in; the e-208 collection also holds files cut out of longer ones. Both are found here, on the
normalized tables the readers return, so that import, calibration and validation leave them out alike.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evenergy.units import J_PER_KWH


def trip_name(df: pd.DataFrame) -> str:
    """The trip's name: its ``trip`` attribute, else the stem of its source file."""
    return str(df.attrs.get("trip") or Path(str(df.attrs.get("source_file", "log"))).stem)


#: A charging session: the car standing (speed below 0.5 m/s) while the battery takes in more than
#: this power [W] ...
CHARGE_POWER_W = 1000.0
#: ... for at least this long [s] (a regenerating stop lasts seconds, a charging stop minutes).
CHARGE_MIN_S = 120.0


def charging_runs(df: pd.DataFrame) -> list[tuple[int, int]]:
    """Sample index ranges ``[i0, i1)`` of the charging sessions in a log (:data:`CHARGE_POWER_W`,
    :data:`CHARGE_MIN_S`); short interruptions of up to 30 s inside a session are bridged."""
    if "p_batt_w" not in df.columns or "speed_mps" not in df.columns or "time_s" not in df.columns:
        return []
    t = df["time_s"].to_numpy(dtype=float)
    v = np.nan_to_num(df["speed_mps"].to_numpy(dtype=float))
    p = df["p_batt_w"].to_numpy(dtype=float)
    p = pd.Series(p).interpolate(limit_direction="both").to_numpy()
    on = (v < 0.5) & (p < -CHARGE_POWER_W)
    runs, i, n = [], 0, on.size
    while i < n:
        if not on[i]:
            i += 1
            continue
        j = i
        last = i
        while j < n and (on[j] or t[j] - t[last] <= 30.0) and v[j] < 0.5:
            if on[j]:
                last = j
            j += 1
        if t[last] - t[i] >= CHARGE_MIN_S:
            runs.append((i, last + 1))
        i = last + 1
    return runs


def split_charging(df: pd.DataFrame) -> tuple[list[pd.DataFrame], list[dict[str, Any]]]:
    """A log cut at its charging sessions: the drives (parts that move at least 100 m; named
    ``<trip>/drive<k>`` when there are several) and one record per session (``trip``, ``start_s``,
    ``duration_s``, ``energy_kwh`` taken in, negative)."""
    runs = charging_runs(df)
    if not runs:
        return [df], []
    name = trip_name(df)
    t = df["time_s"].to_numpy(dtype=float)
    p = pd.Series(df["p_batt_w"].to_numpy(dtype=float)).interpolate(limit_direction="both").to_numpy()
    sessions = []
    for i0, i1 in runs:
        e = float(np.trapezoid(p[i0:i1], t[i0:i1]) / J_PER_KWH)
        sessions.append(
            {"trip": name, "start_s": float(t[i0]), "duration_s": float(t[i1 - 1] - t[i0]), "energy_kwh": e}
        )
    cuts = [0] + [k for r in runs for k in r] + [len(df)]
    parts = []
    for a, b in zip(cuts[0::2], cuts[1::2]):
        g = df.iloc[a:b]
        if len(g) < 3:
            continue
        v = np.nan_to_num(g["speed_mps"].to_numpy(dtype=float))
        tg = g["time_s"].to_numpy(dtype=float)
        if np.trapezoid(v, tg) >= 100.0:
            parts.append(g.reset_index(drop=True))
    for k, g in enumerate(parts, 1):
        g.attrs = dict(df.attrs, trip=name if len(parts) == 1 else f"{name}/drive{k}")
    return parts, sessions


def drive_key(df: pd.DataFrame) -> tuple:
    """What :func:`repeated_drives` compares of one drive: ``(name, start [s since epoch] or None,
    duration [s], (samples, sum of speed, sum of battery power))``; small, so that workers that read one
    log each can send it to the process that compares them all."""
    t = df["time_s"].to_numpy(dtype=float) if "time_s" in df.columns else np.zeros(1)
    dur = float(t[-1] - t[0]) if t.size else 0.0
    start = df.attrs.get("start_datetime")
    t0 = None
    if start:
        try:
            t0 = pd.Timestamp(str(start)).tz_localize(None).timestamp()
        except (ValueError, TypeError):
            t0 = None
    v = df["speed_mps"].to_numpy(dtype=float) if "speed_mps" in df.columns else np.zeros(0)
    p = df["p_batt_w"].to_numpy(dtype=float) if "p_batt_w" in df.columns else np.zeros(0)
    return trip_name(df), t0, dur, (v.size, round(float(np.nansum(v)), 3), round(float(np.nansum(p)), 0))


def repeated_drives(info: list[tuple]) -> dict[str, str]:
    """:func:`duplicate_trips` on the :func:`drive_key` of each drive."""
    out: dict[str, str] = {}
    order = sorted(range(len(info)), key=lambda i: -info[i][2])  # longest first: the one kept
    for a_pos, i in enumerate(order):
        ni, ti, di, ki = info[i]
        if ni in out:
            continue
        for j in order[a_pos + 1 :]:
            nj, tj, dj, kj = info[j]
            if nj in out:
                continue
            if ti is not None and tj is not None:
                overlap = min(ti + di, tj + dj) - max(ti, tj)
                same = overlap > 0.5 * min(di, dj) > 0
            else:
                same = ki == kj and ki[0] > 0
            if same:
                out[nj] = ni
    return out


def duplicate_trips(frames: list[pd.DataFrame]) -> dict[str, str]:
    """Trips that repeat another: ``{name: name of the trip kept}``.

    Two logs are the same drive when their time spans overlap by more than half of the shorter
    (from each log's ``start_datetime`` and duration; the e-208 Car Scanner collection holds
    ``*_100kmh-test`` files cut out of the matching ``*_za-pb-reference-04`` ones), or, without dates,
    when their speed and battery-power traces are identical. The longer one is kept.
    """
    return repeated_drives([drive_key(df) for df in frames])


def repeat_reason(kept: str) -> str:
    """Why a repeated drive is left out (the note that names it)."""
    return f"repeats the drive {kept} (overlapping time span or identical trace)"


__all__ = [
    "CHARGE_MIN_S",
    "CHARGE_POWER_W",
    "charging_runs",
    "drive_key",
    "duplicate_trips",
    "repeat_reason",
    "repeated_drives",
    "split_charging",
    "trip_name",
]
