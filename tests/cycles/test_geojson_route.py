"""GeoJSON routes: LineString, MultiLineString, Feature and FeatureCollection, longitude first (RFC 7946);
hostile files end in one error line naming the file and the feature or coordinate."""

from __future__ import annotations

import json

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from evenergy.cycles.geojson import read_geojson_route, read_geojson_trip
from evenergy.errors import CycleError

COORDS = [[11.50, 48.00, 500.0], [11.51, 48.00, 510.0], [11.52, 48.005, 530.0], [11.53, 48.01, 520.0]]


def _w(tmp_path, obj, name="r.geojson"):
    p = tmp_path / name
    p.write_text(json.dumps(obj) if not isinstance(obj, str) else obj, encoding="utf-8")
    return p


def _length(coords):
    return sum(Geodesic.WGS84.Inverse(a[1], a[0], b[1], b[0])["s12"] for a, b in zip(coords[:-1], coords[1:]))


@pytest.mark.parametrize(
    "obj",
    [
        {"type": "LineString", "coordinates": COORDS},
        {"type": "Feature", "properties": {"name": "climb"}, "geometry": {"type": "LineString", "coordinates": COORDS}},
        {"type": "MultiLineString", "coordinates": [COORDS[:2], COORDS[1:]]},  # the joint point once
        {
            "type": "FeatureCollection",
            "features": [
                {"type": "Feature", "properties": {}, "geometry": {"type": "Point", "coordinates": [11.5, 48.0]}},
                {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": COORDS[:3]}},
                {"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": COORDS[2:]}},
            ],
        },
    ],
)
def test_forms_of_a_route(tmp_path, obj):
    r = read_geojson_route(_w(tmp_path, obj))
    assert r.lon.tolist() == [c[0] for c in COORDS]  # longitude first in the file
    assert r.lat.tolist() == [c[1] for c in COORDS]
    assert r.elevation_m.tolist() == [c[2] for c in COORDS]
    g = read_geojson_trip(_w(tmp_path, obj), speed_kmh=50.0)
    assert g.distance_m[-1] == pytest.approx(_length(COORDS), rel=1e-9)
    assert g.has_elevation and g.elevation_m.max() == pytest.approx(530.0, abs=1.0)


def test_two_dimensional_route_is_flat_with_a_note(tmp_path):
    g = read_geojson_trip(_w(tmp_path, {"type": "LineString", "coordinates": [c[:2] for c in COORDS]}), speed_kmh=50)
    assert not g.has_elevation and any("driven flat" in w for w in g.warnings)


def test_speed_property_sets_the_limits(tmp_path):
    obj = {
        "type": "Feature",
        "properties": {"maxspeed": 30},
        "geometry": {"type": "LineString", "coordinates": COORDS},
    }
    g = read_geojson_trip(_w(tmp_path, obj))
    assert g.speed_mps.max() == pytest.approx(30 / 3.6)


@pytest.mark.parametrize(
    "obj, expect",
    [
        ("{not json", "not valid JSON (line 1"),
        ({"type": "Polygonz"}, "expected a GeoJSON LineString, MultiLineString, Feature or FeatureCollection"),
        ({"type": "LineString", "coordinates": [[11.5, 48.0]]}, "at least 2 points, found 1"),
        ({"type": "LineString", "coordinates": [[11.5, 48.0], [48.0, 191.0]]}, "coordinate 2: expected longitude"),
        ({"type": "LineString", "coordinates": [[11.5, 48.0], ["a", 48.0]]}, "coordinate 2: expected [longitude,"),
        ({"type": "LineString", "coordinates": [[11.5, 48.0], [11.6, float("nan")]]}, "coordinate 2"),
        ({"type": "FeatureCollection", "features": [{"type": "Feature", "geometry": {"type": "Point"}}]}, "no line"),
        ({"type": "FeatureCollection", "features": "x"}, "expected a 'features' list"),
    ],
)
def test_hostile_geojson(tmp_path, obj, expect):
    p = _w(tmp_path, obj)
    with pytest.raises(CycleError) as ei:
        read_geojson_trip(p, speed_kmh=50)
    msg = str(ei.value)
    assert "\n" not in msg and msg.startswith(str(p)) and expect in msg


def test_binary_file(tmp_path):
    p = tmp_path / "b.geojson"
    p.write_bytes(b"\xff\xfe\x00\x01" * 10)
    with pytest.raises(CycleError) as ei:
        read_geojson_route(p)
    assert "expected UTF-8 text" in str(ei.value)


def test_gpx_route_element(tmp_path):
    """A GPX <rte> (a planned route) reads like a track."""
    from evenergy.cycles.gpx import read_gpx

    pts = "".join(f'<rtept lat="{c[1]}" lon="{c[0]}"><ele>{c[2]}</ele></rtept>' for c in COORDS)
    p = tmp_path / "r.gpx"
    p.write_text(
        '<?xml version="1.0"?><gpx version="1.1" creator="t" xmlns="http://www.topografix.com/GPX/1/1">'
        f"<rte><name>planned</name>{pts}</rte></gpx>"
    )
    g = read_gpx(p, speed_kmh=40)
    assert g.name == "planned" and g.distance_m[-1] == pytest.approx(_length(COORDS), rel=1e-9)
    assert np.allclose(g.point_elevation_m, [c[2] for c in COORDS])
