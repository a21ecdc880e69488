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
