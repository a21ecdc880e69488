"""A vehicle file is a car: each value within what a road vehicle can have, the values consistent with
each other, and a motor map that is a map of this motor. Each case below was accepted before and gave
a number (or ran out of memory); now it is one error naming the file and the key."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from evenergy.engine.simulation import simulate
from evenergy.errors import VehicleFileError
from evenergy.vehicle.new import vehicle_from_specs
from evenergy.vehicle.spec import load_vehicle

PRESETS = Path(__file__).resolve().parents[2] / "src" / "evenergy" / "vehicle" / "presets"
ZOE_TEXT = (PRESETS / "renault-zoe-q210.toml").read_text(encoding="utf-8")
OCV_ROW = "  [3.28, 3.48, 3.56, 3.61, 3.66, 3.72, 3.80, 3.88, 3.96, 4.04, 4.13],"
R_ROW = "  [0.0100, 0.0080, 0.0068, 0.0064, 0.0066, 0.0070],"

# case: (old text of the Zoe file, new text, key named in the error)
ABSURD = {
    "massless car": ("curb_mass_kg = 1468 ", "curb_mass_kg = 1e-300 ", "curb_mass_kg"),
    "12 V load of 1e308 W (gave an infinite energy)": (
        "aux_base_load_w = 250 ",
        "aux_base_load_w = 1e308 ",
        "aux_base_load_w",
    ),
    "drag coefficient 1e-300": ("drag_coefficient = 0.35 ", "drag_coefficient = 1e-300 ", "drag_coefficient"),
    "top speed 1e-300 km/h": ("max_speed_kmh = 135 ", "max_speed_kmh = 1e-300 ", "max_speed_kmh"),
    "gear ratio 1e-300": ("gear_ratio = 9.32 ", "gear_ratio = 1e-300 ", "gear_ratio"),
    "cell OCV in megavolts": (
        OCV_ROW,
        "  [3.28e6, 3.48, 3.56, 3.61, 3.66, 3.72, 3.80, 3.88, 3.96, 4.04, 4.13],",
        "battery_cell_ocv.values",
    ),
    "cell resistance of 10 kOhm": (
        R_ROW,
        "  [1.0e4, 0.0080, 0.0068, 0.0064, 0.0066, 0.0070],",
        "battery_cell_resistance.values",
    ),
    # the engine's table on a 1 K grid over this axis asked for 49 GiB
    "table temperatures x 1e6": (
        "temperature_c = [-20.0, 0.0, 25.0, 45.0]\nvalues = [\n  [3.28",
        "temperature_c = [-20.0e6, 0.0, 25.0, 45.0e6]\nvalues = [\n  [3.28",
        "battery_cell_ocv.temperature_c",
    ),
    "nominal voltage above every OCV": (
        "battery_cell_nominal_voltage_v = 3.75",
        "battery_cell_nominal_voltage_v = 4.3",
        "battery_cell_nominal_voltage_v",
    ),
    "battery heavier than the car": ("battery_mass_kg = 275 ", "battery_mass_kg = 2000 ", "battery_mass_kg"),
    "AC charging in gigawatts": (
        "charging_ac_power_kw = [43, 41, 32, 22, 11, 4]",
        "charging_ac_power_kw = [43e6, 41, 32, 22, 11, 4]",
        "charging_ac_power_kw",
    ),
    "derating temperatures x 1e6": (
        "charging_derate_temperature_c = [-10, 0, 10, 20, 40, 50]",
        "charging_derate_temperature_c = [-10e6, 0, 10, 20, 40, 50e6]",
        "charging_derate_temperature_c",
    ),
    "charger efficiency 1e-300": (
        "charging_ac_efficiency = 0.90 ",
        "charging_ac_efficiency = 1e-300 ",
        "charging_ac_efficiency",
    ),
}


def _edited(tmp_path: Path, old: str, new: str, text: str = ZOE_TEXT) -> Path:
    assert text.count(old) == 1, f"the edit {old!r} does not apply"
    f = tmp_path / "car.toml"
    f.write_text(text.replace(old, new), encoding="utf-8")
    return f


@pytest.mark.parametrize("case", list(ABSURD))
def test_an_absurd_value_is_an_error_naming_its_key(tmp_path, case):
    old, new, key = ABSURD[case]
    f = _edited(tmp_path, old, new)
    with pytest.raises(VehicleFileError) as info:
        simulate(load_vehicle(f), "nedc")
    msg = str(info.value)
    assert msg.startswith(f"{f}, key '{key}': expected"), msg
    assert "\n" not in msg


def test_the_discharge_limit_is_one_the_pack_can_give(tmp_path):
    # By hand: the most a cell gives is OCV^2 / 4R (matched load), largest at full charge and 45 C in the
    # Zoe's tables: 4.15 V, 1.49 mOhm -> 4.15^2 / (4 x 0.00149) = 2889.8 W; x 96 x 2 cells = 554.8 kW.
    p_max = 4.15**2 / (4 * 0.00149) * 192 / 1000.0
    assert p_max == pytest.approx(554.8, abs=0.05)
    old = "battery_max_discharge_power_kw = 80 "
    load_vehicle(_edited(tmp_path, old, f"battery_max_discharge_power_kw = {p_max - 1:.1f} "))
    f = _edited(tmp_path, old, f"battery_max_discharge_power_kw = {p_max + 1:.1f} ")
    with pytest.raises(VehicleFileError, match=r"key 'battery_max_discharge_power_kw': expected at most 554\.8 kW"):
        load_vehicle(f)


def test_every_preset_is_within_the_limits():
    for f in PRESETS.glob("*.toml"):
        assert load_vehicle(f).battery_max_discharge_power_kw > 0


def test_vehicle_new_says_the_battery_is_too_small_for_the_motor():
    args = dict(name="x", mass_kg=1500, motor_kw=100, motor_nm=250, voltage_v=350, cd=0.3, area_m2=2.2)
    assert vehicle_from_specs(battery_kwh=5.0, **args).spec.battery_max_discharge_power_kw == 115.0
    with pytest.raises(
        VehicleFileError, match=r"'battery_kwh': a 0\.5 kWh pack .* gives at most 13\.4 kW, less than the 115 kW"
    ):
        vehicle_from_specs(battery_kwh=0.5, **args)


# ---- the motor map file -------------------------------------------------------------------------

ZE50 = PRESETS / "renault-zoe-ze50-fastsim.toml"
ZE50_MAP = PRESETS / "renault-zoe-ze50-fastsim-motor.csv"


def _with_map(tmp_path: Path, df: pd.DataFrame, name: str = "map.csv") -> Path:
    text = re.sub(r'motor_efficiency_map_file = "[^"]*"', f'motor_efficiency_map_file = "{name}"', ZE50.read_text())
    (tmp_path / "car.toml").write_text(text, encoding="utf-8")
    df.to_csv(tmp_path / name, index=False)
    return tmp_path / "car.toml"


def _map() -> pd.DataFrame:
    return pd.read_csv(ZE50_MAP, comment="#")


def _error(car: Path) -> str:
    with pytest.raises(VehicleFileError) as info:
        simulate(load_vehicle(car), "wltc3b")
    return str(info.value)


def test_a_text_cell_in_the_map_names_its_row_and_column(tmp_path):
    df = _map().astype(object)
    df.iloc[5, 0] = "abc"
    assert "map.csv, row 6, column 'speed_rpm': expected a finite number, found 'abc'" in _error(
        _with_map(tmp_path, df)
    )


def test_a_point_given_twice_is_named(tmp_path):
    df = _map()
    df.iloc[5] = df.iloc[6]  # the grid keeps its size, one point is missing and one doubled
    assert "row 7: expected one row per speed and torque" in _error(_with_map(tmp_path, df))


def test_a_map_of_one_torque_is_not_a_grid(tmp_path):
    df = _map()
    df = df[df["torque_nm"] == df["torque_nm"].max()]  # mirrored, it was read as a two-torque grid
    assert "two driving (positive) torques, found 57 speed(s) and 1 driving torque(s)" in _error(
        _with_map(tmp_path, df)
    )


def test_a_map_in_rad_per_s_is_not_taken_for_rpm(tmp_path):
    df = _map()
    df["speed_rpm"] = df["speed_rpm"] * math.pi / 30.0  # 11,300 rpm written as 1,183 rad/s
    msg = _error(_with_map(tmp_path, df))
    assert "reaches the motor's 11300 rpm and 245 N*m" in msg and "found one up to 1183 rpm" in msg


def test_a_map_no_motor_could_have_is_refused(tmp_path):
    df = _map()
    df["efficiency"] = 0.3
    assert "best efficiency of 0.3" in _error(_with_map(tmp_path, df))


def test_a_map_edited_on_disk_is_read_again(tmp_path):
    df = _map()
    car = _with_map(tmp_path, df)
    e1 = simulate(load_vehicle(car), "wltc3b").summary["energy_kwh"]
    lossier = df.assign(efficiency=df["efficiency"] - 0.05)
    lossier.to_csv(tmp_path / "map.csv", index=False)
    e2 = simulate(load_vehicle(car), "wltc3b").summary["energy_kwh"]
    # five points less efficiency at about 0.9 loses about 6 % more of the motor's energy
    assert e2 > e1 * 1.03


# ---- steps beyond the car ---------------------------------------------------------------------


@pytest.mark.parametrize("engine", ["backward", "forward"])
def test_steps_beyond_the_car_are_counted_and_noted(engine):
    res = simulate("renault-zoe-q210", "us06", engine=engine)
    s = res.summary
    flagged = int(np.count_nonzero(res.timeseries["infeasible"].to_numpy()))
    assert flagged > 0  # a 65 kW Zoe cannot follow every US06 acceleration
    note = next(n for n in s["notes"] if "ask more than the car can give" in n or "asks more" in n)
    assert note.startswith(f"{flagged} of {len(res.timeseries) - 1} steps")
    assert f"{s['n_infeasible_motor']} beyond the motor's torque-speed envelope" in note


@pytest.mark.parametrize(
    "option, value, expected",
    [
        # before, each was named by a value derived from it: battery_cell_capacity_ah 14889.8, max_speed_kmh 0
        ("voltage_v", 1.0, "'voltage_v': expected a pack voltage in 12..2000 V, found 1.0"),
        (
            "motor_max_rpm",
            50.0,
            "'motor_max_rpm': expected a number >= 100 and <= 50000 (the vehicle file's motor_max_speed_rpm)",
        ),
        ("mass_kg", 10.0, "'mass_kg': expected a number >= 50 and <= 50000 (the vehicle file's curb_mass_kg)"),
        ("gear_ratio", 0.1, "'gear_ratio': expected a number >= 0.5 and <= 50"),
    ],
)
def test_vehicle_new_names_the_spec_sheet_value_out_of_range(option, value, expected):
    args = dict(name="x", mass_kg=1500, motor_kw=100, motor_nm=250, battery_kwh=50, voltage_v=350, cd=0.3, area_m2=2.2)
    args[option] = value
    with pytest.raises(VehicleFileError) as info:
        vehicle_from_specs(**args)
    assert str(info.value).startswith(f"vehicle new, {expected}"), str(info.value)


def test_predict_gives_the_same_note_as_simulate():
    from evenergy.predict import predict_trip

    sim = simulate("renault-zoe-q210", "us06")
    pred = predict_trip("renault-zoe-q210", "us06", temp_c=20.0)
    sim_note = next(n for n in sim.summary["notes"] if "more than the car can give" in n)
    assert sim_note in pred.summary["notes"]


@pytest.mark.parametrize(
    "field, value, expected",
    [
        # 1e308 W gave an infinite energy; 1e308 kg a "non-finite values" error naming no field
        ("aux_extra_w", 1e308, r"'aux_extra_w': expected an extra auxiliary load in \[0, 100000\] W"),
        ("payload_kg", 1e308, r"'payload_kg': expected a payload in \[0, 50000\] kg"),
    ],
)
def test_trip_conditions_no_car_has_are_errors(field, value, expected):
    from evenergy.engine.simulation import Conditions
    from evenergy.errors import SimulationError

    with pytest.raises(SimulationError, match=expected):
        simulate("renault-zoe-q210", "nedc", conditions=Conditions(**{field: value}))
    # the largest accepted still simulates (a 100 kW load draws 100 kW for the NEDC's 1180 s: 32.8 kWh)
    limit = {"aux_extra_w": 100_000.0, "payload_kg": 50_000.0}[field]
    s = simulate("renault-zoe-q210", "nedc", conditions=Conditions(**{field: limit})).summary
    assert math.isfinite(s["energy_kwh"])
    if field == "aux_extra_w":
        assert s["aux_kwh"] >= 100_000.0 * 1180 / 3.6e6
