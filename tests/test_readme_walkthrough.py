"""The owner's walkthrough of README.md runs as written.

The fenced block after ``<!-- owner-walkthrough -->`` is read from README.md, and each command in it is run
by the shell in a fresh temporary folder that sees the repository's ``examples/`` (paths are relative to
the repository root); ``evenergy`` is this checkout's command line. Every command must exit 0, and the
files and numbers it reports must make sense.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MARK = "<!-- owner-walkthrough -->"


def walkthrough_commands() -> list[str]:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    assert MARK in text, "README.md: the walkthrough block is missing"
    m = re.search(re.escape(MARK) + r"\s*```(?:sh|bash|console)?\n(.*?)```", text, re.S)
    assert m, "README.md: expected a fenced block right after the walkthrough mark"
    cmds = [ln.strip() for ln in m.group(1).splitlines() if ln.strip() and not ln.strip().startswith("#")]
    assert cmds and all(c.startswith("evenergy ") for c in cmds)
    return cmds


def test_walkthrough_block_is_found():
    cmds = walkthrough_commands()
    verbs = [c.split()[1] for c in cmds]
    assert verbs == ["import", "calibrate", "predict", "charge", "plan"]


@pytest.mark.slow
def test_readme_walkthrough_runs_as_written(tmp_path):
    (tmp_path / "examples").symlink_to(REPO / "examples", target_is_directory=True)
    bindir = tmp_path / "_bin"
    bindir.mkdir()
    shim = bindir / "evenergy"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m evenergy.cli "$@"\n')
    shim.chmod(0o755)
    env = dict(os.environ)
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO / "src"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["COLUMNS"] = "200"
    outs = {}
    for cmd in walkthrough_commands():
        r = subprocess.run(["bash", "-c", cmd], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=1200)
        assert r.returncode == 0, f"{cmd}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
        assert "Traceback" not in r.stderr
        outs[cmd.split()[1]] = r.stdout
    # import: the four drives
    assert (tmp_path / "my-drives.parquet").is_file() and outs["import"].count("2026-03-") == 4
    # calibrate: a vehicle file and its sidecar, validated on held-out drives
    assert (tmp_path / "my-zoe.toml").is_file() and (tmp_path / "my-zoe.toml.calibration.json").is_file()
    assert "validation with the engine" in outs["calibrate"]
    # predict: plug energy over the AC efficiency, cost at the price
    assert "energy at the plug kWh (AC" in outs["predict"] and "cost at 0.3/kWh" in outs["predict"]
    fc = json.loads((tmp_path / "my-trip.geojson").read_text())
    line = fc["features"][0]
    assert line["geometry"]["type"] == "LineString"
    lon, lat = line["geometry"]["coordinates"][0][:2]
    assert lon == pytest.approx(11.14, abs=1e-3) and lat == pytest.approx(47.84, abs=1e-3)  # lon, lat
    s = line["properties"]
    assert 20 < s["distance_km"] < 35 and s["climb_m"] > 350
    assert s["energy_plug_kwh"] == pytest.approx(s["energy_kwh"] / s["charge_efficiency"])
    assert s["cost"] == pytest.approx(s["energy_plug_kwh"] * 0.30)
    soc = line["properties"]["coordinateProperties"]["soc_pct"]
    assert soc[0] == pytest.approx(80.0, abs=1e-3) and soc[-1] == pytest.approx(100 * s["soc_end"], abs=1e-3)
    # charge: 20 -> 80 % on AC
    assert "cost" in outs["charge"]
    # plan: at least one stop (30 % does not cover the climb with 10 % kept), a trip cost, stops on the map
    assert "stop(s)" in outs["plan"] and "trip cost" in outs["plan"]
    plan = json.loads((tmp_path / "my-plan.geojson").read_text())
    stops = [f for f in plan["features"] if f["properties"].get("kind") == "stop"]
    assert stops and all(f["geometry"]["type"] == "Point" for f in stops)
    assert min(plan["features"][0]["properties"]["coordinateProperties"]["soc_pct"]) >= 10.0 - 1e-6
    # the prose after the block quotes these runs: each figure at the precision it is printed with
    cal = json.loads((tmp_path / "my-zoe.toml.calibration.json").read_text())
    route = plan["features"][0]["properties"]
    stop = stops[0]["properties"]
    quoted = {
        "validation R^2": (r"R\^2 of ([\d.]+)", cal["validation"]["overall"]["r2"]),
        "validation trip-energy error": (
            r"trip-energy error of ([\d.]+) %",
            cal["validation"]["overall"]["trip_energy_median_abs_pct"],
        ),
        "baseline error": (r"baseline: ([\d.]+) %", cal["baseline"]["validation"]["trip_energy_median_abs_pct"]),
        "trip distance": (r"The ([\d.]+) km trip", s["distance_km"]),
        "trip battery energy": (r"takes ([\d.]+) kWh from the battery", s["energy_kwh"]),
        "trip plug energy": (r"([\d.]+) kWh\s+at the plug \(AC", s["energy_plug_kwh"]),
        "trip cost": (r"\), ([\d.]+) at 0\.30 per kWh", s["cost"]),
        "arrival SOC": (r"arrives at ([\d.]+) %", 100 * s["soc_end"]),
        "stop position": (r"post at km ([\d.]+)", stop["distance_km"]),
        "stop arrival SOC": (r"\(([\d.]+) -> [\d.]+ %", 100 * stop["arrival_soc"]),
        "stop departure SOC": (r"-> ([\d.]+) %,", 100 * stop["departure_soc"]),
        "stop minutes": (r"%,\s+([\d.]+) min", stop["charge_time_s"] / 60),
        "stop plug energy": (r"min, ([\d.]+) kWh at the plug", stop["energy_plug_kwh"]),
        "stop cost": (r"at the plug, ([\d.]+)\)", stop["cost"]),
        "home energy": (r"starting charge's ([\d.]+) kWh", route["home_energy_battery_kwh"]),
        "home cost": (r"cost ([\d.]+) at home", route["home_cost"]),
        "whole trip cost": (r"([\d.]+) in all", route["trip_cost"]),
    }
    prose = _walkthrough_prose()
    drift = []
    for what, (pattern, value) in quoted.items():
        m = re.search(pattern, prose)
        assert m, f"README.md walkthrough prose: the sentence quoting the {what} is gone ({pattern})"
        text = m.group(1)
        decimals = len(text.split(".")[1]) if "." in text else 0
        if f"{value:.{decimals}f}" != text:
            drift.append(f"{what}: README {text}, the run {value:.{decimals}f}")
    assert not drift, "README.md walkthrough figures differ from the run: " + "; ".join(drift)


def _walkthrough_prose() -> str:
    """The paragraph after the walkthrough block that says what the commands answer."""
    text = (REPO / "README.md").read_text(encoding="utf-8")
    after = text[text.index(MARK) :].split("```", 2)[2]
    start = after.index("What they answer")
    return " ".join(after[start : after.index("\n\n", start)].split())
