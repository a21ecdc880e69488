"""Segments for routers: feasibility flags, SOC along a route, units, several vehicles, the lookup table."""

import numpy as np
import pandas as pd
import pytest

from evenergy import predict as P
from evenergy.engine.simulation import Trace, compile_vehicle
from evenergy.errors import SimulationError
from evenergy.units import G
from evenergy.vehicle.spec import load_vehicle

ZOE = "renault-zoe-q210"


def test_flags_against_the_motor_envelope_and_battery_limits_by_hand():
    spec = load_vehicle(ZOE)
    m = spec.mass_kg
    v = 50.0 / 3.6
    w = v / spec.wheel_radius_m * spec.gear_ratio
    # the envelope at this speed: min(T_max, P_max / w), at the wheels through the driveline
    t_env = min(spec.motor_max_torque_nm, spec.motor_max_power_kw * 1000.0 / w)
    f_env = t_env * spec.gear_ratio / spec.wheel_radius_m * spec.driveline_efficiency
    # steady force on a slope s: m g (crr cos + sin) + drag + B v; find the slope where it meets the envelope
    drag = 0.5 * spec.air_density_kg_m3 * spec.cda_m2 * v * v + spec.road_load_b_n_per_mps * v

    def force(s):
        c = 1.0 / np.sqrt(1.0 + s * s)
        return m * G * (spec.crr * c + s * c) + drag

    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if force(mid) < f_env else (lo, mid)
    s_env = lo
    # battery: the 45 % climb of the issue asks far more than the discharge power limit
    p_45 = force(0.45) * v
    assert p_45 > spec.battery_max_discharge_power_kw * 1000.0
    rows = pd.DataFrame(
        {
            "length_m": 500.0,
            "speed_kmh": 50.0,
            "grade_pct": [100 * s_env - 0.5, 100 * s_env + 0.5, 45.0, 0.0],
            "temp_c": 20.0,
        }
    )
    r = P.predict_segments(rows, ZOE, hvac=False)
    assert list(r["flag_motor"]) == [False, True, True, False]
    assert bool(r["flag_battery"].iloc[2]) and not r["flag_battery"].iloc[3]
    assert list(r["feasible"]) == [not r["flag_battery"].iloc[0], False, False, True]
    # limited energy: the battery's most over the cruise time, no more than asked
    lim = r["energy_limited_wh"].to_numpy()
    e = r["energy_wh"].to_numpy()
    assert lim[3] == e[3] and lim[2] < e[2]
    t = 500.0 / v
    p_aux = float(compile_vehicle(spec).aux_power_w(20.0, False, 0.0))
    p_dis = spec.battery_max_discharge_power_kw * 1000.0
    # no more than the battery's discharge limit, no less than the envelope's shaft power (losses >= 0)
    assert lim[2] <= p_dis * t / 3600.0 * 1.000001
    assert lim[2] >= (min(t_env * w, p_dis - p_aux) + p_aux) * t / 3600.0 * 0.999999


def test_adhesion_flag_by_hand():
    """A start up 20 % whose acceleration asks 10 % more (or less) than mu m g at the wheels."""
    spec = load_vehicle(ZOE)
    m, mu = spec.mass_kg, spec.adhesion_coefficient
    v = 20.0 / 3.6
    s = 0.20
    c = 1.0 / np.sqrt(1.0 + s * s)
    rest = (
        m * G * (spec.crr * c + s * c)
        + 0.5 * spec.air_density_kg_m3 * spec.cda_m2 * v * v
        + spec.road_load_b_n_per_mps * v
    )
    seg = pd.DataFrame({"length_m": [300.0], "speed_kmh": [20.0], "grade_pct": [100 * s], "stops": [1.0]})
    flagged = []
    for share in (0.9, 1.1):
        a = (share * mu * m * G - rest) / (m * spec.rotating_mass_factor)
        assert 0.0 < a < 10.0
        flagged.append(bool(P.predict_segments(seg, ZOE, accel_mps2=a)["flag_adhesion"].iloc[0]))
    assert flagged == [False, True]


def _route_trace(rows):
    """The route as one trace: each segment at its constant speed (the speed is the same throughout)."""
    t, v, g, t0 = [], [], [], 0.0
    for length, speed, grade in rows:
        tr = P.segment_trace(length, speed, grade_pct=grade, dt=0.5)
        t.append(t0 + tr.time_s[1:] if t else tr.time_s)
        v.append(tr.speed_mps[1:] if len(t) > 1 else tr.speed_mps)
        g.append(tr.grade()[1:] if len(t) > 1 else tr.grade())
        t0 = t[-1][-1]
    return Trace("route", np.concatenate(t), np.concatenate(v), np.concatenate(g))


def test_soc_chained_along_a_route_equals_predict_trip():
    soc0 = 0.9
    rng = np.random.default_rng(3)
    rows = [(float(rng.uniform(500, 3000)), 80.0, float(rng.uniform(-6, 6))) for _ in range(25)]
    seg = pd.DataFrame(rows, columns=["length_m", "speed_kmh", "grade_pct"])
    seg["route_id"] = "r1"
    seg["seq"] = np.arange(len(seg))
    seg = seg.iloc[::-1].reset_index(drop=True)  # given in reverse order: seq sorts them back
    r = P.predict_segments(seg, ZOE, soc0=soc0, temp_c=20.0, battery_temp_c=20.0)
    chain = r.iloc[::-1]  # route order
    trip = P.predict_trip(ZOE, _route_trace(rows), soc0=soc0, temp_c=20.0).summary
    assert soc0 - chain["soc_end"].iloc[-1] == pytest.approx(soc0 - trip["soc_end"], rel=0.005)
    assert chain["soc_start"].iloc[0] == pytest.approx(soc0)
    # each segment starts where the one before it ended
    np.testing.assert_allclose(chain["soc_start"].to_numpy()[1:], chain["soc_end"].to_numpy()[:-1])
    assert not r["below_empty"].any()


def test_charge_taper_near_a_full_battery_lowers_regeneration():
    """Down a long hill from a full battery the charge acceptance tapers to zero: the chained segments
    regenerate less than the same segments at the middle of the window, and the SOC never passes full."""
    seg = pd.DataFrame({"length_m": [2000.0] * 6, "speed_kmh": 60.0, "grade_pct": -6.0})
    free = P.predict_segments(seg, ZOE)["energy_wh"].to_numpy()
    full = P.predict_segments(seg.assign(route_id=1), ZOE, soc0=1.0)
    assert np.all(full["energy_wh"].to_numpy() > free + 1.0)
    assert full["soc_end"].max() <= 1.0 + 1e-9


def test_route_below_empty_is_flagged():
    # 20 km at 120 km/h up 3 %: about 17 kW of drag, 14 kW of climb and 4 kW of rolling for 600 s, some
    # 6 kWh at the wheels and 7 at the battery, a third of the Zoe's usable 21 kWh. From 50 % the first
    # segment arrives with charge left, the second cannot.
    seg = pd.DataFrame({"length_m": [20000.0] * 4, "speed_kmh": 120.0, "grade_pct": 3.0, "route_id": 7})
    r = P.predict_segments(seg, ZOE, soc0=0.5)
    assert r["below_empty"].iloc[-1] and not r["below_empty"].iloc[0]
    assert np.all(np.diff(r["soc_end"].to_numpy()) < 0)


def test_units_aliases_and_metadata():
    metric = pd.DataFrame(
        {"length_m": [1609.344, 3218.688], "speed_kmh": [48.28032, 96.56064], "grade_pct": [2.0, -1.0]}
    )
    routee = pd.DataFrame({"miles": [1.0, 2.0], "gpsspeed": [30.0, 60.0], "grade": [0.02, -0.01]})
    a = P.predict_segments(metric, ZOE)
    b = P.predict_segments(routee, ZOE)
    np.testing.assert_allclose(b["energy_wh"], a["energy_wh"], rtol=1e-12)
    assert b.attrs["units"]["input"]["length_m"].startswith("miles")
    assert b.attrs["units"]["input"]["grade_pct"].startswith("decimal")
    assert b.attrs["units"]["output"]["energy_wh"] == "Wh"
    declared = P.predict_segments(
        metric.rename(columns={"length_m": "length_m"}).assign(grade_pct=[0.02, -0.01]), ZOE, units={"grade": "decimal"}
    )
    np.testing.assert_allclose(declared["energy_wh"], a["energy_wh"], rtol=1e-12)
    with pytest.raises(SimulationError, match="unknown speed unit"):
        P.predict_segments(metric, ZOE, units={"speed": "furlongs"})
    with pytest.raises(SimulationError, match="both give the length"):
        P.predict_segments(metric.assign(miles=1.0), ZOE)


def test_several_vehicles_in_one_call():
    seg = pd.DataFrame(
        {"length_m": [1000.0, 2000.0, 1500.0], "speed_kmh": [50.0, 90.0, 70.0], "grade_pct": [0.0, 2.0, -1.0]}
    )
    other = "bmw-i3-60ah"
    mixed = P.predict_segments(seg.assign(vehicle=[ZOE, other, ZOE]), None)
    a = P.predict_segments(seg, ZOE)
    b = P.predict_segments(seg, other)
    np.testing.assert_allclose(mixed["energy_wh"], [a["energy_wh"][0], b["energy_wh"][1], a["energy_wh"][2]], rtol=1e-9)
    with pytest.raises(SimulationError, match="row 2, column 'vehicle'"):
        P.predict_segments(seg.assign(vehicle=[ZOE, "no-such-car", ZOE]), None)


def test_lookup_table_within_one_percent_of_the_kernel(tmp_path):
    import pyarrow.parquet as pq

    path = tmp_path / "zoe.parquet"
    table = P.write_segment_energy_table(ZOE, path)
    meta = pq.read_schema(path).metadata[b"evenergy.segment_table"]
    assert b"consumption_wh_per_km" in meta and b"trilinear" in meta
    rng = np.random.default_rng(11)
    n = 3000
    seg = pd.DataFrame(
        {
            "length_m": rng.uniform(100.0, 5000.0, n),
            "speed_kmh": rng.uniform(10.0, 130.0, n),
            "grade_pct": rng.uniform(-8.0, 8.0, n),
            "temp_c": rng.uniform(-20.0, 40.0, n),
        }
    )
    ref = P.predict_segments(seg, ZOE)["consumption_wh_per_km"].to_numpy()
    got = P.interpolate_segment_energy(pd.read_parquet(path), seg["speed_kmh"], seg["grade_pct"], seg["temp_c"])
    assert len(table) == len(P.TABLE_SPEEDS_KMH) * len(P.TABLE_GRADES_PCT) * len(P.TABLE_TEMPS_C)
    # 1 % of the kernel's value; where a downhill segment's consumption passes through zero, 1 % of
    # the flat road's consumption at that speed and temperature
    flat = P.interpolate_segment_energy(table, seg["speed_kmh"], 0.0, seg["temp_c"])
    err = np.abs(got - ref) / np.maximum(np.abs(ref), flat)
    assert err.max() < 0.01, err.max()
