"""Compiled loops of the simulation engines (numba, cached on disk).

The powertrain chain of a step is written once, in :mod:`evenergy.engine.chain` (:func:`step_core`,
:func:`step`), from the functions of :mod:`evenergy.physics` compiled as they are. The backward engine
calls it on the trace; the forward engine integrates the PI driver and the vehicle dynamics over
sub-steps and calls it on the speed it achieved. The layouts of the parameter, scenario, record and
summary vectors are the chain's, re-exported here.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import numpy as np
from numba import prange

from evenergy._util.jitable import njit
from evenergy._util.numba_cache import drop_stale_cache, inlined_sources
from evenergy.engine.chain import (
    N_REC,
    N_SUM,
    REC_COLUMNS,
    REGEN_TAPER_SOC,
    S_AUX,
    S_DIST,
    S_DUR,
    S_EB,
    S_ECHEM,
    S_EREGEN,
    S_EW,
    S_EWN,
    S_EWP,
    S_FR,
    S_LB,
    S_LD,
    S_LM,
    S_MAXE,
    S_NA,
    S_NB,
    S_NM,
    S_OUT,
    S_RMS,
    S_SOC,
    SC_CRR,
    SC_MASS,
    SC_N,
    SC_PAUX,
    SC_SLOPE,
    SC_SOC0,
    SC_TBATT,
    SC_WIND,
    SUM_COLUMNS,
    VP_B,
    VP_CAP_AH,
    VP_CDA,
    VP_DSOC,
    VP_DT,
    VP_DTB,
    VP_DW,
    VP_ETA_TR,
    VP_FADE0,
    VP_FADE1,
    VP_G,
    VP_ICHG,
    VP_IDIS,
    VP_KI,
    VP_KP,
    VP_N,
    VP_NP,
    VP_NS,
    VP_PCHG,
    VP_PDIS,
    VP_PHI,
    VP_PMAX,
    VP_PREGEN,
    VP_R,
    VP_RCAP,
    VP_RDSOC,
    VP_RDT,
    VP_RDW,
    VP_RHO,
    VP_RMF,
    VP_SOC0G,
    VP_SOC_MAX,
    VP_T0,
    VP_TB0,
    VP_TMAX,
    VP_TREGEN,
    VP_W0,
    VP_WIND_MODEL,
    VP_WMAX,
    battery_rows,
    battery_state,
    grade_loads,
    initial_record,
    max_braking_force,
    motor_point,
    road_load,
    step,
    step_core,
)
from evenergy.physics import driver

if TYPE_CHECKING:
    from evenergy._util.typing import FloatArray

__all__ = [  # the layouts and the step of the chain, and the engines' loops
    "N_REC",
    "N_SUM",
    "REC_COLUMNS",
    "REGEN_TAPER_SOC",
    "S_AUX",
    "S_DIST",
    "S_DUR",
    "S_EB",
    "S_ECHEM",
    "S_EREGEN",
    "S_EW",
    "S_EWN",
    "S_EWP",
    "S_FR",
    "S_LB",
    "S_LD",
    "S_LM",
    "S_MAXE",
    "S_NA",
    "S_NB",
    "S_NM",
    "S_OUT",
    "S_RMS",
    "S_SOC",
    "SC_CRR",
    "SC_MASS",
    "SC_N",
    "SC_PAUX",
    "SC_SLOPE",
    "SC_SOC0",
    "SC_TBATT",
    "SC_WIND",
    "SUM_COLUMNS",
    "VP_B",
    "VP_CAP_AH",
    "VP_CDA",
    "VP_DSOC",
    "VP_DT",
    "VP_DTB",
    "VP_DW",
    "VP_ETA_TR",
    "VP_FADE0",
    "VP_FADE1",
    "VP_G",
    "VP_ICHG",
    "VP_IDIS",
    "VP_KI",
    "VP_KP",
    "VP_N",
    "VP_NP",
    "VP_NS",
    "VP_PCHG",
    "VP_PDIS",
    "VP_PHI",
    "VP_PMAX",
    "VP_PREGEN",
    "VP_R",
    "VP_RCAP",
    "VP_RDSOC",
    "VP_RDT",
    "VP_RDW",
    "VP_RHO",
    "VP_RMF",
    "VP_SOC0G",
    "VP_SOC_MAX",
    "VP_T0",
    "VP_TB0",
    "VP_TMAX",
    "VP_TREGEN",
    "VP_W0",
    "VP_WIND_MODEL",
    "VP_WMAX",
    "battery_rows",
    "step",
    "step_core",
    "trace_steps",
    "backward_batch",
    "backward_serial",
    "backward_record",
    "forward_batch",
    "forward_serial",
    "forward_record",
    "BLOCK",
    "TR_DT",
    "N_TR",
]

pi_command = njit(cache=True, nogil=True, inline="always")(driver.pi_command)
pedals = njit(cache=True, nogil=True, inline="always")(driver.pedals)
_jit = njit(cache=True, nogil=True, inline="always")

# --- the per-step quantities of a trace that every scenario shares (rows of trace_steps) -----------------
(TR_DT, TR_V, TR_A, TR_W, TR_RW, TR_GRADE, TR_TENV, TR_FADE, N_TR) = range(9)


@_jit
def trace_steps(time_s: FloatArray, speed: FloatArray, grade: FloatArray, vp: FloatArray) -> FloatArray:
    """Per-step quantities of a trace shared by every scenario (rows TR_*; column 0 unused): dt, mean
    speed, acceleration, mean grade, and :func:`chain.motor_point` at the mean speed."""
    n = time_s.shape[0]
    tr = np.zeros((N_TR, n))
    for i in range(1, n):
        dt = time_s[i] - time_s[i - 1]
        v = 0.5 * (speed[i] + speed[i - 1])
        w_m, r_w, t_env, fade = motor_point(v, vp)
        tr[TR_DT, i] = dt
        tr[TR_V, i] = v
        tr[TR_A, i] = (speed[i] - speed[i - 1]) / dt
        tr[TR_W, i] = w_m
        tr[TR_RW, i] = r_w
        tr[TR_GRADE, i] = 0.5 * (grade[i] + grade[i - 1])
        tr[TR_TENV, i] = t_env
        tr[TR_FADE, i] = fade
    return tr


@_jit
def _one_scenario(
    vp: FloatArray,
    sc: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
    acc: FloatArray,
    record: bool,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Set-up of a single-scenario run: record buffer, battery rows, the scenario and its summary as
    one-row arrays for :func:`step_core` (summary zeroed)."""
    buf = np.zeros(N_REC if record else 0)
    bat = battery_rows(vp, sc[SC_TBATT], ocv_tbl, r_tbl)
    for k in range(N_SUM):
        acc[k] = 0.0
    return (
        buf,
        bat,
        sc.reshape((1, sc.shape[0])),
        bat.reshape((1, bat.shape[0], bat.shape[1])),
        acc.reshape((1, acc.shape[0])),
    )


@_jit
def _run_backward_one(
    speed: FloatArray,
    grade0: float,
    tr: FloatArray,
    vp: FloatArray,
    sc: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
    acc: FloatArray,
    recs: FloatArray,
    record: bool,
) -> None:
    n = tr.shape[1]
    buf, bat, scen, bats, acc2 = _one_scenario(vp, sc, ocv_tbl, r_tbl, acc, record)
    soc = sc[SC_SOC0]
    mass = sc[SC_MASS]
    if record:
        _initial_record(speed[0], grade0 + sc[SC_SLOPE], soc, vp, bat, recs[0])
    dist = 0.0
    g_prev = np.nan
    f_r0 = 0.0
    f_g = 0.0
    for i in range(1, n):
        dt = tr[TR_DT, i]
        v = tr[TR_V, i]
        g = tr[TR_GRADE, i] + sc[SC_SLOPE]
        if g != g_prev:  # most traces hold their grade: the trigonometry is done once per change
            f_r0, f_g = grade_loads(mass, sc[SC_CRR], g)
            g_prev = g
        soc = step_core(
            speed[i],
            v,
            tr[TR_A, i],
            dt,
            tr[TR_W, i],
            tr[TR_RW, i],
            tr[TR_TENV, i],
            tr[TR_FADE, i],
            g,
            f_r0,
            f_g,
            soc,
            vp,
            scen,
            0,
            loss_tbl,
            bats,
            0,
            buf,
            acc2,
            0,
        )
        dist += v * dt
        if record:
            for k in range(N_REC):
                recs[i, k] = buf[k]
    acc[S_DIST] = dist
    acc[S_SOC] = soc


@_jit
def _initial_record(v: float, g: float, soc: float, vp: FloatArray, bat: FloatArray, rec: FloatArray) -> None:
    """Row 0 of a record: the state at the start, no energy exchanged yet."""
    ocv, _ = battery_state(soc, vp, bat.reshape((1, bat.shape[0], bat.shape[1])), 0)
    initial_record(v, g, soc, ocv, vp, rec)


BLOCK = 4
"""Scenarios a thread advances in lockstep: their SOC recurrences are independent, so the processor
overlaps them instead of waiting on one scenario's battery -> current -> SOC chain at every step."""


@_jit
def _run_backward_block(
    speed: FloatArray,
    tr: FloatArray,
    vp: FloatArray,
    scen: FloatArray,
    s0: int,
    s1: int,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
    out: FloatArray,
) -> None:
    """Backward engine, summaries only, for scenarios ``s0 <= s < s1`` (at most BLOCK) stepped together."""
    nb = s1 - s0
    n = tr.shape[1]
    empty = np.zeros(0)
    bats = np.empty((nb, 2, ocv_tbl.shape[1]))
    soc = np.empty(nb)
    dist = 0.0
    g_prev = np.full(nb, np.nan)
    f_r0 = np.zeros(nb)
    f_g = np.zeros(nb)
    for b in range(nb):
        sc = scen[s0 + b]
        bats[b] = battery_rows(vp, sc[SC_TBATT], ocv_tbl, r_tbl)
        soc[b] = sc[SC_SOC0]
        for k in range(N_SUM):
            out[s0 + b, k] = 0.0
    for i in range(1, n):
        dt = tr[TR_DT, i]
        v = tr[TR_V, i]
        dist += v * dt
        for b in range(nb):
            si = s0 + b
            g = tr[TR_GRADE, i] + scen[si, SC_SLOPE]
            if g != g_prev[b]:
                f_r0[b], f_g[b] = grade_loads(scen[si, SC_MASS], scen[si, SC_CRR], g)
                g_prev[b] = g
            soc[b] = step_core(
                speed[i],
                v,
                tr[TR_A, i],
                dt,
                tr[TR_W, i],
                tr[TR_RW, i],
                tr[TR_TENV, i],
                tr[TR_FADE, i],
                g,
                f_r0[b],
                f_g[b],
                soc[b],
                vp,
                scen,
                s0 + b,
                loss_tbl,
                bats,
                b,
                empty,
                out,
                s0 + b,
            )
    for b in range(nb):
        out[s0 + b, S_DIST] = dist
        out[s0 + b, S_SOC] = soc[b]


@njit(cache=True, parallel=True, nogil=True)
def backward_batch(
    time_s: FloatArray,
    speed: FloatArray,
    grade: FloatArray,
    vp: FloatArray,
    scen: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
) -> FloatArray:
    """Backward engine over one trace for many scenarios (rows of ``scen``): summaries only."""
    ns = scen.shape[0]
    out = np.zeros((ns, N_SUM))
    tr = trace_steps(time_s, speed, grade, vp)
    nblocks = (ns + BLOCK - 1) // BLOCK
    for k in prange(nblocks):
        _run_backward_block(speed, tr, vp, scen, k * BLOCK, min(ns, (k + 1) * BLOCK), loss_tbl, ocv_tbl, r_tbl, out)
    return out


@njit(cache=True, nogil=True)
def backward_serial(
    time_s: FloatArray,
    speed: FloatArray,
    grade: FloatArray,
    vp: FloatArray,
    scen: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
) -> FloatArray:
    """:func:`backward_batch` on one thread (small batches: no thread start-up cost)."""
    ns = scen.shape[0]
    out = np.zeros((ns, N_SUM))
    tr = trace_steps(time_s, speed, grade, vp)
    for s0 in range(0, ns, BLOCK):
        _run_backward_block(speed, tr, vp, scen, s0, min(ns, s0 + BLOCK), loss_tbl, ocv_tbl, r_tbl, out)
    return out


@_jit
def backward_record(
    time_s: FloatArray,
    speed: FloatArray,
    grade: FloatArray,
    vp: FloatArray,
    sc: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Backward engine over one trace for one scenario, with the per-step record."""
    recs = np.zeros((time_s.shape[0], N_REC))
    acc = np.zeros(N_SUM)
    tr = trace_steps(time_s, speed, grade, vp)
    _run_backward_one(speed, grade[0], tr, vp, sc, loss_tbl, ocv_tbl, r_tbl, acc, recs, True)
    return acc, recs


@_jit
def _run_forward_one(
    time_s: FloatArray,
    vref: FloatArray,
    grade: FloatArray,
    vp: FloatArray,
    sc: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
    n_sub: int,
    acc: FloatArray,
    recs: FloatArray,
    record: bool,
) -> None:
    """PI driver (eq. 1) and vehicle dynamics integrated over ``n_sub`` sub-steps per trace step.

    The driver's command u = Kp e + Ki int(e) on the speed error against the reference at the end of
    each sub-step is the accelerator (u > 0, eq. 3: T = D_acc T_max(w)) or the brake pedal
    (u < 0, a share of the adhesion limit phi M g of eq. 2). The achieved speed at each trace step
    then goes through the same powertrain chain as the backward engine.
    """
    n = time_s.shape[0]
    buf, bat, scen, bats, acc2 = _one_scenario(vp, sc, ocv_tbl, r_tbl, acc, record)
    soc = sc[SC_SOC0]
    mass = sc[SC_MASS]
    m_eff = mass * vp[VP_RMF]
    f_brake_max = max_braking_force(mass, vp[VP_PHI])
    kp = vp[VP_KP]
    ki = vp[VP_KI]
    if record:
        _initial_record(vref[0], grade[0] + sc[SC_SLOPE], soc, vp, bat, recs[0])
    v = vref[0]
    integ = 0.0
    dist = 0.0
    se2 = 0.0
    emax = 0.0
    t_out = 0.0
    r_meff = 1.0 / m_eff
    f_drive_max = vp[VP_TMAX] * vp[VP_G] * vp[VP_ETA_TR] / vp[VP_R]
    p_drive_max = vp[VP_PMAX] * vp[VP_ETA_TR]
    v_top = vp[VP_WMAX] * vp[VP_R] / vp[VP_G]
    g_prev = np.nan
    f_r0 = 0.0
    f_g = 0.0
    for i in range(1, n):
        dt = time_s[i] - time_s[i - 1]
        h = dt / n_sub
        g = 0.5 * (grade[i] + grade[i - 1]) + sc[SC_SLOPE]
        if g != g_prev:
            f_r0, f_g = grade_loads(mass, sc[SC_CRR], g)
            g_prev = g
        v_start = v
        dv_ref = (vref[i] - vref[i - 1]) / n_sub
        for j in range(n_sub):
            r_end = vref[i - 1] + dv_ref * (j + 1.0)
            e = r_end - v
            u, integ = pi_command(e, integ, h, kp, ki)
            d_acc, d_brk = pedals(u)
            f_drive = 0.0
            if d_acc > 0.0:
                # eq. 3 at the wheels: D_acc * T_max(w) * G * eta / r, with T_max(w) = min(T, P / w)
                f_env = f_drive_max
                if v * f_drive_max > p_drive_max:
                    f_env = p_drive_max / v
                if v > v_top:
                    f_env = 0.0
                f_drive = d_acc * f_env
            f_brk = d_brk * f_brake_max
            _, _, _, f_res = road_load(v, 0.0, mass, sc[SC_WIND], vp[VP_RHO], f_r0, f_g, vp)  # resistances only
            f_net = f_drive - f_brk - f_res
            if v <= 0.0 and f_net < 0.0 and f_drive - f_res + f_brake_max >= 0.0:
                f_net = 0.0  # held at standstill by the brakes
            v = v + f_net * r_meff * h
            if v < 0.0:
                v = 0.0
        vm = 0.5 * (v_start + v)
        w_m, r_w, t_env, fade = motor_point(vm, vp)
        soc = step_core(
            v,
            vm,
            (v - v_start) / dt,
            dt,
            w_m,
            r_w,
            t_env,
            fade,
            g,
            f_r0,
            f_g,
            soc,
            vp,
            scen,
            0,
            loss_tbl,
            bats,
            0,
            buf,
            acc2,
            0,
        )
        dist += vm * dt
        err = v - vref[i]
        se2 += err * err
        if abs(err) > emax:
            emax = abs(err)
        if abs(err) > 2.0 / 3.6:
            t_out += dt
        if record:
            for k in range(N_REC):
                recs[i, k] = buf[k]
    acc[S_DIST] = dist
    acc[S_SOC] = soc
    acc[S_RMS] = np.sqrt(se2 / max(n - 1, 1))
    acc[S_MAXE] = emax
    acc[S_OUT] = t_out


@njit(cache=True, parallel=True, nogil=True)
def forward_batch(
    time_s: FloatArray,
    vref: FloatArray,
    grade: FloatArray,
    vp: FloatArray,
    scen: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
    n_sub: int,
) -> FloatArray:
    ns = scen.shape[0]
    out = np.zeros((ns, N_SUM))
    dummy = np.zeros((1, N_REC))
    for s in prange(ns):
        _run_forward_one(time_s, vref, grade, vp, scen[s], loss_tbl, ocv_tbl, r_tbl, n_sub, out[s], dummy, False)
    return out


@njit(cache=True, nogil=True)
def forward_serial(
    time_s: FloatArray,
    vref: FloatArray,
    grade: FloatArray,
    vp: FloatArray,
    scen: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
    n_sub: int,
) -> FloatArray:
    """:func:`forward_batch` on one thread."""
    ns = scen.shape[0]
    out = np.zeros((ns, N_SUM))
    dummy = np.zeros((1, N_REC))
    for s in range(ns):
        _run_forward_one(time_s, vref, grade, vp, scen[s], loss_tbl, ocv_tbl, r_tbl, n_sub, out[s], dummy, False)
    return out


@_jit
def forward_record(
    time_s: FloatArray,
    vref: FloatArray,
    grade: FloatArray,
    vp: FloatArray,
    sc: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
    n_sub: int,
) -> tuple[FloatArray, FloatArray]:
    recs = np.zeros((time_s.shape[0], N_REC))
    acc = np.zeros(N_SUM)
    _run_forward_one(time_s, vref, grade, vp, sc, loss_tbl, ocv_tbl, r_tbl, n_sub, acc, recs, True)
    return acc, recs


# the loops inline the chain, the physics and the tables: their cache is stale when any of those change
drop_stale_cache(__file__, inlined_sources(sys.modules[__name__]))
