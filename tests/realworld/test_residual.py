"""The learned residual on the calibrated physics: kept where the logs carry an effect the physics cannot
represent, not kept on physics plus white noise, not evaluated on too few trips; the CLI flag end to end."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from evenergy.cli import app
from evenergy.cycles import get_cycle
from evenergy.realworld.residual import FEATURES, MIN_GAIN_PCT_POINTS, evaluate_residual, physics_power
from evenergy.realworld.trips import prepare_trip
from evenergy.vehicle.spec import load_vehicle

#: (cycle, ambient temperature C) of the training and the held-out trips.
TRAIN = [("udds", 2.0), ("hwfet", 10.0), ("us06", 18.0), ("wltc3b", 5.0), ("nedc", 14.0), ("wltc2", 0.0)]
HELD_OUT = [("ftp75", 8.0), ("wltc3a", 3.0), ("eudc", 16.0), ("wltc1", 12.0)]


def _trips(items):
    spec = load_vehicle("bmw-i3-60ah")
    out = []
    for k, (name, temp) in enumerate(items):
        c = get_cycle(name)
        t, v = np.asarray(c.time_s, float), np.asarray(c.speed_mps, float)
        # a placeholder power (replaced by _measured): positive, so that every bin's mode comes from the speed
        df = pd.DataFrame(
            {"time_s": t, "speed_mps": v, "p_batt_w": 1000.0, "ambient_temp_c": temp, "batt_temp_c": temp}
        )
        df.attrs = {"trip": f"{name}{k}", "source_file": f"{name}.csv"}
        out.append(prepare_trip(df, spec, lag_s=0.0))
    return spec, out


@pytest.fixture(scope="module")
def physics():
    spec, train = _trips(TRAIN)
    _, held = _trips(HELD_OUT)
    phys = physics_power(train + held, spec)
    return train, held, phys


def _measured(trips, phys, extra, noise_w, seed):
    """The trips with a 'measured' power: the physics, plus ``extra(trip)`` (W per bin), plus white noise."""
    rng = np.random.default_rng(seed)
    return [dataclasses.replace(t, p_batt_w=phys[t.name] + extra(t) + rng.normal(0.0, noise_w, t.n)) for t in trips]


def _cold_drag(t):
    """An extra load the physics cannot represent: ~v^2, growing as the air gets colder below 20 C
    (W; 2.2 kW at 30 m/s and 0 C)."""
    return 1.2 * t.v_mean**2 * np.maximum(20.0 - t.ambient_temp_c, 0.0) / 10.0


def test_residual_is_kept_and_cuts_the_held_out_error_of_an_unmodelled_load(physics):
    train, held, phys = physics
    tr = _measured(train, phys, _cold_drag, 500.0, 1)
    va = _measured(held, phys, _cold_drag, 500.0, 2)
    rep = evaluate_residual(tr, va, phys)
    assert rep.kept, rep.reason
    assert rep.cv_folds == 5 and set(rep.cv_trips) == {t.name for t in tr}
    # the physics misses the load: every trip comes out low by several percent
    assert rep.cv_physics_median_abs_pct > 3.0
    assert rep.cv_gain_pct_points >= MIN_GAIN_PCT_POINTS
    assert rep.cv_residual_median_abs_pct < 0.5 * rep.cv_physics_median_abs_pct
    p, h = rep.validation["physics"], rep.validation["physics_residual"]
    # the held-out physics error is the load's share of each trip's energy, computed here independently
    for t in va:
        e_extra = float(np.sum(_cold_drag(t) * t.dt_s))
        e_meas = float(np.sum(t.p_batt_w * t.dt_s))
        noise_3sigma_pct = 100.0 * 3.0 * 500.0 * np.sqrt(np.sum(t.dt_s**2)) / e_meas
        assert p["trip_energy_error_pct"][t.name] == pytest.approx(-100.0 * e_extra / e_meas, abs=noise_3sigma_pct)
    assert h["trip_energy_median_abs_pct"] < 0.5 * p["trip_energy_median_abs_pct"]
    assert h["trip_energy_max_abs_pct"] < p["trip_energy_max_abs_pct"]
    assert h["r2"] > p["r2"]
    d = rep.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["kept"] is True and d["features"] == list(FEATURES)
    assert "trip" not in " ".join(FEATURES) and "time" not in " ".join(FEATURES)
    assert "physics + residual" in rep.line() and "held-out trips (4)" in rep.line()


def test_residual_is_not_kept_on_physics_plus_white_noise(physics):
    train, held, phys = physics
    tr = _measured(train, phys, lambda t: 0.0, 1500.0, 3)
    va = _measured(held, phys, lambda t: 0.0, 1500.0, 4)
    rep = evaluate_residual(tr, va, phys)
    assert not rep.kept, rep.reason
    assert rep.cv_gain_pct_points < MIN_GAIN_PCT_POINTS
    assert "below the" in rep.reason
    # the held-out scores are still reported side by side: a correction learned from other trips' noise
    # cannot lower the squared error of new noise (over ~6000 bins: no chance gain in R^2), and it stays
    # small beside the noise
    p, h = rep.validation["physics"], rep.validation["physics_residual"]
    assert h["r2"] <= p["r2"] + 1e-4
    assert h["rmse_w"] >= p["rmse_w"] - 1.0
    assert p["rmse_w"] == pytest.approx(1500.0, rel=0.05)
    assert h["rmse_w"] ** 2 - p["rmse_w"] ** 2 < (0.3 * 1500.0) ** 2


def test_fewer_than_three_training_trips_are_not_evaluated(physics):
    train, held, phys = physics
    tr = _measured(train[:2], phys, _cold_drag, 500.0, 5)
    rep = evaluate_residual(tr, held, phys)
    assert not rep.kept
    assert "2 training trip(s)" in rep.reason and "at least 3" in rep.reason
    assert rep.validation is None and rep.cv_folds is None
    d = rep.to_dict()
    assert d["kept"] is False and d["cv_physics_median_abs_pct"] is None


def test_drives_of_one_log_share_a_fold(physics):
    train, held, phys = physics
    tr = _measured(train, phys, _cold_drag, 500.0, 1)
    # the six training trips as drives of two logs: a fold holds whole logs, so two folds
    named = [dataclasses.replace(t, name=f"log{k // 3}/drive{k % 3 + 1}") for k, t in enumerate(tr)]
    phys2 = {n.name: phys[t.name] for n, t in zip(named, tr)}
    phys2.update({t.name: phys[t.name] for t in held})
    rep = evaluate_residual(named, _measured(held, phys, _cold_drag, 500.0, 2), phys2)
    assert rep.cv_folds == 2
    # drives of a single log cannot be cross-validated by log: said, not a traceback
    one = [dataclasses.replace(t, name=f"log0/drive{k + 1}") for k, t in enumerate(tr)]
    phys1 = {n.name: phys[t.name] for n, t in zip(one, tr)} | {t.name: phys[t.name] for t in held}
    rep1 = evaluate_residual(one, held, phys1)
    assert not rep1.kept and "drives of one log" in rep1.reason


def _write_logs(folder, cycles):
    from evenergy.realworld.logs import simulated_log

    paths = []
    for k, c in enumerate(cycles, 1):
        p = folder / f"trip{k}.csv"
        simulated_log("renault-zoe-q210", c).to_csv(p, index=False)
        paths.append(str(p))
    return paths


def test_cli_residual_flag_reports_beside_the_physics(tmp_path):
    logs = _write_logs(tmp_path, ["udds", "hwfet", "us06", "wltc3b", "nedc", "wltc2"])
    out = tmp_path / "zoe.toml"
    args = ["calibrate", *logs, "--vehicle", "renault-zoe-q210", "--out", str(out), "--split", "odd-even"]
    r = CliRunner().invoke(app, [*args, "--residual", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    res = d["residual"]
    assert isinstance(res["kept"], bool) and res["reason"]
    assert res["n_train_trips"] == 3 and res["cv_folds"] == 3
    assert set(res["cv_trips"]) == {"trip1", "trip3", "trip5"}
    # the physics column of the report is the calibration's own held-out validation
    ph = res["validation"]["physics"]
    assert ph["n_trips"] == 3
    assert ph["trip_energy_median_abs_pct"] == pytest.approx(d["validation"]["overall"]["trip_energy_median_abs_pct"])
    assert ph["r2"] == pytest.approx(d["validation"]["overall"]["r2"])
    assert res["validation"]["physics_residual"]["n_trips"] == 3
    side = json.loads((tmp_path / "zoe.toml.calibration.json").read_text())
    assert side["residual"]["kept"] == res["kept"]
    # nothing but the vehicle file and its sidecar is written: no model file
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith(".csv")) == [
        "zoe.toml",
        "zoe.toml.calibration.json",
    ]
    # without the flag there is no residual record
    r = CliRunner().invoke(app, [*args, "--json"])
    assert r.exit_code == 0, r.output
    assert "residual" not in json.loads(r.output)


def test_cli_residual_with_a_single_trip_gives_the_reason_not_a_traceback(tmp_path):
    logs = _write_logs(tmp_path, ["udds"])
    out = tmp_path / "zoe.toml"
    r = CliRunner().invoke(app, ["calibrate", *logs, "--vehicle", "renault-zoe-q210", "--out", str(out), "--residual"])
    assert r.exit_code == 0, r.output
    assert "Traceback" not in r.output
    line = [x for x in r.output.splitlines() if x.startswith("learned residual")]
    assert len(line) == 1 and "not kept" in line[0] and "at least 3" in line[0]
