"""A prediction at an ambient temperature uses the road load that calibrate and validate use there: the air
density by the ideal-gas law, and a calibrated vehicle's temperature coefficient of the rolling resistance.

Checked by hand calculations on a steady cruise: the difference of the battery energies at two temperatures
is the difference of the wheel energies (0.5 d_rho CdA v^3 t, m g d_Crr v t) through the drivetrain, whose
marginal efficiency at a cruise lies between 0.80 and 0.97.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from evenergy import predict_range, predict_trip
from evenergy.engine.simulation import Trace
from evenergy.errors import EvEnergyError
from evenergy.units import G
from evenergy.vehicle.spec import load_vehicle

I3 = "bmw-i3-60ah"
V_MPS = 100.0 / 3.6
DURATION_S = 1800.0


def _cruise() -> Trace:
    t = np.arange(0.0, DURATION_S + 1.0, 1.0)
    return Trace("cruise 100 km/h", t, np.full(t.size, V_MPS), np.zeros(t.size))


def _energy_j(vehicle, temp_c: float, **kw) -> float:
    s = predict_trip(vehicle, _cruise(), soc0=0.9, temp_c=temp_c, battery_temp_c=25.0, hvac=False, **kw).summary
    return s["energy_kwh"] * 3.6e6


def test_cold_air_costs_what_its_density_says():
    spec = load_vehicle(I3)
    rho20 = spec.air_density_kg_m3
    rho_cold = rho20 * (20.0 + 273.15) / (-10.0 + 273.15)  # ideal gas at constant pressure: +11.4 %
    d_wheel = 0.5 * (rho_cold - rho20) * spec.cda_m2 * V_MPS**3 * DURATION_S
    d_batt = _energy_j(I3, -10.0) - _energy_j(I3, 20.0)
    assert d_batt > 0.0
    assert 0.80 < d_wheel / d_batt < 0.97


def test_at_the_reference_temperature_nothing_changes():
    # the file's density is the density at 20 C: the prediction there is the engine's with the file as it is
    from evenergy.engine.simulation import Conditions, simulate

    ref = simulate(I3, _cruise(), "backward", Conditions(temp_c=20.0, battery_temp_c=25.0, soc0=0.9, hvac=False))
    assert _energy_j(I3, 20.0) == pytest.approx(ref.summary["energy_kwh"] * 3.6e6, rel=1e-12)


def _calibrated(tmp_path, k: object, rho_from_temp: object = False):
    spec = load_vehicle(I3)
    path = tmp_path / "car.toml"
    path.write_text(spec.to_toml(), encoding="utf-8")
    record = {
        "temperature_model": {"crr_temp_coeff_per_k": k, "air_density_from_temp": rho_from_temp},
        "trip_energy_error_pct": [-3.0, 1.0, 2.5, 4.0],
    }
    (tmp_path / "car.toml.calibration.json").write_text(json.dumps(record), encoding="utf-8")
    return path, spec


def test_a_calibrated_rolling_resistance_follows_the_temperature(tmp_path):
    path, spec = _calibrated(tmp_path, 0.03)
    # Crr(T) = Crr (1 + k (20 - T)): at 0 C, 1.6 x the file's value
    d_wheel = spec.mass_kg * G * spec.crr * 0.03 * 20.0 * V_MPS * DURATION_S
    d_batt = _energy_j(path, 0.0) - _energy_j(path, 20.0)
    assert 0.80 < d_wheel / d_batt < 0.97


def test_a_surface_given_keeps_its_rolling_resistance(tmp_path):
    path, _ = _calibrated(tmp_path, 0.03)
    assert _energy_j(path, 0.0, surface="wet-asphalt") == pytest.approx(_energy_j(path, 20.0, surface="wet-asphalt"))


def test_the_range_at_a_cold_temperature_is_shorter_by_the_denser_air():
    warm = predict_range(I3, soc0=1.0, speed_kmh=120.0, temp_c=20.0, hvac=False).range_km
    cold = predict_range(I3, soc0=1.0, speed_kmh=120.0, temp_c=-10.0, hvac=False).range_km
    assert cold < warm


@pytest.mark.parametrize(
    ("k", "flag", "key"),
    [
        ("fast", False, "crr_temp_coeff_per_k"),
        (5.0, False, "crr_temp_coeff_per_k"),
        (-0.01, False, "crr_temp_coeff_per_k"),
        (True, False, "crr_temp_coeff_per_k"),
        (0.01, "yes", "air_density_from_temp"),
    ],
)
def test_a_hostile_temperature_model_is_one_error_naming_its_key(tmp_path, k, flag, key):
    path, _ = _calibrated(tmp_path, k, flag)
    with pytest.raises(EvEnergyError, match=key):
        predict_trip(path, "udds", temp_c=0.0)


def test_a_temperature_model_that_is_not_an_object_is_an_error(tmp_path):
    path, _ = _calibrated(tmp_path, 0.0)
    (tmp_path / "car.toml.calibration.json").write_text(json.dumps({"temperature_model": [1, 2]}), encoding="utf-8")
    with pytest.raises(EvEnergyError, match="temperature_model"):
        predict_trip(path, "udds", temp_c=0.0)


# --- road segments: each segment's temperature sets its air density and (calibrated) rolling resistance


def _segment_wh(vehicle, temp_c: float, column: bool = False, **kw) -> float:
    from evenergy.predict import predict_segments

    seg = pd.DataFrame({"length_m": [10_000.0], "speed_kmh": [100.0], "grade_pct": [0.0]})
    if column:
        seg["temp_c"] = [temp_c]
        out = predict_segments(seg, vehicle, hvac=False, battery_temp_c=25.0, **kw)
    else:
        out = predict_segments(seg, vehicle, temp_c=temp_c, hvac=False, battery_temp_c=25.0, **kw)
    return float(out["energy_wh"].iloc[0])


def test_a_cold_segment_costs_what_its_air_density_says():
    spec = load_vehicle(I3)
    d_rho = spec.air_density_kg_m3 * (293.15 / 263.15 - 1.0)
    d_wheel_wh = 0.5 * d_rho * spec.cda_m2 * V_MPS**2 * 10_000.0 / 3600.0
    d_batt_wh = _segment_wh(I3, -10.0) - _segment_wh(I3, 20.0)
    assert 0.80 < d_wheel_wh / d_batt_wh < 0.97
    # a temperature column and the scalar give the same segment
    assert _segment_wh(I3, -10.0, column=True) == pytest.approx(_segment_wh(I3, -10.0), rel=1e-12)


def test_a_calibrated_rolling_resistance_follows_each_segments_temperature(tmp_path):
    path, spec = _calibrated(tmp_path, 0.03)
    d_wheel_wh = spec.mass_kg * G * spec.crr * 0.03 * 20.0 * 10_000.0 / 3600.0
    d_batt_wh = _segment_wh(path, 0.0, column=True) - _segment_wh(path, 20.0, column=True)
    assert 0.80 < d_wheel_wh / d_batt_wh < 0.97


def test_segments_and_trips_agree_on_a_cold_cruise():
    # the same 10 km at 100 km/h, one as a segment, one as a trace (after its start)
    trip = predict_trip(I3, _cruise(), soc0=0.9, temp_c=-10.0, battery_temp_c=25.0, hvac=False).summary
    per_km_trip = trip["energy_kwh"] * 1000.0 / trip["distance_km"]
    per_km_seg = _segment_wh(I3, -10.0) / 10.0
    assert per_km_seg == pytest.approx(per_km_trip, rel=0.02)


def test_the_kernels_reference_temperature_is_the_road_loads():
    from evenergy.predict import segment_layout
    from evenergy.vehicle import temperature as conditions

    assert segment_layout.T_REF_C == conditions.T_REF_C


def test_the_record_named_after_the_stem_is_read_as_the_interval_is(tmp_path):
    path, spec = _calibrated(tmp_path, 0.03)
    (tmp_path / "car.toml.calibration.json").rename(tmp_path / "car.calibration.json")
    d_wheel = spec.mass_kg * G * spec.crr * 0.03 * 20.0 * V_MPS * DURATION_S
    d_batt = _energy_j(path, 0.0) - _energy_j(path, 20.0)
    assert 0.80 < d_wheel / d_batt < 0.97
    s = predict_trip(path, "udds", temp_c=0.0).summary
    assert s["interval_source"].startswith("calibration")


def test_the_coldest_accepted_temperature_is_predicted_with_the_densest_air_a_file_may_hold():
    # -60 C: the ideal gas gives 1.65 kg/m^3 from 1.2 at 20 C, above the vehicle file's 1.6 (validate clips
    # the same way); before, the prediction failed on the file's bound
    from evenergy.vehicle.temperature import AIR_DENSITY_BOUNDS_KG_M3, TemperatureModel

    spec = load_vehicle(I3)
    assert TemperatureModel().vehicle_at(spec, -60.0).air_density_kg_m3 == AIR_DENSITY_BOUNDS_KG_M3[1]
    assert predict_trip(I3, "udds", temp_c=-60.0).summary["energy_kwh"] > 0.0
