"""Charging sessions, gaps and repeated drives in logs: what a log holds besides the drives to learn from.

A log recorded by an app while the car charges has a stretch at standstill with the battery taking
energy in; a logger that pauses (the phone app closed, the adapter asleep while the car is parked) leaves
a stretch with no sample at all; the e-208 collection also holds files cut out of longer ones. All are
found here, on the normalized tables the readers return, so that import, calibration and validation
leave them out alike.

A gap is a step between two samples longer than a minute (:data:`GAP_CUT_S`; or than the readers
interpolate, for a logger slower than one sample in 20 s). What the car did in it is unknown: read across
it, a logger that paused for twenty minutes at 60 km/h would add 20 km of driving nobody logged, and a
parked night would add the 12 V load of every hour. The log is cut there into drives, as at a charging
session. Shorter steps (a tunnel, a logger's hiccup) are read across, as the readers bridge a signal's
gap: cutting there would leave pieces of a trip to be scored as trips of their own.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evenergy.realworld.logs._common import GAP_CUT_S, gap_cut_s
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


#: The suffix :func:`split_charging` gives the drives of a log it cuts.
_DRIVE_SUFFIX = re.compile(r"/drive\d+$")


def log_name(trip: str) -> str:
    """The name of the log a drive was cut from (the drive's name without its ``/drive<k>``)."""
    return _DRIVE_SUFFIX.sub("", str(trip))


def gap_starts(df: pd.DataFrame) -> list[int]:
    """Indices of the samples that follow a gap: a step in ``time_s`` longer than
    :func:`~evenergy.realworld.logs._common.gap_cut_s` of the log (module docstring)."""
    if "time_s" not in df.columns or len(df) < 2:
        return []
    t = df["time_s"].to_numpy(dtype=float)
    return [int(k) + 1 for k in np.flatnonzero(np.diff(t) > gap_cut_s(t))]


def _shift_start(start: object, seconds: float) -> str | None:
    """``start`` (ISO 8601) moved by ``seconds``; None where there is no readable start."""
    if not start:
        return None
    try:
        ts = pd.Timestamp(str(start))
    except (ValueError, TypeError):
        return None
    return (ts + pd.Timedelta(seconds=float(seconds))).isoformat()


def split_charging(df: pd.DataFrame) -> tuple[list[pd.DataFrame], list[dict[str, Any]]]:
    """A log cut at its charging sessions and at its gaps (module docstring).

    Returns the drives (parts that move at least 100 m; named ``<trip>/drive<k>`` when there are several,
    each with its own time from 0 s and its ``start_datetime`` moved to its first sample) and one record
    per cut: ``kind`` ``"charging"`` (with ``trip``, ``start_s``, ``duration_s``, ``energy_kwh`` taken in,
    negative), ``"gap"`` (``trip``, ``start_s``, ``duration_s`` without a sample) or ``"short"`` (a part
    between cuts that moves less than 100 m: ``trip``, ``start_s``, ``duration_s``, ``distance_m``)."""
    runs = charging_runs(df)
    gaps = [k for k in gap_starts(df) if not any(i0 < k < i1 for i0, i1 in runs)]
    if not runs and not gaps:
        return [df], []
    name = trip_name(df)
    t = df["time_s"].to_numpy(dtype=float)
    sessions: list[dict[str, Any]] = []
    if runs:
        p = pd.Series(df["p_batt_w"].to_numpy(dtype=float)).interpolate(limit_direction="both").to_numpy()
        for i0, i1 in runs:
            e = float(np.trapezoid(p[i0:i1], t[i0:i1]) / J_PER_KWH)
            sessions.append(
                {
                    "kind": "charging",
                    "trip": name,
                    "start_s": float(t[i0]),
                    "duration_s": float(t[i1 - 1] - t[i0]),
                    "energy_kwh": e,
                }
            )
    for k in gaps:
        sessions.append({"kind": "gap", "trip": name, "start_s": float(t[k - 1]), "duration_s": float(t[k] - t[k - 1])})
    # the ranges cut out: each charging session, and an empty range where a gap separates two samples
    cut = sorted([*runs, *((k, k) for k in gaps)])
    bounds = [0] + [k for r in cut for k in r] + [len(df)]
    parts = []
    for a, b in zip(bounds[0::2], bounds[1::2]):
        g = df.iloc[a:b]
        if len(g) < 1:
            continue
        v = np.nan_to_num(g["speed_mps"].to_numpy(dtype=float))
        tg = g["time_s"].to_numpy(dtype=float)
        dist = float(np.trapezoid(v, tg)) if len(g) > 1 else 0.0
        if len(g) >= 3 and dist >= 100.0:
            parts.append(g.reset_index(drop=True))
        elif gaps:  # a piece left between two cuts (charging alone leaves standing time, not worth a note)
            sessions.append(
                {
                    "kind": "short",
                    "trip": name,
                    "start_s": float(tg[0]),
                    "duration_s": float(tg[-1] - tg[0]),
                    "distance_m": dist,
                }
            )
    for k, g in enumerate(parts, 1):
        t0 = float(g["time_s"].iloc[0])
        attrs = dict(df.attrs, trip=name if len(parts) == 1 else f"{name}/drive{k}")
        if t0 != 0.0:
            g["time_s"] = g["time_s"] - t0
            attrs["start_datetime"] = _shift_start(df.attrs.get("start_datetime"), t0)
            if attrs.get("gaps"):
                attrs["gaps"] = [
                    [a - t0, b - t0] for a, b in attrs["gaps"] if b >= t0 and a - t0 <= float(g["time_s"].iloc[-1])
                ]
        g.attrs = attrs
    return parts, sessions


def _span(seconds: float) -> str:
    """A duration as a person reads it: seconds, minutes, hours or days."""
    s = float(seconds)
    if s < 120.0:
        return f"{s:.0f} s"
    if s < 7200.0:
        return f"{s / 60.0:.0f} min"
    if s < 172800.0:
        return f"{s / 3600.0:.1f} h"
    return f"{s / 86400.0:.1f} days"


def session_note(session: dict[str, Any]) -> tuple[str, str]:
    """``(key, why)`` of a cut of :func:`split_charging`, as the notes of what is left out name it."""
    kind = session["kind"]
    key = f"{session['trip']}@{session['start_s']:.0f}s"
    if kind == "gap":
        return key, f"no sample for {_span(session['duration_s'])} (a gap in the log): cut there into drives"
    if kind == "short":
        return key, (
            f"a piece of {_span(session['duration_s'])} between cuts that moves {session['distance_m']:.0f} m "
            "(less than 100 m): not a drive"
        )
    return key, (
        f"charging session of {session['duration_s'] / 60:.0f} min ({session['energy_kwh']:+.2f} kWh), not a trip"
    )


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
            # the drive's first sample, where its time does not start at 0 s
            t0 = pd.Timestamp(str(start)).tz_localize(None).timestamp() + (float(t[0]) if t.size else 0.0)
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
    "GAP_CUT_S",
    "gap_starts",
    "log_name",
    "repeat_reason",
    "repeated_drives",
    "session_note",
    "split_charging",
    "trip_name",
]
