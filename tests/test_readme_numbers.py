"""The numbers the README quotes are the numbers the tool prints (or BENCHMARKS.md records).

Each quoted figure is found in the README by the sentence that carries it, recomputed with the tool
(or read from BENCHMARKS.md, which `make bench` writes), and compared at the precision the README prints
it with: a README figure that drifts from the tool fails here. A sentence that is reworded so that its
pattern no longer matches fails too, so the check cannot silently stop checking.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
BENCHMARKS = (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8")

#: README label of the cycle table -> cycle name
CYCLES = {
    "ECE-15": "ece15",
    "EUDC": "eudc",
    "NEDC": "nedc",
    "UDDS": "udds",
    "FTP-75": "ftp75",
    "HWFET": "hwfet",
    "US06": "us06",
    "WLTC 1": "wltc1",
    "WLTC 2": "wltc2",
    "WLTC 3a": "wltc3a",
    "WLTC 3b": "wltc3b",
}


def _decimals(text: str) -> int:
    return len(text.split(".")[1]) if "." in text else 0


def _same_at_precision(quoted: str, value: float) -> bool:
    """``value`` printed with as many decimals as ``quoted`` is ``quoted``."""
    return f"{float(value):.{_decimals(quoted)}f}" == quoted.replace(",", "")


def test_precision_rule():
    assert _same_at_precision("96.1", 96.14) and not _same_at_precision("96.1", 96.62)
    assert _same_at_precision("13.5", 13.46) and not _same_at_precision("13.5", 16.0)
    assert _same_at_precision("70", 70.4) and not _same_at_precision("70", 39.2)


def _cycle_table() -> list[tuple[str, str, str]]:
    block = README[README.index("| cycle | backward Wh/km | forward Wh/km |") :]
    rows = re.findall(r"^\| ([^|]+?) \| ([\d.]+) \| ([\d.]+) \|$", block, re.M)
    assert len(rows) == len(CYCLES), rows
    return rows


@pytest.mark.slow
def test_readme_cycle_consumption_matches_simulate():
    from evenergy.engine.simulation import simulate

    for label, backward, forward in _cycle_table():
        name = CYCLES[label]
        b = simulate("renault-zoe-q210", name, "backward").summary["consumption_wh_per_km"]
        f = simulate("renault-zoe-q210", name, "forward").summary["consumption_wh_per_km"]
        assert _same_at_precision(backward, b), f"README {label} backward {backward} Wh/km, the tool prints {b:.2f}"
        assert _same_at_precision(forward, f), f"README {label} forward {forward} Wh/km, the tool prints {f:.2f}"


def _benchmark_numbers() -> list[float]:
    """Every number in BENCHMARKS.md, with ``M`` (million) read as such and in millions too."""
    out = []
    for m in re.finditer(r"(\d[\d,]*(?:\.\d+)?(?:e[+-]?\d+)?)\s*(M\b|x\b)?", BENCHMARKS):
        v = float(m.group(1).replace(",", ""))
        out.append(v)
        if m.group(2) == "M":
            out.append(v * 1e6)
        if v >= 1e5:
            out.append(v / 1e6)
    return out


SPEED_SENTENCES = [
    (r"the backward engine runs\s+(\d+) million vehicle-seconds", "backward engine throughput (millions)"),
    (r"\((\d+)x FASTSim", "backward engine vs FASTSim"),
    (r"the forward engine ([\d.]+) million", "forward engine throughput (millions)"),
    (r"million \((\d+)x\); segment", "forward engine vs FASTSim"),
    (r"segment prediction does (\d+) million", "segments per second (millions)"),
    (r"\((\d+)x RouteE", "segments vs RouteE"),
    (r"streams at ([\d.]+) million rows per second", "dataset rows per second (millions)"),
    (r"within ([\d.]+) GiB", "dataset build memory"),
    (r"`evenergy reproduce` takes ([\d.]+) s", "reproduce time"),
    (r"\(([\d.]+) s with `--quick`\)", "reproduce --quick time"),
    (r"starts and finishes in\s+([\d.]+) s", "simulate start-up"),
]


@pytest.mark.parametrize("pattern, what", SPEED_SENTENCES)
def test_readme_speed_figures_are_in_benchmarks(pattern, what):
    speed = README[README.index("## Speed") :]
    m = re.search(pattern, speed)
    assert m, f"README ## Speed: the sentence of the {what} is gone (pattern {pattern!r})"
    quoted = m.group(1)
    assert any(_same_at_precision(quoted, v) for v in _benchmark_numbers()), (
        f"README quotes {quoted} for the {what}; BENCHMARKS.md has no such figure at that precision"
    )


#: README sentence -> (mech source, which record, key, scale); the run of `evenergy calibrate ... --split odd-even`
CALIBRATION_SENTENCES = [
    (r"battery-power R\^2 ([\d.]+) over all modes", "speed", "validation", "r2"),
    (r"over all modes and ([\d.]+) in\s+traction", "speed", "validation", "r2_traction"),
    (r"traction, median trip-energy error ([\d.]+) %", "speed", "validation", "trip_energy_median_abs_pct"),
    (r"error [\d.]+ % \(largest ([\d.]+) %\), against", "speed", "validation", "trip_energy_max_abs_pct"),
    (r"against ([\d.]+) / [\d.]+ / [\d.]+ % for a plain", "speed", "baseline", "r2"),
    (r"against [\d.]+ / ([\d.]+) / [\d.]+ % for a plain", "speed", "baseline", "r2_traction"),
    (r"against [\d.]+ / [\d.]+ / ([\d.]+) % for a plain", "speed", "baseline", "trip_energy_median_abs_pct"),
    (r"reaches\s+R\^2 ([\d.]+),", "torque", "validation", "r2"),
    (r"reaches\s+R\^2 [\d.]+, ([\d.]+) in traction", "torque", "validation", "r2_traction"),
    (r"in traction, median ([\d.]+) %", "torque", "validation", "trip_energy_median_abs_pct"),
    (r"in traction, median [\d.]+ % \(largest ([\d.]+) %\)", "torque", "validation", "trip_energy_max_abs_pct"),
]


@pytest.fixture(scope="module")
def tum_calibrations(shared_data):
    from evenergy.realworld.calibration import calibrate

    files = sorted((shared_data / "bmw_i3_tum").glob("Trip*.csv"))
    if not files:
        pytest.skip(f"data {shared_data / 'bmw_i3_tum'} is absent")
    out = {}
    for source in ("speed", "torque"):
        res = calibrate(files, "bmw-i3-60ah", split="odd-even", mech_source=source)
        out[source] = {"validation": res.validation.overall, "baseline": res.baseline["validation"]}
    return out


@pytest.mark.slow
@pytest.mark.requires_shared_data("bmw_i3_tum")
def test_readme_calibration_figures_match_calibrate(tum_calibrations):
    """The README's TUM calibration paragraph quotes what `evenergy calibrate --split odd-even` gives."""
    text = " ".join(README[README.index("Calibrating the `bmw-i3-60ah` preset") :].split())
    drift = []
    for pattern, source, record, key in CALIBRATION_SENTENCES:
        m = re.search(pattern, text)
        assert m, f"README calibration paragraph: the sentence of {source} {record} {key} is gone ({pattern!r})"
        value = tum_calibrations[source][record][key]
        if not _same_at_precision(m.group(1), value):
            drift.append(f"{source} {record} {key}: README {m.group(1)}, calibrate {value:.4g}")
    assert not drift, "README calibration figures differ from the tool: " + "; ".join(drift)
