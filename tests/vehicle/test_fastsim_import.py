"""``evenergy vehicle import fastsim``: a FASTSim 3 BEV file as a vehicle file.

The hand-written file tests/data/fastsim/tiny_bev.yaml is checked against values computed by hand (mass,
rotating-mass factor, usable energy, the motor map) and a steady cruise against the road-load physics.
Where FASTSim is installed (the ``bench`` extra), every BEV that FASTSim ships is imported and its UDDS
and HWFET energies compared with FASTSim's own simulation (within 3 %).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from evenergy.errors import VehicleFileError
from evenergy.vehicle.fastsim_import import import_fastsim, read_fastsim
from evenergy.vehicle.spec import load_vehicle_file

TINY = Path(__file__).resolve().parents[1] / "data" / "fastsim" / "tiny_bev.yaml"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("fastsim") / "tiny.toml"
    import_fastsim(TINY, out)
    return out


def test_mapped_values_by_hand(tiny):
    s = load_vehicle_file(tiny)
    assert s.curb_mass_kg == pytest.approx(1500.0)  # 1600 total less 100 cargo
    assert s.payload_kg == pytest.approx(100.0)
    assert s.drag_coefficient == pytest.approx(0.3) and s.frontal_area_m2 == pytest.approx(2.0)
    assert s.rolling_resistance_coefficient == pytest.approx(0.01)
    # 1 + 4 wheels x 0.8 kg m^2 / 0.32^2 m^2 / 1600 kg = 1 + 31.25 / 1600
    assert s.rotating_mass_factor == pytest.approx(1.01953125)
    assert s.battery_capacity_kwh == pytest.approx(45.0)  # 180 MJ x (0.95 - 0.05) / 3.6 MJ/kWh
    assert s.battery_soc_max == pytest.approx(0.95)
    assert s.battery_max_discharge_power_kw == pytest.approx(150.0)
    assert s.motor_max_power_kw == pytest.approx(100.0) and s.motor_max_regen_power_kw == pytest.approx(100.0)
    assert s.driveline_efficiency == pytest.approx(0.95)
    assert s.aux_base_load_w == pytest.approx(500.0) and s.aux_dcdc_efficiency == 1.0
    assert s.adhesion_coefficient == pytest.approx(0.9)
    assert s.hvac_heating_w_per_k == 0.0 and s.hvac_cooling_w_per_k == 0.0
    assert s.regen_fade_start_kmh == 0.0
    # the torque limit: 100 kW at 30 km/h through 9:1 on 0.32 m, w = 8.333 / 0.32 x 9 = 234.375 rad/s
    assert s.motor_max_torque_nm == pytest.approx(100_000 / 234.375)


def test_every_key_commented(tiny):
    text = tiny.read_text()
    keys = [line for line in text.splitlines() if re.match(r"^[a-z_]+ = ", line)]
    assert len(keys) > 40
    for line in keys:
        if line.startswith(("name =", "description =", "soc =", "temperature_c =", "values =")):
            continue
        assert re.search(r"#\s*\[(FS|FS3\.1|AS)\]", line), line
    assert "[AS]" in text and "[FS]" in text
    raw = tomllib.loads(text)
    assert raw["name"] == "tiny-test-bev"


def test_motor_map_follows_the_curve(tiny):
    s = load_vehicle_file(tiny)
    rows = np.loadtxt(s.motor_efficiency_map_file, delimiter=",", comments="#", skiprows=9)
    assert rows.shape[1] == 3
    assert np.allclose(rows[:, 2], 0.90)  # a flat curve in the file: 0.90 motoring and generating


def test_steady_cruise_against_road_load(tiny):
    """20 m/s on the flat for 600 s: F = m g C_rr + rho/2 C_d A v^2 = 1600 x 9.80665 x 0.01 + 0.6 x 0.3 x
    2 x 400 = 300.91 N; at the battery 300.91 x 20 / (0.95 x 0.90) + 500 W = 7538.8 W, i.e. 104.71 Wh/km."""
    from evenergy.cycles.cycle import Cycle
    from evenergy.engine.simulation import simulate

    t = np.arange(0.0, 601.0)
    c = Cycle(name="cruise", time_s=t, speed_mps=np.full_like(t, 20.0))
    r = simulate(str(tiny), c).summary
    assert r["distance_km"] == pytest.approx(12.0, rel=1e-6)
    assert r["consumption_wh_per_km"] == pytest.approx(104.71, rel=0.005)


def test_not_a_bev(tmp_path):
    f = tmp_path / "conv.yaml"
    f.write_text(TINY.read_text().replace("  BEV:\n", "  Conv:\n"))
    with pytest.raises(VehicleFileError, match=r"conv\.yaml, key 'pt_type': expected a battery-electric"):
        read_fastsim(f)


def test_missing_and_bad_keys(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text(TINY.read_text().replace("  drag_coef: 0.3\n", ""))
    with pytest.raises(VehicleFileError, match=r"bad\.yaml, key 'chassis\.drag_coef'"):
        read_fastsim(f)
    f.write_text(TINY.read_text().replace("drag_coef: 0.3", "drag_coef: fast"))
    with pytest.raises(VehicleFileError, match=r"key 'chassis\.drag_coef': expected a number, found 'fast'"):
        read_fastsim(f)
    f.write_text("pt_type: [unclosed")
    with pytest.raises(VehicleFileError, match=r"bad\.yaml: expected valid YAML"):
        read_fastsim(f)


def test_cli_writes_and_errors(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2] / "src"))
    cmd = [sys.executable, "-m", "evenergy", "vehicle", "import", "fastsim"]
    out = tmp_path / "car.toml"
    r = subprocess.run([*cmd, str(TINY), "-o", str(out)], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert out.exists() and (tmp_path / "car-motor.csv").exists()
    assert load_vehicle_file(out).name == "tiny-test-bev"
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\npt_type:\n  HEV: {}\n")
    r = subprocess.run([*cmd, str(bad), "-o", str(tmp_path / "x.toml")], capture_output=True, text=True, env=env)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "bad.yaml" in lines[0], r.stderr


# --------------------------------------------------------------------------------------------------
# FASTSim's own vehicles, against FASTSim's own simulation


def _fastsim():
    os.environ.pop("RUST_BACKTRACE", None)  # it slows FASTSim about 15-fold
    return pytest.importorskip("fastsim", reason="fastsim is not installed (the bench extra: pip install -e .[bench])")


def _fastsim_bevs() -> list[str]:
    try:
        import fastsim
    except ImportError:
        return []
    names = []
    for r in fastsim.Vehicle.list_resources():
        if "BEV" in fastsim.Vehicle.from_resource(str(r)).to_dict()["pt_type"]:
            names.append(str(r))
    return names


@pytest.mark.slow
@pytest.mark.parametrize("resource", _fastsim_bevs() or ["(fastsim not installed)"])
def test_fastsim_bevs_reproduce_fastsim(resource, tmp_path):
    fsim = _fastsim()
    from evenergy.cycles import get_cycle
    from evenergy.engine.simulation import simulate

    veh = fsim.Vehicle.from_resource(resource)
    src = tmp_path / Path(resource).name.replace(" ", "_")
    src.write_text(veh.to_yaml())
    toml = import_fastsim(src, tmp_path / "car.toml")
    for cyc in ("udds", "hwfet"):
        sd = fsim.SimDrive(fsim.Vehicle.from_resource(resource), fsim.Cycle.from_resource(f"{cyc}.csv"))
        sd.run() if hasattr(sd, "run") else sd.walk()
        d = sd.to_dict()
        km = d["veh"]["state"]["dist_meters"] / 1000.0
        theirs = d["veh"]["pt_type"]["BEV"]["res"]["state"]["energy_out_electrical_joules"] / 3600.0 / km
        ours = simulate(str(toml), get_cycle(cyc)).summary["consumption_wh_per_km"]
        assert ours == pytest.approx(theirs, rel=0.03), f"{resource} {cyc}: {ours:.1f} vs FASTSim {theirs:.1f} Wh/km"
