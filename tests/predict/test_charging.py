"""Charging sessions: time against the integral written out by hand, plug energy, cost, limits, errors.

The charging model (evenergy.physics.charging): P_plug(s) = min(charger, derating x curve(s)),
P_batt = eta x P_plug, t = C x integral ds / P_batt with C the usable capacity.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evenergy.errors import EvEnergyError, VehicleFileError
from evenergy.physics import charging as PC
from evenergy.predict.charging import ChargingError, charge_session, cost_of, parse_charger, plug_energy
from evenergy.vehicle.spec import load_vehicle, load_vehicle_file, preset_names

ROOT = Path(__file__).resolve().parents[2]
PRESETS = ROOT / "src" / "evenergy" / "vehicle" / "presets"
CLI = Path(sys.executable).with_name("evenergy")

# a stated DC curve: 100 kW flat to 50 %, linear to 40 kW at 80 %, linear to 10 kW at 100 %
CURVE_SOC = [0.0, 0.5, 0.8, 1.0]
CURVE_KW = [100.0, 100.0, 40.0, 10.0]
ETA = 0.95


@pytest.fixture(scope="module")
def car():
    base = load_vehicle("peugeot-e208")
    return base.replace(
        charging_dc_soc=CURVE_SOC,
        charging_dc_power_kw=CURVE_KW,
        charging_dc_efficiency=ETA,
        charging_derate_temperature_c=None,
        charging_derate_factor=None,
    )


def test_charge_time_10_to_80_is_the_closed_form_integral(car):
    c = car.battery_capacity_kwh  # 46.3 kWh
    # 10-50 %: flat 100 kW at the plug, 95 kW into the battery
    t1 = c * 0.4 / (ETA * 100.0)
    # 50-80 %: p(s) = 100 - 200 (s - 0.5), integral ds / p = 0.3 ln(40/100) / (40 - 100)
    t2 = c / ETA * 0.3 * math.log(40.0 / 100.0) / (40.0 - 100.0)
    s = charge_session(car, 0.10, 0.80, charger="dc150")
    assert s.time_s == pytest.approx((t1 + t2) * 3600.0, rel=1e-12)
    # the same by a fine trapezoid
    g = np.linspace(0.10, 0.80, 700_001)
    p = ETA * np.interp(g, CURVE_SOC, CURVE_KW)
    assert s.time_s == pytest.approx(np.trapezoid(c / p, g) * 3600.0, rel=1e-9)
    assert s.energy_battery_kwh == pytest.approx(c * 0.7)
    assert s.mean_power_kw == pytest.approx(s.energy_plug_kwh / (s.time_s / 3600.0))


def test_charger_below_the_curve_caps_the_power(car):
    c = car.battery_capacity_kwh
    # a 50 kW charger: the curve falls below 50 kW at s = 0.5 + 0.3 (100 - 50) / 60 = 0.75
    s_x = 0.5 + 0.3 * 50.0 / 60.0
    t = c / ETA * ((s_x - 0.10) / 50.0 + (0.80 - s_x) * math.log(40.0 / 50.0) / (40.0 - 50.0))
    s = charge_session(car, 0.10, 0.80, power_kw=50.0, mode="dc")
    assert s.time_s == pytest.approx(t * 3600.0, rel=1e-12)
    assert s.curve["plug_power_kw"].max() == pytest.approx(50.0)
    g = np.linspace(0.10, 0.80, 700_001)
    p = ETA * np.minimum(50.0, np.interp(g, CURVE_SOC, CURVE_KW))
    assert s.time_s == pytest.approx(np.trapezoid(c / p, g) * 3600.0, rel=1e-9)


def test_per_soc_curve_rows(car):
    s = charge_session(car, 0.10, 0.80, charger="dc150")
    cur = s.curve
    assert list(cur["soc_pct"].round(6)) == [float(k) for k in range(10, 81)]
    assert np.all(np.diff(cur["time_s"]) > 0)
    assert cur["time_s"].iloc[-1] == pytest.approx(s.time_s)
    # each row's time is the exact integral from the start
    for _, r in cur.iloc[::10].iterrows():
        part = charge_session(car, 0.10, r["soc_pct"] / 100.0, charger="dc150").time_s
        assert r["time_s"] == pytest.approx(part, rel=1e-9, abs=1e-9)
    assert cur["battery_power_kw"].to_numpy() == pytest.approx(ETA * cur["plug_power_kw"].to_numpy())


def test_plug_energy_is_battery_energy_over_efficiency(car):
    s = charge_session(car, 0.2, 0.9, charger="dc50")
    assert s.energy_plug_kwh == pytest.approx(s.energy_battery_kwh / ETA)
    e208 = load_vehicle("peugeot-e208")
    assert plug_energy(e208, 10.0, "ac") == pytest.approx(10.0 / e208.charging_ac_efficiency)
    assert plug_energy(e208, 10.0, "dc") == pytest.approx(10.0 / e208.charging_dc_efficiency)
    assert plug_energy("nissan-leaf-40kwh", 0.0, "ac") == 0.0


def test_cost_of():
    assert cost_of(20.0, 0.5) == pytest.approx(10.0)
    assert cost_of(0.0, 0.79) == 0.0
    for e, p in ((-1.0, 0.5), (10.0, -0.1), (float("nan"), 0.5), ("x", 0.5)):
        with pytest.raises(ChargingError):
            cost_of(e, p)
    s = charge_session("peugeot-e208", 0.1, 0.8, charger="dc150", price_per_kwh=0.59)
    assert s.cost == pytest.approx(0.59 * s.energy_plug_kwh)


def test_ac_is_bounded_by_the_on_board_charger():
    e208 = load_vehicle("peugeot-e208")  # 7.4 kW on-board charger
    s = charge_session(e208, 0.1, 0.5, charger="ac22")
    t = e208.battery_capacity_kwh * 0.4 / (e208.charging_ac_efficiency * 7.4)
    assert s.time_s == pytest.approx(t * 3600.0, rel=1e-12)
    assert s.mode == "ac" and s.charger_kw == 7.4
    # a 3.7 kW socket is below the on-board charger
    s2 = charge_session(e208, 0.1, 0.5, charger="ac3.7")
    assert s2.time_s == pytest.approx(2.0 * s.time_s, rel=1e-9)


def test_ac_curve_of_a_car_without_dc():
    zoe = load_vehicle("renault-zoe-q210")
    s = charge_session(zoe, 0.0, 0.5, charger="ac43")
    # the AC curve goes from 43 kW at 0 % to 41 kW at 50 %: log form on one piece
    t = zoe.battery_capacity_kwh / zoe.charging_ac_efficiency * 0.5 * math.log(41.0 / 43.0) / (41.0 - 43.0)
    assert s.time_s == pytest.approx(t * 3600.0, rel=1e-12)
    with pytest.raises(ChargingError, match="no DC charging"):
        charge_session(zoe, 0.1, 0.8, charger="dc50")


def test_temperature_derating():
    leaf = load_vehicle("nissan-leaf-40kwh")
    # [OB] 27.5 kW of 45 kW at a 40 C battery: factor 0.61 on the flat part of the curve (to 50 %)
    s = charge_session(leaf, 0.1, 0.5, charger="dc50", temp_c=40.0)
    p = 0.61 * 45.0
    t = leaf.battery_capacity_kwh * 0.4 / (leaf.charging_dc_efficiency * p)
    assert s.time_s == pytest.approx(t * 3600.0, rel=1e-12)
    # between table points the factor is interpolated, beyond the ends held
    assert float(PC.derating_factor(37.5, [35, 40], [0.73, 0.61])) == pytest.approx(0.67)
    assert float(PC.derating_factor(60.0, [35, 40], [0.73, 0.61])) == pytest.approx(0.61)
    assert float(PC.derating_factor(10.0)) == 1.0
    warm = charge_session(leaf, 0.1, 0.8, charger="dc50", temp_c=25.0)
    assert s.time_s > warm.time_s * (0.4 / 0.7)


def test_zero_power_piece_is_infinite_and_reported():
    assert math.isinf(PC.charge_time_h(0.9, 1.0, 40.0, math.inf, 0.9, [0.0, 1.0], [50.0, 0.0]))
    # a curve that starts at 0 kW still gives a finite time from above the start
    t = PC.charge_time_h(0.1, 0.5, 40.0, math.inf, 0.9, [0.0, 0.5, 1.0], [0.0, 50.0, 50.0])
    g = np.linspace(0.1, 0.5, 400_001)
    assert t == pytest.approx(np.trapezoid(40.0 / (0.9 * np.interp(g, [0, 0.5], [0, 50])), g), rel=1e-8)
    car = load_vehicle("peugeot-e208").replace(charging_dc_soc=[0.0, 1.0], charging_dc_power_kw=[50.0, 0.0])
    with pytest.raises(ChargingError, match="falls to 0 kW"):
        charge_session(car, 0.5, 1.0, charger="dc50")


def test_every_preset_has_a_charging_table():
    for name in preset_names():
        v = load_vehicle(name)
        assert v.charging_ac_max_power_kw is not None, name
        s = charge_session(v, 0.1, 0.8)
        assert 5 * 60 < s.time_s < 2 * 3600, (name, s.time_s)
        assert s.energy_plug_kwh > s.energy_battery_kwh


def test_published_10_80_times_of_the_curves():
    # e-208 on the Fastned curve [FN]: Fastned quote 53 kW mean at 20-80 %; the test of [APS] timed 27 min.
    e208 = charge_session("peugeot-e208", 0.2, 0.8, charger="dc150")
    assert e208.mean_power_kw == pytest.approx(53.0, rel=0.1)
    # Zoe ZE50 [APZ]: 10-80 % in 53 min at a 50 kW charger
    ze50 = charge_session("renault-zoe-ze50-fastsim", 0.1, 0.8, charger="dc50")
    assert ze50.time_s / 60 == pytest.approx(53.0, rel=0.15)


@pytest.mark.parametrize(
    "bad",
    [
        dict(soc_from=0.8, soc_to=0.1),
        dict(soc_from=10, soc_to=80),
        dict(soc_from=0.1, soc_to=0.8, charger="hpc"),
        dict(soc_from=0.1, soc_to=0.8, charger="dc150", power_kw=50.0),
        dict(soc_from=0.1, soc_to=0.8, power_kw=-5.0),
        dict(soc_from=0.1, soc_to=0.8, temp_c=200.0),
        dict(soc_from=0.1, soc_to=0.8, charger="ac11", mode="dc"),
    ],
)
def test_bad_requests_raise_one_line_project_errors(bad):
    with pytest.raises(EvEnergyError) as exc:
        charge_session("peugeot-e208", **bad)
    assert "\n" not in str(exc.value)


def test_parse_charger():
    assert parse_charger("dc150") == ("dc", 150.0)
    assert parse_charger("AC7.4") == ("ac", 7.4)
    assert parse_charger("ac 11 kW") == ("ac", 11.0)
    with pytest.raises(ChargingError):
        parse_charger("dc0")


# ---- the [charging] table of a vehicle file ------------------------------------------------------


def _edit(tmp_path, old_key: str, new_line: str) -> Path:
    text = (PRESETS / "peugeot-e208.toml").read_text(encoding="utf-8")
    text, n = re.subn(rf"^{old_key} = .*$", new_line, text, flags=re.M)
    assert n == 1
    f = tmp_path / "car.toml"
    f.write_text(text, encoding="utf-8")
    return f


@pytest.mark.parametrize(
    "key, line, expect",
    [
        ("charging_dc_power_kw", "charging_dc_power_kw = [99, 50]", "as many values as 'charging_dc_soc'"),
        (
            "charging_dc_soc",
            "charging_dc_soc = [0.0, 0.5, 0.4, 0.6, 0.7, 0.71, 0.72, 0.73, 0.74, 0.8, 0.85, 0.9, 0.95, 1.0]",
            "increasing strictly",
        ),
        (
            "charging_dc_soc",
            "charging_dc_soc = [0.0, 0.12, 0.20, 0.21, 0.48, 0.52, 0.65, 0.68, 0.71, 0.74, 0.84, 0.85, 0.93, 1.5]",
            "within 0..1",
        ),
        (
            "charging_dc_power_kw",
            "charging_dc_power_kw = [99, 99, 95, 76, 76, 50, 50, 43, 43, 27, 27, 11, 10, -3]",
            "powers of 0 to 10,000 kW",
        ),
        ("charging_ac_efficiency", "charging_ac_efficiency = 1.2", "<= 1"),
        ("charging_dc_efficiency", "charging_dc_efficiency = 0", ">= 0.3"),
        ("charging_ac_max_power_kw", "charging_ac_max_power_kw = -7", ">= 0.5"),
        ("charging_derate_factor", "charging_derate_factor = [0.35, 0.55, 0.8, 1.0, 1.0, 1.7]", "factors in 0..1"),
        ("charging_derate_factor", "# no factors", "beside 'charging_derate_temperature_c'"),
    ],
)
def test_bad_charging_table_names_the_key(tmp_path, key, line, expect):
    f = _edit(tmp_path, key, line)
    with pytest.raises(VehicleFileError) as exc:
        load_vehicle_file(f)
    msg = str(exc.value)
    assert "\n" not in msg and str(f) in msg and f"key '{key}" in msg and expect in msg, msg


def test_charging_table_round_trips_through_toml(tmp_path):
    v = load_vehicle("peugeot-e208")
    text = v.to_toml()
    assert "[charging]" in text
    f = tmp_path / "copy.toml"
    f.write_text(text, encoding="utf-8")
    w = load_vehicle_file(f)
    assert w.charging_dc_power_kw == v.charging_dc_power_kw
    assert w.charging_ac_max_power_kw == v.charging_ac_max_power_kw


# ---- command line -------------------------------------------------------------------------------


def _cli(*args: str) -> subprocess.CompletedProcess:
    exe = [str(CLI)] if CLI.exists() else [sys.executable, "-m", "evenergy.cli"]
    return subprocess.run([*exe, *args], capture_output=True, text=True, timeout=120)


def test_cli_charge_json_in_percent():
    r = _cli(
        "charge",
        "--vehicle",
        "peugeot-e208",
        "--from",
        "10",
        "--to",
        "80",
        "--charger",
        "dc150",
        "--price-per-kwh",
        "0.5",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    s = charge_session("peugeot-e208", 0.1, 0.8, charger="dc150")
    assert d["time_s"] == pytest.approx(s.time_s)
    assert d["soc_from_pct"] == 10 and d["soc_to_pct"] == 80
    assert d["cost"] == pytest.approx(0.5 * s.energy_plug_kwh)
    assert len(d["curve"]) == 71


@pytest.mark.parametrize(
    "args",
    [
        ("--from", "10", "--to", "180"),
        ("--charger", "xyz"),
        ("--from", "80", "--to", "10"),
    ],
)
def test_cli_charge_errors_are_one_line(args):
    r = _cli("charge", "--vehicle", "peugeot-e208", *args)
    assert r.returncode != 0 and r.stdout == ""
    assert r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1


def test_cli_charge_help_says_percent():
    r = _cli("charge", "--help")
    assert r.returncode == 0 and "percent" in r.stdout
