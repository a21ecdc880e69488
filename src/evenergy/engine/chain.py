"""The powertrain chain of one step, written once: road load, braking split, regeneration capacity,
motor and inverter, driveline, battery, and the accumulation of a run's summary.

Each link is a small compiled function (numba, inlined into its caller) that calls the functions of
:mod:`evenergy.physics` compiled as they are. The engines' loops (:mod:`evenergy.engine.kernels`) compose
them in :func:`step_core`; the calibration evaluates the same composition over the 1 s bins of real
logs (:func:`battery_power_bins`); the segment prediction uses :func:`wheel_to_battery` from the wheels
on. What the loops precompute once (per trace, per grade change, per battery temperature) is passed
in: the grade's rolling and grade forces, the motor speed and its reciprocal, the motor envelope and
the regeneration fade at that speed, the battery's OCV and resistance rows over SOC.

The vehicle parameter vector (``VP_*``), the scenario vector (``SC_*``), the per-step record
(:data:`REC_COLUMNS`, indices ``R_*``) and the summary (:data:`SUM_COLUMNS`, indices ``S_*``) are laid out
in :mod:`evenergy.engine.layout` and re-exported here; :func:`evenergy.engine.layout.vehicle_arrays` fills the
parameter vector.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, ParamSpec, overload

import numpy as np

from evenergy._util import tables
from evenergy._util.jitable import njit
from evenergy._util.numba_cache import drop_stale_cache, inlined_sources
from evenergy.engine.layout import (  # the chain's layout, kept apart: laying out vectors needs no numba
    N_REC,
    N_SUM,
    R_ACCEL,
    R_F_AERO,
    R_F_GRADE,
    R_F_INERTIA,
    R_F_ROLL,
    R_FLAG_ADHESION,
    R_FLAG_BATTERY,
    R_FLAG_MOTOR,
    R_GRADE,
    R_I_BATT,
    R_LOSS_BATT,
    R_LOSS_DRIVELINE,
    R_LOSS_MOTOR,
    R_MOTOR_SPEED,
    R_MOTOR_TORQUE,
    R_P_AUX,
    R_P_BATT,
    R_P_BATT_CHEM,
    R_P_FRICTION,
    R_P_MOTOR_ELEC,
    R_P_MOTOR_MECH,
    R_P_WHEEL,
    R_SOC,
    R_SPEED,
    R_V_BATT,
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
    vehicle_arrays,
)
from evenergy.physics import battery, braking, driveline, dynamics, motor

if TYPE_CHECKING:
    from evenergy._util.typing import ArrayLike, BoolArray, FloatArray

_jit = njit(cache=True, nogil=True, inline="always")

_P = ParamSpec("_P")


@overload
def _scalar(fn: Callable[_P, tuple[ArrayLike, bool | BoolArray]]) -> Callable[_P, tuple[float, bool]]: ...
@overload
def _scalar(fn: Callable[_P, tuple[ArrayLike, ArrayLike]]) -> Callable[_P, tuple[float, float]]: ...
@overload
def _scalar(fn: Callable[_P, ArrayLike]) -> Callable[_P, float]: ...
def _scalar(fn: Callable[_P, object]) -> Callable[_P, object]:
    """``_jit(fn)``, the physics function compiled and inlined, typed as the chain calls it: on scalars,
    where the physics' float-or-array results are floats (the parameters keep the physics' types)."""
    return _jit(fn)


inertia_force = _scalar(dynamics.inertia_force)
aero_force = _scalar(dynamics.aero_force)
rolling_force = _scalar(dynamics.rolling_force)
grade_force = _scalar(dynamics.grade_force)
rolling_force_cos = _scalar(dynamics.rolling_force_cos)
grade_force_sin = _scalar(dynamics.grade_force_sin)
coast_down_force = _scalar(dynamics.coast_down_force)
slope_cos_sin = _scalar(dynamics.slope_cos_sin)
wheel_power = _scalar(dynamics.wheel_power)
regen_fade = _scalar(braking.regen_fade)
split_braking = _scalar(braking.split_braking)
max_braking_force = _scalar(braking.max_braking_force)
motor_speed = _scalar(driveline.motor_speed)
motor_shaft_power = _scalar(driveline.motor_shaft_power)
traction_shaft_power = _scalar(driveline.traction_shaft_power)
regen_shaft_power = _scalar(driveline.regen_shaft_power)
wheel_power_from_shaft = _scalar(driveline.wheel_power_from_shaft)
max_torque = _scalar(motor.max_torque)
current_from_power = _scalar(battery.current_from_power)
joule_loss = _scalar(battery.joule_loss)
terminal_voltage = _scalar(battery.terminal_voltage)
lookup2 = tables.uniform_lookup2
lookup2r = tables.uniform_lookup2r


# --- battery tables -----------------------------------------------------------------------------------


@_jit
def battery_rows(vp: FloatArray, t_batt: float, ocv_tbl: FloatArray, r_tbl: FloatArray) -> FloatArray:
    """Pack OCV (row 0, V) and resistance (row 1, ohm) over the SOC grid at one battery temperature,
    from the cell tables of :func:`evenergy.engine.simulation.compile_vehicle` (eq. 4 and the Ns x Np pack)."""
    bat = np.empty((2, ocv_tbl.shape[1]))
    battery_rows_into(bat, vp, t_batt, ocv_tbl, r_tbl)
    return bat


@_jit
def battery_rows_into(bat: FloatArray, vp: FloatArray, t_batt: float, ocv_tbl: FloatArray, r_tbl: FloatArray) -> None:
    """:func:`battery_rows` into ``bat`` (2 x the SOC grid), for code that allocates nothing."""
    for j in range(ocv_tbl.shape[1]):
        soc = vp[VP_SOC0G] + j * vp[VP_DSOC]
        bat[0, j] = vp[VP_NS] * lookup2(vp[VP_TB0], vp[VP_DTB], vp[VP_SOC0G], vp[VP_DSOC], ocv_tbl, t_batt, soc)
        bat[1, j] = (
            vp[VP_NS] / vp[VP_NP] * lookup2(vp[VP_TB0], vp[VP_DTB], vp[VP_SOC0G], vp[VP_DSOC], r_tbl, t_batt, soc)
        )


@_jit
def battery_state(soc: float, vp: FloatArray, bats: FloatArray, bi: int) -> tuple[float, float]:
    """Pack OCV (V) and resistance (ohm) at a cell SOC, linear on the uniform SOC grid of ``bats[bi]``
    (rows of :func:`battery_rows`)."""
    n = bats.shape[2]
    f = (soc - vp[VP_SOC0G]) * vp[VP_RDSOC]
    if f < 0.0:
        f = 0.0
    elif f > n - 1.0:
        f = n - 1.0
    i = int(f)
    if i > n - 2:
        i = n - 2
    t = f - i
    return (bats[bi, 0, i] * (1.0 - t) + bats[bi, 0, i + 1] * t, bats[bi, 1, i] * (1.0 - t) + bats[bi, 1, i + 1] * t)


# --- the links of the chain -----------------------------------------------------------------------------


@_jit
def grade_loads(mass: float, crr: float, grade: float) -> tuple[float, float]:
    """Rolling force without its speed term (eq. 12) and grade force (eq. 13) on a grade (rad): the
    trigonometry of the chain, which the loops evaluate once per grade change."""
    return rolling_force(mass, crr, grade, 0.0, 0.0), grade_force(mass, grade)


@_jit
def slope_loads(mass: float, crr: float, slope: float) -> tuple[float, float]:
    """:func:`grade_loads` on a slope (rise over run) rather than an angle: the cosine and sine of the
    grade by :func:`evenergy.physics.dynamics.slope_cos_sin`, no trigonometry."""
    cos_g, sin_g = slope_cos_sin(slope)
    return rolling_force_cos(mass, crr, cos_g, 0.0, 0.0), grade_force_sin(mass, sin_g)


@_jit
def motor_point(v: float, vp: FloatArray) -> tuple[float, float, float, float]:
    """Motor speed (rad/s) at a vehicle speed, its reciprocal (0 at standstill), the motor's torque
    envelope (eq. 3) and the regeneration fade at that speed: what depends on the speed alone."""
    w_m = motor_speed(v, vp[VP_R], vp[VP_G])
    r_w = 1.0 / w_m if w_m > 1e-6 else 0.0
    t_env = max_torque(w_m, vp[VP_TMAX], vp[VP_PMAX], vp[VP_WMAX])
    fade = regen_fade(v, vp[VP_FADE0], vp[VP_FADE1])
    return w_m, r_w, t_env, fade


@_jit
def road_load(
    v: float, a: float, mass: float, wind: float, rho: float, f_r0: float, f_g: float, vp: FloatArray
) -> tuple[float, float, float, float]:
    """Forces the wheels must supply (eq. 9-13): inertia, drag, rolling (``f_r0`` of :func:`grade_loads`
    plus the coast-down B v term) and grade ``f_g``; returns ``(f_i, f_a, f_r, f_total)``."""
    f_i = inertia_force(mass, a, vp[VP_RMF])
    f_a = aero_force(v, wind, vp[VP_CDA], rho, vp[VP_WIND_MODEL])
    f_r = f_r0 + coast_down_force(v, vp[VP_B])  # eq. 12's speed term alone
    return f_i, f_a, f_r, f_i + f_a + f_r + f_g


@_jit
def motor_loss(t_m: float, w_m: float, vp: FloatArray, loss_tbl: FloatArray) -> float:
    """Motor-and-inverter loss (W) at a shaft torque and speed, from the uniform loss map; 0 at standstill."""
    if w_m > 1e-6:
        return lookup2r(vp[VP_T0], vp[VP_RDT], vp[VP_W0], vp[VP_RDW], loss_tbl, t_m, w_m)
    return 0.0


@_jit
def charge_acceptance(soc: float, ocv: float, res: float, vp: FloatArray) -> float:
    """Electric power (W, >= 0) the battery accepts: its charge power limit and the power of its charge
    current limit, P = (OCV + I R) I, tapering to zero over the last REGEN_TAPER_SOC below a full battery."""
    i_chg = vp[VP_ICHG]
    lim = min(vp[VP_PCHG], (ocv + i_chg * res) * i_chg)
    return lim * min(max((vp[VP_SOC_MAX] - soc) * (1.0 / REGEN_TAPER_SOC), 0.0), 1.0)  # type: ignore[no-any-return]  # numpy types vp[i] as Any


@_jit
def regen_capacity(
    w_m: float,
    r_w: float,
    t_env: float,
    fade: float,
    soc: float,
    ocv: float,
    res: float,
    p_aux_const: float,
    vp: FloatArray,
    loss_tbl: FloatArray,
) -> float:
    """Regeneration capacity (W, >= 0) at the motor shaft: the regenerative torque and power limits,
    the motor envelope and the low-speed fade; then the battery's :func:`charge_acceptance` plus the
    auxiliaries' draw ``p_aux_const`` (they consume part of what the motor returns) as an electric
    limit, turned into the shaft power whose electric output it is (|P_m| = limit + loss, by fixed
    point). The electric limit is only evaluated where it can bind: |P_elec| < |P_shaft| <= cap."""
    cap = min(vp[VP_TREGEN] * w_m, vp[VP_PREGEN], t_env * w_m) * fade
    if cap > 0.0:
        lim_e = charge_acceptance(soc, ocv, res, vp) + p_aux_const
        if cap > lim_e:
            p_m = lim_e
            for _ in range(3):
                p_m = lim_e + motor_loss(-p_m * r_w, w_m, vp, loss_tbl)
            cap = min(cap, p_m)
    return cap  # type: ignore[no-any-return]  # numpy types vp[i] as Any


@_jit
def motor_electric(
    p_drive: float, w_m: float, r_w: float, vp: FloatArray, loss_tbl: FloatArray
) -> tuple[float, float, float, float]:
    """Driveline (eq. 7, both ways) and motor-and-inverter (eq. 3, loss map) from the wheel power the
    motor carries: returns ``(p_mm, t_m, loss_m, p_me)``, shaft power and torque, motor loss and the
    motor's electric power (W). In traction (``p_drive`` >= 0, nothing to split) this is all of
    :func:`wheel_to_battery` but the auxiliaries."""
    p_mm = motor_shaft_power(p_drive, vp[VP_ETA_TR])
    t_m, loss_m, p_me = motor_from_shaft(p_mm, w_m, r_w, vp, loss_tbl)
    return p_mm, t_m, loss_m, p_me


@_jit
def motor_from_shaft(
    p_mm: float, w_m: float, r_w: float, vp: FloatArray, loss_tbl: FloatArray
) -> tuple[float, float, float]:
    """Motor and inverter (eq. 3, loss map) at a shaft power: returns ``(t_m, loss_m, p_me)``, shaft
    torque, motor loss and the motor's electric power (W)."""
    t_m = p_mm * r_w  # driveline.motor_torque, with the reciprocal speed precomputed
    loss_m = motor_loss(t_m, w_m, vp, loss_tbl)
    return t_m, loss_m, p_mm + loss_m


@_jit
def wheel_to_battery(
    p_wheel: float,
    w_m: float,
    r_w: float,
    t_env: float,
    fade: float,
    soc: float,
    ocv: float,
    res: float,
    p_aux: float,
    p_aux_const: float,
    vp: FloatArray,
    loss_tbl: FloatArray,
) -> tuple[float, float, float, float, float, float, float]:
    """From the wheels to the battery terminals: braking split (eq. 2), driveline both ways (eq. 7),
    motor and inverter (eq. 3, loss map), auxiliaries. Returns ``(p_drive, p_fric, p_mm, t_m, loss_m,
    p_me, p_b)``: the wheel power the motor carries, the friction brakes' power, the shaft power and
    torque, the motor loss, the motor's electric power and the battery terminal power (W)."""
    eta = vp[VP_ETA_TR]
    if p_wheel >= 0.0:  # traction passes split_braking unchanged: no regeneration capacity to find
        p_drive = p_wheel
        p_fric = 0.0
        p_mm = traction_shaft_power(p_drive, eta)
    else:
        cap_w = -wheel_power_from_shaft(
            -regen_capacity(w_m, r_w, t_env, fade, soc, ocv, res, p_aux_const, vp, loss_tbl), eta
        )
        p_drive, p_fric = split_braking(p_wheel, cap_w)
        p_mm = regen_shaft_power(p_drive, eta)
    t_m, loss_m, p_me = motor_from_shaft(p_mm, w_m, r_w, vp, loss_tbl)
    return p_drive, p_fric, p_mm, t_m, loss_m, p_me, p_me + p_aux


@_jit
def motor_flag(w_m: float, t_m: float, t_env: float, p_mm: float, vp: FloatArray) -> float:
    """1.0 where the motor is beyond its maximum speed or its torque envelope, or asked to drive at
    standstill; else 0.0."""
    if w_m > vp[VP_WMAX] * 1.000001 or t_m > t_env * 1.000001 or (w_m <= 1e-6 and p_mm > 0.0):
        return 1.0
    return 0.0


@_jit
def adhesion_flag(f: float, p_wheel: float, mass: float, vp: FloatArray) -> float:
    """1.0 where the force at the wheels, driving or braking, exceeds the adhesion limit (eq. 2)."""
    f_max = max_braking_force(mass, vp[VP_PHI])
    if (f > f_max) if p_wheel >= 0.0 else (-f > f_max):
        return 1.0
    return 0.0


@_jit
def battery_response(p_b: float, ocv: float, res: float, vp: FloatArray) -> tuple[float, float, float, float]:
    """The pack's answer to a terminal power (eq. 4-5): current, Joule loss, terminal voltage, and 1.0
    where the demand is beyond the pack (no solution, discharge power or current limit)."""
    cur, feas = current_from_power(p_b, ocv, res)
    flag_b = 0.0
    if (not feas) or p_b > vp[VP_PDIS] * 1.000001 or cur > vp[VP_IDIS] * 1.000001:
        flag_b = 1.0
    return cur, joule_loss(cur, res), terminal_voltage(ocv, cur, res), flag_b


@_jit
def soc_after(soc: float, cur: float, dt: float, vp: FloatArray) -> float:
    """Eq. 6 over a step (battery.soc_step), with the pack's reciprocal charge 1 / (3600 C) precomputed."""
    return soc - cur * dt * vp[VP_RCAP]  # type: ignore[no-any-return]  # numpy types vp[i] as Any


@_jit
def accumulate(
    acc: FloatArray,
    ai: int,
    dt: float,
    p_wheel: float,
    p_drive: float,
    p_fric: float,
    p_mm: float,
    loss_m: float,
    p_me: float,
    p_aux: float,
    p_b: float,
    loss_b: float,
    flag_m: float,
    flag_a: float,
    flag_b: float,
) -> None:
    """Add a step's energies (J) and flags to row ``ai`` of a summary (SUM_COLUMNS order)."""
    acc[ai, S_EB] += p_b * dt
    acc[ai, S_ECHEM] += (p_b + loss_b) * dt
    acc[ai, S_EW] += p_wheel * dt
    if p_wheel > 0.0:
        acc[ai, S_EWP] += p_wheel * dt
    else:
        acc[ai, S_EWN] += p_wheel * dt
    if p_me < 0.0:
        acc[ai, S_EREGEN] -= p_me * dt
    acc[ai, S_LM] += loss_m * dt
    acc[ai, S_LD] += (p_mm - p_drive) * dt
    acc[ai, S_FR] += p_fric * dt
    acc[ai, S_AUX] += p_aux * dt
    acc[ai, S_LB] += loss_b * dt
    acc[ai, S_DUR] += dt
    acc[ai, S_NM] += flag_m
    acc[ai, S_NA] += flag_a
    acc[ai, S_NB] += flag_b


@_jit
def initial_record(v: float, g: float, soc: float, ocv: float, vp: FloatArray, rec: FloatArray) -> None:
    """Row 0 of a record: the state at the start, no energy exchanged yet."""
    for k in range(N_REC):
        rec[k] = 0.0
    rec[R_SPEED] = v
    rec[R_GRADE] = g
    rec[R_MOTOR_SPEED] = motor_speed(v, vp[VP_R], vp[VP_G])
    rec[R_V_BATT] = ocv
    rec[R_SOC] = soc


# --- the step -------------------------------------------------------------------------------------------


@_jit
def step_core(
    v1: float,
    v: float,
    a: float,
    dt: float,
    w_m: float,
    r_w: float,
    t_env: float,
    fade: float,
    grade: float,
    f_r0: float,
    f_g: float,
    soc: float,
    vp: FloatArray,
    scen: FloatArray,
    si: int,
    loss_tbl: FloatArray,
    bats: FloatArray,
    bi: int,
    out: FloatArray,
    acc: FloatArray,
    ai: int,
) -> float:
    """One step of the chain for a step of mean speed ``v``, acceleration ``a`` and end speed ``v1``
    over ``dt`` (s); returns the SOC at the end of the step.

    ``w_m``, ``r_w``, ``t_env``, ``fade`` are :func:`motor_point` at ``v``; ``f_r0``, ``f_g`` are
    :func:`grade_loads` of the scenario on ``grade``: precomputed once per trace, or per grade change, by
    the engines' loops. The scenario is row ``si`` of ``scen``, its battery rows ``bats[bi]``: rows and
    indices rather than views, which keeps reference counting out of the per-step loop. The step's
    energies are added to row ``ai`` of ``acc`` (SUM_COLUMNS order) and its quantities written to
    ``out`` (REC_COLUMNS order); an ``acc`` without rows or an empty ``out`` skips that part (the batch
    kernels keep no per-step record)."""
    mass = scen[si, SC_MASS]
    p_aux = scen[si, SC_PAUX]
    f_i, f_a, f_r, f = road_load(v, a, mass, scen[si, SC_WIND], vp[VP_RHO], f_r0, f_g, vp)
    p_wheel = wheel_power(f, v)
    ocv, res = battery_state(soc, vp, bats, bi)
    p_drive, p_fric, p_mm, t_m, loss_m, p_me, p_b = wheel_to_battery(
        p_wheel, w_m, r_w, t_env, fade, soc, ocv, res, p_aux, p_aux, vp, loss_tbl
    )
    flag_m = motor_flag(w_m, t_m, t_env, p_mm, vp)
    flag_a = adhesion_flag(f, p_wheel, mass, vp)
    cur, loss_b, v_t, flag_b = battery_response(p_b, ocv, res, vp)
    soc_new = soc_after(soc, cur, dt, vp)
    if acc.shape[0] > 0:
        accumulate(
            acc, ai, dt, p_wheel, p_drive, p_fric, p_mm, loss_m, p_me, p_aux, p_b, loss_b, flag_m, flag_a, flag_b
        )
    if out.shape[0] > 0:
        out[R_SPEED] = v1
        out[R_ACCEL] = a
        out[R_GRADE] = grade
        out[R_F_INERTIA] = f_i
        out[R_F_AERO] = f_a
        out[R_F_ROLL] = f_r
        out[R_F_GRADE] = f_g
        out[R_P_WHEEL] = p_wheel
        out[R_MOTOR_SPEED] = w_m
        out[R_MOTOR_TORQUE] = t_m
        out[R_P_MOTOR_MECH] = p_mm
        out[R_P_MOTOR_ELEC] = p_me
        out[R_LOSS_MOTOR] = loss_m
        out[R_LOSS_DRIVELINE] = p_mm - p_drive
        out[R_P_FRICTION] = p_fric
        out[R_P_AUX] = p_aux
        out[R_LOSS_BATT] = loss_b
        out[R_P_BATT] = p_b
        out[R_P_BATT_CHEM] = p_b + loss_b
        out[R_I_BATT] = cur
        out[R_V_BATT] = v_t
        out[R_SOC] = soc_new
        out[R_FLAG_MOTOR] = flag_m
        out[R_FLAG_ADHESION] = flag_a
        out[R_FLAG_BATTERY] = flag_b
    return soc_new


@_jit
def step(
    v0: float,
    v1: float,
    dt: float,
    grade: float,
    soc: float,
    vp: FloatArray,
    sc: FloatArray,
    loss_tbl: FloatArray,
    bat: FloatArray,
    out: FloatArray,
) -> float:
    """:func:`step_core` for a speed change v0 -> v1 over dt (s) of one scenario ``sc`` on ``grade``.

    Forces use the step's mean speed and its mean acceleration, so that the inertia energy of the step
    is exactly the change of kinetic energy. Writes the step's quantities into ``out`` (REC_COLUMNS
    order) and returns the SOC at the end of the step. ``bat`` holds the pack's OCV (row 0) and
    resistance (row 1) on the uniform SOC grid at the scenario's battery temperature.
    """
    v = 0.5 * (v0 + v1)
    a = (v1 - v0) / dt if dt > 0.0 else 0.0
    w_m, r_w, t_env, fade = motor_point(v, vp)
    f_r0, f_g = grade_loads(sc[SC_MASS], sc[SC_CRR], grade)
    scen = sc.reshape((1, sc.shape[0]))
    bats = bat.reshape((1, bat.shape[0], bat.shape[1]))
    no_acc = scen[:0]
    return step_core(
        v1, v, a, dt, w_m, r_w, t_env, fade, grade, f_r0, f_g, soc, vp, scen, 0, loss_tbl, bats, 0, out, no_acc, 0
    )


# --- the chain over the bins of a log -------------------------------------------------------------------


@njit(cache=True, nogil=True)
def battery_power_bins(
    v: FloatArray,
    a: FloatArray,
    grade: FloatArray,
    crr: FloatArray,
    rho: FloatArray,
    p_aux: FloatArray,
    p_aux_const: FloatArray,
    soc: FloatArray,
    t_batt: FloatArray,
    mass: float,
    vp: FloatArray,
    loss_tbl: FloatArray,
    ocv_tbl: FloatArray,
    r_tbl: FloatArray,
) -> FloatArray:
    """Battery terminal power (W) of :func:`step_core` for each of a set of steps (a log's 1 s bins).

    Per step: mean speed ``v`` (m/s), acceleration ``a`` (m/s^2), grade (rad), rolling-resistance
    coefficient ``crr``, air density ``rho`` (kg/m^3), the auxiliaries' draw ``p_aux`` and the constant
    auxiliary term ``p_aux_const`` that lowers the regeneration limit (W), the cell SOC and the battery
    temperature (C); still air, one vehicle ``mass`` (kg). ``vp``, ``loss_tbl``, ``ocv_tbl``, ``r_tbl`` are
    those of :func:`evenergy.engine.simulation.compile_vehicle`. The grade loads are evaluated once per
    change of grade or ``crr``, the battery rows once per change of temperature, as the engines do.
    """
    n = v.shape[0]
    out = np.empty(n)
    bats = np.empty((1, 2, ocv_tbl.shape[1]))
    t_prev = np.nan
    g_prev = np.nan
    c_prev = np.nan
    f_r0 = 0.0
    f_g = 0.0
    for i in range(n):
        if t_batt[i] != t_prev:
            bats[0] = battery_rows(vp, t_batt[i], ocv_tbl, r_tbl)
            t_prev = t_batt[i]
        if grade[i] != g_prev or crr[i] != c_prev:
            f_r0, f_g = grade_loads(mass, crr[i], grade[i])
            g_prev = grade[i]
            c_prev = crr[i]
        w_m, r_w, t_env, fade = motor_point(v[i], vp)
        _, _, _, f = road_load(v[i], a[i], mass, 0.0, rho[i], f_r0, f_g, vp)
        ocv, res = battery_state(soc[i], vp, bats, 0)
        _, _, _, _, _, _, p_b = wheel_to_battery(
            wheel_power(f, v[i]), w_m, r_w, t_env, fade, soc[i], ocv, res, p_aux[i], p_aux_const[i], vp, loss_tbl
        )
        out[i] = p_b
    return out


# the compiled code above inlines the physics and the tables: its cache is stale when those change
drop_stale_cache(__file__, inlined_sources(sys.modules[__name__]))


__all__ = [
    "inertia_force",
    "aero_force",
    "rolling_force",
    "grade_force",
    "rolling_force_cos",
    "grade_force_sin",
    "coast_down_force",
    "slope_cos_sin",
    "wheel_power",
    "regen_fade",
    "split_braking",
    "max_braking_force",
    "motor_speed",
    "motor_shaft_power",
    "traction_shaft_power",
    "regen_shaft_power",
    "wheel_power_from_shaft",
    "max_torque",
    "current_from_power",
    "joule_loss",
    "terminal_voltage",
    "lookup2",
    "lookup2r",
    "REGEN_TAPER_SOC",
    "VP_CDA",
    "VP_RHO",
    "VP_RMF",
    "VP_B",
    "VP_R",
    "VP_G",
    "VP_ETA_TR",
    "VP_TMAX",
    "VP_PMAX",
    "VP_WMAX",
    "VP_TREGEN",
    "VP_PREGEN",
    "VP_FADE0",
    "VP_FADE1",
    "VP_PHI",
    "VP_NS",
    "VP_NP",
    "VP_CAP_AH",
    "VP_PDIS",
    "VP_PCHG",
    "VP_IDIS",
    "VP_ICHG",
    "VP_SOC_MAX",
    "VP_KP",
    "VP_KI",
    "VP_WIND_MODEL",
    "VP_T0",
    "VP_DT",
    "VP_W0",
    "VP_DW",
    "VP_SOC0G",
    "VP_DSOC",
    "VP_TB0",
    "VP_DTB",
    "VP_RDT",
    "VP_RDW",
    "VP_RDSOC",
    "VP_RCAP",
    "VP_N",
    "SC_MASS",
    "SC_WIND",
    "SC_CRR",
    "SC_SLOPE",
    "SC_TBATT",
    "SC_SOC0",
    "SC_PAUX",
    "SC_N",
    "REC_COLUMNS",
    "N_REC",
    "R_SPEED",
    "R_ACCEL",
    "R_GRADE",
    "R_F_INERTIA",
    "R_F_AERO",
    "R_F_ROLL",
    "R_F_GRADE",
    "R_P_WHEEL",
    "R_MOTOR_SPEED",
    "R_MOTOR_TORQUE",
    "R_P_MOTOR_MECH",
    "R_P_MOTOR_ELEC",
    "R_LOSS_MOTOR",
    "R_LOSS_DRIVELINE",
    "R_P_FRICTION",
    "R_P_AUX",
    "R_LOSS_BATT",
    "R_P_BATT",
    "R_P_BATT_CHEM",
    "R_I_BATT",
    "R_V_BATT",
    "R_SOC",
    "R_FLAG_MOTOR",
    "R_FLAG_ADHESION",
    "R_FLAG_BATTERY",
    "SUM_COLUMNS",
    "N_SUM",
    "S_EB",
    "S_ECHEM",
    "S_EW",
    "S_EWP",
    "S_EWN",
    "S_EREGEN",
    "S_LM",
    "S_LD",
    "S_FR",
    "S_AUX",
    "S_LB",
    "S_DIST",
    "S_SOC",
    "S_NM",
    "S_NA",
    "S_NB",
    "S_RMS",
    "S_MAXE",
    "S_OUT",
    "S_DUR",
    "battery_rows",
    "battery_rows_into",
    "battery_state",
    "grade_loads",
    "slope_loads",
    "motor_point",
    "road_load",
    "motor_loss",
    "charge_acceptance",
    "regen_capacity",
    "motor_electric",
    "motor_from_shaft",
    "wheel_to_battery",
    "motor_flag",
    "adhesion_flag",
    "battery_response",
    "soc_after",
    "accumulate",
    "initial_record",
    "step_core",
    "step",
    "vehicle_arrays",
    "battery_power_bins",
]
