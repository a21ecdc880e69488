"""Compiled kernels of :func:`evenergy.predict.segments.predict_segments` (numba, parallel over segments).

The powertrain from the wheels to the battery is the engines' own chain
(:func:`evenergy.engine.chain.wheel_to_battery`): braking split and regeneration capacity (regenerative
torque and power limits, motor envelope, low-speed fade, the battery's charge power and charge current
limits, the auxiliaries' offset), the driveline both ways (eq. 7) and the motor loss map (eq. 3); the
road load is the chain's too (drag on the relative airspeed, rolling resistance with its coast-down B
term, grade force, eq. 9-13).

A segment does not know its SOC. The battery state the regeneration limits are evaluated at is the
vector ``bat`` = (cell SOC, pack OCV in V, pack resistance in ohm) of a call: :func:`battery_state` gives
it at the middle of the vehicle's usable SOC window and a battery at 25 C unless told otherwise (there
the SOC taper near a full battery does not act). Without ``bat``, :data:`NO_BATTERY_STATE` leaves the
charge current limit out (the charge power limit and the auxiliaries' offset still apply).

The kernels a call runs write into arrays the caller allocates and allocate nothing themselves, so that
the same functions also compile ahead of time without numba's runtime
(:data:`evenergy.predict.segment_layout.SEGMENTS`); the calls, and the vectors' layout, are
:mod:`evenergy.predict.segment_layout`'s.
"""

from __future__ import annotations

import sys

import numpy as np
from numba import prange

from evenergy._util.jitable import njit
from evenergy._util.numba_cache import drop_stale_cache, inlined_sources
from evenergy.engine import chain as C
from evenergy.predict import segment_layout as SL
from evenergy.predict.segment_layout import (
    B_N,
    B_OCV,
    B_RES,
    B_SOC,
    CC_ACCEPT,
    CC_LOSS_FLOOR,
    CC_N,
    ERRORS,
    FLAG_ADHESION,
    FLAG_BATTERY,
    FLAG_MOTOR,
    NO_BATTERY_STATE,
    SG_ACC,
    SG_AUX,
    SG_CRR,
    SG_CRR_K,
    SG_DEC,
    SG_HVAC,
    SG_IDLE,
    SG_KC,
    SG_KH,
    SG_MASS,
    SG_N,
    SG_PC,
    SG_PH,
    SG_RHO_T,
    SG_TEMP,
    SG_THI,
    SG_TLO,
    SG_WIND,
    T_REF_C,
)

_jit = njit(cache=True, nogil=True, inline="always")

_GL8 = np.array(
    [
        [-0.9602898564975363, 0.1012285362903763],
        [-0.7966664774136267, 0.2223810344533745],
        [-0.5255324099163290, 0.3137066458778873],
        [-0.1834346424956498, 0.3626837833783620],
        [0.1834346424956498, 0.3626837833783620],
        [0.5255324099163290, 0.3137066458778873],
        [0.7966664774136267, 0.2223810344533745],
        [0.9602898564975363, 0.1012285362903763],
    ]
)


@njit(cache=True, nogil=True)
def _validate_range(L, V, Gp, T, S, I, lim, lo, hi, res):
    """Check rows lo..hi-1 against ``lim`` (one closed, finite interval [lo, hi] per ERRORS code, in code
    order: :func:`evenergy.bounds.limits`, where NaN and infinities fail); res = [code, row, grade min,
    grade max, speed max]. T, S, I may be empty (column absent: not checked)."""
    n = L.shape[0]
    hasT = T.shape[0] == n
    hasS = S.shape[0] == n
    hasI = I.shape[0] == n

    def bad(x, c):
        return not (x >= lim[c, 0] and x <= lim[c, 1])

    gmin = np.inf
    gmax = -np.inf
    vmax = 0.0
    for i in range(lo, hi):
        code = 0
        if bad(L[i], 0):
            code = 1
        elif bad(V[i], 1):
            code = 2
        elif bad(Gp[i], 2):
            code = 3
        elif hasT and bad(T[i], 3):
            code = 4
        elif hasS and bad(S[i], 4):
            code = 5
        elif hasI and bad(I[i], 5):
            code = 6
        if code:
            res[0] = code
            res[1] = i
            return
        g = Gp[i] * 0.01
        gmin = min(gmin, g)
        gmax = max(gmax, g)
        vmax = max(vmax, V[i])
    res[0] = 0
    res[1] = -1
    res[2] = gmin
    res[3] = gmax
    res[4] = vmax


@njit(cache=True, nogil=True, parallel=True)
def validate_chunks(L, V, Gp, T, S, I, lim, res):
    """:func:`_validate_range` over the rows in ``res.shape[0]`` chunks (in parallel), chunk c into res[c]."""
    n = L.shape[0]
    nc = res.shape[0]
    for c in prange(nc):
        _validate_range(L, V, Gp, T, S, I, lim, c * n // nc, (c + 1) * n // nc, res[c])


def validate(L, V, Gp, T, S, I, lim):
    """:func:`evenergy.predict.segment_layout.validate` on these kernels."""
    return SL.validate(sys.modules[__name__], L, V, Gp, T, S, I, lim)


def battery_state(cv, soc_cell: float | None = None, t_batt_c: float = 25.0) -> np.ndarray:
    """:func:`evenergy.predict.segment_layout.battery_state` on these kernels."""
    return SL.battery_state(sys.modules[__name__], cv, soc_cell, t_batt_c)


@njit(cache=True, nogil=True)
def battery_at(rows, vp, t_batt, ocv_tbl, r_tbl, soc):
    """Pack OCV (V) and resistance (ohm) at a cell SOC and battery temperature: the engine's battery rows
    (into ``rows``, shaped 1 x 2 x the SOC grid) and its state on them."""
    C.battery_rows_into(rows[0], vp, t_batt, ocv_tbl, r_tbl)
    return C.battery_state(soc, vp, rows, 0)


@_jit
def aux_power(temp, sc):
    """Auxiliaries and HVAC (W) at an ambient temperature, from the call's scenario vector."""
    return sc[SG_AUX] + sc[SG_HVAC] * (
        min(sc[SG_KH] * max(sc[SG_TLO] - temp, 0.0), sc[SG_PH])
        + min(sc[SG_KC] * max(temp - sc[SG_THI], 0.0), sc[SG_PC])
    )


@_jit
def ambient(temp, sc, vp):
    """Air density (kg/m^3) and rolling-resistance coefficient at an ambient temperature (C): the road
    load's temperature model of calibrate and validate (``sc[SG_RHO_T]``, ``sc[SG_CRR_K]``)."""
    rho = vp[C.VP_RHO]
    if sc[SG_RHO_T] > 0.0:
        rho = rho * (T_REF_C + 273.15) / (temp + 273.15)
    crr = sc[SG_CRR] * max(1.0 + sc[SG_CRR_K] * (T_REF_C - temp), 0.5)
    return rho, crr


@_jit
def grade_loads(g, sc, crr):
    """The chain's rolling (without its B v term) and grade forces on a grade given as rise over run."""
    return C.slope_loads(sc[SG_MASS], crr, g)


@_jit
def road_force(v, a, f_r0, f_g, vp, sc, rho):
    """Force (N) the wheels supply at speed v and acceleration a in air of density rho: the chain's road
    load (eq. 9-13)."""
    _, _, _, f = C.road_load(v, a, sc[SG_MASS], sc[SG_WIND], rho, f_r0, f_g, vp)
    return f


def call_constants(vp, loss, bat) -> np.ndarray:
    """:func:`evenergy.predict.segment_layout.call_constants` on these kernels."""
    return SL.call_constants(sys.modules[__name__], vp, loss, bat)


@njit(cache=True, nogil=True)
def call_constants_into(cc, vp, loss, bat):
    """``cc`` of a call into ``cc``: the charge acceptance (W) at the battery state ``bat`` and the
    smallest motor loss of the map (W, at most 0)."""
    cc[CC_ACCEPT] = C.charge_acceptance(bat[B_SOC], bat[B_OCV], bat[B_RES], vp)
    floor = 0.0
    for i in range(loss.shape[0]):
        for j in range(loss.shape[1]):
            floor = min(floor, loss[i, j])
    cc[CC_LOSS_FLOOR] = floor


@_jit
def regen_bound(p_wheel, w_m, t_env, fade, vp, p_aux_const, cc):
    """The regeneration capacity of :func:`evenergy.engine.chain.regen_capacity` before its charge limit,
    ``cap0`` = min(regenerative torque and power limits, envelope) x fade (W at the shaft), and whether
    the charge limit can change the braking split of a wheel power ``p_wheel`` (W).

    The chain lowers cap0 to the shaft power whose electric output is the charge limit ``lim_e``
    (acceptance + auxiliaries) only where cap0 > lim_e; that shaft power is a fixed point whose iterates
    are lim_e + a looked-up loss, so it is at least lim_e + the map's smallest loss
    ``cc[CC_LOSS_FLOOR]``. Where cap0 <= lim_e, or where the braking demand at the shaft is within that
    bound, the split with cap0 is the chain's to the last bit (the same functions on the same operands);
    elsewhere (the second value 1.0, else 0.0) the chain's fixed point must run. The flag is a float: a
    boolean carried out of the caller's braking branch kept the compiler from turning that branch into
    selects, which cost a quarter of the segment kernel's time on random grades."""
    cap = min(vp[C.VP_TREGEN] * w_m, vp[C.VP_PREGEN], t_env * w_m) * fade
    lim_e = cc[CC_ACCEPT] + p_aux_const
    thr = -((lim_e + cc[CC_LOSS_FLOOR]) / vp[C.VP_ETA_TR])
    return cap, 1.0 if (p_wheel < 0.0 and cap > lim_e and p_wheel < thr) else 0.0


@_jit
def motor_drive(p_wheel, cap, vp):
    """Shaft power (W) the motor carries for a wheel power ``p_wheel`` (W) given the regeneration
    capacity ``cap`` (W at the shaft): the braking split and driveline of
    :func:`evenergy.engine.chain.wheel_to_battery` (traction passes the split unchanged)."""
    eta = vp[C.VP_ETA_TR]
    p_drive, _ = C.split_braking(p_wheel, -C.wheel_power_from_shaft(-cap, eta))
    return C.motor_shaft_power(p_drive, eta)


@_jit
def p_elec_cc(v, f, vp, loss, bat, p_aux_const, cc):
    """:func:`p_elec_loss` with the call's constants ``cc`` (:func:`call_constants`): the chain's fixed
    point only where :func:`regen_bound` says it can change the result."""
    w_m, r_w, t_env, fade = C.motor_point(v, vp)
    p_wheel = C.wheel_power(f, v)
    cap, full = regen_bound(p_wheel, w_m, t_env, fade, vp, p_aux_const, cc)
    if full > 0.0:
        cap = C.regen_capacity(w_m, r_w, t_env, fade, bat[B_SOC], bat[B_OCV], bat[B_RES], p_aux_const, vp, loss)
    _, _, p_me = C.motor_from_shaft(motor_drive(p_wheel, cap, vp), w_m, r_w, vp, loss)
    return p_me


@_jit
def p_elec_fast(v, f, vp, loss, p_aux_const, cc):
    """:func:`p_elec_cc` without the fixed point: ``(p_me, full)``, p_me exact where ``full`` is 0.0 (1.0:
    the fixed point must run). The braking quantities (envelope, fade, capacity) are evaluated for braking
    demands only."""
    w_m = C.motor_speed(v, vp[C.VP_R], vp[C.VP_G])
    r_w = 1.0 / w_m if w_m > 1e-6 else 0.0
    p_wheel = C.wheel_power(f, v)
    full = 0.0
    if p_wheel >= 0.0:
        p_mm = C.traction_shaft_power(p_wheel, vp[C.VP_ETA_TR])
    else:
        t_env = C.max_torque(w_m, vp[C.VP_TMAX], vp[C.VP_PMAX], vp[C.VP_WMAX])
        fade = C.regen_fade(v, vp[C.VP_FADE0], vp[C.VP_FADE1])
        cap, full = regen_bound(p_wheel, w_m, t_env, fade, vp, p_aux_const, cc)
        p_mm = motor_drive(p_wheel, cap, vp)
    _, _, p_me = C.motor_from_shaft(p_mm, w_m, r_w, vp, loss)
    return p_me, full


@_jit
def p_elec_loss(v, f, vp, loss, bat, p_aux_const):
    """Electric power of the motor (W, before the auxiliaries) for a wheel force f (N) at speed v (m/s):
    :func:`evenergy.engine.chain.wheel_to_battery`, whose regeneration limit the auxiliaries' draw
    ``p_aux_const`` offsets, at the battery state ``bat``."""
    w_m, r_w, t_env, fade = C.motor_point(v, vp)
    _, _, _, _, _, p_me, _ = C.wheel_to_battery(
        C.wheel_power(f, v), w_m, r_w, t_env, fade, bat[B_SOC], bat[B_OCV], bat[B_RES], 0.0, p_aux_const, vp, loss
    )
    return p_me


@njit(cache=True, nogil=True)
def stop_energy(V, f_r0, f_g, rho, vp, sc, loss, bat, p_aux_const, cc):
    """Electric energy (J, before auxiliaries) of one stop at peak speed V: 0 -> V at the acceleration,
    V -> 0 at the deceleration, each integrated over speed (dt = dv / a), piecewise Gauss-Legendre
    between the speeds where the regeneration limits change. ``cc``: :func:`call_constants`."""
    if V <= 0.0:
        return 0.0
    r_g = vp[C.VP_R] / vp[C.VP_G]  # m/s per rad/s of motor
    lim_e = cc[CC_ACCEPT] + p_aux_const
    bp = (
        vp[C.VP_FADE0],
        vp[C.VP_FADE1],
        vp[C.VP_PREGEN] / vp[C.VP_TREGEN] * r_g,
        lim_e / vp[C.VP_TREGEN] * r_g,
        vp[C.VP_PMAX] / vp[C.VP_TMAX] * r_g,
    )
    e = 0.0
    for ph in range(2):
        acc = sc[SG_ACC] if ph == 0 else -sc[SG_DEC]
        # the intervals between consecutive distinct break points in (0, V), in increasing order (each
        # next one the smallest above the last: no array to sort, so nothing is allocated)
        lo = 0.0
        while lo < V:
            hi = V
            for b in bp:
                if b > lo and b < hi:
                    hi = b
            mid = 0.5 * (lo + hi)
            half = 0.5 * (hi - lo)
            for q in range(_GL8.shape[0]):
                v = mid + half * _GL8[q, 0]
                f = road_force(v, acc, f_r0, f_g, vp, sc, rho)
                e += half * _GL8[q, 1] * p_elec_cc(v, f, vp, loss, bat, p_aux_const, cc) / abs(acc)
            lo = hi
    return e


@njit(cache=True, nogil=True, parallel=True)
def stop_table_into(tbl, vp, sc, loss, gmin, dg, dv, bat, cc):
    """Stop energies into ``tbl`` (rows grade gmin + k dg, columns peak speed j dv; in parallel over grades)."""
    p_aux = aux_power(sc[SG_TEMP], sc)
    for k in prange(tbl.shape[0]):
        rho, crr = ambient(sc[SG_TEMP], sc, vp)  # the stops at the call's temperature
        f_r0, f_g = grade_loads(gmin + k * dg, sc, crr)
        for j in range(tbl.shape[1]):
            tbl[k, j] = stop_energy(j * dv, f_r0, f_g, rho, vp, sc, loss, bat, p_aux, cc)


def stop_table(vp, sc, loss, vmax_mps, gmin, gmax, bat=None):
    """:func:`evenergy.predict.segment_layout.stop_table` on these kernels."""
    return SL.stop_table(sys.modules[__name__], vp, sc, loss, vmax_mps, gmin, gmax, bat)


@_jit
def _segment(i, L, V, Gp, T, S, I, hasT, hasS, hasI, kd, kt, sc, tbl, tg, vp):
    """Segment i up to its powertrain: cruise speed (m/s), the grade's rolling and grade forces (N), the
    cruise time (s), the stops' energy (J), the auxiliaries' power (W), the duration (s) and the air
    density (kg/m^3) at its temperature. The stops' energies come from the call's table (at the call's
    temperature)."""
    v = V[i] * (1.0 / 3.6)
    g = Gp[i] * 0.01
    temp = T[i] if hasT else sc[SG_TEMP]
    rho, crr = ambient(temp, sc, vp)
    f_r0, f_g = grade_loads(g, sc, crr)
    paux = aux_power(temp, sc)
    ns = S[i] if hasS else 0.0
    e_st = 0.0
    t_st = 0.0
    lc = L[i]
    if ns > 0.0:
        need = ns * v * v * kd
        if need > lc:
            v = np.sqrt(lc / (ns * kd))
            lc = 0.0
        else:
            lc = lc - need
        e_st = ns * C.lookup2(tg[0], tg[1], tg[2], tg[3], tbl, g, v)
        t_st = ns * v * kt
    tc = lc / max(v, 1e-300)  # v is 0 only for stops on a segment of no length (lc 0): no cruise
    idle = I[i] if hasI else ns * sc[SG_IDLE]
    return v, f_r0, f_g, tc, e_st, paux, tc + t_st + idle, rho


# --- segments, with their feasibility flags --------------------------------------------------------------


@_jit
def _point_flags(v, f, p_me, paux, vp, sc, loss, bat):
    """Flags (FLAG_* bits) of one operating point (speed v, wheel force f, the motor's electric power p_me
    the chain gives for it) and the motor's electric power it can have (W: the motor envelope and the
    battery's discharge limits, less the auxiliaries ``paux``)."""
    w_m, r_w, t_env, _ = C.motor_point(v, vp)
    p_wheel = C.wheel_power(f, v)
    p_mm = C.motor_shaft_power(p_wheel, vp[C.VP_ETA_TR])
    t_m = p_mm * r_w
    flags = 0
    if C.motor_flag(w_m, t_m, t_env, p_mm, vp) > 0.0:
        flags |= FLAG_MOTOR
    if C.adhesion_flag(f, p_wheel, sc[SG_MASS], vp) > 0.0:
        flags |= FLAG_ADHESION
    ocv = bat[B_OCV]
    res = bat[B_RES]
    _, _, _, flag_b = C.battery_response(p_me + paux, ocv, res, vp)
    if flag_b > 0.0:
        flags |= FLAG_BATTERY
    # the most the battery gives: its discharge power limit, the power at its discharge current limit and
    # its maximum-power point OCV^2 / 4R; the most the motor gives: its envelope at this speed
    i_dis = vp[C.VP_IDIS]
    p_b_max = min(vp[C.VP_PDIS], (ocv - i_dis * res) * i_dis, ocv * ocv / (4.0 * res) if res > 0.0 else 1e30)
    p_me_env = t_env * w_m + C.motor_loss(t_env, w_m, vp, loss)
    return flags, min(p_me_env, p_b_max - paux)


@_jit
def _segment_flags(v, f, f_r0, f_g, rho, p_me, paux, stops, vp, sc, loss, bat, cc):
    """Flags of a segment whose cruise (speed v, force f) asks the motor's electric power p_me: at the
    cruise, at the peak of a start and, for adhesion, at the end of a stop; and the cruise's electric
    power (W) capped at the motor envelope and the battery's discharge limits."""
    fl, p_max = _point_flags(v, f, p_me, paux, vp, sc, loss, bat)
    if stops:
        # start: force and speed both rise to the peak, the envelope falls: the peak is the worst point
        fa = road_force(v, sc[SG_ACC], f_r0, f_g, vp, sc, rho)
        p_a, full = p_elec_fast(v, fa, vp, loss, paux, cc)
        if full > 0.0:
            p_a = p_elec_cc(v, fa, vp, loss, bat, paux, cc)
        fl |= _point_flags(v, fa, p_a, paux, vp, sc, loss, bat)[0]
        # stop: the braking force is largest at standstill, where drag and the B v term vanish
        fb = road_force(0.0, -sc[SG_DEC], f_r0, f_g, vp, sc, rho)
        if C.adhesion_flag(fb, C.wheel_power(fb, 1e-3), sc[SG_MASS], vp) > 0.0:
            fl |= FLAG_ADHESION
    return fl, min(p_me, p_max) if p_me > 0.0 else p_me


@_jit
def _call_setup(L, T, S, I, sc):
    """Which optional columns a call has (temp_c, stops, idle_s: each an array as long as the lengths, else
    empty) and the stops' constants: kd (m of a stop per (m/s)^2 of its peak speed) and kt (s of a stop per
    m/s of its peak speed), from the call's acceleration and deceleration."""
    n = L.shape[0]
    kd = 0.5 / sc[SG_ACC] + 0.5 / sc[SG_DEC]
    kt = 1.0 / sc[SG_ACC] + 1.0 / sc[SG_DEC]
    return T.shape[0] == n, S.shape[0] == n, I.shape[0] == n, kd, kt


@_jit
def _put_energy(out, i, ei, L):
    """Segment i's energy (Wh) and consumption (Wh/km, NaN for a zero length) into the rows 0 and 1 of out."""
    out[0, i] = ei
    out[1, i] = ei * 1000.0 / L[i] if L[i] > 0.0 else np.nan


@_jit
def _cruise_energy(p_me, tc, e_st, paux, t):
    """Energy (Wh) of a segment from its cruise's motor power (W) and time (s), its stops' energy (J) and
    the auxiliaries (W) over its duration (s)."""
    return (p_me * tc + e_st + paux * t) * (1.0 / 3600.0)


@njit(cache=True, nogil=True, parallel=True, fastmath=True)
def segments_into(out, L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bat, cc):
    """Energies into ``out`` (3 x n): rows energy (Wh), consumption (Wh/km), duration (s), exact where the
    count returned is zero, else after :func:`segments_redo_into`."""
    n = L.shape[0]
    hasT, hasS, hasI, kd, kt = _call_setup(L, T, S, I, sc)
    # 1: every segment, the fixed point of the regeneration capacity left out, and a count of the cruises
    # whose regeneration the battery's charge limit may lower. The body holds no inner loop and stores no
    # per-segment mark, so that its braking branch becomes selects: with the fixed point in the body it took
    # 1.4x the time, with a mark stored 1.1x.
    n_redo = 0.0
    for i in prange(n):
        v, f_r0, f_g, tc, e_st, paux, t, rho = _segment(i, L, V, Gp, T, S, I, hasT, hasS, hasI, kd, kt, sc, tbl, tg, vp)
        p_me, full = p_elec_fast(v, road_force(v, 0.0, f_r0, f_g, vp, sc, rho), vp, loss, paux, cc)
        n_redo += full
        ei = _cruise_energy(p_me, tc, e_st, paux, t)
        _put_energy(out, i, ei, L)
        out[2, i] = t
    return n_redo


@njit(cache=True, nogil=True, parallel=True, fastmath=True)
def segments_redo_into(out, L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bat, cc):
    """The second pass of :func:`segments_into`, where its count is not zero (e.g. near a full battery): the
    cruises whose regeneration the battery's charge limit may lower, again, with the chain's fixed point.
    A kernel of its own, so that the compiler cannot fuse it into the first pass's loop."""
    n = L.shape[0]
    hasT, hasS, hasI, kd, kt = _call_setup(L, T, S, I, sc)
    for i in prange(n):
        v, f_r0, f_g, tc, e_st, paux, t, rho = _segment(i, L, V, Gp, T, S, I, hasT, hasS, hasI, kd, kt, sc, tbl, tg, vp)
        f = road_force(v, 0.0, f_r0, f_g, vp, sc, rho)
        _, full = p_elec_fast(v, f, vp, loss, paux, cc)
        if full > 0.0:
            ei = _cruise_energy(p_elec_cc(v, f, vp, loss, bat, paux, cc), tc, e_st, paux, t)
            _put_energy(out, i, ei, L)


@njit(cache=True, nogil=True, parallel=True, fastmath=True)
def segments_flagged_into(out, flags, L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bat, cc):
    """:func:`segments_into` with the limited energy (Wh) as a fourth row of ``out`` (4 x n), and the flags
    into ``flags``. One loop: the flags' points cost more than the fixed point's branch does."""
    n = L.shape[0]
    hasT, hasS, hasI, kd, kt = _call_setup(L, T, S, I, sc)
    for i in prange(n):
        v, f_r0, f_g, tc, e_st, paux, t, rho = _segment(i, L, V, Gp, T, S, I, hasT, hasS, hasI, kd, kt, sc, tbl, tg, vp)
        f = road_force(v, 0.0, f_r0, f_g, vp, sc, rho)
        p_me, full = p_elec_fast(v, f, vp, loss, paux, cc)
        if full > 0.0:
            p_me = p_elec_cc(v, f, vp, loss, bat, paux, cc)
        ei = _cruise_energy(p_me, tc, e_st, paux, t)
        _put_energy(out, i, ei, L)
        out[2, i] = t
        fl, p_lim = _segment_flags(v, f, f_r0, f_g, rho, p_me, paux, hasS and S[i] > 0.0, vp, sc, loss, bat, cc)
        flags[i] = fl
        out[3, i] = ei - (p_me - p_lim) * tc * (1.0 / 3600.0)


def segments(L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bat=None, flags=False):
    """:func:`evenergy.predict.segment_layout.segments` on these kernels."""
    return SL.segments(sys.modules[__name__], L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bat, flags)


# --- SOC along a route ----------------------------------------------------------------------------------


@njit(cache=True, nogil=True, parallel=True)
def _routes(order, starts, L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bats, soc0, loss_floor):
    """Segments in ``order`` (row numbers), route r being order[starts[r]:starts[r + 1]], each chained
    from the cell SOC soc0[r]: the battery state (OCV, resistance, charge acceptance with its taper near a
    full battery) at the SOC where the segment starts. Rows: energy (Wh), cell SOC at the start, at the end."""
    n = L.shape[0]
    out = np.empty((3, n))
    hasT, hasS, hasI, kd, kt = _call_setup(L, T, S, I, sc)
    nr = starts.shape[0] - 1
    for r in prange(nr):
        soc = soc0[r]
        bat = np.empty(3)
        cc = np.empty(CC_N)
        cc[CC_LOSS_FLOOR] = loss_floor
        for k in range(starts[r], starts[r + 1]):
            i = order[k]
            ocv, res = C.battery_state(soc, vp, bats, 0)
            bat[B_SOC] = soc
            bat[B_OCV] = ocv
            bat[B_RES] = res
            cc[CC_ACCEPT] = C.charge_acceptance(soc, ocv, res, vp)
            v, f_r0, f_g, tc, e_st, paux, t, rho = _segment(
                i, L, V, Gp, T, S, I, hasT, hasS, hasI, kd, kt, sc, tbl, tg, vp
            )
            p_me = p_elec_cc(v, road_force(v, 0.0, f_r0, f_g, vp, sc, rho), vp, loss, bat, paux, cc)
            out[0, i] = _cruise_energy(p_me, tc, e_st, paux, t)
            out[1, i] = soc
            # charge drawn: the cruise at its terminal power, the stops and idling at their mean power
            cur, _ = C.current_from_power(p_me + paux, ocv, res)
            soc = C.soc_after(soc, cur, tc, vp)
            t_rest = t - tc
            if t_rest > 0.0:
                cur, _ = C.current_from_power((e_st + paux * t_rest) / t_rest, ocv, res)
                soc = C.soc_after(soc, cur, t_rest, vp)
            out[2, i] = soc
    return out


def routes(order, starts, L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bats, soc0):
    """:func:`_routes`; ``bats`` the battery rows (:func:`evenergy.engine.chain.battery_rows`) at the
    battery temperature, shaped (1, 2, n)."""
    return _routes(order, starts, L, V, Gp, T, S, I, vp, sc, loss, tbl, tg, bats, soc0, min(float(np.min(loss)), 0.0))


# the kernels inline the engine's chain, the physics and the tables: their cache follows those sources
drop_stale_cache(__file__, inlined_sources(sys.modules[__name__]))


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
    "SG_N",
    "ERRORS",
    "validate",
    "validate_chunks",
    "B_SOC",
    "B_OCV",
    "B_RES",
    "B_N",
    "NO_BATTERY_STATE",
    "battery_state",
    "battery_at",
    "aux_power",
    "grade_loads",
    "ambient",
    "road_force",
    "CC_ACCEPT",
    "CC_LOSS_FLOOR",
    "CC_N",
    "call_constants",
    "call_constants_into",
    "regen_bound",
    "motor_drive",
    "p_elec_cc",
    "p_elec_fast",
    "p_elec_loss",
    "stop_energy",
    "stop_table",
    "stop_table_into",
    "segments",
    "segments_into",
    "segments_redo_into",
    "segments_flagged_into",
    "FLAG_MOTOR",
    "FLAG_BATTERY",
    "FLAG_ADHESION",
    "routes",
]
