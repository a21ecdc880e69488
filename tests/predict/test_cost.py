"""Energy at the plug and cost of a trip, a range and a charging plan, checked by hand:
plug energy = battery energy / charger efficiency, cost = plug energy x price."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from evenergy.predict import plan_route, predict_range, predict_trip
from evenergy.predict.charging import ChargingError
from evenergy.predict.plan import Charger, Route
from evenergy.vehicle.spec import load_vehicle

ZOE = "renault-zoe-q210"


def test_trip_plug_energy_and_cost_by_hand():
    spec = load_vehicle(ZOE)
    ac, dc = spec.charging_ac_efficiency, spec.charging_dc_efficiency
    assert 0.7 < ac < 1.0 and 0.7 < dc < 1.0
    s = predict_trip(ZOE, "wltc3b", soc0=0.8, price_per_kwh=0.25).summary
    e = s["energy_kwh"]
    assert s["energy_plug_kwh"] == pytest.approx(e / ac, rel=1e-12)
    assert s["cost"] == pytest.approx(e / ac * 0.25, rel=1e-12)
    assert s["charge_efficiency"] == ac and s["price_per_kwh"] == 0.25
    s_dc = predict_trip(ZOE, "wltc3b", soc0=0.8, price_per_kwh=0.59, charge_mode="dc").summary
    assert s_dc["energy_plug_kwh"] == pytest.approx(e / dc, rel=1e-12)
    assert s_dc["cost"] == pytest.approx(e / dc * 0.59, rel=1e-12)
    none = predict_trip(ZOE, "wltc3b", soc0=0.8).summary
    assert none["cost"] is None and none["energy_plug_kwh"] == pytest.approx(e / ac)


def test_trip_that_gains_energy_costs_nothing():
    # a long descent: the battery is charged on the way, nothing to buy back
    n = 200
    t = np.arange(n, dtype=float)
    from evenergy.cycles.cycle import Cycle

    c = Cycle("descent", t, np.full(n, 15.0), np.full(n, -0.08))
    s = predict_trip(ZOE, c, soc0=0.5, price_per_kwh=0.3).summary
    assert s["energy_kwh"] < 0
    assert s["energy_plug_kwh"] == 0.0 and s["cost"] == 0.0


@pytest.mark.parametrize("price", [-0.1, float("nan"), "x"])
def test_bad_price(price):
    with pytest.raises(ChargingError) as ei:
        predict_trip(ZOE, "udds", price_per_kwh=price)
    assert "price_per_kwh" in str(ei.value)


def test_range_plug_energy_and_cost_by_hand():
    spec = load_vehicle(ZOE)
    r = predict_range(ZOE, soc0=0.9, reserve=0.1, speed_kmh=90.0, price_per_kwh=0.30)
    d = r.summary
    # the range spends the energy between 90 % and 10 %: about 80 % of the usable capacity
    assert r.energy_kwh == pytest.approx(0.8 * spec.battery_capacity_kwh, rel=0.03)
    assert d["energy_plug_kwh"] == pytest.approx(r.energy_kwh / spec.charging_ac_efficiency, rel=1e-12)
    assert d["cost"] == pytest.approx(d["energy_plug_kwh"] * 0.30, rel=1e-12)
    assert d["cost_per_100km"] == pytest.approx(d["cost"] / r.range_km * 100.0, rel=1e-12)


def _route():
    lon = np.linspace(11.0, 13.0, 41)  # about 149 km along 48 N
    return Route.from_points(np.full(41, 48.0), lon, speed_kmh=100.0, name="hand-built")


def test_plan_costs_per_stop_and_home_tariff_by_hand():
    spec = load_vehicle("peugeot-e208")
    cap = spec.battery_capacity_kwh
    route = _route()
    energy = np.diff(route.distance_m) / 1000.0 * 0.2  # 0.2 kWh/km: about 29.8 kWh
    ch = [
        Charger("fast", 48.0, float(route.lon[10]), 150.0, "dc", price_per_kwh=0.59),
        Charger("slow", 48.0, float(route.lon[25]), 50.0, "dc"),  # no price: the default
    ]
    p = plan_route(
        spec, route, ch, 0.30, 0.10, energy=energy, price_per_kwh=0.45, home_price_per_kwh=0.20, max_detour_km=1.0
    )
    assert p.stops
    total_cost = 0.0
    for st in p.stops:
        e_b = cap * (st["departure_soc"] - st["arrival_soc"])
        assert st["energy_battery_kwh"] == pytest.approx(e_b, rel=1e-9)
        assert st["energy_plug_kwh"] == pytest.approx(e_b / spec.charging_dc_efficiency, rel=1e-9)
        price = 0.59 if st["name"] == "fast" else 0.45
        assert st["price_per_kwh"] == price
        assert st["cost"] == pytest.approx(e_b / spec.charging_dc_efficiency * price, rel=1e-9)
        total_cost += st["cost"]
    t = p.totals
    assert t["cost"] == pytest.approx(total_cost, rel=1e-12)
    home_b = cap * (0.30 - t["arrival_soc"])
    assert t["home_energy_battery_kwh"] == pytest.approx(max(home_b, 0.0), rel=1e-9)
    assert t["home_energy_plug_kwh"] == pytest.approx(max(home_b, 0.0) / spec.charging_ac_efficiency, rel=1e-9)
    assert t["home_cost"] == pytest.approx(t["home_energy_plug_kwh"] * 0.20, rel=1e-12)
    assert t["trip_cost"] == pytest.approx(total_cost + t["home_cost"], rel=1e-12)
    # the energy bought on the way plus the home refill is the trip's energy at the battery
    assert t["energy_battery_charged_kwh"] + home_b == pytest.approx(t["energy_kwh"], rel=1e-6)


def test_plan_geojson_profile():
    spec = load_vehicle("peugeot-e208")
    route = _route()
    energy = np.diff(route.distance_m) / 1000.0 * 0.2
    ch = [Charger("fast", 48.0, float(route.lon[10]), 150.0, "dc", price_per_kwh=0.59)]
    p = plan_route(spec, route, ch, 0.30, 0.10, energy=energy, max_detour_km=1.0)
    gj = json.loads(json.dumps(p.to_geojson()))
    line = gj["features"][0]
    cp = line["properties"]["coordinateProperties"]
    n = len(line["geometry"]["coordinates"])
    assert all(len(v) == n for v in cp.values())
    assert line["geometry"]["coordinates"][0] == [11.0, 48.0]  # lon, lat
    soc = np.array(cp["soc_pct"])
    assert soc[0] == pytest.approx(30.0)
    assert soc[-1] == pytest.approx(100 * p.totals["arrival_soc"], abs=1e-6)
    assert soc.min() >= 10.0 - 1e-6
    # the charge: the SOC rises once, at the stop
    assert int(np.sum(np.diff(soc) > 0)) == 1
    # cumulative energy: the route energy at the end (no detour: the charger is on the route)
    assert cp["energy_kwh"][-1] == pytest.approx(float(np.sum(energy)), rel=1e-9)
    # power of a section = its energy over its time
    assert cp["p_batt_kw"][0] == pytest.approx(energy[0] / route.duration_s[0] * 3600.0, rel=1e-9)
    stops = [f for f in gj["features"] if f["properties"].get("kind") == "stop"]
    assert len(stops) == len(p.stops) and stops[0]["geometry"]["type"] == "Point"


def _run(monkeypatch, capsys, *args):
    from evenergy.cli import main

    monkeypatch.setattr(sys, "argv", ["evenergy", *args])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = exc.code or 0
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_predict_and_range_cost(monkeypatch, capsys):
    spec = load_vehicle(ZOE)
    code, out, err = _run(monkeypatch, capsys, "predict", "wltc3b", "--soc", "80", "--price-per-kwh", "0.3", "--json")
    assert code == 0, err
    s = json.loads(out)
    assert s["cost"] == pytest.approx(s["energy_kwh"] / spec.charging_ac_efficiency * 0.3)
    code, out, err = _run(monkeypatch, capsys, "predict", "wltc3b", "--soc", "80", "--price-per-kwh", "0.3")
    assert code == 0 and "energy at the plug kWh (AC" in out and "cost at 0.3/kWh" in out
    code, out, err = _run(monkeypatch, capsys, "range", "--soc", "80", "--price-per-kwh", "0.3")
    assert code == 0 and "kWh at the plug" in out and "per 100 km" in out
    code, out, err = _run(monkeypatch, capsys, "range", "--soc", "80", "--price-per-kwh", "0.3", "--json")
    d = json.loads(out)
    assert d["cost"] == pytest.approx(d["energy_kwh"] / spec.charging_ac_efficiency * 0.3)
    code, out, err = _run(monkeypatch, capsys, "predict", "wltc3b", "--charge-mode", "solar")
    assert code != 0 and "--charge-mode: expected ac or dc" in err
