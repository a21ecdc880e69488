"""GeoJSON routes: a LineString or MultiLineString (bare, in a Feature, or the line features of a
FeatureCollection, in order) as the points of one trip.

Coordinates are ``[longitude, latitude]`` or ``[longitude, latitude, elevation_m]`` (RFC 7946, section
3.1.1: WGS84, longitude first). The lines of a MultiLineString or of several features are joined in
order; a point that repeats the last one of the previous line is dropped. Point features (e.g. the
stops of a plan written by ``evenergy plan --out``) are skipped. A feature's ``speed_kmh`` or
``maxspeed`` property (km/h) becomes the speed limit of its points.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evenergy.errors import CycleError

MAX_GEOJSON_BYTES = 200_000_000
"""Largest GeoJSON route read, bytes (a continental route at full resolution is some tens of MB)."""


@dataclass(frozen=True)
class GeoJsonRoute:
    """Points of a GeoJSON route: degrees, elevation in m (NaN where absent), speed limits (km/h or None)."""

    name: str
    lat: np.ndarray
    lon: np.ndarray
    elevation_m: np.ndarray
    limits_kmh: list[float | None]


def _lines(path, obj, where: str, props: dict | None, out: list) -> None:
    if not isinstance(obj, dict):
        raise CycleError(f"{path}, {where}: expected a GeoJSON object, found {type(obj).__name__}")
    t = obj.get("type")
    if t == "FeatureCollection":
        feats = obj.get("features")
        if not isinstance(feats, list):
            raise CycleError(f"{path}, {where}: expected a 'features' list, found {type(feats).__name__}")
        for k, f in enumerate(feats, start=1):
            _lines(path, f, f"feature {k}", None, out)
    elif t == "Feature":
        p = obj.get("properties") or {}
        _lines(path, obj.get("geometry"), where, p if isinstance(p, dict) else {}, out)
    elif t == "LineString":
        out.append((where, obj.get("coordinates"), props or {}))
    elif t == "MultiLineString":
        parts = obj.get("coordinates")
        if not isinstance(parts, list):
            raise CycleError(f"{path}, {where}: expected a list of lines, found {type(parts).__name__}")
        for k, c in enumerate(parts, start=1):
            out.append((f"{where}, line {k}", c, props or {}))
    elif t == "GeometryCollection":
        for k, g in enumerate(obj.get("geometries") or [], start=1):
            _lines(path, g, f"{where}, geometry {k}", props, out)
    elif t in ("Point", "MultiPoint", "Polygon", "MultiPolygon"):
        return
    elif where == "the file":
        raise CycleError(
            f"{path}: expected a GeoJSON LineString, MultiLineString, Feature or FeatureCollection, found type {t!r}"
        )
    else:
        raise CycleError(f"{path}, {where}: expected a GeoJSON geometry, found type {t!r}")


def _limit(props: dict, path: object = "GeoJSON", where: str = "the file") -> float | None:
    """The speed limit (km/h) of a feature's properties; None where it gives none. Text that is not a
    number (OpenStreetMap's ``maxspeed = "none"`` or ``"signals"``) gives none; true or false, or a number
    that is not a speed (zero, negative, NaN), is an error naming the property."""
    for key in ("speed_kmh", "maxspeed", "speed_limit_kmh"):
        if key not in props or props[key] is None:
            continue
        raw = props[key]
        if isinstance(raw, bool):
            raise CycleError(f"{path}, {where}, property '{key}': expected a speed in km/h, found {json.dumps(raw)}")
        try:
            v = float(raw)
        except (TypeError, ValueError):
            continue
        if not (math.isfinite(v) and v > 0):
            if isinstance(raw, str):
                continue
            raise CycleError(f"{path}, {where}, property '{key}': expected a speed > 0 km/h, found {raw!r}")
        return v
    return None


def parse_geojson_route(data, path="GeoJSON", name: str | None = None) -> GeoJsonRoute:
    """The route in a parsed GeoJSON object (see the module documentation)."""
    lines: list = []
    _lines(path, data, "the file", None, lines)
    if not lines:
        raise CycleError(f"{path}: expected a LineString or MultiLineString route, found no line geometry")
    lat: list[float] = []
    lon: list[float] = []
    ele: list[float] = []
    lim: list[float | None] = []
    for where, coords, props in lines:
        if not isinstance(coords, list):
            raise CycleError(f"{path}, {where}: expected a list of coordinates, found {type(coords).__name__}")
        v = _limit(props, path, where)
        for k, c in enumerate(coords, start=1):
            ok = isinstance(c, (list, tuple)) and 2 <= len(c) <= 4
            try:
                xs = [float(x) for x in c] if ok else []
            except (TypeError, ValueError):
                ok = False
            if not ok or not all(math.isfinite(x) for x in xs):
                raise CycleError(
                    f"{path}, {where}, coordinate {k}: expected [longitude, latitude] or "
                    f"[longitude, latitude, elevation_m], found {json.dumps(c)[:80]}"
                )
            x, y = xs[0], xs[1]
            if not (-180.0 <= x <= 180.0 and -90.0 <= y <= 90.0):
                raise CycleError(
                    f"{path}, {where}, coordinate {k}: expected longitude in -180..180 and latitude in -90..90 "
                    f"(GeoJSON puts the longitude first), found [{x:g}, {y:g}]"
                )
            z = xs[2] if len(xs) > 2 else math.nan
            if lat and lat[-1] == y and lon[-1] == x and k == 1:
                continue  # the joint of two consecutive lines
            lat.append(y)
            lon.append(x)
            ele.append(z)
            lim.append(v)
    if len(lat) < 2:
        raise CycleError(f"{path}: expected a route of at least 2 points, found {len(lat)}")
    if name is None:
        name = Path(str(path)).stem
        if isinstance(data, dict):
            props = data.get("properties") if data.get("type") == "Feature" else None
            if isinstance(props, dict) and props.get("name"):
                name = str(props["name"])
    return GeoJsonRoute(str(name), np.array(lat), np.array(lon), np.array(ele), lim)


def read_geojson_route(path) -> GeoJsonRoute:
    """Read a GeoJSON route file (module documentation)."""
    path = Path(path)
    if not path.is_file():
        raise CycleError(f"{path}: GeoJSON file not found")
    if path.stat().st_size > MAX_GEOJSON_BYTES:
        raise CycleError(
            f"{path}: expected a GeoJSON route of at most {MAX_GEOJSON_BYTES} bytes, found {path.stat().st_size}"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise CycleError(f"{path}: expected UTF-8 text, found byte {exc.object[exc.start]:#04x}") from None
    except json.JSONDecodeError as exc:
        raise CycleError(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    except RecursionError:
        raise CycleError(f"{path}: expected a GeoJSON route, found JSON nested too deeply to read") from None
    try:
        return parse_geojson_route(data, path)
    except RecursionError:
        raise CycleError(f"{path}: expected a GeoJSON route, found geometries nested too deeply to read") from None


def read_geojson_trip(path, *, speed_kmh: float | None = None, elevation_window_m: float = 200.0, dem=None):
    """A GeoJSON route as a :class:`evenergy.cycles.gpx.GpxTrip` (untimed: speeds from the features'
    ``speed_kmh``/``maxspeed`` or ``speed_kmh``), elevations from the third coordinate or the DEM."""
    from evenergy.cycles.gpx import trip_from_points

    r = read_geojson_route(path)
    return trip_from_points(
        r.lat,
        r.lon,
        r.elevation_m,
        limits_kmh=r.limits_kmh,
        name=r.name,
        label=str(path),
        speed_kmh=speed_kmh,
        elevation_window_m=elevation_window_m,
        dem=dem,
    )


__all__ = [
    "MAX_GEOJSON_BYTES",
    "GeoJsonRoute",
    "parse_geojson_route",
    "read_geojson_route",
    "read_geojson_trip",
]
