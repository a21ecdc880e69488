"""Layout of the vectors the compiled chain reads and writes: the vehicle parameter vector ``vp``
(indices ``VP_*``), the per-scenario vector (``SC_*``), the per-step record (:data:`REC_COLUMNS`,
indices ``R_*``) and the summary (:data:`SUM_COLUMNS`, indices ``S_*``), and :func:`vehicle_arrays`,
which fills ``vp`` from a vehicle.

Plain Python and numpy: a single run that uses the precompiled engine
(:mod:`evenergy.engine.aot`) lays out its vectors without importing numba. :mod:`evenergy.engine.chain`
re-exports every name.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from evenergy.physics.motor import LossMap
    from evenergy.vehicle.spec import VehicleSpec

REGEN_TAPER_SOC = 0.02
"""Cell-SOC span below a full battery over which the battery's charge acceptance falls to zero."""

# --- layout of the vehicle parameter vector -------------------------------------------------------
(
    VP_CDA,
    VP_RHO,
    VP_RMF,
    VP_B,
    VP_R,
    VP_G,
    VP_ETA_TR,
    VP_TMAX,
    VP_PMAX,
    VP_WMAX,
    VP_TREGEN,
    VP_PREGEN,
    VP_FADE0,
    VP_FADE1,
    VP_PHI,
    VP_NS,
    VP_NP,
    VP_CAP_AH,
    VP_PDIS,
    VP_PCHG,
    VP_IDIS,
    VP_ICHG,
    VP_SOC_MAX,
    VP_KP,
    VP_KI,
    VP_WIND_MODEL,
    VP_T0,
    VP_DT,
    VP_W0,
    VP_DW,
    VP_SOC0G,
    VP_DSOC,
    VP_TB0,
    VP_DTB,
    VP_RDT,
    VP_RDW,
    VP_RDSOC,
    VP_RCAP,
    VP_N,
) = range(39)
# VP_RDT, VP_RDW, VP_RDSOC: reciprocal grid steps; VP_RCAP = 1 / (3600 * pack capacity in Ah)

# --- layout of the per-scenario vectors -------------------------------------------------------------
(SC_MASS, SC_WIND, SC_CRR, SC_SLOPE, SC_TBATT, SC_SOC0, SC_PAUX, SC_N) = range(8)

# --- per-step record columns --------------------------------------------------------------------------
REC_COLUMNS = (
    "speed_mps",
    "accel_mps2",
    "grade_rad",
    "f_inertia_n",
    "f_aero_n",
    "f_roll_n",
    "f_grade_n",
    "p_wheel_w",
    "motor_speed_radps",
    "motor_torque_nm",
    "p_motor_mech_w",
    "p_motor_elec_w",
    "p_loss_motor_w",
    "p_loss_driveline_w",
    "p_brake_friction_w",
    "p_aux_w",
    "p_loss_batt_w",
    "p_batt_w",
    "p_batt_chem_w",
    "i_batt_a",
    "v_batt_v",
    "soc",
    "flag_motor",
    "flag_adhesion",
    "flag_battery",
)
N_REC = len(REC_COLUMNS)
R_SPEED = REC_COLUMNS.index("speed_mps")
R_ACCEL = REC_COLUMNS.index("accel_mps2")
R_GRADE = REC_COLUMNS.index("grade_rad")
R_F_INERTIA = REC_COLUMNS.index("f_inertia_n")
R_F_AERO = REC_COLUMNS.index("f_aero_n")
R_F_ROLL = REC_COLUMNS.index("f_roll_n")
R_F_GRADE = REC_COLUMNS.index("f_grade_n")
R_P_WHEEL = REC_COLUMNS.index("p_wheel_w")
R_MOTOR_SPEED = REC_COLUMNS.index("motor_speed_radps")
R_MOTOR_TORQUE = REC_COLUMNS.index("motor_torque_nm")
R_P_MOTOR_MECH = REC_COLUMNS.index("p_motor_mech_w")
R_P_MOTOR_ELEC = REC_COLUMNS.index("p_motor_elec_w")
R_LOSS_MOTOR = REC_COLUMNS.index("p_loss_motor_w")
R_LOSS_DRIVELINE = REC_COLUMNS.index("p_loss_driveline_w")
R_P_FRICTION = REC_COLUMNS.index("p_brake_friction_w")
R_P_AUX = REC_COLUMNS.index("p_aux_w")
R_LOSS_BATT = REC_COLUMNS.index("p_loss_batt_w")
R_P_BATT = REC_COLUMNS.index("p_batt_w")
R_P_BATT_CHEM = REC_COLUMNS.index("p_batt_chem_w")
R_I_BATT = REC_COLUMNS.index("i_batt_a")
R_V_BATT = REC_COLUMNS.index("v_batt_v")
R_SOC = REC_COLUMNS.index("soc")
R_FLAG_MOTOR = REC_COLUMNS.index("flag_motor")
R_FLAG_ADHESION = REC_COLUMNS.index("flag_adhesion")
R_FLAG_BATTERY = REC_COLUMNS.index("flag_battery")

# --- summary columns (energies in J) -------------------------------------------------------------------
SUM_COLUMNS = (
    "e_batt_j",
    "e_batt_chem_j",
    "e_wheel_j",
    "e_wheel_pos_j",
    "e_wheel_neg_j",
    "e_regen_j",
    "e_loss_motor_j",
    "e_loss_driveline_j",
    "e_brake_friction_j",
    "e_aux_j",
    "e_loss_batt_j",
    "distance_m",
    "soc_end",
    "n_infeasible_motor",
    "n_infeasible_adhesion",
    "n_infeasible_battery",
    "speed_rms_error_mps",
    "speed_max_error_mps",
    "time_outside_band_s",
    "duration_s",
)
N_SUM = len(SUM_COLUMNS)
S_EB = SUM_COLUMNS.index("e_batt_j")
S_ECHEM = SUM_COLUMNS.index("e_batt_chem_j")
S_EW = SUM_COLUMNS.index("e_wheel_j")
S_EWP = SUM_COLUMNS.index("e_wheel_pos_j")
S_EWN = SUM_COLUMNS.index("e_wheel_neg_j")
S_EREGEN = SUM_COLUMNS.index("e_regen_j")
S_LM = SUM_COLUMNS.index("e_loss_motor_j")
S_LD = SUM_COLUMNS.index("e_loss_driveline_j")
S_FR = SUM_COLUMNS.index("e_brake_friction_j")
S_AUX = SUM_COLUMNS.index("e_aux_j")
S_LB = SUM_COLUMNS.index("e_loss_batt_j")
S_DIST = SUM_COLUMNS.index("distance_m")
S_SOC = SUM_COLUMNS.index("soc_end")
S_NM = SUM_COLUMNS.index("n_infeasible_motor")
S_NA = SUM_COLUMNS.index("n_infeasible_adhesion")
S_NB = SUM_COLUMNS.index("n_infeasible_battery")
S_RMS = SUM_COLUMNS.index("speed_rms_error_mps")
S_MAXE = SUM_COLUMNS.index("speed_max_error_mps")
S_OUT = SUM_COLUMNS.index("time_outside_band_s")
S_DUR = SUM_COLUMNS.index("duration_s")


def vehicle_arrays(spec: VehicleSpec, loss_map: LossMap) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parameter vector ``vp`` and the cell OCV and resistance tables over (temperature, SOC) of a vehicle
    with a given motor loss map: what :func:`evenergy.engine.simulation.compile_vehicle` lays out, without
    building the loss map (the costly part) nor the vehicle's round trip through its JSON form. For the
    calibration, which evaluates the chain on many variants of a vehicle and keeps their loss maps."""
    from evenergy.physics.dynamics import WIND_RELATIVE

    soc_g = np.linspace(0.0, 1.0, 101)
    t_lo, t_hi = spec.battery_cell_ocv.temperature_c[0], spec.battery_cell_ocv.temperature_c[-1]
    t_lo = min(t_lo, spec.battery_cell_resistance.temperature_c[0])
    t_hi = max(t_hi, spec.battery_cell_resistance.temperature_c[-1])
    n_t = max(2, int(round(t_hi - t_lo)) + 1)
    t_g = np.linspace(t_lo, t_hi if t_hi > t_lo else t_lo + 1.0, n_t)
    tt, ss = np.meshgrid(t_g, soc_g, indexing="ij")
    ocv_tbl = np.ascontiguousarray(spec.battery_cell_ocv.at(ss, tt))
    r_tbl = np.ascontiguousarray(spec.battery_cell_resistance.at(ss, tt))
    vp = np.zeros(VP_N)
    vp[VP_CDA] = spec.cda_m2
    vp[VP_RHO] = spec.air_density_kg_m3
    vp[VP_RMF] = spec.rotating_mass_factor
    vp[VP_B] = spec.road_load_b_n_per_mps
    vp[VP_R] = spec.wheel_radius_m
    vp[VP_G] = spec.gear_ratio
    vp[VP_ETA_TR] = spec.driveline_efficiency
    vp[VP_TMAX] = spec.motor_max_torque_nm
    vp[VP_PMAX] = spec.motor_max_power_kw * 1000.0
    vp[VP_WMAX] = spec.motor_max_speed_radps
    vp[VP_TREGEN] = spec.regen_torque_limit_nm
    vp[VP_PREGEN] = spec.regen_power_limit_w
    vp[VP_FADE0] = spec.regen_fade_start_kmh / 3.6
    vp[VP_FADE1] = spec.regen_fade_full_kmh / 3.6
    vp[VP_PHI] = spec.adhesion_coefficient
    vp[VP_NS] = spec.battery_cells_series
    vp[VP_NP] = spec.battery_cells_parallel
    vp[VP_CAP_AH] = spec.battery_pack_capacity_ah
    vp[VP_PDIS] = spec.battery_max_discharge_power_kw * 1000.0
    vp[VP_PCHG] = spec.battery_max_charge_power_kw * 1000.0
    vp[VP_IDIS] = spec.battery_max_discharge_current_a or 1e12
    vp[VP_ICHG] = spec.battery_max_charge_current_a or 1e12
    vp[VP_SOC_MAX] = spec.battery_soc_max
    vp[VP_KP] = spec.driver_kp
    vp[VP_KI] = spec.driver_ki
    vp[VP_WIND_MODEL] = WIND_RELATIVE
    vp[VP_T0], vp[VP_DT], vp[VP_W0], vp[VP_DW] = loss_map.grid
    vp[VP_SOC0G], vp[VP_DSOC] = 0.0, soc_g[1] - soc_g[0]
    vp[VP_TB0], vp[VP_DTB] = t_g[0], t_g[1] - t_g[0]
    vp[VP_RDT], vp[VP_RDW] = 1.0 / vp[VP_DT], 1.0 / vp[VP_DW]
    vp[VP_RDSOC] = 1.0 / vp[VP_DSOC]
    vp[VP_RCAP] = 1.0 / (3600.0 * spec.battery_pack_capacity_ah)
    return vp, ocv_tbl, r_tbl


__all__ = [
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
    "vehicle_arrays",
]
