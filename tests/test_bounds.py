"""The one table of condition bounds, and every validator reading it."""

import math

import numpy as np
import pandas as pd
import pytest

from evenergy import bounds
from evenergy.bounds import BOUNDS, check, check_column
from evenergy.errors import GridError, SimulationError

ZOE = "renault-zoe-q210"


def test_table_rows_are_well_formed():
    for name, b in BOUNDS.items():
        assert b.lo < b.hi, name
        assert b.text and isinstance(b.unit, str), name
        assert "\n" not in b.expected


def test_inclusive_flags_and_finiteness():
    slope = BOUNDS["slope_deg"]  # (-45, 45) exclusive
    assert list(slope.ok([-45.0, -44.9, 0.0, 44.9, 45.0])) == [False, True, True, True, False]
    speed = BOUNDS["speed_kmh"]  # (0, 400]
    assert list(speed.ok([0.0, 0.1, 400.0, 400.1])) == [False, True, True, False]
    length = BOUNDS["length_m"]  # [0, inf): a value must be finite
    assert list(length.ok([0.0, 1e12, math.inf, math.nan, -1.0])) == [True, True, False, False, False]


def test_check_message_names_place_field_unit_and_value():
    with pytest.raises(SimulationError) as e:
        check("temp_c", 80.0, where="condition")
    msg = str(e.value)
    assert msg == "condition 'temp_c': expected an ambient temperature in [-60, 70] C, found 80 C"
    with pytest.raises(SimulationError, match=r"'soc0': expected .*\(0\.\.100 %\), found 1\.2 \(120 %\)"):
        check("soc0", 1.2)
    with pytest.raises(GridError, match="'wind_mps': expected a head-wind component within \\+-100 m/s"):
        check("wind_mps", 150.0, error=GridError)
    with pytest.raises(SimulationError, match="found 'x'"):
        check("payload_kg", "x")
    assert check("payload_kg", 0.0) == 0.0


def test_check_column_names_the_first_bad_row():
    with pytest.raises(SimulationError) as e:
        check_column("crr", [0.01, np.nan, 0.5], where="scenarios", allow_nan=True)
    assert str(e.value).startswith("scenarios, row 3, column 'crr': expected a rolling-resistance coefficient")
    check_column("crr", [0.01, np.nan], where="scenarios", allow_nan=True)
    with pytest.raises(SimulationError, match="row 2"):
        check_column("crr", [0.01, np.nan], where="scenarios")


def test_limits_array_for_compiled_checks():
    """The closed intervals of the compiled check accept exactly what Bound.ok accepts, at and next to
    each end (inclusive and exclusive), at the infinities and at NaN, for every bound of the table."""
    names = list(BOUNDS)
    lim = bounds.limits(names)
    assert lim.shape == (len(names), 2)
    assert bounds.limits(["speed_kmh"])[0].tolist() == [np.nextafter(0.0, 1.0), 400.0]  # (0, 400]
    for (lo, hi), name in zip(lim, names):
        b = BOUNDS[name]
        probes = [np.nan, np.inf, -np.inf, 0.0, 1.0, -1.0]
        for end in (b.lo, b.hi):
            if np.isfinite(end):
                probes += [end, np.nextafter(end, np.inf), np.nextafter(end, -np.inf)]
        x = np.array(probes)
        with np.errstate(invalid="ignore"):
            assert np.array_equal((x >= lo) & (x <= hi), b.ok(x)), name


def test_every_validator_uses_the_table(monkeypatch):
    """Narrow one bound in the table: Conditions, simulate_batch, predict_segments and the compiled
    segment check all follow it."""
    from evenergy.engine import Conditions, simulate_batch
    from evenergy.predict import predict_segments

    narrow = bounds.Bound(-10.0, 15.0, "C", "an ambient temperature")
    monkeypatch.setitem(BOUNDS, "temp_c", narrow)
    with pytest.raises(SimulationError, match=r"condition 'temp_c': expected .*\[-10, 15\] C, found 20 C"):
        Conditions(temp_c=20.0).validate()
    with pytest.raises(SimulationError, match=r"scenarios, row 1, column 'temp_c': .*\[-10, 15\] C"):
        simulate_batch(ZOE, pd.DataFrame({"cycle": ["udds"], "temp_c": [20.0]}))
    seg = pd.DataFrame({"length_m": [100.0, 100.0], "speed_kmh": [50.0, 50.0], "grade_pct": [0.0, 0.0]})
    seg["temp_c"] = [5.0, 20.0]
    with pytest.raises(SimulationError, match=r"segments, row 2, column 'temp_c': .*\[-10, 15\] C, found 20 C"):
        predict_segments(seg, ZOE)
    monkeypatch.setitem(BOUNDS, "grade_pct", bounds.Bound(-5.0, 5.0, "%", "a segment grade"))
    seg = pd.DataFrame({"length_m": [100.0], "speed_kmh": [50.0], "grade_pct": [6.0]})
    # the default ambient 20 C is outside the narrowed temperature table, and is refused as such
    with pytest.raises(SimulationError, match=r"segments 'temp_c': expected .*\[-10, 15\] C, found 20 C"):
        predict_segments(seg, ZOE)
    with pytest.raises(SimulationError, match=r"row 1, column 'grade_pct': expected a segment grade within \+-5 %"):
        predict_segments(seg, ZOE, temp_c=5.0)


def test_grid_reads_the_same_bounds():
    from evenergy.dataset.grid import _RANGE_KEYS

    for k in ("wind_mps", "slope_deg", "crr"):
        b = BOUNDS[k]
        assert _RANGE_KEYS[k][:4] == (b.lo, b.hi, b.lo_inclusive, b.hi_inclusive)
