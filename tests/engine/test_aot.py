"""The precompiled single-run kernels (evenergy.engine.aot): the engine's own functions, loaded without numba."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from evenergy.engine import aot

SRC = Path(__file__).resolve().parents[2] / "src"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A current module: the installed one when ``evenergy warmup`` built it, else one built here."""
    if aot.status() == "current":
        return aot.directory()
    if not aot.have_compiler():
        pytest.skip("no C compiler on this machine: the precompiled kernels cannot be built")
    where = tmp_path_factory.mktemp("aot")
    aot.build(where)
    return where


def _args(cycle: str, grade_pct: float = 0.0, wind: float = 0.0):
    from evenergy.cycles import get_cycle
    from evenergy.engine.layout import SC_WIND
    from evenergy.engine.simulation import Conditions, as_trace, compile_vehicle

    cv = compile_vehicle("renault-zoe-q210")
    tr = as_trace(get_cycle(cycle))
    cond = Conditions(wind_mps=wind).validate()
    sc = cv.scenario_row(cond)
    sc[SC_WIND] = wind
    g = np.full(tr.time_s.shape, grade_pct / 100.0)
    vp = cv.with_wind_model(cond.wind_model)
    return (tr.time_s, tr.speed_mps, g, vp, sc, cv.loss_map.loss_w, cv.ocv_tbl, cv.r_tbl)


@pytest.mark.parametrize(
    ("cycle", "grade_pct", "wind"), [("udds", 0.0, 0.0), ("wltc3", 3.0, -4.0), ("hwfet", -4.0, 6.0)]
)
def test_precompiled_kernels_equal_the_numba_ones(built, cycle, grade_pct, wind):
    from evenergy.engine import kernels as K

    m = aot.load(built)
    assert m is not None
    args = _args(cycle, grade_pct, wind)
    for got, ref in (
        (m.backward_record(*args), K.backward_record(*args)),
        (m.forward_record(*args, 10), K.forward_record(*args, 10)),
    ):
        for a, b in zip(got, ref):
            assert a.shape == b.shape
            np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


def test_a_single_run_uses_them_without_numba(built):
    """In a fresh process a single simulate loads the module and never imports numba; its summary is the
    numba engine's."""
    from evenergy.engine.simulation import simulate

    code = (
        "import json, sys\n"
        "from evenergy.engine.simulation import simulate\n"
        "r = simulate('renault-zoe-q210', 'udds')\n"
        "f = simulate('renault-zoe-q210', 'nedc', engine='forward')\n"
        "print(json.dumps({'numba': 'numba' in sys.modules, 'b': r.summary, 'f': f.summary}, default=float))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(SRC), EVENERGY_AOT_DIR=str(built))
    env.pop("EVENERGY_AOT", None)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["numba"] is False
    os.environ["EVENERGY_AOT"] = "0"
    try:
        ref = {
            "b": simulate("renault-zoe-q210", "udds").summary,
            "f": simulate("renault-zoe-q210", "nedc", engine="forward").summary,
        }
    finally:
        del os.environ["EVENERGY_AOT"]
    for k in ("b", "f"):
        for key, value in ref[k].items():
            if isinstance(value, float):
                assert got[k][key] == pytest.approx(value, rel=1e-9, abs=1e-9), (k, key)


def _copy(built, tmp_path):
    for f in Path(built).glob(aot.NAME + "*"):
        shutil.copy(f, tmp_path / f.name)
    return tmp_path / (aot.NAME + ".json")


def test_a_changed_source_makes_it_stale(built, tmp_path):
    manifest = _copy(built, tmp_path)
    assert aot.status(tmp_path) == "current"
    info = json.loads(manifest.read_text())
    rel = sorted(info["sources"])[0]
    info["sources"][rel] = "0" * 64
    manifest.write_text(json.dumps(info))
    assert aot.status(tmp_path) == f"stale: {rel}"
    assert aot.load(tmp_path) is None


@pytest.mark.parametrize(
    "change",
    [
        lambda i: i.update(numpy="0.0"),
        lambda i: i["sources"].update({"../../../etc/passwd": "0" * 64}),
        lambda i: i.update(sources=["not", "a", "table"]),
    ],
    ids=["numpy-version", "path-outside-the-package", "malformed"],
)
def test_a_foreign_or_hostile_manifest_is_not_loaded(built, tmp_path, change):
    manifest = _copy(built, tmp_path)
    info = json.loads(manifest.read_text())
    change(info)
    manifest.write_text(json.dumps(info))
    assert aot.status(tmp_path).startswith("stale")
    assert aot.load(tmp_path) is None


def test_garbage_manifest_and_missing_module(built, tmp_path):
    manifest = _copy(built, tmp_path)
    manifest.write_text("{not json")
    assert aot.status(tmp_path) == "stale: unreadable manifest"
    assert aot.load(tmp_path) is None
    aot.remove(tmp_path)
    assert aot.status(tmp_path) == "missing"


def test_turned_off(built, monkeypatch):
    monkeypatch.setenv("EVENERGY_AOT", "0")
    assert aot.load(built) is None
