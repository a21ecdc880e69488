"""The segment energy table as an ONNX model: run by ONNX Runtime, it answers what the Python interpolation
and the kernel answer."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from evenergy import predict as P

ort = pytest.importorskip("onnxruntime", reason="onnxruntime is not installed (pip install onnxruntime)")
pytest.importorskip("onnx", reason="onnx is not installed (pip install 'evenergy[onnx]')")

ZOE = "renault-zoe-q210"


def _run(path, speed, grade, temp):
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    feeds = {
        k: np.asarray(x, dtype=np.float64) for k, x in zip(("speed_kmh", "grade_pct", "temp_c"), (speed, grade, temp))
    }
    return sess.run(["consumption_wh_per_km"], feeds)[0], sess


def test_onnx_table_equals_the_interpolation_and_stays_within_one_percent_of_the_kernel(tmp_path):
    path = tmp_path / "zoe.onnx"
    table = P.write_segment_energy_table(ZOE, path)
    rng = np.random.default_rng(5)
    n = 3000
    seg = pd.DataFrame(
        {
            "length_m": rng.uniform(100.0, 5000.0, n),
            "speed_kmh": rng.uniform(10.0, 130.0, n),
            "grade_pct": rng.uniform(-8.0, 8.0, n),
            "temp_c": rng.uniform(-20.0, 40.0, n),
        }
    )
    got, sess = _run(path, seg["speed_kmh"], seg["grade_pct"], seg["temp_c"])
    py = P.interpolate_segment_energy(table, seg["speed_kmh"], seg["grade_pct"], seg["temp_c"])
    np.testing.assert_allclose(got, py, rtol=1e-12, atol=1e-9)
    ref = P.predict_segments(seg, ZOE)["consumption_wh_per_km"].to_numpy()
    flat = P.interpolate_segment_energy(table, seg["speed_kmh"], 0.0, seg["temp_c"])
    assert (np.abs(got - ref) / np.maximum(np.abs(ref), flat)).max() < 0.01
    meta = json.loads(sess.get_modelmeta().custom_metadata_map["evenergy.segment_table"])
    assert meta["vehicle"] == load_name() and meta["output"] == {"consumption_wh_per_km": "Wh/km"}


def load_name():
    from evenergy.vehicle.spec import load_vehicle

    return load_vehicle(ZOE).name


def test_onnx_table_at_the_nodes_and_clamped_outside_by_hand(tmp_path):
    # a small grid whose values are known: consumption = speed + 10 grade + 100 temp (trilinear is exact on it)
    s, g, t = [10.0, 20.0, 40.0], [-2.0, 0.0, 3.0], [0.0, 10.0]
    ss, gg, tt = np.meshgrid(s, g, t, indexing="ij")
    table = pd.DataFrame({"speed_kmh": ss.ravel(), "grade_pct": gg.ravel(), "temp_c": tt.ravel()})
    table["consumption_wh_per_km"] = table["speed_kmh"] + 10 * table["grade_pct"] + 100 * table["temp_c"]
    from evenergy.predict.table_onnx import segment_table_model

    path = tmp_path / "small.onnx"
    path.write_bytes(segment_table_model(table.sample(frac=1.0, random_state=1)).SerializeToString())
    speed = [10.0, 40.0, 15.0, 30.0, 5.0, 99.0]
    grade = [-2.0, 3.0, 1.5, -1.0, -9.0, 9.0]
    temp = [0.0, 10.0, 2.5, 7.0, -5.0, 50.0]
    got, _ = _run(path, speed, grade, temp)
    # inside: the plane itself; outside: the plane at the clamped point
    want = [
        10 - 20 + 0,
        40 + 30 + 1000,
        15 + 15 + 250,
        30 - 10 + 700,
        10 - 20 + 0,
        40 + 30 + 1000,
    ]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_onnx_table_errors_are_one_line(tmp_path):
    from evenergy.errors import EvEnergyError
    from evenergy.predict.table_onnx import segment_table_model

    with pytest.raises(EvEnergyError, match="missing column"):
        segment_table_model(pd.DataFrame({"speed_kmh": [1.0]}))
    one = pd.DataFrame({"speed_kmh": [10.0, 20.0], "grade_pct": [0.0, 0.0], "temp_c": [5.0, 5.0]})
    one["consumption_wh_per_km"] = [1.0, 2.0]
    with pytest.raises(EvEnergyError, match="grade_pct axis needs at least 2"):
        segment_table_model(one)
    holes = pd.DataFrame({"speed_kmh": [10.0, 20.0, 10.0], "grade_pct": [0.0, 0.0, 1.0], "temp_c": [5.0, 5.0, 5.0]})
    holes["consumption_wh_per_km"] = 1.0
    with pytest.raises(EvEnergyError, match="not a full grid"):
        segment_table_model(holes)


def test_cli_exports_an_onnx_table(tmp_path):
    out = tmp_path / "t.onnx"
    exe = Path(sys.executable).with_name("evenergy")
    r = subprocess.run(
        [str(exe), "predict", "--vehicle", ZOE, "--export-table", str(out), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["rows"] == len(P.TABLE_SPEEDS_KMH) * len(P.TABLE_GRADES_PCT) * len(P.TABLE_TEMPS_C)
    got, _ = _run(out, [50.0], [0.0], [20.0])
    want = P.predict_segments(pd.DataFrame({"length_m": [1000.0], "speed_kmh": [50.0], "grade_pct": [0.0]}), ZOE)
    assert got[0] == pytest.approx(want["consumption_wh_per_km"].iloc[0], rel=0.01)
    bad = subprocess.run(
        [str(exe), "predict", "--vehicle", ZOE, "--export-table", str(tmp_path / "t.onnxx")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert bad.returncode != 0 and bad.stderr.count("\n") == 1 and bad.stderr.startswith("error:")
