"""Remaining range: the Zoe on WLTC 3b, cold weather, reserve, steady speeds, and the CLI table."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from evenergy import predict as P
from evenergy.cycles import get_cycle
from evenergy.engine.simulation import compile_vehicle
from evenergy.errors import SimulationError
from evenergy.units import G
from evenergy.vehicle.spec import load_vehicle

ZOE = "renault-zoe-q210"


@pytest.fixture(scope="module")
def warm():
    return P.predict_range(ZOE, soc0=1.0, cycle="wltc3b", temp_c=20.0)


def test_zoe_wltc3b_range_at_20c(warm):
    # about 22 kWh usable at 115 to 150 Wh/km
    assert 140.0 < warm.range_km < 190.0
    spec = load_vehicle(ZOE)
    # the energy drawn until empty is the usable energy, within the spread of the cell voltage
    assert warm.energy_kwh == pytest.approx(spec.battery_capacity_kwh, rel=0.06)
    assert warm.range_km == pytest.approx(warm.energy_kwh / warm.consumption_wh_per_km * 1000, rel=0.03)
    lo, hi = warm.interval_km
    assert lo < warm.range_km < hi


def test_cold_range_is_shorter_by_the_heating_power(warm):
    spec = load_vehicle(ZOE)
    cold = P.predict_range(ZOE, soc0=1.0, cycle="wltc3b", temp_c=-10.0)
    assert cold.range_km < 0.8 * warm.range_km
    # heating at -10 C: min(k (T_low - T), P_max) over the cycle's duration, per km
    cyc = get_cycle("wltc3b")
    p_heat = min(spec.hvac_heating_w_per_k * (spec.hvac_comfort_low_c + 10.0), spec.hvac_max_heating_w)
    extra = p_heat * cyc.duration_s / 3600.0 / (cyc.distance_m / 1000.0)
    # and the denser air: 0.5 (rho(-10 C) - rho(20 C)) CdA v^3 at the wheels, ideal gas at constant pressure,
    # through the drivetrain in traction (efficiency 0.8-1) and off the braking in deceleration
    t, v = np.asarray(cyc.time_s), np.asarray(cyc.speed_mps)
    v_mid = 0.5 * (v[1:] + v[:-1])
    d_rho = spec.air_density_kg_m3 * (293.15 / 263.15 - 1.0)
    aero = 0.5 * d_rho * spec.cda_m2 * np.sum(v_mid**3 * np.diff(t)) / 3600.0 / (cyc.distance_m / 1000.0)
    # (at the battery terminals; the SOC leaves the regeneration taper near full charge a little sooner)
    d = cold.consumption_wh_per_km - warm.consumption_wh_per_km
    assert 0.97 * (extra + 0.8 * aero) < d < 1.03 * (extra + aero / 0.8)


def test_reserve_shortens_the_range_in_proportion(warm):
    r = P.predict_range(ZOE, soc0=1.0, cycle="wltc3b", reserve=0.1)
    assert r.range_km == pytest.approx(0.9 * warm.range_km, rel=0.03)
    # from half charge: the lower half of the window holds less energy, its cells being at a lower OCV
    spec = load_vehicle(ZOE)
    cv = compile_vehicle(spec)
    soc = np.linspace(float(cv.cell_soc(0.0)), float(cv.cell_soc(1.0)), 2001)
    ocv = spec.battery_cell_ocv.at(soc, 20.0)
    lower = soc <= float(cv.cell_soc(0.5))
    frac = np.trapezoid(ocv[lower], soc[lower]) / np.trapezoid(ocv, soc)
    assert 0.45 < frac < 0.5
    half = P.predict_range(ZOE, soc0=0.5, cycle="wltc3b")
    assert half.range_km == pytest.approx(frac * warm.range_km, rel=0.03)
    with pytest.raises(SimulationError, match="reserve"):
        P.predict_range(ZOE, soc0=0.1, reserve=0.2)


def test_steady_speed_range_by_hand():
    spec = load_vehicle(ZOE)
    cv = compile_vehicle(spec)
    v = 90 / 3.6
    f = 0.5 * spec.air_density_kg_m3 * spec.cda_m2 * v * v + spec.mass_kg * G * spec.crr
    w = v / spec.wheel_radius_m * spec.gear_ratio
    p_shaft = f * v / spec.driveline_efficiency
    p_elec = p_shaft + float(cv.loss_map.loss(p_shaft / w, w)) + float(cv.aux_power_w(20.0))
    wh_per_km = p_elec / v / 3.6
    r = P.predict_range(ZOE, soc0=1.0, speed_kmh=90.0)
    assert r.consumption_wh_per_km == pytest.approx(wh_per_km, rel=0.005)
    assert r.range_km == pytest.approx(spec.battery_capacity_kwh * 1000 / wh_per_km, rel=0.06)


def test_range_table_and_plot(tmp_path):
    png = tmp_path / "range.png"
    res = CliRunner().invoke(
        __import__("evenergy.cli", fromlist=["app"]).app,
        ["range", "--vehicle", ZOE, "--soc", "100", "--cycle", "wltc3b", "--table", "--json", "--plot", str(png)],
    )
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    speeds = [r["speed_kmh"] for r in d["by_speed"]]
    temps = [r["temp_c"] for r in d["by_temperature"]]
    assert speeds[0] == 30 and speeds[-1] == 130 and temps[0] == -10 and temps[-1] == 35
    r_speed = [r["range_km"] for r in d["by_speed"]]
    assert all(a > b for a, b in zip(r_speed, r_speed[1:]))  # drag grows with speed
    by_t = {r["temp_c"]: r["range_km"] for r in d["by_temperature"]}
    assert by_t[-10.0] < 0.8 * by_t[20.0]
    assert by_t[20.0] == pytest.approx(d["range_km"], rel=1e-9)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
