"""The segment kernel's shortcut around the regeneration fixed point gives the engine's chain exactly."""

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evenergy.engine import chain as C
from evenergy.engine.simulation import compile_vehicle
from evenergy.predict import segment_kernels as SK
from evenergy.vehicle.spec import preset_names

cases = st.fixed_dictionaries(
    {
        "vehicle": st.sampled_from(preset_names()),
        "v": st.floats(0.0, 45.0),
        "f": st.floats(-20000.0, 8000.0),
        "soc": st.floats(0.0, 1.0),
        "t_batt": st.floats(-20.0, 45.0),
        "p_aux": st.floats(0.0, 6000.0),
        # a charge power limit below the regenerative one makes the battery's limit bind
        "pchg_scale": st.sampled_from([1.0, 0.5, 0.2, 0.05]),
        "loss_shift": st.sampled_from([0.0, -50.0]),
    }
)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cases)
def test_fast_split_equals_the_chain(s):
    cv = compile_vehicle(s["vehicle"])
    vp = cv.vp.copy()
    vp[C.VP_PCHG] *= s["pchg_scale"]
    loss = cv.loss_map.loss_w + s["loss_shift"]  # a map with negative entries lowers the bound
    bat = SK.battery_state(cv, s["soc"], s["t_batt"])
    cc = SK.call_constants(vp, loss, bat)
    ref = SK.p_elec_loss(s["v"], s["f"], vp, loss, bat, s["p_aux"])
    assert SK.p_elec_cc(s["v"], s["f"], vp, loss, bat, s["p_aux"], cc) == ref
    fast, full = SK.p_elec_fast(s["v"], s["f"], vp, loss, s["p_aux"], cc)
    if not full:
        assert fast == ref


def test_the_fixed_point_is_reached_where_the_charge_limit_binds():
    """Hard braking on a vehicle whose battery accepts less than its motor regenerates: the shortcut
    must hand over to the fixed point, and the electric power returned is then the charge limit."""
    cv = compile_vehicle("renault-zoe-q210")
    vp = cv.vp.copy()
    vp[C.VP_PCHG] = 10000.0
    loss = cv.loss_map.loss_w
    bat = SK.battery_state(cv)
    cc = SK.call_constants(vp, loss, bat)
    v, f = 20.0, -6000.0  # 120 kW of braking at the wheels
    _, full = SK.p_elec_fast(v, f, vp, loss, 0.0, cc)
    assert full
    p_me = SK.p_elec_cc(v, f, vp, loss, bat, 0.0, cc)
    assert p_me == SK.p_elec_loss(v, f, vp, loss, bat, 0.0)
    assert abs(p_me + 10000.0) < 50.0  # the battery's 10 kW, to the fixed point's last iterate
    assert np.isclose(cc[SK.CC_ACCEPT], 10000.0)


def test_both_segment_kernels_give_the_chain_where_the_charge_limit_binds():
    """Descents on a battery that accepts little: many cruises need the fixed point. The energies' kernel
    (a first pass without it, a second where its count is not zero) and the kernel with the flags must
    both give each segment the chain's electric power (evaluated here row by row, outside the kernels)."""
    cv = compile_vehicle("renault-zoe-q210")
    s = cv.spec
    vp = cv.vp.copy()
    vp[C.VP_PCHG] = 8000.0
    loss = cv.loss_map.loss_w
    bat = SK.battery_state(cv)
    rng = np.random.default_rng(3)
    n = 400
    L = rng.uniform(100.0, 2000.0, n)
    V = rng.uniform(20.0, 120.0, n)
    Gp = rng.uniform(-12.0, 4.0, n)
    T = rng.uniform(-10.0, 35.0, n)
    sc = np.zeros(SK.SG_N)
    sc[SK.SG_MASS] = s.mass_kg + 80.0
    sc[SK.SG_CRR] = s.crr
    sc[SK.SG_ACC], sc[SK.SG_DEC] = 1.0, 1.2
    sc[SK.SG_AUX] = 300.0
    sc[SK.SG_TLO], sc[SK.SG_THI] = s.hvac_comfort_low_c, s.hvac_comfort_high_c
    sc[SK.SG_KH], sc[SK.SG_KC] = s.hvac_heating_w_per_k, s.hvac_cooling_w_per_k
    sc[SK.SG_PH], sc[SK.SG_PC] = s.hvac_max_heating_w, s.hvac_max_cooling_w
    sc[SK.SG_HVAC], sc[SK.SG_TEMP] = 1.0, 20.0
    # each segment's air density (ideal gas from the vehicle's at 20 C) and rolling resistance at its temperature
    sc[SK.SG_RHO_T], sc[SK.SG_CRR_K] = 1.0, 0.01
    cc = SK.call_constants(vp, loss, bat)
    ref = np.empty(n)
    n_fixed_point = 0
    for i in range(n):
        v = V[i] / 3.6
        rho = vp[C.VP_RHO] * 293.15 / (T[i] + 273.15)
        crr = s.crr * max(1.0 + 0.01 * (20.0 - T[i]), 0.5)
        f_r0, f_g = SK.grade_loads(Gp[i] / 100.0, sc, crr)
        paux = SK.aux_power(T[i], sc)
        f = SK.road_force(v, 0.0, f_r0, f_g, vp, sc, rho)
        n_fixed_point += SK.p_elec_fast(v, f, vp, loss, paux, cc)[1] > 0.0
        tc = L[i] / v
        ref[i] = (SK.p_elec_loss(v, f, vp, loss, bat, paux) * tc + paux * tc) / 3600.0
    assert n_fixed_point >= 20  # the second pass has work to do
    empty = np.zeros(0)
    args = (L, V, Gp, T, empty, empty, vp, sc, loss, np.zeros((2, 2)), np.array([0.0, 1.0, 0.0, 1.0]), bat)
    energies, no_flags = SK.segments(*args)
    flagged, flags = SK.segments(*args, flags=True)
    assert no_flags.shape == (0,) and flags.shape == (n,)
    np.testing.assert_allclose(energies[0], ref, rtol=1e-9)
    np.testing.assert_allclose(flagged[0], ref, rtol=1e-9)
    np.testing.assert_allclose(energies[2], L / (V / 3.6), rtol=1e-12)
