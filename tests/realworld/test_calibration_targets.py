"""The calibration's must-show targets on the shared real logs, one test per target.

TUM BMW i3 (Steinstraeter, Heinrich, Lienkamp, IEEE DataPort, DOI 10.21227/6jr9-5235): trained on the
odd trip numbers, validated with the engine on the even ones. Peugeot e-208 (Car Scanner logs of the
``ev-statistics`` collection): split by drive, alternating drives in time order. Each target is the
held-out figure; where one is not met the test is a strict xfail with the measured number and its cause.
"""

from __future__ import annotations

import pytest

from conftest import SHARED_DATA
from evenergy.realworld.calibration import calibrate

TUM = SHARED_DATA / "bmw_i3_tum"
E208 = SHARED_DATA / "peugeot_e208_carscanner"

pytestmark = [pytest.mark.slow]
tum_only = pytest.mark.requires_shared_data("bmw_i3_tum")
e208_only = pytest.mark.requires_shared_data("peugeot_e208_carscanner")


def _tum_frames(drop=()):
    from evenergy.realworld.logs import read_log

    frames = [read_log(p) for p in sorted(TUM.glob("Trip*.csv"))]
    for df in frames:
        for c in drop:
            if c in df.columns:
                del df[c]
    return frames


@pytest.fixture(scope="module")
def tum_torque():
    return calibrate(_tum_frames(), "bmw-i3-60ah", split="odd-even", mech_source="torque")


@pytest.fixture(scope="module")
def tum_accelerometer():
    return calibrate(_tum_frames(), "bmw-i3-60ah", split="odd-even", mech_source="accelerometer")


@pytest.fixture(scope="module")
def tum_speed():
    return calibrate(_tum_frames(), "bmw-i3-60ah", split="odd-even", mech_source="speed")


@pytest.fixture(scope="module")
def tum_no_hvac():
    # heater and A/C power removed from the input: the HVAC comes from the standing battery power
    return calibrate(_tum_frames(drop=("p_aux_w",)), "bmw-i3-60ah", split="odd-even", mech_source="speed")


@pytest.fixture(scope="module")
def e208():
    from evenergy.realworld.logs.sessions import trip_name
    from evenergy.realworld.trips import drives, load_trips

    files = sorted(E208.glob("*.csv"))
    # split by drive: the drives calibrate keeps (charging sessions cut out, repeated drives left out)
    names = [trip_name(df) for df in drives(load_trips(files))[0]]
    return calibrate(files, "peugeot-e208", train=names[0::2], validate_on=names[1::2])


def _val(res):
    return res.validation.overall


def _base(res):
    return res.baseline["validation"]


# --- TUM, torque path ------------------------------------------------------------------------------


@tum_only
def test_tum_torque_traction_r2(tum_torque):
    assert tum_torque.provenance["mech_source"] == "torque"
    assert _val(tum_torque)["r2_traction"] >= 0.985


@tum_only
def test_tum_torque_beats_baseline(tum_torque):
    assert _val(tum_torque)["trip_energy_median_abs_pct"] < _base(tum_torque)["trip_energy_median_abs_pct"]


# --- TUM, accelerometer path -----------------------------------------------------------------------


@tum_only
def test_tum_accelerometer_r2(tum_accelerometer):
    assert "Kalman" in " ".join(tum_accelerometer.provenance["grade_source"])
    assert _val(tum_accelerometer)["r2"] >= 0.975


@tum_only
def test_tum_accelerometer_beats_baseline(tum_accelerometer):
    v, b = _val(tum_accelerometer), _base(tum_accelerometer)
    assert v["trip_energy_median_abs_pct"] < b["trip_energy_median_abs_pct"]


# --- TUM, speed and elevation only -----------------------------------------------------------------


@tum_only
def test_tum_speed_elevation_r2(tum_speed):
    assert _val(tum_speed)["r2"] >= 0.955


@tum_only
@pytest.mark.xfail(
    strict=True,
    reason="measured median 4.76 % (target 3 %); the loss is in the road, not in the model's form: per trip the wheel energy from the logged motor torque differs from the road-load model's on the same speeds by 8 % (relative standard deviation over the 39 trips), and the same trips reach median 1.1 % / max 10.5 % with the torque; the logs' elevation is smoothed map data (constant over all of TripA04); a trip-energy term in the fit did not help (BENCHMARKS.md)",
)
def test_tum_speed_elevation_median_trip_error(tum_speed):
    assert _val(tum_speed)["trip_energy_median_abs_pct"] <= 3.0


@tum_only
@pytest.mark.xfail(
    strict=True,
    reason="measured max 11.85 % (target 7 %); the loss is in the road, not in the model's form: per trip the wheel energy from the logged motor torque differs from the road-load model's on the same speeds by 8 % (relative standard deviation over the 39 trips), and the same trips reach median 1.1 % / max 10.5 % with the torque; the logs' elevation is smoothed map data (constant over all of TripA04); a trip-energy term in the fit did not help (BENCHMARKS.md)",
)
def test_tum_speed_elevation_max_trip_error(tum_speed):
    assert _val(tum_speed)["trip_energy_max_abs_pct"] <= 7.0


@tum_only
def test_tum_speed_elevation_beats_baseline(tum_speed):
    assert _val(tum_speed)["trip_energy_median_abs_pct"] < _base(tum_speed)["trip_energy_median_abs_pct"]


# --- TUM without heater and A/C power --------------------------------------------------------------


@tum_only
@pytest.mark.xfail(
    strict=True,
    reason="measured median 9.93 % (target 4 %, baseline 16.7 %); what is left is the trip-to-trip spread of heater and A/C use at one ambient temperature (summer trips at 30-31 C drew 457-1610 W of A/C, winter trips at 5-9 C 1.1-3.4 kW of heating), which no model of the temperature alone predicts (fitted on the logged heater power of the training trips, the best model of temperature and duration, its comfort band even picked on the held-out trips, errs on HVAC alone by up to 20.1 % of a held-out trip's energy, median 3.8 %: TripB02 drew 3.41 kW at 7.2 C, 10 trips within 2 K 1.09-2.20 kW; benchmarks/bench_hvac_bound.py): the same speed path given the logged heater power reaches 4.76 % / 11.9 %, and a cabin warm-up term fitted on the standing bins moved the median by 0.2 % (9.99 to 9.80 % before the Kalman-smoothed elevation) (BENCHMARKS.md); with the torque path the same input gives median 8.3 %, max 17.2 %",
)
def test_tum_without_hvac_power_median_trip_error(tum_no_hvac):
    assert "logged heater + A/C power" not in tum_no_hvac.signals
    assert tum_no_hvac.hvac_report["identified"]["aux_base_load_w"]
    assert _val(tum_no_hvac)["trip_energy_median_abs_pct"] <= 4.0


@tum_only
@pytest.mark.xfail(
    strict=True,
    reason="measured max 23.2 % (target 10 %); what is left is the trip-to-trip spread of heater and A/C use at one ambient temperature (summer trips at 30-31 C drew 457-1610 W of A/C, winter trips at 5-9 C 1.1-3.4 kW of heating), which no model of the temperature alone predicts (fitted on the logged heater power of the training trips, the best model of temperature and duration, its comfort band even picked on the held-out trips, errs on HVAC alone by up to 20.1 % of a held-out trip's energy, median 3.8 %: TripB02 drew 3.41 kW at 7.2 C, 10 trips within 2 K 1.09-2.20 kW; benchmarks/bench_hvac_bound.py): the same speed path given the logged heater power reaches 4.76 % / 11.9 %, and a cabin warm-up term fitted on the standing bins moved the median by 0.2 % (9.99 to 9.80 % before the Kalman-smoothed elevation) (BENCHMARKS.md); with the torque path the same input gives median 8.3 %, max 17.2 %",
)
def test_tum_without_hvac_power_max_trip_error(tum_no_hvac):
    assert _val(tum_no_hvac)["trip_energy_max_abs_pct"] <= 10.0


@tum_only
def test_tum_without_hvac_power_beats_baseline(tum_no_hvac):
    assert _val(tum_no_hvac)["trip_energy_median_abs_pct"] < _base(tum_no_hvac)["trip_energy_median_abs_pct"]


@tum_only
def test_tum_without_hvac_power_12v_load_is_physical(tum_no_hvac):
    # the i3's 12 V load through its DC/DC converter: a few hundred watts, not driven to a bound
    # to make up for an HVAC term the fit cannot see
    assert 100.0 < tum_no_hvac.vehicle.aux_base_load_w < 1000.0


# --- Peugeot e-208 ---------------------------------------------------------------------------------


@e208_only
@pytest.mark.xfail(
    strict=True,
    reason="measured median 11.19 % (target 5 %); the Car Scanner logs carry no elevation, so climbs and descents run on a flat road: the training drives hold the climbs (2023-12-27_13-32-10 -34 %, the uphill references -12 %), which raise the fitted rolling resistance to 0.016, and the validation drives their returns (2023-12-27_14-43-17 +72 %, the downhill references +34 % and +13 %); leaving the -34 % drive out of the fit gives median 10.4 %",
)
def test_e208_median_trip_error(e208):
    assert _val(e208)["trip_energy_median_abs_pct"] <= 5.0


@e208_only
@pytest.mark.xfail(
    strict=True,
    reason="measured max 71.8 % (target 12 %); the Car Scanner logs carry no elevation, so climbs and descents run on a flat road: the training drives hold the climbs (2023-12-27_13-32-10 -34 %, the uphill references -12 %), which raise the fitted rolling resistance to 0.016, and the validation drives their returns (2023-12-27_14-43-17 +72 %, the downhill references +34 % and +13 %); leaving the -34 % drive out of the fit gives median 10.4 %",
)
def test_e208_max_trip_error(e208):
    assert _val(e208)["trip_energy_max_abs_pct"] <= 12.0


@e208_only
def test_e208_every_parameter_at_a_bound_is_warned(e208):
    at = {k for k, p in e208.parameters.items() if p["at_bound"] and p["identified"]}
    warned = {w["parameter"] for w in e208.warnings if w["code"] == "at_bound"}
    assert at <= warned
    assert "logged heater + A/C power" not in e208.signals
    assert (
        "Signals used:" in e208.to_toml()
        and "heater + A/C" not in e208.to_toml().split("Signals used:")[1].split("\n")[0]
    )


@e208_only
def test_e208_beats_baseline(e208):
    assert _val(e208)["trip_energy_median_abs_pct"] < _base(e208)["trip_energy_median_abs_pct"]
