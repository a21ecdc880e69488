"""A route asked from an OSRM-compatible HTTP server (``--router URL --from LAT,LON --to LAT,LON``).

The request is OSRM's route service (HTTP API v5, http://project-osrm.org/docs/v5.24.0/api/#route-service)::

    GET {URL}/route/v1/driving/{lon},{lat};{lon},{lat}?overview=full&geometries=geojson

and the answer's ``routes[0].geometry`` is read either as a GeoJSON LineString (``geometries=geojson``)
or as an encoded polyline of precision 6 (``geometries=polyline6``; Google's polyline algorithm with
1e-6 degrees). ``routes[0].distance`` (m) and ``duration`` (s) are kept for the record; without a
``speed_kmh`` the trip is driven at the route's mean speed (distance / duration), started and ended at a
standstill. Elevation: an OSRM geometry has none, so a DEM (``dem=``) fills it or the route is driven
flat (with a note saying so).

Every failure is one line naming the router: unreachable (connection refused, DNS, timeout after
``timeout_s``), an HTTP error status, an answer that is not JSON, or no route (``code`` other than
``"Ok"`` or an empty ``routes``). Only the URL given is contacted.
"""

from __future__ import annotations

import json
import math
import socket
import urllib.error
import urllib.parse
import urllib.request

import numpy as np

from evenergy.errors import EvEnergyError

DEFAULT_TIMEOUT_S = 30.0
"""Seconds to wait for the router's answer."""
MAX_ANSWER_BYTES = 100_000_000
"""Largest answer read from a router, bytes."""


class RouterError(EvEnergyError):
    """A router that cannot be reached, answers badly or finds no route."""


def parse_latlon(text: str, option: str = "--from") -> tuple[float, float]:
    """``"48.137,11.575"`` -> ``(48.137, 11.575)`` (latitude first, degrees)."""
    parts = str(text).replace(" ", "").split(",")
    try:
        lat, lon = (float(x) for x in parts)
    except ValueError:
        raise RouterError(f"{option}: expected LAT,LON in degrees (e.g. 48.137,11.575), found {text!r}") from None
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise RouterError(f"{option}: expected a latitude in -90..90 and a longitude in -180..180, found {text!r}")
    return lat, lon


def decode_polyline(text: str, precision: int = 6) -> tuple[np.ndarray, np.ndarray]:
    """Latitudes and longitudes of an encoded polyline (Google's algorithm; OSRM's polyline6 has
    precision 6)."""
    lat, lon = [], []
    index = la = lo = 0
    n = len(text)
    factor = 10.0**precision
    while index < n:
        vals = []
        for _ in range(2):
            shift = result = 0
            while True:
                if index >= n:
                    raise RouterError("router: the encoded polyline ends in the middle of a value")
                b = ord(text[index]) - 63
                index += 1
                result |= (b & 0x1F) << shift
                shift += 5
                if b < 0x20:
                    break
            vals.append(~(result >> 1) if result & 1 else result >> 1)
        la += vals[0]
        lo += vals[1]
        lat.append(la / factor)
        lon.append(lo / factor)
    return np.array(lat), np.array(lon)


def request_route(
    url: str, origin: tuple[float, float], destination: tuple[float, float], *, timeout_s: float = DEFAULT_TIMEOUT_S
) -> dict:
    """Ask the router for a route: ``{"lat", "lon", "distance_m", "duration_s", "url"}`` (module doc)."""
    base = str(url).rstrip("/")
    scheme = urllib.parse.urlsplit(base).scheme
    if scheme not in ("http", "https"):
        raise RouterError(f"router {url}: expected an http:// or https:// URL")
    (la0, lo0), (la1, lo1) = origin, destination
    q = f"{base}/route/v1/driving/{lo0:.6f},{la0:.6f};{lo1:.6f},{la1:.6f}?overview=full&geometries=geojson"
    host = (urllib.parse.urlsplit(base).hostname or "").lower()
    # a router on this machine is asked directly, never through a proxy of the environment
    local = host in ("localhost", "::1") or host.startswith("127.")
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({})) if local else urllib.request.build_opener()
    try:
        with opener.open(q, timeout=timeout_s) as resp:
            body = resp.read(MAX_ANSWER_BYTES + 1)
    except urllib.error.HTTPError as exc:
        # OSRM answers 400 with a JSON body for "NoRoute" / "InvalidQuery"
        try:
            data = json.loads(exc.read(MAX_ANSWER_BYTES).decode("utf-8"))
        except (ValueError, UnicodeDecodeError, OSError):
            raise RouterError(f"router {base}: HTTP {exc.code} {exc.reason}") from None
        _check_code(base, data, f"HTTP {exc.code}")
        raise RouterError(f"router {base}: HTTP {exc.code} {exc.reason}") from None
    except TimeoutError:
        raise RouterError(f"router {base}: no answer within {timeout_s:g} s") from None
    except (urllib.error.URLError, OSError) as exc:
        reason = getattr(exc, "reason", exc)
        if isinstance(reason, (TimeoutError, socket.timeout)):
            raise RouterError(f"router {base}: no answer within {timeout_s:g} s") from None
        raise RouterError(f"router {base}: unreachable ({' '.join(str(reason).split())})") from None
    if len(body) > MAX_ANSWER_BYTES:
        raise RouterError(f"router {base}: the answer exceeds {MAX_ANSWER_BYTES} bytes")
    try:
        data = json.loads(body.decode("utf-8"))
    except (ValueError, UnicodeDecodeError):
        raise RouterError(f"router {base}: expected an OSRM route answer in JSON, found {body[:60]!r}") from None
    _check_code(base, data, "")
    r0 = data["routes"][0]
    if not isinstance(r0, dict):
        raise RouterError(f"router {base}: expected routes[0] to be an object, found {type(r0).__name__}")
    geom = r0.get("geometry")
    if isinstance(geom, dict) and geom.get("type") == "LineString":
        coords = geom.get("coordinates")
        try:
            arr = np.asarray(coords, dtype=float)
        except (TypeError, ValueError):
            raise RouterError(f"router {base}: routes[0].geometry.coordinates is not a list of [lon, lat]") from None
        if arr.ndim != 2 or arr.shape[1] < 2:
            raise RouterError(f"router {base}: routes[0].geometry.coordinates is not a list of [lon, lat]")
        lon, lat = arr[:, 0], arr[:, 1]
    elif isinstance(geom, str):
        lat, lon = decode_polyline(geom, 6)
    else:
        raise RouterError(
            f"router {base}: expected routes[0].geometry as a GeoJSON LineString or a polyline6 string, "
            f"found {type(geom).__name__}"
        )
    if len(lat) < 2 or not (np.all(np.abs(lat) <= 90) and np.all(np.abs(lon) <= 180)):
        raise RouterError(f"router {base}: expected a route geometry of at least 2 points in degrees")

    def num(key):
        v = r0.get(key)
        try:
            x = float(v)
        except (TypeError, ValueError):
            return None
        return x if math.isfinite(x) and x >= 0 else None

    return {"lat": lat, "lon": lon, "distance_m": num("distance"), "duration_s": num("duration"), "url": base}


def _check_code(base: str, data, status: str) -> None:
    if not isinstance(data, dict):
        raise RouterError(f"router {base}: expected a JSON object, found {type(data).__name__}")
    code = data.get("code")
    if code != "Ok":
        msg = " ".join(str(data.get("message") or "").split())
        raise RouterError(
            f"router {base}: no route ({status + ', ' if status else ''}code {code!r}{': ' + msg if msg else ''})"
        )
    routes = data.get("routes")
    if not isinstance(routes, list) or not routes:
        raise RouterError(f"router {base}: no route (the answer holds no routes)")


def router_trip(
    url: str,
    origin,
    destination,
    *,
    speed_kmh: float | None = None,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    elevation_window_m: float = 200.0,
    dem=None,
):
    """The router's route from ``origin`` to ``destination`` ((lat, lon) or ``"LAT,LON"``) as a
    :class:`evenergy.cycles.gpx.GpxTrip` (untimed; the route's mean speed unless ``speed_kmh``)."""
    from evenergy.cycles.gpx import trip_from_points

    o = parse_latlon(origin, "--from") if isinstance(origin, str) else (float(origin[0]), float(origin[1]))
    d = (
        parse_latlon(destination, "--to")
        if isinstance(destination, str)
        else (float(destination[0]), float(destination[1]))
    )
    r = request_route(url, o, d, timeout_s=timeout_s)
    v = speed_kmh
    note = None
    if v is None:
        if r["duration_s"] and r["distance_m"]:
            v = r["distance_m"] / r["duration_s"] * 3.6
            note = f"router {r['url']}: driven at the route's mean speed {v:.0f} km/h (its distance / duration)"
        else:
            raise RouterError(f"router {r['url']}: the answer gives no duration; give a speed (--speed-kmh)")
    g = trip_from_points(
        r["lat"],
        r["lon"],
        None,
        name=f"route {o[0]:.4f},{o[1]:.4f} -> {d[0]:.4f},{d[1]:.4f}",
        label=f"router {r['url']}",
        speed_kmh=v,
        elevation_window_m=elevation_window_m,
        dem=dem,
        source=f"router {r['url']}",
    )
    if note:
        g.warnings.append(note)
    return g


__all__ = [
    "DEFAULT_TIMEOUT_S",
    "MAX_ANSWER_BYTES",
    "RouterError",
    "parse_latlon",
    "decode_polyline",
    "request_route",
    "router_trip",
]
