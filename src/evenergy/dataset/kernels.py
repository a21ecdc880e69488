"""Compiled kernels of the synthetic dataset (numba, parallel over runs, cached on disk).

A *run* is one profile driven under one scenario of conditions; run ``r`` is scenario ``r // n_prof``,
profile ``r % n_prof``. :func:`plan` counts, per run, the intervals whose acceleration is beyond the
vehicle; :func:`fill` writes the rows of a range of runs into preallocated column arrays at given
offsets, so that the output does not depend on how the runs are scheduled over threads.

The powertrain is not written again here: the chain's step (:func:`evenergy.engine.chain.step`), its road
load and motor envelope, and the forward engine (:func:`evenergy.engine.kernels._run_forward_one`) are
called as they are, and the mechanical energy of eq. 15 is
:func:`evenergy.physics.dynamics.interval_mech_energy` compiled.
"""

from __future__ import annotations

import sys
import types

import numpy as np
from numba import prange

from evenergy._util.jitable import njit
from evenergy._util.numba_cache import drop_stale_cache, inlined_sources
from evenergy.engine import chain as C
from evenergy.engine import kernels as K
from evenergy.physics import dynamics

_jit = njit(cache=True, nogil=True, inline="always")


def _rebind(fn, **names):
    """``fn`` with some of its module's globals replaced (here: by their compiled forms)."""
    g = dict(fn.__globals__)
    g.update(names)
    out = types.FunctionType(fn.__code__, g, fn.__name__, fn.__defaults__, fn.__closure__)
    out.__qualname__ = fn.__qualname__
    out.__module__ = fn.__module__
    return out


#: eq. 15 over a linear-speed interval, the physics' own function compiled with its compiled drag force
interval_mech_energy = _jit(_rebind(dynamics.interval_mech_energy, aero_force=C.aero_force))

# float columns, in the order of ``F`` rows
(
    F_SPEED,
    F_ACCEL,
    F_VMEAN,
    F_SLOPE,
    F_CRR,
    F_MASS,
    F_WIND,
    F_EMECH,
    F_PMECH,
    F_PWHEEL,
    F_EBATT,
    F_PBATT,
    F_EREGEN,
    F_EFRIC,
    F_SOC,
    F_VEND,
    N_F,
) = range(17)
# flag columns, in the order of ``U`` rows
(U_MOTOR, U_ADHESION, U_BATTERY, U_ACCEL, N_U) = range(5)
# per-scenario table ``cond``
(C_MASS, C_WIND, C_CRR, C_SLOPE_DEG, N_C) = range(5)


@_jit
def _required_force(v, a, sc, vp):
    """Force the wheels must supply at speed v and acceleration a (eq. 9-13, the engine's form)."""
    f_r0, f_g = C.grade_loads(sc[C.SC_MASS], sc[C.SC_CRR], sc[C.SC_SLOPE])
    _, _, _, f = C.road_load(v, a, sc[C.SC_MASS], sc[C.SC_WIND], vp[C.VP_RHO], f_r0, f_g, vp)
    return f


@_jit
def _tractive_limit(v, vp):
    """Largest tractive force at the wheels at speed v: T_env(w) G eta / r (torque and power limits)."""
    _, _, t_env, _ = C.motor_point(v, vp)
    return t_env * vp[C.VP_G] * vp[C.VP_ETA_TR] / vp[C.VP_R]


@_jit
def beyond_vehicle(v0, v1, a, sc, vp, a_rated):
    """True where a > 0 exceeds the rated mean acceleration, or the force it needs at the interval's
    start or end speed exceeds the motor's tractive limit there."""
    if a <= 0.0:
        return False
    if a > a_rated * (1.0 + 1e-12):
        return True
    if _required_force(v0, a, sc, vp) > _tractive_limit(v0, vp):
        return True
    return _required_force(v1, a, sc, vp) > _tractive_limit(v1, vp)


@njit(cache=True, parallel=True, nogil=True)
def plan(n_prof, p_v0, p_a, p_n, scen, vp, dt, a_rated):
    """Number of beyond-vehicle intervals of every run (scenario-major)."""
    n_runs = scen.shape[0] * n_prof
    out = np.zeros(n_runs, dtype=np.int32)
    for r in prange(n_runs):
        c = r // n_prof
        p = r - c * n_prof
        cnt = 0
        for k in range(p_n[p]):
            v0 = p_v0[p] + p_a[p] * (k * dt)
            v1 = p_v0[p] + p_a[p] * ((k + 1) * dt)
            if beyond_vehicle(v0, v1, p_a[p], scen[c], vp, a_rated):
                cnt += 1
        out[r] = cnt
    return out


@njit(cache=True, parallel=True, nogil=True)
def fill(
    runs,
    offsets,
    n_prof,
    p_v0,
    p_a,
    p_n,
    p_mode,
    cond,
    scen,
    vp,
    loss_tbl,
    bat,
    ocv_tbl,
    r_tbl,
    dt,
    a_rated,
    soc_lo,
    soc_span,
    forward,
    n_sub,
    F,
    sid,
    pid,
    tim,
    mode,
    U,
):
    """Write the rows of ``runs`` (run indices) at row ``offsets[i]`` of the column arrays.

    ``forward`` = 0: backward engine, one :func:`step` per interval with the SOC carried along the
    profile; 1: the forward engine (PI driver) on the profile, with its own achieved speed.
    """
    for i in prange(runs.shape[0]):
        r = runs[i]
        c = r // n_prof
        p = r - c * n_prof
        n = p_n[p]
        a = p_a[p]
        sc = scen[c]
        mass = cond[c, C_MASS]
        buf = np.zeros(C.N_REC)
        recs = np.zeros((1, C.N_REC))
        if forward == 1:
            t_s = np.empty(n + 1)
            vref = np.empty(n + 1)
            grade = np.zeros(n + 1)
            for k in range(n + 1):
                t_s[k] = k * dt
                vref[k] = p_v0[p] + a * (k * dt)
            acc, recs = K.forward_record(t_s, vref, grade, vp, sc, loss_tbl, ocv_tbl, r_tbl, n_sub)
        soc = sc[C.SC_SOC0]
        o = offsets[i]
        for k in range(n):
            j = o + k
            v0 = p_v0[p] + a * (k * dt)
            v1 = p_v0[p] + a * ((k + 1) * dt)
            if forward == 1:
                soc = recs[k, C.R_SOC]
                for q in range(C.N_REC):
                    buf[q] = recs[k + 1, q]
                soc_next = buf[C.R_SOC]
            else:
                soc_next = C.step(v0, v1, dt, sc[C.SC_SLOPE], soc, vp, sc, loss_tbl, bat, buf)
            e_mech = interval_mech_energy(
                v0,
                a,
                dt,
                sc[C.SC_SLOPE],
                mass,
                vp[C.VP_CDA],
                sc[C.SC_CRR],
                sc[C.SC_WIND],
                vp[C.VP_RHO],
                vp[C.VP_RMF],
                vp[C.VP_WIND_MODEL],
            )
            # the coast-down linear term B v of the vehicle's road load, integrated exactly
            e_mech += vp[C.VP_B] * dt * (v0 * v0 + v0 * a * dt + a * a * dt * dt / 3.0)
            F[F_SPEED, j] = v0
            F[F_ACCEL, j] = a
            F[F_VMEAN, j] = 0.5 * (v0 + v1)
            F[F_SLOPE, j] = cond[c, C_SLOPE_DEG]
            F[F_CRR, j] = cond[c, C_CRR]
            F[F_MASS, j] = mass
            F[F_WIND, j] = cond[c, C_WIND]
            F[F_EMECH, j] = e_mech
            F[F_PMECH, j] = e_mech / dt
            F[F_PWHEEL, j] = buf[C.R_P_WHEEL]
            F[F_EBATT, j] = buf[C.R_P_BATT] * dt
            F[F_PBATT, j] = buf[C.R_P_BATT]
            F[F_EREGEN, j] = -buf[C.R_P_MOTOR_ELEC] * dt if buf[C.R_P_MOTOR_ELEC] < 0.0 else 0.0
            F[F_EFRIC, j] = buf[C.R_P_FRICTION] * dt
            F[F_SOC, j] = (soc - soc_lo) / soc_span
            F[F_VEND, j] = buf[C.R_SPEED]
            U[U_MOTOR, j] = buf[C.R_FLAG_MOTOR] > 0.0
            U[U_ADHESION, j] = buf[C.R_FLAG_ADHESION] > 0.0
            U[U_BATTERY, j] = buf[C.R_FLAG_BATTERY] > 0.0
            U[U_ACCEL, j] = beyond_vehicle(v0, v1, a, sc, vp, a_rated)
            sid[j] = c
            pid[j] = p
            tim[j] = k
            mode[j] = p_mode[p]
            soc = soc_next


# the kernels inline the engine's chain and loops, the physics and the tables: their cache follows those sources
drop_stale_cache(__file__, inlined_sources(sys.modules[__name__]))


__all__ = [
    "interval_mech_energy",
    "F_SPEED",
    "F_ACCEL",
    "F_VMEAN",
    "F_SLOPE",
    "F_CRR",
    "F_MASS",
    "F_WIND",
    "F_EMECH",
    "F_PMECH",
    "F_PWHEEL",
    "F_EBATT",
    "F_PBATT",
    "F_EREGEN",
    "F_EFRIC",
    "F_SOC",
    "F_VEND",
    "N_F",
    "U_MOTOR",
    "U_ADHESION",
    "U_BATTERY",
    "U_ACCEL",
    "N_U",
    "C_MASS",
    "C_WIND",
    "C_CRR",
    "C_SLOPE_DEG",
    "N_C",
    "beyond_vehicle",
    "plan",
    "fill",
]
