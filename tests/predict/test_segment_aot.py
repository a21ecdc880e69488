"""The precompiled segment kernels (evenergy.predict.segment_layout.SEGMENTS): numba's segment kernels'
own functions, run on one thread and loaded without numba."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from evenergy.engine import aot
from evenergy.errors import SimulationError
from evenergy.predict import segment_layout as SL
from evenergy.predict import segments as PS
from evenergy.predict.segments import predict_segments
from evenergy.vehicle.spec import load_vehicle

SRC = Path(__file__).resolve().parents[2] / "src"
VEHICLE = "renault-zoe-q210"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A current module: the installed one when ``evenergy warmup`` built it, else one built here."""
    if aot.status(unit=SL.SEGMENTS) == "current":
        return aot.directory()
    if not aot.have_compiler():
        pytest.skip("no C compiler on this machine: the precompiled segment kernels cannot be built")
    where = tmp_path_factory.mktemp("segments-aot")
    aot.build(where, unit=SL.SEGMENTS)
    return where


def _segments(n: int, seed: int = 3, grade=(-9.0, 9.0)) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    segs = pd.DataFrame(
        {
            "length_m": rng.uniform(0.0, 3000.0, n),
            "speed_kmh": rng.uniform(5.0, 130.0, n),
            "grade_pct": rng.uniform(*grade, n),
            "temp_c": rng.uniform(-15.0, 38.0, n),
            "stops": rng.integers(0, 3, n).astype(float),
            "idle_s": rng.uniform(0.0, 30.0, n),
        }
    )
    segs.loc[: n // 50, "length_m"] = 0.0  # segments of no length, some with stops: nothing to divide by
    return segs


def _on(kernels, monkeypatch, *args, **kwargs) -> pd.DataFrame:
    """predict_segments with every kernel call on ``kernels`` (its stop table computed afresh)."""
    with monkeypatch.context() as m:
        m.setattr(PS, "kernels", lambda rows, routes=False: kernels)
        m.setattr(PS, "_TABLES", {})
        return predict_segments(*args, **kwargs)


def _numba():
    from evenergy.predict import segment_kernels as SK

    return SK


def _assert_same(got: pd.DataFrame, ref: pd.DataFrame) -> None:
    assert list(got.columns) == list(ref.columns)
    for c in ref.columns:
        if ref[c].dtype.kind == "f":
            np.testing.assert_allclose(got[c], ref[c], rtol=1e-9, atol=1e-9, err_msg=c)
        else:
            assert (got[c].to_numpy() == ref[c].to_numpy()).all(), c


@pytest.mark.parametrize("flags", [True, False])
def test_precompiled_segments_equal_the_numba_ones(built, monkeypatch, flags):
    m = aot.load(built, unit=SL.SEGMENTS)
    assert m is not None
    segs = _segments(4000)
    for cols in (["length_m", "speed_kmh", "grade_pct"], list(segs.columns)):
        ref = _on(_numba(), monkeypatch, segs[cols], VEHICLE, flags=flags, temp_c=-5.0)
        got = _on(m, monkeypatch, segs[cols], VEHICLE, flags=flags, temp_c=-5.0)
        _assert_same(got, ref)
        assert ref["energy_wh"].abs().sum() > 0.0
    if flags:
        assert not got["feasible"].all()  # grades to 9 % at 130 km/h: some segments exceed the car


def test_a_stop_on_a_segment_of_no_length_costs_its_idle_time(built, monkeypatch):
    """No length, one stop: no cruise and no start (the peak speed is 0); the stop's idle time with the
    auxiliaries running, 30 s at 20 C (inside the comfort band: no HVAC). Both kernel sets."""
    from evenergy.engine.simulation import compile_vehicle

    aux_w = float(compile_vehicle(VEHICLE).aux_power_w(0.0, False, 0.0))
    segs = pd.DataFrame(
        {"length_m": [0.0, 0.0], "speed_kmh": [50.0, 90.0], "grade_pct": [0.0, 4.0], "stops": [1.0, 2.0]}
    )
    for kernels in (aot.load(built, unit=SL.SEGMENTS), _numba()):
        for flags in (True, False):
            got = _on(kernels, monkeypatch, segs, VEHICLE, flags=flags, temp_c=20.0, stop_idle_s=30.0)
            np.testing.assert_allclose(got["duration_s"], [30.0, 60.0], rtol=1e-12)
            np.testing.assert_allclose(got["energy_wh"], [aux_w * 30.0 / 3600.0, aux_w * 60.0 / 3600.0], rtol=1e-9)
            assert got["consumption_wh_per_km"].isna().all()  # per km of no length: undefined


def test_precompiled_second_pass_runs_where_the_charge_limit_binds(built, monkeypatch):
    """On descents with a battery that accepts 10 kW the first pass hands segments to the fixed point:
    the precompiled second pass runs and gives numba's energies."""
    m = aot.load(built, unit=SL.SEGMENTS)
    calls = []

    def redo(*a):
        calls.append(1)
        return m.segments_redo_into(*a)

    spy = SimpleNamespace(**{name: getattr(m, name) for name in SL.SEGMENTS.exports})
    spy.segments_redo_into = redo
    weak = load_vehicle(VEHICLE).model_copy(update={"battery_max_charge_power_kw": 10.0})
    segs = _segments(3000, seed=5, grade=(-12.0, -4.0))
    ref = _on(_numba(), monkeypatch, segs, weak, flags=False)
    got = _on(spy, monkeypatch, segs, weak, flags=False)
    assert calls == [1]
    _assert_same(got, ref)


def test_precompiled_check_names_the_first_bad_row(built, monkeypatch):
    m = aot.load(built, unit=SL.SEGMENTS)
    segs = _segments(1000)
    segs.loc[717, "grade_pct"] = 95.0
    segs.loc[900, "speed_kmh"] = -1.0
    for kernels in (m, _numba()):
        with pytest.raises(SimulationError, match=r"row 718, column 'grade_pct'"):
            _on(kernels, monkeypatch, segs, VEHICLE)


def test_a_segment_call_runs_them_without_numba(built):
    """In a fresh process a call of 10^4 segments loads the module and never imports numba; a call with a
    route chain takes numba's kernels. Both give numba's energies."""
    code = (
        "import json, sys\n"
        "import numpy as np, pandas as pd\n"
        "from evenergy.predict.segments import predict_segments\n"
        "rng = np.random.default_rng(11)\n"
        "n = 10000\n"
        "df = pd.DataFrame({'length_m': rng.uniform(50, 2000, n), 'speed_kmh': rng.uniform(10, 120, n),"
        " 'grade_pct': rng.uniform(-6, 6, n)})\n"
        "e = predict_segments(df, 'renault-zoe-q210')['energy_wh'].to_numpy()\n"
        "first = 'numba' in sys.modules\n"
        "r = predict_segments(df.assign(route_id=0), 'renault-zoe-q210')['soc_end'].to_numpy()\n"
        "print(json.dumps({'numba_first': first, 'numba_routes': 'numba' in sys.modules,"
        " 'sum': float(e.sum()), 'e0': float(e[0]), 'soc_end': float(r[-1])}))\n"
    )
    env = dict(os.environ, PYTHONPATH=str(SRC), EVENERGY_AOT_DIR=str(built))
    env.pop("EVENERGY_AOT", None)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["numba_first"] is False
    assert got["numba_routes"] is True
    rng = np.random.default_rng(11)
    n = 10000
    df = pd.DataFrame(
        {"length_m": rng.uniform(50, 2000, n), "speed_kmh": rng.uniform(10, 120, n), "grade_pct": rng.uniform(-6, 6, n)}
    )
    ref = predict_segments(df, VEHICLE)["energy_wh"].to_numpy()  # numba's: loaded in this process
    assert got["sum"] == pytest.approx(float(ref.sum()), rel=1e-9)
    assert got["e0"] == pytest.approx(float(ref[0]), rel=1e-9)
    assert got["soc_end"] == pytest.approx(float(predict_segments(df.assign(route_id=0), VEHICLE)["soc_end"].iloc[-1]))


def test_large_calls_and_routes_take_numba(built, monkeypatch):
    """Above AOT_MAX_ROWS, with a route chain, or with numba's kernels loaded already, numba's kernels."""
    _numba()  # loaded in this process
    assert PS.kernels(10).__name__ == "evenergy.predict.segment_kernels"
    monkeypatch.delitem(sys.modules, "evenergy.predict.segment_kernels", raising=False)
    monkeypatch.setenv("EVENERGY_AOT_DIR", str(built))
    monkeypatch.delenv("EVENERGY_AOT", raising=False)
    assert PS.kernels(10).__name__ == SL.SEGMENTS.name
    assert PS.kernels(SL.AOT_MAX_ROWS + 1).__name__ == "evenergy.predict.segment_kernels"
    monkeypatch.delitem(sys.modules, "evenergy.predict.segment_kernels", raising=False)
    assert PS.kernels(10, routes=True).__name__ == "evenergy.predict.segment_kernels"
    monkeypatch.delitem(sys.modules, "evenergy.predict.segment_kernels", raising=False)
    monkeypatch.setenv("EVENERGY_AOT", "0")
    assert PS.kernels(10).__name__ == "evenergy.predict.segment_kernels"


def test_the_manifest_lists_the_segment_sources(built):
    info = json.loads((Path(built) / (SL.SEGMENTS.name + ".json")).read_text())
    for rel in ("predict/segment_kernels.py", "predict/segment_layout.py", "engine/chain.py"):
        assert rel in info["sources"], rel
