"""A route from an OSRM-compatible router: a local stand-in on 127.0.0.1 answers OSRM route JSON.

The trip built from its geometry has the geometry's geodesic length (GeographicLib on WGS84, summed here
leg by leg) within 0.5 %; unreachable routers, bad JSON and "no route" answers end in one error line.
"""

from __future__ import annotations

import json
import socket
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlsplit

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from evenergy.predict.router import RouterError, decode_polyline, request_route, router_trip

# a winding 8 km route south of Munich: a meander of latitude against longitude
LON = np.linspace(11.50, 11.60, 81)
LAT = 48.05 + 0.01 * np.sin((LON - 11.50) * 60.0)


def _geodesic_length_m(lat, lon) -> float:
    return sum(
        Geodesic.WGS84.Inverse(float(lat[k]), float(lon[k]), float(lat[k + 1]), float(lon[k + 1]))["s12"]
        for k in range(len(lat) - 1)
    )


def _encode(values, precision=6) -> str:
    """Google's polyline encoding (the reference algorithm), for the stand-in's polyline6 answers."""
    out = []
    prev = [0, 0]
    for lat, lon in values:
        for i, v in enumerate((lat, lon)):
            iv = int(round(v * 10**precision))
            d = iv - prev[i]
            prev[i] = iv
            d = ~(d << 1) if d < 0 else d << 1
            while d >= 0x20:
                out.append(chr((0x20 | (d & 0x1F)) + 63))
                d >>= 5
            out.append(chr(d + 63))
    return "".join(out)


class _Osrm(BaseHTTPRequestHandler):
    mode = "geojson"
    seen: list[str] = []

    def log_message(self, *a):  # quiet
        pass

    def do_GET(self):
        u = urlsplit(self.path)
        type(self).seen.append(self.path)
        q = parse_qs(u.query)
        mode = type(self).mode
        if mode == "slow":
            time.sleep(3.0)
        if mode == "badjson":
            body, status = b"<html>oops</html>", 200
        elif mode == "noroute":
            body, status = json.dumps({"code": "NoRoute", "message": "Impossible route between points"}).encode(), 400
        elif mode == "empty":
            body, status = json.dumps({"code": "Ok", "routes": []}).encode(), 200
        else:
            assert u.path.startswith("/route/v1/driving/")
            assert q.get("overview") == ["full"]
            dist = _geodesic_length_m(LAT, LON)
            geom = (
                _encode(zip(LAT, LON))
                if mode == "polyline6"
                else {"type": "LineString", "coordinates": [[float(x), float(y)] for x, y in zip(LON, LAT)]}
            )
            route = {"geometry": geom, "distance": dist, "duration": dist / (60 / 3.6), "legs": [], "weight": 1.0}
            body, status = json.dumps({"code": "Ok", "routes": [route], "waypoints": []}).encode(), 200
        self.send_response(status)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


class _Server(ThreadingHTTPServer):
    """The stand-in's server: its handler threads are joined when it closes, so that the slow mode's
    late answer (to a client that has timed out) is written, or fails, within its own test; a client gone
    is no error of the server's (its traceback landed in the stderr of whichever test ran next)."""

    daemon_threads = False
    block_on_close = True

    def handle_error(self, request, client_address):
        if isinstance(sys.exc_info()[1], (BrokenPipeError, ConnectionResetError)):
            return
        super().handle_error(request, client_address)


@pytest.fixture
def osrm():
    srv = _Server(("127.0.0.1", 0), _Osrm)
    th = threading.Thread(target=srv.serve_forever, daemon=True)
    th.start()
    _Osrm.mode = "geojson"
    _Osrm.seen = []
    yield f"http://127.0.0.1:{srv.server_address[1]}"
    srv.shutdown()
    srv.server_close()


def test_polyline_decoder_on_the_published_example():
    # Google's polyline documentation: "_p~iF~ps|U_ulLnnqC_mqNvxq`@" is (38.5, -120.2), (40.7, -120.95),
    # (43.252, -126.453) at precision 5
    lat, lon = decode_polyline("_p~iF~ps|U_ulLnnqC_mqNvxq`@", precision=5)
    assert lat.tolist() == pytest.approx([38.5, 40.7, 43.252])
    assert lon.tolist() == pytest.approx([-120.2, -120.95, -126.453])


@pytest.mark.parametrize("mode", ["geojson", "polyline6"])
def test_router_route_becomes_a_trip_of_the_geodesic_length(osrm, mode):
    _Osrm.mode = mode
    g = router_trip(osrm, "48.05,11.50", (48.05, 11.60))
    expected = _geodesic_length_m(LAT, LON)
    assert 7_000 < expected < 10_000
    assert g.distance_m[-1] == pytest.approx(expected, rel=0.005)
    # the speed trace integrates to the same distance (what the engines drive)
    from evenergy.predict.route import trip_from_route

    tp = trip_from_route(g, "router")
    assert tp.distance_m[-1] == pytest.approx(expected, rel=0.005)
    assert tp.lat_deg is not None and len(tp.lat_deg) == len(tp.trace.time_s)
    # the request: the OSRM route service with lon,lat order and a full GeoJSON overview
    path = _Osrm.seen[-1]
    assert path.startswith("/route/v1/driving/11.500000,48.050000;11.600000,48.050000?")
    assert "geometries=geojson" in path
    # no elevation and no DEM: said so
    assert any("driven flat" in w for w in g.warnings)
    # mean speed from the answer's distance / duration: 60 km/h
    assert g.speed_mps.max() == pytest.approx(60 / 3.6, rel=1e-6)


def test_router_prediction_distance(osrm):
    from evenergy.predict import predict_trip
    from evenergy.predict.route import trip_from_route

    tp = trip_from_route(router_trip(osrm, "48.05,11.50", "48.05,11.60"), "router")
    s = predict_trip("renault-zoe-q210", tp, soc0=0.8).summary
    assert s["distance_km"] * 1000 == pytest.approx(_geodesic_length_m(LAT, LON), rel=0.005)
    assert any("driven flat" in n for n in s["notes"])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    "mode, expect",
    [
        ("badjson", "expected an OSRM route answer in JSON"),
        ("noroute", "no route (HTTP 400, code 'NoRoute': Impossible route between points)"),
        ("empty", "no route (the answer holds no routes)"),
        ("slow", "no answer within 0.5 s"),
    ],
)
def test_router_errors_are_one_line(osrm, mode, expect):
    _Osrm.mode = mode
    with pytest.raises(RouterError) as ei:
        request_route(osrm, (48.05, 11.5), (48.05, 11.6), timeout_s=0.5)
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(f"router {osrm}: ") and expect in msg


def test_unreachable_router():
    url = f"http://127.0.0.1:{_free_port()}"
    with pytest.raises(RouterError) as ei:
        request_route(url, (48.05, 11.5), (48.05, 11.6), timeout_s=2.0)
    assert str(ei.value).startswith(f"router {url}: unreachable (")


@pytest.mark.parametrize("bad", ["48.05", "x,y", "95,11", "48.05,11.5,3"])
def test_bad_latlon(bad):
    with pytest.raises(RouterError) as ei:
        router_trip("http://127.0.0.1:9", bad, "48,11")
    assert str(ei.value).startswith("--from: expected")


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


def test_cli_predict_with_router(osrm, monkeypatch, capsys, tmp_path):
    gj = tmp_path / "trip.geojson"
    code, out, err = _run(
        monkeypatch,
        capsys,
        "predict",
        "--router",
        osrm,
        "--from",
        "48.05,11.50",
        "--to",
        "48.05,11.60",
        "--price-per-kwh",
        "0.30",
        "--json",
        "--geojson",
        str(gj),
    )
    assert code == 0, err
    s = json.loads(out)
    assert s["distance_km"] * 1000 == pytest.approx(_geodesic_length_m(LAT, LON), rel=0.005)
    assert s["cost"] == pytest.approx(s["energy_plug_kwh"] * 0.30)
    fc = json.loads(gj.read_text())
    coords = np.array(fc["features"][0]["geometry"]["coordinates"])
    # RFC 7946: longitude first
    assert coords[:, 0].min() == pytest.approx(11.50, abs=1e-6) and coords[:, 0].max() == pytest.approx(11.60, abs=1e-6)
    assert np.all(np.abs(coords[:, 1] - 48.05) <= 0.0101)


def test_cli_router_errors(monkeypatch, capsys):
    url = f"http://127.0.0.1:{_free_port()}"
    code, out, err = _run(monkeypatch, capsys, "predict", "--router", url, "--from", "48.05,11.5", "--to", "48.05,11.6")
    assert code != 0 and err.strip().count("\n") == 0 and err.startswith("error: router ")
    code, out, err = _run(monkeypatch, capsys, "predict", "--router", url, "--from", "48.05,11.5")
    assert code != 0 and "--router: expected --router URL with --from LAT,LON and --to LAT,LON" in err


def test_cli_plan_with_router(osrm, monkeypatch, capsys, tmp_path):
    ch = tmp_path / "ch.csv"
    # a 22 kW post by the route, 3 km in
    ch.write_text(f"name,lat,lon,power_kw,price_per_kwh\nP,{LAT[24]:.6f},{LON[24]:.6f},22,0.4\n")
    out = tmp_path / "plan.geojson"
    code, o, e = _run(
        monkeypatch,
        capsys,
        "plan",
        "--router",
        osrm,
        "--from",
        "48.05,11.50",
        "--to",
        "48.05,11.60",
        "--vehicle",
        "renault-zoe-q210",
        "--soc",
        "12",
        "--min-arrival-soc",
        "10",
        "--chargers",
        str(ch),
        "--price-per-kwh",
        "0.3",
        "--json",
        "--out",
        str(out),
    )
    assert code == 0, e
    d = json.loads(o)
    # 12 % of 22 kWh less a 10 % reserve is 0.44 kWh: not enough for 8 km, one stop at P
    assert [s["name"] for s in d["stops"]] == ["P"]
    t = d["totals"]
    assert t["home_price_per_kwh"] == 0.3 and t["trip_cost"] == pytest.approx(t["cost"] + t["home_cost"])
    fc = json.loads(out.read_text())
    assert fc["features"][0]["geometry"]["coordinates"][0] == pytest.approx([11.50, 48.05])
    assert "driven flat" in e
