"""The segment kernels' vectors and calls, without numba: what :func:`evenergy.predict_segments` needs to lay
out a call and run it on either set of kernels.

The kernels themselves are in :mod:`evenergy.predict.segment_kernels` (numba, parallel over segments). The
same functions are also compiled ahead of time (:data:`SEGMENTS`, numba's ``pycc``, built by ``evenergy
warmup``) into an extension module that imports with numpy alone. Its loops run on one thread, but a
command that predicts up to a few million segments spends less time in them than numba takes to start (to
import, set up its CPU target and load the cached parallel kernels: 0.7-1 s on this machine), so
:func:`evenergy.predict.segments.kernels` picks it for such calls when it is built and current, and numba's kernels otherwise (more
rows, a route's state-of-charge chain, numba's kernels already loaded in the process, ``EVENERGY_AOT=0``).

Both sets take the same arguments and write into arrays the caller allocates (the compiled module is built
without numba's runtime: :class:`evenergy.engine.aot.Unit`); the functions here allocate them and are the
one way a call reaches either set.
"""

from __future__ import annotations

import numpy as np

from evenergy import bounds as B
from evenergy.engine.aot import Unit

# scenario vector of a call
(
    SG_MASS,
    SG_WIND,
    SG_CRR,
    SG_ACC,
    SG_DEC,
    SG_AUX,
    SG_IDLE,
    SG_TLO,
    SG_THI,
    SG_KH,
    SG_KC,
    SG_PH,
    SG_PC,
    SG_HVAC,
    SG_TEMP,
    SG_RHO_T,
    SG_CRR_K,
    SG_N,
) = range(18)
#: ``sc[SG_RHO_T]`` 1: the air density follows each segment's ambient temperature (ideal gas at constant
#: pressure from the vehicle's value at :data:`T_REF_C`), 0: the vehicle's value; ``sc[SG_CRR_K]``: the rolling
#: resistance's temperature coefficient k (1/K), ``Crr(T) = Crr (1 + k (T_REF_C - T))`` clipped to
#: ``>= 0.5 Crr`` (:class:`evenergy.realworld.trips.TemperatureModel`, whose reference this is).
T_REF_C = 20.0

#: code -> (column, what it expects); the limits are evenergy.bounds.BOUNDS', passed to validate() as
#: evenergy.bounds.limits(names in code order)
ERRORS = {
    k + 1: (name, B.BOUNDS[name].expected)
    for k, name in enumerate(("length_m", "speed_kmh", "grade_pct", "temp_c", "stops", "idle_s"))
}

# battery state of a call (``bat``)
(B_SOC, B_OCV, B_RES, B_N) = range(4)

NO_BATTERY_STATE = np.array([0.0, 1e30, 0.0])
"""``bat`` that leaves the charge current limit out: an OCV so high that the current limit's power,
(OCV + I R) I, never binds (finite: the segment kernel is compiled with fast math, which excludes infinities)."""

# per-call constants of the powertrain (``cc``), evaluated once per call by :func:`call_constants`
(CC_ACCEPT, CC_LOSS_FLOOR, CC_N) = range(3)

#: bits of the feasibility flags of a segment
FLAG_MOTOR, FLAG_BATTERY, FLAG_ADHESION = 1, 2, 4

VALIDATE_CHUNKS = 64
"""Row chunks the input check runs in (in parallel with numba's kernels); the first bad row of the
first chunk that has one is the first bad row."""

STOP_SPEEDS = 161
"""Peak speeds (0 ... the call's top speed) of the stop-energy table."""
STOP_GRADE_STEP = 0.004
"""Grade step (rise over run) of the stop-energy table, at most."""

_ROWS = "f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[::1]"  # length, speed, grade, temp, stops, idle
_CALL = f"{_ROWS}, f8[::1], f8[::1], f8[:, ::1], f8[:, ::1], f8[::1], f8[::1], f8[::1]"
SEGMENTS = Unit(
    "evenergy_segments_aot",
    "evenergy.predict.segment_kernels",
    {
        "validate_chunks": ("validate_chunks", f"none({_ROWS}, f8[:, ::1], f8[:, ::1])"),
        "battery_at": ("battery_at", "UniTuple(f8, 2)(f8[:, :, ::1], f8[::1], f8, f8[:, ::1], f8[:, ::1], f8)"),
        "call_constants_into": ("call_constants_into", "none(f8[::1], f8[::1], f8[:, ::1], f8[::1])"),
        "stop_table_into": (
            "stop_table_into",
            "none(f8[:, ::1], f8[::1], f8[::1], f8[:, ::1], f8, f8, f8, f8[::1], f8[::1])",
        ),
        "segments_into": ("segments_into", f"f8(f8[:, ::1], {_CALL})"),
        "segments_redo_into": ("segments_redo_into", f"none(f8[:, ::1], {_CALL})"),
        "segments_flagged_into": ("segments_flagged_into", f"none(f8[:, ::1], u1[::1], {_CALL})"),
    },
    use_nrt=False,
    error_model="numpy",
)
"""The segment kernels compiled ahead of time: each function of :mod:`evenergy.predict.segment_kernels`
that a call runs, with its one signature (C-contiguous float64 arrays; the optional columns empty where
absent)."""

AOT_MAX_ROWS = 4_000_000
"""Most segments a call runs on the precompiled (one-thread) kernels: above it numba's parallel kernels
gain more than numba's start-up costs (on 2 cores they save ~0.1 s per 10^6 segments with the flags,
~0.06 s without, against ~0.7-1 s of start-up; ``benchmarks/bench_segments.py``)."""


def validate(K, L, V, Gp, T, S, I, lim) -> tuple[int, int, float, float, float]:  # noqa: E741
    """First bad row: (code, row, grade_min, grade_max, speed_max_kmh); code 0 when all rows are valid.
    Codes are the keys of ERRORS, ``lim`` their limits (``evenergy.bounds.limits``); T, S, I may be empty
    (column absent: not checked). ``K``: a kernel set (:func:`evenergy.predict.segments.kernels`)."""
    res = np.zeros((VALIDATE_CHUNKS, 5))
    K.validate_chunks(L, V, Gp, T, S, I, np.ascontiguousarray(lim, dtype=np.float64), res)
    bad = np.flatnonzero(res[:, 0])
    if bad.size:
        return int(res[bad[0], 0]), int(res[bad[0], 1]), 0.0, 0.0, 0.0
    return 0, -1, float(res[:, 2].min()), float(res[:, 3].max()), float(max(res[:, 4].max(), 0.0))


def battery_state(K, cv, soc_cell: float | None = None, t_batt_c: float = 25.0) -> np.ndarray:
    """``bat`` of a compiled vehicle (:func:`evenergy.engine.simulation.compile_vehicle`): cell SOC, pack OCV
    (V) and resistance (ohm) from the engine's battery tables, at ``soc_cell`` (default the middle of the
    usable window) and the battery temperature ``t_batt_c``."""
    s = cv.spec
    soc = 0.5 * (s.battery_soc_min + s.battery_soc_max) if soc_cell is None else float(soc_cell)
    rows = np.empty((1, 2, cv.ocv_tbl.shape[1]))
    ocv, res = K.battery_at(rows, cv.vp, float(t_batt_c), cv.ocv_tbl, cv.r_tbl, soc)
    return np.array([soc, ocv, res])


def call_constants(K, vp, loss, bat) -> np.ndarray:
    """``cc`` of a call: the battery's charge acceptance (W) at the call's battery state ``bat`` and the
    smallest motor loss of the map (W; the map's bilinear interpolation is clamped, so no loss the chain
    looks up is below it)."""
    cc = np.empty(CC_N)
    K.call_constants_into(cc, vp, loss, bat)
    return cc


def stop_table(K, vp, sc, loss, vmax_mps, gmin, gmax, bat=None) -> tuple[np.ndarray, np.ndarray]:
    """Stop energy (J) on a uniform grid: rows grade (fraction), columns peak speed (m/s), and the grid
    (first grade, grade step, first speed, speed step). The regeneration limit is offset by the
    auxiliaries at the call's temperature ``sc[SG_TEMP]``."""
    bat = NO_BATTERY_STATE if bat is None else bat
    ng = max(2, int(np.ceil((gmax - gmin) / STOP_GRADE_STEP)) + 1)
    if gmax - gmin < 1e-9:
        gmax = gmin + 1e-3
    dv = max(vmax_mps, 1.0) / (STOP_SPEEDS - 1)
    dg = (gmax - gmin) / (ng - 1)
    tbl = np.empty((ng, STOP_SPEEDS))
    K.stop_table_into(tbl, vp, sc, loss, float(gmin), dg, dv, bat, call_constants(K, vp, loss, bat))
    return tbl, np.array([gmin, dg, 0.0, dv])


def segments(K, L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bat=None, flags=False):  # noqa: E741
    """Rows of the result: energy (Wh), consumption (Wh/km, NaN for a zero length), duration (s) and, with
    ``flags``, the limited energy (Wh): the cruise's motor power capped at the motor envelope and the
    battery's discharge limits over the same cruise time (the stops as asked). The cruise's regeneration
    limit is offset by the auxiliaries at the segment's temperature. Second value: with ``flags``, the
    FLAG_* bits of each segment (motor envelope or speed, battery discharge power or current, adhesion; at
    the cruise, at the peak of a start and, for adhesion, at the end of a stop), else an empty array."""
    bat = NO_BATTERY_STATE if bat is None else bat
    args = (L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bat, call_constants(K, vp, loss, bat))
    n = L.shape[0]
    if flags:
        out = np.empty((4, n))
        fl = np.zeros(n, dtype=np.uint8)
        K.segments_flagged_into(out, fl, *args)
        return out, fl
    out = np.empty((3, n))
    if K.segments_into(out, *args) > 0.0:  # segments whose regeneration the charge limit may lower
        K.segments_redo_into(out, *args)
    return out, np.zeros(0, dtype=np.uint8)


__all__ = [
    "SG_MASS",
    "SG_WIND",
    "SG_CRR",
    "SG_ACC",
    "SG_DEC",
    "SG_AUX",
    "SG_IDLE",
    "SG_TLO",
    "SG_THI",
    "SG_KH",
    "SG_KC",
    "SG_PH",
    "SG_PC",
    "SG_HVAC",
    "SG_TEMP",
    "SG_RHO_T",
    "SG_CRR_K",
    "SG_N",
    "T_REF_C",
    "ERRORS",
    "B_SOC",
    "B_OCV",
    "B_RES",
    "B_N",
    "NO_BATTERY_STATE",
    "CC_ACCEPT",
    "CC_LOSS_FLOOR",
    "CC_N",
    "FLAG_MOTOR",
    "FLAG_BATTERY",
    "FLAG_ADHESION",
    "VALIDATE_CHUNKS",
    "STOP_SPEEDS",
    "STOP_GRADE_STEP",
    "SEGMENTS",
    "AOT_MAX_ROWS",
    "validate",
    "battery_state",
    "call_constants",
    "stop_table",
    "segments",
]
