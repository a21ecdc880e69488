"""GeoJSON output of a trip (RFC 7946: longitude, latitude order) with per-point SOC, power and energy."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from evenergy.errors import EvEnergyError
from evenergy.predict import predict_trip
from evenergy.predict.geojson import trip_geojson, write_geojson

# a 3 km route north-east with a 60 m climb, as a GeoJSON LineString (lon, lat, ele)
N = 31
LON = np.linspace(11.50, 11.53, N)
LAT = np.linspace(48.00, 48.01, N)
ELE = 500.0 + 60.0 * np.linspace(0, 1, N)


def _route(tmp_path):
    p = tmp_path / "climb.geojson"
    coords = [[float(a), float(b), float(c)] for a, b, c in zip(LON, LAT, ELE)]
    p.write_text(json.dumps({"type": "LineString", "coordinates": coords}))
    return p


def test_trip_geojson_parses_back(tmp_path):
    pred = predict_trip("renault-zoe-q210", _route(tmp_path), soc0=0.8, speed_kmh=50.0)
    out = write_geojson(trip_geojson(pred), tmp_path / "out.geojson")
    fc = json.loads(out.read_text())
    assert fc["type"] == "FeatureCollection" and len(fc["features"]) == 1
    f = fc["features"][0]
    assert f["type"] == "Feature" and f["geometry"]["type"] == "LineString"
    c = np.array(f["geometry"]["coordinates"])
    # longitude first, within the route's box; ends at the route's ends
    assert c[0, :2].tolist() == pytest.approx([11.50, 48.00]) and c[-1, :2].tolist() == pytest.approx([11.53, 48.01])
    assert np.all((c[:, 0] >= 11.5 - 1e-9) & (c[:, 0] <= 11.53 + 1e-9))
    assert np.all((c[:, 1] >= 48.0 - 1e-9) & (c[:, 1] <= 48.01 + 1e-9))
    assert c[0, 2] == pytest.approx(500.0, abs=0.1) and c[-1, 2] == pytest.approx(560.0, abs=0.1)
    cp = f["properties"]["coordinateProperties"]
    assert set(cp) >= {"soc_pct", "p_batt_kw", "energy_kwh", "distance_km", "time_s", "speed_kmh"}
    assert all(len(v) == len(c) for v in cp.values())
    s = pred.summary
    assert cp["soc_pct"][0] == pytest.approx(80.0, abs=1e-3)
    assert cp["soc_pct"][-1] == pytest.approx(100 * s["soc_end"], abs=1e-4)
    assert cp["energy_kwh"][-1] == pytest.approx(s["energy_kwh"], rel=1e-4)
    assert cp["distance_km"][-1] == pytest.approx(s["distance_km"], rel=1e-6)
    # the SOC falls on the climb, the energy grows; power: the mean of the samples' power times time
    assert np.all(np.diff(cp["distance_km"]) > 0)
    assert f["properties"]["energy_kwh"] == pytest.approx(s["energy_kwh"])
    ts = pred.timeseries
    assert np.max(cp["p_batt_kw"]) == pytest.approx(ts["p_batt_w"].max() / 1000.0, abs=1e-3)


def test_cycle_has_no_coordinates():
    pred = predict_trip("renault-zoe-q210", "udds")
    with pytest.raises(EvEnergyError) as ei:
        trip_geojson(pred)
    assert "has no coordinates" in str(ei.value)


def test_style_and_congestion_keep_the_coordinates(tmp_path):
    pred = predict_trip("renault-zoe-q210", _route(tmp_path), speed_kmh=50.0, congestion=0.5, style=1.3)
    ts = pred.timeseries
    assert {"lat_deg", "lon_deg"} <= set(ts.columns)
    assert ts["lon_deg"].iloc[-1] == pytest.approx(11.53, abs=1e-6)
    assert ts["lat_deg"].iloc[-1] == pytest.approx(48.01, abs=1e-6)


def test_cli_geojson_and_atomic_failure(tmp_path, monkeypatch, capsys):
    from evenergy.cli import main

    def run(*args):
        monkeypatch.setattr(sys, "argv", ["evenergy", *args])
        try:
            main()
            code = 0
        except SystemExit as exc:
            code = exc.code or 0
        o = capsys.readouterr()
        return code, o.out, o.err

    out = tmp_path / "trip.geojson"
    code, o, e = run("predict", str(_route(tmp_path)), "--speed-kmh", "50", "--geojson", str(out))
    assert code == 0, e
    assert json.loads(out.read_text())["features"][0]["geometry"]["type"] == "LineString"
    bad = tmp_path / "x.geojson"
    code, o, e = run("predict", "udds", "--geojson", str(bad))
    assert code != 0 and e.startswith("error: GeoJSON: trip") and not bad.exists()


def test_cli_plan_on_a_geojson_route(tmp_path, monkeypatch, capsys):
    from evenergy.cli import main

    ch = tmp_path / "ch.csv"
    ch.write_text(f"name,lat,lon,power_kw\nA,{LAT[15]:.6f},{LON[15]:.6f},22\n")
    monkeypatch.setattr(
        sys,
        "argv",
        [
            "evenergy",
            "plan",
            str(_route(tmp_path)),
            "--vehicle",
            "renault-zoe-q210",
            "--soc",
            "80",
            "--chargers",
            str(ch),
            "--speed-kmh",
            "50",
            "--json",
        ],
    )
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = exc.code or 0
    o = capsys.readouterr()
    assert code == 0, o.err
    d = json.loads(o.out)
    assert d["stops"] == [] and d["route"] == "climb"
    assert d["totals"]["distance_km"] == pytest.approx(3.0, rel=0.35)
