"""The calibration's model of a log: the trips' 1 s bins stacked into arrays and the battery power the
engine's compiled chain gives on them (:func:`evenergy.engine.chain.battery_power_bins`), by the speed
path or the logged motor torque. Calibration fits on it; validation of the torque path evaluates it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from evenergy.realworld.trips import TripData


@dataclass
class _Stack:
    """Training trips concatenated: per-bin inputs of the step chain and the measured power."""

    v: np.ndarray
    a: np.ndarray
    g: np.ndarray
    dt: np.ndarray
    p_meas: np.ndarray
    p_aux_log: np.ndarray  # logged heater + A/C per bin (0 where not logged)
    has_aux: np.ndarray  # bool per bin
    temp_c: np.ndarray  # trip-mean ambient temperature per bin (engine's HVAC input)
    aux_log_mean: np.ndarray  # trip mean of the logged auxiliaries per bin (engine's constant)
    soc_cell: np.ndarray  # trip initial cell SOC per bin
    t_batt: np.ndarray  # trip-mean battery temperature per bin
    mode: np.ndarray
    trip_index: np.ndarray
    p_shaft: np.ndarray  # logged motor torque x motor speed per bin (NaN where the torque is not used)

    @classmethod
    def of(cls, trips: Sequence[TripData], spec, mech_source: str = "speed") -> _Stack:
        from evenergy.physics import driveline
        from evenergy.realworld.trips import trip_conditions

        parts: dict[str, list] = {k: [] for k in cls.__dataclass_fields__}
        for k, tr in enumerate(trips):
            n = tr.n
            if mech_source == "torque" and tr.motor_torque_nm is not None:
                w = driveline.motor_speed(tr.v_mean, spec.wheel_radius_m, spec.gear_ratio)
                parts["p_shaft"].append(tr.motor_torque_nm * w)
            else:
                parts["p_shaft"].append(np.full(n, np.nan))
            cond = trip_conditions(tr, spec)
            parts["v"].append(tr.v_mean)
            parts["a"].append(tr.accel)
            parts["g"].append(tr.grade_mean)
            parts["dt"].append(tr.dt_s)
            parts["p_meas"].append(tr.p_batt_w)
            has = tr.p_aux_w is not None
            parts["p_aux_log"].append(tr.p_aux_w if has else np.zeros(n))
            parts["has_aux"].append(np.full(n, has))
            parts["temp_c"].append(np.full(n, cond.temp_c))
            parts["aux_log_mean"].append(np.full(n, cond.aux_extra_w))
            parts["soc_cell"].append(
                np.full(n, spec.battery_soc_min + cond.soc0 * (spec.battery_soc_max - spec.battery_soc_min))
            )
            parts["t_batt"].append(np.full(n, cond.temp_c if cond.battery_temp_c is None else cond.battery_temp_c))
            parts["mode"].append(tr.mode)
            parts["trip_index"].append(np.full(n, k))
        return cls(**{k: np.concatenate(v) for k, v in parts.items()})


def model_battery_power(
    spec, v, a, g, p_aux_w, p_aux_const_w=None, soc_cell=None, t_batt_c=25.0, loss_map=None, crr=None, rho=None
) -> np.ndarray:
    """Battery terminal power (W) of the backward engine's step, for arrays of steps.

    ``v`` step mean speed, ``a`` step acceleration, ``g`` grade (rad), ``p_aux_w`` the auxiliary
    draw of each step; ``p_aux_const_w`` the engine's constant auxiliary term that lowers the charge
    limit (default ``p_aux_w``); ``soc_cell`` (default the middle of the usable window) and ``t_batt_c``
    set the battery's state; ``crr`` and ``rho`` (scalars or per step) override the vehicle's rolling
    resistance and air density. ``loss_map`` is the vehicle's motor loss map where the caller keeps it
    (default: the one :func:`evenergy.engine.simulation.compile_vehicle` builds). The engine's own
    compiled chain, :func:`evenergy.engine.chain.battery_power_bins`, evaluates every step.
    """
    from evenergy.engine import chain

    if loss_map is None:
        from evenergy.engine.simulation import compile_vehicle

        cv = compile_vehicle(spec)
        loss_map, vp, ocv_tbl, r_tbl = cv.loss_map, cv.vp, cv.ocv_tbl, cv.r_tbl
    else:
        vp, ocv_tbl, r_tbl = chain.vehicle_arrays(spec, loss_map)
    v = np.require(v, float, ["C", "W"])

    def per_step(x, default=None):  # contiguous and writable: one compiled signature for every call
        x = default if x is None else x
        return np.require(np.broadcast_to(np.asarray(x, dtype=float), v.shape), float, ["C", "W"])

    aux = per_step(p_aux_w)
    return chain.battery_power_bins(
        v,
        per_step(a),
        per_step(g),
        per_step(crr, spec.crr),
        per_step(rho, spec.air_density_kg_m3),
        aux,
        per_step(p_aux_const_w, aux),
        per_step(soc_cell, 0.5 * (spec.battery_soc_min + spec.battery_soc_max)),
        per_step(t_batt_c),
        float(spec.mass_kg),
        vp,
        np.ascontiguousarray(loss_map.loss_w, dtype=float),
        ocv_tbl,
        r_tbl,
    )


def _aux_of(spec, stack: _Stack) -> tuple[np.ndarray, np.ndarray]:
    """Per-bin auxiliary draw and the engine's constant term, as the engine builds them."""
    from evenergy.physics import auxiliary

    base = auxiliary.aux_power(spec.aux_base_load_w, spec.aux_dcdc_efficiency, spec.aux_lv_battery_efficiency)
    hv = auxiliary.hvac_power(
        stack.temp_c,
        spec.hvac_comfort_low_c,
        spec.hvac_comfort_high_c,
        spec.hvac_heating_w_per_k,
        spec.hvac_cooling_w_per_k,
        spec.hvac_max_heating_w,
        spec.hvac_max_cooling_w,
    )
    per_bin = base + np.where(stack.has_aux, stack.p_aux_log, hv)
    const = base + np.where(stack.has_aux, stack.aux_log_mean, hv)
    return per_bin, const


def _stack_power(spec, stack: _Stack, loss_map=None, temperature=None) -> np.ndarray:
    from evenergy.realworld.trips import TemperatureModel

    tm = temperature or TemperatureModel()
    aux, aux_c = _aux_of(spec, stack)
    rho = tm.rho(spec, stack.temp_c)
    crr = np.clip(tm.crr(spec, stack.temp_c), 0.0, 0.2)
    a, g = stack.a, stack.g
    tq = np.isfinite(stack.p_shaft)
    if tq.any():
        a, g = torque_inputs(spec, stack.v, stack.p_shaft, crr, rho, a, g)
    return model_battery_power(
        spec, stack.v, a, g, aux, aux_c, stack.soc_cell, stack.t_batt, loss_map, crr=crr, rho=rho
    )


def torque_inputs(spec, v, p_shaft, crr, rho, a, g) -> tuple[np.ndarray, np.ndarray]:
    """Acceleration and grade inputs of the step chain that make it carry the logged shaft power.

    Where ``p_shaft`` (motor torque x motor speed, W) is finite, the wheel power the driveline passes
    (``p_shaft eta`` in traction, ``p_shaft / eta`` in regeneration) is turned into the wheel force
    ``F = P / v``; the chain on a flat road with the acceleration ``(F - F_drag - F_roll) / (m k_rot)``
    asks the motor for exactly that shaft power, so that what the fit sees is the motor, the
    inverter, the auxiliaries and the battery, not the road load. Elsewhere ``a`` and ``g`` are kept.
    """
    from evenergy.physics import dynamics

    v = np.asarray(v, float)
    tq = np.isfinite(p_shaft) & (v > 0.05)
    eta = spec.driveline_efficiency
    ps = np.nan_to_num(p_shaft)
    p_drive = np.where(ps >= 0.0, ps * eta, ps / eta)
    f = p_drive / np.where(v > 0.05, v, 1.0)
    road = dynamics.road_load_force(
        v,
        0.0,
        0.0,
        spec.mass_kg,
        spec.cda_m2,
        np.broadcast_to(crr, v.shape),
        0.0,
        np.broadcast_to(rho, v.shape),
        spec.rotating_mass_factor,
        spec.road_load_b_n_per_mps,
    )
    a_eff = (f - road) / (spec.mass_kg * spec.rotating_mass_factor)
    still = np.isfinite(p_shaft) & ~tq
    a_out = np.where(tq, a_eff, np.where(still, 0.0, a))
    g_out = np.where(np.isfinite(p_shaft), 0.0, g)
    return a_out, g_out


# ---------------------------------------------------------------------------------------------
# splitting trips


def torque_vehicle(spec):
    """The vehicle as the torque path runs it: regeneration limited by the motor envelope and the
    battery only (the logged torque is what the motor regenerated, the friction brakes' share is not
    in it), so that the chain does not cut a logged regenerative torque again."""
    return spec.replace(
        rescale_pack=False,
        motor_max_regen_power_kw=float(spec.motor_max_power_kw),
        motor_max_regen_torque_nm=float(spec.motor_max_torque_nm),
        regen_fade_start_kmh=0.0,
        regen_fade_full_kmh=1.0,
    )


__all__ = ["model_battery_power", "torque_inputs", "torque_vehicle"]
