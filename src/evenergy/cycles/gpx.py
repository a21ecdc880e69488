"""GPX tracks and routes as trips: distance, elevation, heading and a speed trace for the engines.

A GPX file (1.0 or 1.1) is read with ``gpxpy``; the points of all its tracks (``<trk>``; or, if it has
none, of its routes, ``<rte>``) are taken in order as one trip. :func:`trip_from_points` applies the same
rules to points from elsewhere (a GeoJSON line, :mod:`evenergy.cycles.geojson`; a router's answer).
Distances and headings are geodesics on the WGS84 ellipsoid (GeographicLib, :func:`geodesic_legs`):
the length of each leg and its initial bearing (degrees clockwise from true north).
:func:`haversine_m` (a sphere of the mean Earth radius) stays for callers that want the sphere.

Speed
-----
* **A timed track** (every point has a ``<time>``): the cumulative distance is read at 1 s steps,
  the speed is its derivative smoothed by a centred moving average of ``smooth_s`` seconds (GPS
  positions jitter by metres; an unsmoothed derivative inflates the accelerations).
* **An untimed track** (a planned route): each leg is driven at the speed given for the point where
  it starts, taken from, in this order, the point's extensions -- an element whose local name is
  ``speed_limit_kmh`` or ``maxspeed`` (km/h, the OpenStreetMap tag name), or ``speed`` (m/s, as in
  Garmin's ``gpxtpx:speed``) -- then the GPX 1.0 ``<speed>`` element (m/s), then the ``speed_kmh``
  argument (``--speed-kmh``); a point without any of these keeps the previous point's speed. The
  trip starts and ends at a standstill and changes speed at ``accel_mps2`` / ``decel_mps2`` (a
  distance-domain speed profile: the largest speed under the limits reachable with those rates).

Elevation
---------
``<ele>`` gives the grade, taken over distance by :func:`evenergy.cycles.grade.grade_from_trace`
(a least-squares slope over ``elevation_window_m`` of road). Points missing an elevation are filled by
interpolation along the distance -- or, given a DEM raster (``dem=``, :mod:`evenergy.cycles.dem`), from the
raster's heights at those points; a track with no elevation at all and no DEM is driven flat, with a
warning that says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from evenergy.bounds import ELEVATION_RANGE_M, TRACE_MAX_SPEED_MPS
from evenergy.cycles.cycle import Cycle
from evenergy.errors import CycleError

EARTH_RADIUS_M = 6_371_008.8
"""Mean Earth radius (IUGG), m."""
DEFAULT_ACCEL_MPS2 = 1.0
"""Acceleration of an untimed route's speed profile, m/s^2: a moderate urban start (WLTC class 3b's
mean positive acceleration is about 0.4 m/s^2, its 95th percentile near 1.0)."""
DEFAULT_DECEL_MPS2 = 1.5
"""Deceleration of an untimed route's speed profile, m/s^2: ordinary service braking."""
DEFAULT_SMOOTH_S = 5.0
DEFAULT_STEP_M = 5.0


@dataclass(frozen=True)
class GpxTrip:
    """A GPX track turned into a speed trace (one row per trace sample)."""

    name: str
    time_s: np.ndarray
    speed_mps: np.ndarray
    grade_rad: np.ndarray
    distance_m: np.ndarray
    elevation_m: np.ndarray
    heading_deg: np.ndarray
    has_elevation: bool
    timed: bool
    warnings: list[str] = field(default_factory=list)
    source: str = ""
    lat_deg: np.ndarray | None = None  # per sample
    lon_deg: np.ndarray | None = None
    point_lat_deg: np.ndarray | None = None  # per point of the input
    point_lon_deg: np.ndarray | None = None
    point_distance_m: np.ndarray | None = None
    point_elevation_m: np.ndarray | None = None  # None for a route driven flat

    def to_trace(self) -> Cycle:
        """The track as a :class:`Cycle` (time, speed and grade)."""
        return Cycle(self.name, self.time_s, self.speed_mps, self.grade_rad, source=self.source)


# ------------------------------------------------------------------------------------------------
# geometry


def haversine_m(lat_deg, lon_deg) -> np.ndarray:
    """Great-circle distance (m) between consecutive points of arrays of latitude and longitude."""
    lat = np.radians(np.asarray(lat_deg, dtype=float))
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    dlat = np.diff(lat)
    dlon = np.diff(lon)
    h = np.sin(dlat / 2) ** 2 + np.cos(lat[:-1]) * np.cos(lat[1:]) * np.sin(dlon / 2) ** 2
    return 2.0 * EARTH_RADIUS_M * np.arcsin(np.sqrt(np.clip(h, 0.0, 1.0)))


def bearing_deg(lat_deg, lon_deg) -> np.ndarray:
    """Initial great-circle bearing (degrees clockwise from north, 0-360) of each leg."""
    lat = np.radians(np.asarray(lat_deg, dtype=float))
    lon = np.radians(np.asarray(lon_deg, dtype=float))
    dlon = np.diff(lon)
    y = np.sin(dlon) * np.cos(lat[1:])
    x = np.cos(lat[:-1]) * np.sin(lat[1:]) - np.sin(lat[:-1]) * np.cos(lat[1:]) * np.cos(dlon)
    return np.degrees(np.arctan2(y, x)) % 360.0


def head_wind_mps(wind_speed_mps, wind_from_deg, heading_deg):
    """Signed head-wind component (> 0 against the car) of a wind blowing FROM a compass bearing.

    A wind from the north (0 deg) meets a car heading north head-on: ``W cos(heading - from)``.
    """
    return np.asarray(wind_speed_mps, dtype=float) * np.cos(np.radians(np.asarray(heading_deg) - wind_from_deg))


# ------------------------------------------------------------------------------------------------
# distance-domain speed profiles (shared with congestion in predict)


def limited_speed_profile(s_m, v_limit_mps, accel_mps2, decel_mps2):
    """Largest speed under ``v_limit_mps`` at each distance that the rates allow (m/s).

    v^2 may grow by at most 2 a ds forwards and fall by at most 2 b ds; the forward and backward passes
    are cumulative minima of ``v_lim^2 -+ 2 a s`` (the min-plus form of the usual two-pass sweep).
    Points with a zero limit (start, end, stops) are reached and left at those rates.
    """
    s = np.asarray(s_m, dtype=float)
    u = np.asarray(v_limit_mps, dtype=float) ** 2
    fwd = np.minimum.accumulate(u - 2.0 * accel_mps2 * s) + 2.0 * accel_mps2 * s
    bwd = np.minimum.accumulate((u + 2.0 * decel_mps2 * s)[::-1])[::-1] - 2.0 * decel_mps2 * s
    return np.sqrt(np.maximum(np.minimum(np.minimum(fwd, bwd), u), 0.0))


def distance_grid(points_m, total_m: float, step_m: float, tol_m: float = 1e-3) -> np.ndarray:
    """The points given plus a regular grid of ``step_m`` over 0..total, without grid points closer
    than ``tol_m`` to a given point (near-coincident points would make steps of no duration)."""
    pts = np.unique(np.asarray(points_m, dtype=float))
    reg = np.arange(0.0, total_m, step_m)
    k = np.clip(np.searchsorted(pts, reg), 1, len(pts) - 1) if len(pts) > 1 else np.zeros(len(reg), int)
    near = np.minimum(np.abs(reg - pts[k - 1 if len(pts) > 1 else 0]), np.abs(reg - pts[k]))
    return np.union1d(pts, reg[near > tol_m])


def trace_from_distance_profile(s_m, v_mps, idle_s=None):
    """Time (s) and speed (m/s) of a trace that drives the speed profile ``v(s)``.

    Each distance step takes 2 ds / (v0 + v1) (speed linear in time over the step); ``idle_s[i]`` > 0
    holds the car at standstill at point ``i`` for that long (the sample is repeated). Returns
    ``(time_s, speed_mps, index)`` with ``index`` the profile point of each trace sample.
    """
    s = np.asarray(s_m, dtype=float)
    v = np.asarray(v_mps, dtype=float)
    ds = np.diff(s)
    vs = v[1:] + v[:-1]
    if np.any((vs <= 0) & (ds > 0)):
        k = int(np.argmax((vs <= 0) & (ds > 0)))
        raise CycleError(f"speed profile: zero speed over the distance step at {s[k]:.1f} m")
    dt = np.where(ds > 0, 2.0 * ds / np.where(vs > 0, vs, 1.0), 0.0)
    keep = np.concatenate([[True], dt > 0])  # coincident points collapse into one
    idle = np.zeros_like(s) if idle_s is None else np.asarray(idle_s, dtype=float)
    t_move = np.concatenate([[0.0], np.cumsum(dt)])
    idle_before = np.concatenate([[0.0], np.cumsum(idle)[:-1]])
    t_arrive = t_move + idle_before
    idx = np.flatnonzero(keep)
    has_idle = idle[idx] > 0
    # a point with idle time appears twice: on arrival and on departure
    rep = np.where(has_idle, 2, 1)
    idx_out = np.repeat(idx, rep)
    t_out = np.repeat(t_arrive[idx], rep)
    first_of = np.cumsum(rep) - 1  # position of the last copy of each point
    t_out[first_of[has_idle]] += idle[idx][has_idle]
    return t_out, v[idx_out], idx_out


# ------------------------------------------------------------------------------------------------
# reading


def _ext_speed_kmh(point) -> float | None:
    """Planned speed at a point from its extensions or GPX 1.0 <speed>, km/h (None if absent)."""
    stack = list(getattr(point, "extensions", None) or [])
    while stack:
        el = stack.pop(0)
        tag = str(el.tag).rsplit("}", 1)[-1].lower()
        text = (el.text or "").strip()
        if text:
            try:
                val = float(text)
            except ValueError:
                val = None
            if val is not None:
                if tag in ("speed_limit_kmh", "maxspeed"):
                    return val
                if tag == "speed":
                    return val * 3.6
        stack.extend(list(el))
    if getattr(point, "speed", None) is not None:
        return float(point.speed) * 3.6
    return None


def _check_points(pts, path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Latitude, longitude and elevation (NaN where absent) of the points; a point with a latitude
    outside -90..90, a longitude outside -180..180 or an elevation that is not a finite number is an
    error naming it (1-based, in track order)."""

    def num(x) -> float:
        try:
            return float(x)
        except (TypeError, ValueError):
            return math.nan

    lat = np.array([num(p.latitude) for p in pts], dtype=float)
    lon = np.array([num(p.longitude) for p in pts], dtype=float)
    ele = np.array([np.nan if p.elevation is None else num(p.elevation) for p in pts], dtype=float)
    for name, x, lo, hi in (("latitude", lat, -90.0, 90.0), ("longitude", lon, -180.0, 180.0)):
        bad = np.flatnonzero(~((x >= lo) & (x <= hi)))
        if bad.size:
            i = int(bad[0])
            raise CycleError(f"{path}, point {i + 1}: expected a {name} within {lo:g}..{hi:g} degrees, found {x[i]:g}")
    given = np.array([p.elevation is not None for p in pts])
    bad = np.flatnonzero(given & ~np.isfinite(ele))
    if bad.size:
        i = int(bad[0])
        raise CycleError(f"{path}, point {i + 1}: expected a finite elevation in metres, found {pts[i].elevation}")
    return lat, lon, ele


def read_gpx(
    path,
    *,
    speed_kmh: float | None = None,
    elevation_window_m: float = 200.0,
    accel_mps2: float = DEFAULT_ACCEL_MPS2,
    decel_mps2: float = DEFAULT_DECEL_MPS2,
    smooth_s: float = DEFAULT_SMOOTH_S,
    step_m: float = DEFAULT_STEP_M,
    dem=None,
) -> GpxTrip:
    """Read a GPX file into a :class:`GpxTrip` (see the module documentation for the rules).

    The points of its tracks (``<trk>``) are taken, or where it has none those of its routes (``<rte>``).
    ``dem``: a raster file (GeoTIFF) whose heights fill the points without ``<ele>``
    (:mod:`evenergy.cycles.dem`).
    """
    import gpxpy
    import gpxpy.gpx

    path = Path(path)
    if not path.is_file():
        raise CycleError(f"{path}: GPX file not found")
    try:
        with open(path, encoding="utf-8") as f:
            g = gpxpy.parse(f)
    except (gpxpy.gpx.GPXException, ValueError, UnicodeDecodeError) as exc:
        raise CycleError(f"{path}: not a readable GPX file ({' '.join(str(exc).split())})") from None
    pts = [p for trk in g.tracks for seg in trk.segments for p in seg.points]
    kind = "track"
    if not pts:
        pts = [p for rte in g.routes for p in rte.points]
        kind = "route"
    if len(pts) < 2:
        raise CycleError(f"{path}: expected a track or route of at least 2 points, found {len(pts)}")
    lat, lon, ele = _check_points(pts, path)
    if kind == "track":
        name = (g.tracks[0].name if g.tracks and g.tracks[0].name else None) or path.stem
    else:
        name = (g.routes[0].name if g.routes and g.routes[0].name else None) or path.stem
    return trip_from_points(
        lat,
        lon,
        ele,
        times=[p.time for p in pts],
        limits_kmh=[_ext_speed_kmh(p) for p in pts],
        name=str(name),
        label=str(path),
        speed_kmh=speed_kmh,
        elevation_window_m=elevation_window_m,
        accel_mps2=accel_mps2,
        decel_mps2=decel_mps2,
        smooth_s=smooth_s,
        step_m=step_m,
        dem=dem,
    )


def geodesic_legs(lat_deg, lon_deg) -> tuple[np.ndarray, np.ndarray]:
    """Length (m) and initial bearing (degrees clockwise from north, 0-360) of each leg between
    consecutive points, on the WGS84 ellipsoid (GeographicLib: C. F. F. Karney, "Algorithms for
    geodesics", J. Geodesy 87 (2013) 43-55)."""
    from geographiclib.geodesic import Geodesic

    geod = Geodesic.WGS84
    la = np.asarray(lat_deg, dtype=float)
    lo = np.asarray(lon_deg, dtype=float)
    n = max(len(la) - 1, 0)
    s = np.empty(n)
    az = np.empty(n)
    mask = Geodesic.DISTANCE | Geodesic.AZIMUTH
    for k in range(n):
        r = geod.Inverse(float(la[k]), float(lo[k]), float(la[k + 1]), float(lo[k + 1]), mask)
        s[k] = r["s12"]
        az[k] = r["azi1"] % 360.0
    return s, az


def trip_from_points(
    lat,
    lon,
    ele=None,
    *,
    times=None,
    limits_kmh=None,
    name: str = "route",
    label: str = "route",
    speed_kmh: float | None = None,
    elevation_window_m: float = 200.0,
    accel_mps2: float = DEFAULT_ACCEL_MPS2,
    decel_mps2: float = DEFAULT_DECEL_MPS2,
    smooth_s: float = DEFAULT_SMOOTH_S,
    step_m: float = DEFAULT_STEP_M,
    dem=None,
    source: str | None = None,
) -> GpxTrip:
    """A :class:`GpxTrip` from points (degrees; elevation in m, NaN where absent), with the rules of the
    module documentation: ``times`` (datetimes, one per point, or None) for a timed track, else
    ``limits_kmh`` (one per point, None where absent) and ``speed_kmh`` for the speed profile.
    ``label`` names the input in messages (a file, a router URL). Distances and headings are geodesics on
    the WGS84 ellipsoid (:func:`geodesic_legs`). ``dem``: a raster whose heights fill the points without
    an elevation (all of them for a track without any)."""
    from evenergy.cycles.grade import MAX_GRADE, grade_from_trace

    lat = np.asarray(lat, dtype=float)
    lon = np.asarray(lon, dtype=float)
    n_pts = len(lat)
    ele = np.full(n_pts, np.nan) if ele is None else np.asarray(ele, dtype=float)
    if n_pts < 2:
        raise CycleError(f"{label}: expected a track or route of at least 2 points, found {n_pts}")
    warnings: list[str] = []
    seg, head_legs = geodesic_legs(lat, lon)
    s_pts = np.concatenate([[0.0], np.cumsum(seg)])
    if s_pts[-1] <= 0:
        raise CycleError(f"{label}: the track does not move (all {n_pts} points at one place)")

    missing = ~np.isfinite(ele)
    if missing.any() and dem is not None:
        from evenergy.cycles.dem import elevation_from_dem

        ele = ele.copy()
        ele[missing] = elevation_from_dem(dem, lat[missing], lon[missing], first_point=np.flatnonzero(missing))
        warnings.append(f"{label}: elevation of {int(missing.sum())} point(s) from the DEM {dem} (bilinear)")
    lo, hi = ELEVATION_RANGE_M
    off = np.isfinite(ele) & ~((ele >= lo) & (ele <= hi))
    if off.any():
        i = int(np.argmax(off))
        raise CycleError(
            f"{label}, point {i + 1}: expected an elevation within {lo:g}..{hi:g} m (the lowest and highest "
            f"roads), found {ele[i]:g}"
        )
    has_ele = bool(np.isfinite(ele).any())
    if not has_ele:
        warnings.append(f"{label}: no elevation in the route and no DEM (--dem FILE.tif): the route is driven flat")
        ele = np.zeros_like(s_pts)
    elif not np.isfinite(ele).all():
        n_miss = int((~np.isfinite(ele)).sum())
        warnings.append(f"{label}: {n_miss} point(s) without elevation, interpolated along the distance")
        ok = np.isfinite(ele)
        ele = np.interp(s_pts, s_pts[ok], ele[ok])

    times = list(times) if times is not None else [None] * n_pts
    timed = all(t is not None for t in times)
    if any(t is not None for t in times) and not timed:
        warnings.append(f"{label}: some points have no time; timestamps ignored, speeds from limits")

    if timed:
        t0 = times[0]
        t_pts = np.array([(t - t0).total_seconds() for t in times], dtype=float)
        back = np.diff(t_pts) < 0
        if back.any():
            i = int(np.argmax(back)) + 1
            raise CycleError(
                f"{label}, point {i + 1}: expected non-decreasing time, found {times[i]} after {times[i - 1]}"
            )
        # several fixes at one instant: keep the last position of that instant
        last = np.concatenate([np.diff(t_pts) > 0, [True]])
        t_u, s_u = t_pts[last], s_pts[last]
        if len(t_u) < 2:
            raise CycleError(f"{label}: expected timestamps spanning some time, found all points at {times[0]}")
        n = int(math.floor(t_u[-1] - t_u[0])) + 1
        tg = t_u[0] + np.arange(n, dtype=float)
        if tg[-1] < t_u[-1]:
            tg = np.append(tg, t_u[-1])
        sg = np.interp(tg, t_u, s_u)
        w = np.diff(sg) / np.diff(tg)
        k = max(1, int(round(smooth_s)))
        if k > 1 and len(w) > k:
            pad = np.concatenate([np.full(k // 2, w[0]), w, np.full(k - 1 - k // 2, w[-1])])
            w = np.convolve(pad, np.ones(k) / k, mode="valid")
        v = np.concatenate([[w[0]], 0.5 * (w[1:] + w[:-1]), [w[-1]]])
        if np.any(v > TRACE_MAX_SPEED_MPS):
            k = int(np.argmax(v > TRACE_MAX_SPEED_MPS))
            i = min(int(np.searchsorted(t_pts, tg[k], side="right")), n_pts - 1)
            raise CycleError(
                f"{label}, point {i + 1}: the track moves at {v[k] * 3.6:.0f} km/h there (averaged over {smooth_s:g} s); "
                f"expected at most {TRACE_MAX_SPEED_MPS * 3.6:g} km/h: a fix in the wrong place, or times in "
                f"another unit"
            )
        time_s = tg - tg[0]
        speed = np.maximum(v, 0.0)
        s_samp = sg
    else:
        raw = [None] * n_pts if limits_kmh is None else list(limits_kmh)
        lim = np.array([np.nan if x is None else float(x) for x in raw], dtype=float)
        if np.isnan(lim).all():
            if speed_kmh is None:
                raise CycleError(
                    f"{label}: the track has no timestamps and no speed limits; give a speed (--speed-kmh)"
                )
            lim[:] = speed_kmh
        else:
            if np.isnan(lim[0]):
                lim[0] = speed_kmh if speed_kmh is not None else lim[np.isfinite(lim)][0]
            if speed_kmh is not None:
                lim = np.where(np.isnan(lim), speed_kmh, lim)
            # forward fill
            idx = np.where(np.isfinite(lim), np.arange(len(lim)), 0)
            lim = lim[np.maximum.accumulate(idx)]
        top_kmh = TRACE_MAX_SPEED_MPS * 3.6
        if not (np.all(lim > 0) and np.all(lim <= top_kmh)):
            i = int(np.argmax(~((lim > 0) & (lim <= top_kmh))))
            raise CycleError(f"{label}, point {i + 1}: expected a speed > 0 and <= {top_kmh:g} km/h, found {lim[i]:g}")
        # distance grid: the points plus a regular step; each leg at the limit of its first point
        grid = distance_grid(s_pts, s_pts[-1], step_m)
        leg = np.clip(np.searchsorted(s_pts, grid, side="right") - 1, 0, len(s_pts) - 2)
        v_lim = lim[leg] / 3.6
        at_pt = np.isin(grid, s_pts)
        prev = lim[np.clip(leg - 1, 0, None)] / 3.6
        v_lim = np.where(at_pt, np.minimum(v_lim, prev), v_lim)
        v_lim[0] = 0.0
        v_lim[-1] = 0.0
        v_prof = limited_speed_profile(grid, v_lim, accel_mps2, decel_mps2)
        time_s, speed, idx = trace_from_distance_profile(grid, v_prof)
        s_samp = grid[idx]

    z = np.interp(s_samp, s_pts, ele)
    leg = np.clip(np.searchsorted(s_pts, s_samp, side="right") - 1, 0, len(s_pts) - 2)
    heading = head_legs[leg]
    grade = grade_from_trace(time_s, speed, z, window_m=elevation_window_m) if has_ele else np.zeros_like(z)
    clipped = np.abs(np.tan(grade)) >= MAX_GRADE * (1.0 - 1e-9)
    if clipped.any():
        share = float(np.sum(np.diff(s_samp)[clipped[1:]]) / max(float(s_samp[-1] - s_samp[0]), 1e-9))
        warnings.append(
            f"{label}: the elevation rises or falls faster than a road over {share:.0%} of the route; its slope "
            f"is held at {MAX_GRADE:.0%} there (an elevation in another unit, or jumps between fixes?)"
        )
    # positions of the samples: linear along each leg between its end points
    f = np.clip((s_samp - s_pts[leg]) / np.where(seg[leg] > 0, seg[leg], 1.0), 0.0, 1.0)
    return GpxTrip(
        name=str(name),
        time_s=time_s,
        speed_mps=speed,
        grade_rad=grade,
        distance_m=s_samp,
        elevation_m=z,
        heading_deg=heading,
        has_elevation=has_ele,
        timed=timed,
        warnings=warnings,
        source=f"file {label}" if source is None else source,
        lat_deg=lat[leg] + f * (lat[leg + 1] - lat[leg]),
        lon_deg=lon[leg] + f * (lon[leg + 1] - lon[leg]),
        point_lat_deg=lat,
        point_lon_deg=lon,
        point_distance_m=s_pts,
        point_elevation_m=ele if has_ele else None,
    )


__all__ = [
    "EARTH_RADIUS_M",
    "DEFAULT_ACCEL_MPS2",
    "DEFAULT_DECEL_MPS2",
    "DEFAULT_SMOOTH_S",
    "DEFAULT_STEP_M",
    "GpxTrip",
    "haversine_m",
    "bearing_deg",
    "head_wind_mps",
    "limited_speed_profile",
    "distance_grid",
    "trace_from_distance_profile",
    "read_gpx",
    "geodesic_legs",
    "trip_from_points",
]
