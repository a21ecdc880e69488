"""The powertrain chain is written once: the calibration's bins and the segment kernel give the engine's step."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evenergy.engine import chain as C
from evenergy.engine.simulation import compile_vehicle
from evenergy.predict import segment_kernels as SK
from evenergy.realworld.calibration import model_battery_power
from evenergy.vehicle.spec import load_vehicle, preset_names

PRESETS = preset_names()
REL = 1e-9
ABS_W = 1e-6  # floor for powers near zero


def _close(x, ref):
    return abs(x - ref) <= REL * abs(ref) + ABS_W


steps = st.fixed_dictionaries(
    {
        "vehicle": st.sampled_from(PRESETS),
        "v0": st.floats(0.0, 45.0),
        "v1": st.floats(0.0, 45.0),
        "dt": st.floats(0.1, 2.0),
        "grade": st.floats(-0.15, 0.15),
        "soc": st.floats(0.0, 1.0),
        "t_batt": st.floats(-20.0, 45.0),
        "p_aux": st.floats(0.0, 6000.0),
        "crr": st.floats(0.004, 0.02),
        "wind": st.floats(-10.0, 10.0),
    }
)


def _engine_step(s):
    """The engine's step on one case: its record, the compiled vehicle and the scenario vector."""
    cv = compile_vehicle(s["vehicle"])
    sc = np.zeros(C.SC_N)
    sc[C.SC_MASS] = cv.spec.mass_kg
    sc[C.SC_WIND] = s["wind"]
    sc[C.SC_CRR] = s["crr"]
    sc[C.SC_TBATT] = s["t_batt"]
    sc[C.SC_SOC0] = s["soc"]
    sc[C.SC_PAUX] = s["p_aux"]
    bat = C.battery_rows(cv.vp, s["t_batt"], cv.ocv_tbl, cv.r_tbl)
    out = np.zeros(C.N_REC)
    C.step(s["v0"], s["v1"], s["dt"], s["grade"], s["soc"], cv.vp, sc, cv.loss_map.loss_w, bat, out)
    return out, cv, sc


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(steps)
def test_calibration_chain_is_the_engine_step(s):
    s["wind"] = 0.0  # the calibration's bins are in still air
    out, cv, _ = _engine_step(s)
    v = np.array([0.5 * (s["v0"] + s["v1"])])
    a = np.array([(s["v1"] - s["v0"]) / s["dt"]])
    p = model_battery_power(
        cv.spec,
        v,
        a,
        np.array([s["grade"]]),
        np.array([s["p_aux"]]),
        soc_cell=np.array([s["soc"]]),
        t_batt_c=s["t_batt"],
        crr=s["crr"],
    )
    assert _close(p[0], out[C.R_P_BATT]), (p[0], out[C.R_P_BATT])
    # with the loss map the fit keeps, through the parameter vector laid out without compile_vehicle
    p2 = model_battery_power(
        cv.spec,
        v,
        a,
        np.array([s["grade"]]),
        np.array([s["p_aux"]]),
        soc_cell=np.array([s["soc"]]),
        t_batt_c=s["t_batt"],
        loss_map=cv.loss_map,
        crr=s["crr"],
    )
    assert _close(p2[0], out[C.R_P_BATT])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(steps)
def test_segment_kernel_wheel_to_battery_is_the_engine_step(s):
    out, cv, sc = _engine_step(s)
    v = 0.5 * (s["v0"] + s["v1"])
    f = out[C.R_F_INERTIA] + out[C.R_F_AERO] + out[C.R_F_ROLL] + out[C.R_F_GRADE]
    bat = SK.battery_state(cv, s["soc"], s["t_batt"])
    p_me = SK.p_elec_loss(v, f, cv.vp, cv.loss_map.loss_w, bat, s["p_aux"])
    assert _close(p_me + s["p_aux"], out[C.R_P_BATT]), (p_me + s["p_aux"], out[C.R_P_BATT])
    assert _close(p_me, out[C.R_P_MOTOR_ELEC])
    # the segment's road load on a grade given as rise over run is the engine's on that angle
    sg = np.zeros(SK.SG_N)
    sg[SK.SG_MASS], sg[SK.SG_WIND], sg[SK.SG_CRR] = sc[C.SC_MASS], sc[C.SC_WIND], sc[C.SC_CRR]
    f_r0, f_g = SK.grade_loads(np.tan(s["grade"]), sg, sg[SK.SG_CRR])
    f_seg = SK.road_force(v, (s["v1"] - s["v0"]) / s["dt"], f_r0, f_g, cv.vp, sg, cv.vp[C.VP_RHO])
    assert f_seg == pytest.approx(f, rel=1e-12, abs=1e-9)


def test_calibration_bins_over_a_trip_are_the_engine_steps():
    """Many bins in one call, with per-bin SOC, temperature, crr, air density and auxiliaries."""
    rng = np.random.default_rng(3)
    n = 2000
    for name in PRESETS:
        cv = compile_vehicle(name)
        v0, v1 = rng.uniform(0.0, 40.0, n), rng.uniform(0.0, 40.0, n)
        dt = rng.uniform(0.2, 2.0, n)
        g = np.repeat(rng.uniform(-0.1, 0.1, n // 100), 100)  # held grades, as on a road
        soc = rng.uniform(0.0, 1.0, n)
        tb = np.repeat(rng.uniform(-20.0, 45.0, n // 500), 500)
        crr = np.repeat(rng.uniform(0.005, 0.015, n // 250), 250)
        rho = rng.uniform(1.1, 1.35, n)
        aux = rng.uniform(0.0, 5000.0, n)
        vm, a = 0.5 * (v0 + v1), (v1 - v0) / dt
        p = C.battery_power_bins(
            vm, a, g, crr, rho, aux, aux, soc, tb, cv.spec.mass_kg, cv.vp, cv.loss_map.loss_w, cv.ocv_tbl, cv.r_tbl
        )
        ref = np.empty(n)
        out = np.zeros(C.N_REC)
        for i in range(n):
            vp = cv.vp.copy()
            vp[C.VP_RHO] = rho[i]
            sc = np.zeros(C.SC_N)
            sc[C.SC_MASS], sc[C.SC_CRR], sc[C.SC_PAUX] = cv.spec.mass_kg, crr[i], aux[i]
            bat = C.battery_rows(vp, tb[i], cv.ocv_tbl, cv.r_tbl)
            C.step(v0[i], v1[i], dt[i], g[i], soc[i], vp, sc, cv.loss_map.loss_w, bat, out)
            ref[i] = out[C.R_P_BATT]
        np.testing.assert_allclose(p, ref, rtol=REL, atol=ABS_W)


@pytest.mark.parametrize("name", PRESETS)
def test_vehicle_arrays_are_compile_vehicles(name):
    cv = compile_vehicle(name)
    vp, ocv_tbl, r_tbl = C.vehicle_arrays(load_vehicle(name), cv.loss_map)
    np.testing.assert_array_equal(vp, cv.vp)
    np.testing.assert_array_equal(ocv_tbl, cv.ocv_tbl)
    np.testing.assert_array_equal(r_tbl, cv.r_tbl)


def test_record_indices_follow_the_columns():
    names = {k: getattr(C, k) for k in dir(C) if k.startswith("R_")}
    assert sorted(names.values()) == list(range(C.N_REC))
    assert C.REC_COLUMNS[C.R_P_BATT] == "p_batt_w" and C.REC_COLUMNS[C.R_SOC] == "soc"
    s_names = {k: getattr(C, k) for k in dir(C) if k.startswith("S_")}
    assert sorted(s_names.values()) == list(range(C.N_SUM))
