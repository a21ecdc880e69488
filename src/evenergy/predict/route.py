"""A trip ready for the engines (:class:`Trip`, :func:`load_trip`) and the knobs that reshape it:
driving style (:func:`apply_style`), congestion (:func:`apply_congestion`) and the wind along a GPX
track (:func:`wind_runs`). The factors are described in :mod:`evenergy.predict.trip`.

Routes: a GPX track or route (``.gpx``), a GeoJSON LineString / MultiLineString / Feature /
FeatureCollection (``.geojson``, ``.json``; :mod:`evenergy.cycles.geojson`), or a route asked from an
OSRM-compatible router (:func:`evenergy.predict.router.router_trip`, passed in as a :class:`Trip` via
:func:`trip_from_route`). Those carry latitude and longitude per sample (``lat_deg``, ``lon_deg``), which
the GeoJSON output (:mod:`evenergy.predict.geojson`) needs. A DEM raster (``dem=``) fills the elevation
where a route lacks it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from evenergy import bounds as B
from evenergy.errors import SimulationError

# ------------------------------------------------------------------------------------------------
# trips


@dataclass
class Trip:
    """A trip ready for the engines: the trace and what is known along it."""

    trace: Any  # evenergy.engine.simulation.Trace
    kind: str  # cycle | file | gpx | geojson | router | trace
    heading_deg: np.ndarray | None = None
    elevation_m: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)
    source: str = ""
    lat_deg: np.ndarray | None = None  # per sample, for routes with coordinates
    lon_deg: np.ndarray | None = None

    @property
    def distance_m(self) -> np.ndarray:
        return _distance(self.trace.time_s, self.trace.speed_mps)


def _distance(t, v) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])


def _elevation_from_grade(t, v, g) -> np.ndarray:
    s = _distance(t, v)
    gm = 0.5 * (g[1:] + g[:-1])
    return np.concatenate([[0.0], np.cumsum(np.sin(gm) * np.diff(s))])


def trip_from_route(g, kind: str = "gpx") -> Trip:
    """A :class:`Trip` from a :class:`evenergy.cycles.gpx.GpxTrip` (a GPX file, GeoJSON or router route)."""
    return Trip(g.to_trace(), kind, g.heading_deg, g.elevation_m, list(g.warnings), g.source, g.lat_deg, g.lon_deg)


ROUTE_SUFFIXES = (".gpx", ".geojson", ".json")


def read_route(path, *, speed_kmh: float | None = None, elevation_window_m: float = 200.0, dem=None):
    """A GPX or GeoJSON route file as a :class:`evenergy.cycles.gpx.GpxTrip` (points, samples, warnings)."""
    p = Path(str(path))
    if p.suffix.lower() == ".gpx":
        from evenergy.cycles.gpx import read_gpx

        return read_gpx(p, speed_kmh=speed_kmh, elevation_window_m=elevation_window_m, dem=dem)
    from evenergy.cycles.geojson import read_geojson_trip

    return read_geojson_trip(p, speed_kmh=speed_kmh, elevation_window_m=elevation_window_m, dem=dem)


def load_trip(trip, *, speed_kmh: float | None = None, elevation_window_m: float = 200.0, dem=None) -> Trip:
    """Turn a cycle name, a CSV/Parquet trace, a GPX or GeoJSON route or a trace object into a :class:`Trip`.

    ``dem``: a DEM raster that fills the elevation of a GPX/GeoJSON route where it has none."""
    from evenergy.engine.simulation import Trace, as_trace

    if isinstance(trip, Trip):
        return trip
    if isinstance(trip, (str, Path)):
        p = Path(str(trip))
        if p.suffix.lower() in ROUTE_SUFFIXES:
            g = read_route(p, speed_kmh=speed_kmh, elevation_window_m=elevation_window_m, dem=dem)
            return trip_from_route(g, "gpx" if p.suffix.lower() == ".gpx" else "geojson")
        if dem is not None:
            raise SimulationError(f"--dem: only a GPX or GeoJSON route takes its elevation from a DEM, found {p}")
        if p.suffix.lower() in (".csv", ".parquet", ".pq") or p.is_file():
            from evenergy.cycles import load_cycle_file

            c = load_cycle_file(p, elevation_window_m=elevation_window_m)
            tr = as_trace(c)
            return Trip(tr, "file", None, _elevation_from_grade(tr.time_s, tr.speed_mps, tr.grade()), [], c.source)
    tr = as_trace(trip)
    kind = "cycle" if isinstance(trip, str) else "trace"
    return Trip(
        Trace(tr.name, tr.time_s, tr.speed_mps, tr.grade()),
        kind,
        None,
        _elevation_from_grade(tr.time_s, tr.speed_mps, tr.grade()),
        [],
        str(trip) if kind == "cycle" else "",
    )


def _regrade(trip: Trip, t_new, v_new, name=None) -> Trip:
    """The trip's grade, elevation and heading carried onto a retimed trace by distance."""
    from evenergy.engine.simulation import Trace

    tr = trip.trace
    s_old = trip.distance_m
    s_new = _distance(t_new, v_new)
    g = np.interp(s_new, s_old, tr.grade())
    elev = None if trip.elevation_m is None else np.interp(s_new, s_old, trip.elevation_m)
    head = None
    if trip.heading_deg is not None:
        k = np.clip(np.searchsorted(s_old, s_new, side="right") - 1, 0, len(s_old) - 1)
        head = trip.heading_deg[k]
    lat = lon = None
    if trip.lat_deg is not None and trip.lon_deg is not None:
        lat = np.interp(s_new, s_old, trip.lat_deg)
        lon = np.interp(s_new, s_old, trip.lon_deg)
    return Trip(
        Trace(name or tr.name, np.asarray(t_new, float), np.asarray(v_new, float), g),
        trip.kind,
        head,
        elev,
        list(trip.warnings),
        trip.source,
        lat,
        lon,
    )


STYLE_RANGE = (B.BOUNDS["style"].lo, B.BOUNDS["style"].hi)
STYLE_ACCEL_THRESHOLD_MPS2 = 0.1
STYLE_MIN_STRETCH = 0.5


def apply_style(trip: Trip, style: float) -> Trip:
    """Driving style: accelerations and decelerations times ``style``, distance and speeds kept.

    Steps with |a| > 0.1 m/s^2 take ``dt / style``; the distance they gain or lose is given back by
    stretching the steady-speed steps (|a| <= 0.1 m/s^2, moving) in time, by at most a factor 2 either
    way; what those cannot give back (an eco style on a cycle with little steady driving) is taken by
    scaling all speeds by the ratio of the distances. See the module doc.
    """
    B.check("style", style)
    if style == 1.0:
        return trip
    t, v = trip.trace.time_s, trip.trace.speed_mps
    dt = np.diff(t)
    a = np.diff(v) / dt
    vbar = 0.5 * (v[1:] + v[:-1])
    trans = np.abs(a) > STYLE_ACCEL_THRESHOLD_MPS2
    steady = ~trans & (vbar > 0.1)
    dt_new = np.where(trans, dt / style, dt)
    gained = float(np.sum(vbar[trans] * dt[trans]) * (1.0 - 1.0 / style))
    d_steady = float(np.sum(vbar[steady] * dt[steady]))
    c = max((d_steady + gained) / d_steady, STYLE_MIN_STRETCH) if d_steady > 0 else 1.0
    dt_new = np.where(steady, dt * c, dt_new)
    t_new = np.concatenate([[t[0]], t[0] + np.cumsum(dt_new)])
    # where the steady driving cannot give back all of it (an eco style on a transient cycle), the speeds
    # are scaled to keep the distance: that last share of the change goes to the speeds
    d_new = float(np.sum(vbar * dt_new))
    d_old = float(np.sum(vbar * dt))
    if d_new > 0 and abs(d_new - d_old) > 1e-9 * d_old:
        v = v * (d_old / d_new)
    return _regrade(trip, t_new, v)


CONGESTION_STOPS_PER_KM = 2.0
CONGESTION_IDLE_S = 30.0
CONGESTION_SPEED_CUT = 0.5
CONGESTION_ACCEL_MPS2 = 1.0
CONGESTION_DECEL_MPS2 = 1.5


def apply_congestion(trip: Trip, congestion: float, step_m: float = 2.0) -> Trip:
    """Congestion level c in 0..1: slower top speeds, added stops with idling, same distance (module doc)."""
    from evenergy.cycles.gpx import distance_grid, trace_from_distance_profile

    B.check("congestion", congestion)
    if congestion == 0.0:
        return trip
    t, v = trip.trace.time_s, trip.trace.speed_mps
    s = trip.distance_m
    total = s[-1]
    if total <= 0:
        return trip
    # one point per place: a standstill's samples collapse, their time becomes idle time
    dt = np.diff(t)
    still = np.diff(s) <= 0
    first = np.concatenate([[True], ~still])
    grp = np.cumsum(first) - 1
    s_u = s[first]
    v_u = v[first]
    idle_u = np.bincount(grp[1:], weights=np.where(still, dt, 0.0), minlength=len(s_u))
    n_stops = int(round(congestion * CONGESTION_STOPS_PER_KM * total / 1000.0))
    stops = (np.arange(n_stops) + 0.5) * total / max(n_stops, 1)
    grid = distance_grid(np.concatenate([s_u, stops]), total, step_m)
    vg = np.interp(grid, s_u, v_u)
    # the original standstills stay standstills
    at_u = np.searchsorted(grid, s_u)
    vg[at_u] = v_u
    vg = np.minimum(vg, (1.0 - CONGESTION_SPEED_CUT * congestion) * v.max())
    idle = np.zeros_like(grid)
    idle[at_u] = idle_u
    if n_stops:
        k = np.searchsorted(stops, grid, side="right")
        prev = np.where(k > 0, stops[np.maximum(k - 1, 0)], -np.inf)
        nxt_k = np.searchsorted(stops, grid, side="left")
        nxt = np.where(nxt_k < n_stops, stops[np.minimum(nxt_k, n_stops - 1)], np.inf)
        env2 = np.minimum(2 * CONGESTION_ACCEL_MPS2 * (grid - prev), 2 * CONGESTION_DECEL_MPS2 * (nxt - grid))
        vg = np.minimum(vg, np.sqrt(np.maximum(env2, 0.0)))
        idle[np.searchsorted(grid, stops)] += CONGESTION_IDLE_S
    t_new, v_new, _ = trace_from_distance_profile(grid, vg, idle)
    out = _regrade(trip, t[0] + t_new, v_new)
    out.warnings.append(
        f"congestion {congestion:g}: {n_stops} stop(s) of {CONGESTION_IDLE_S:g} s added, "
        f"speeds capped at {(1 - CONGESTION_SPEED_CUT * congestion) * v.max() * 3.6:.0f} km/h"
    )
    return out


def _empty_distance(s, soc, reserve) -> float | None:
    below = soc < reserve - 1e-12
    if not below.any():
        return None
    i = int(np.argmax(below))
    if i == 0:
        return 0.0
    f = (soc[i - 1] - reserve) / (soc[i - 1] - soc[i])
    return float(s[i - 1] + f * (s[i] - s[i - 1]))


# ------------------------------------------------------------------------------------------------
# wind runs

WIND_QUANTUM_MPS = 0.5
WIND_SMOOTH_M = 200.0


def wind_runs(
    trip: Trip, wind_mps: float = 0.0, wind_speed_mps: float | None = None, wind_from_deg: float | None = None
) -> tuple[np.ndarray, list[tuple[int, int, float]]]:
    """Head-wind component per step and the runs of equal (rounded) head wind.

    Returns ``(head_wind_per_sample, [(first_sample, last_sample, wind_mps), ...])``; consecutive runs
    share their boundary sample.
    """
    n = len(trip.trace.time_s)
    if wind_from_deg is None:
        if wind_speed_mps is not None:
            raise SimulationError(
                "wind: a wind speed needs the bearing it comes from (--wind-from-deg); "
                "or give the signed head-wind component (--wind-mps)"
            )
        return np.full(n, float(wind_mps)), [(0, n - 1, float(wind_mps))]
    if trip.heading_deg is None:
        raise SimulationError(
            f"wind from {wind_from_deg:g} deg: trip '{trip.trace.name}' has no heading (only a GPX "
            f"track has one); give the signed head-wind component (--wind-mps) instead"
        )
    B.check("wind_from_deg", wind_from_deg)
    if wind_mps:
        raise SimulationError("wind: give either a head-wind component or a wind speed and bearing, not both")
    from evenergy.cycles.gpx import head_wind_mps

    w = float(wind_speed_mps or 0.0)
    B.check("wind_speed_mps", w)
    hw = head_wind_mps(w, wind_from_deg, trip.heading_deg)
    s = trip.distance_m
    # smooth over distance: mean of the component over WIND_SMOOTH_M of road centred on each sample
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (hw[1:] + hw[:-1]) * np.diff(s))])
    if s[-1] > WIND_SMOOTH_M:
        a = np.clip(s - WIND_SMOOTH_M / 2, 0, s[-1] - WIND_SMOOTH_M)
        hs = (np.interp(a + WIND_SMOOTH_M, s, cum) - np.interp(a, s, cum)) / WIND_SMOOTH_M
    else:
        hs = np.full(n, cum[-1] / s[-1] if s[-1] > 0 else 0.0)
    q = np.round(hs / WIND_QUANTUM_MPS) * WIND_QUANTUM_MPS
    q_step = q[:-1]
    bounds = np.concatenate([[0], np.flatnonzero(np.diff(q_step) != 0) + 1, [n - 1]])
    runs = [(int(bounds[j]), int(bounds[j + 1]), float(q_step[bounds[j]])) for j in range(len(bounds) - 1)]
    return hw, runs


__all__ = [
    "Trip",
    "ROUTE_SUFFIXES",
    "trip_from_route",
    "read_route",
    "load_trip",
    "STYLE_RANGE",
    "STYLE_ACCEL_THRESHOLD_MPS2",
    "STYLE_MIN_STRETCH",
    "apply_style",
    "CONGESTION_STOPS_PER_KM",
    "CONGESTION_IDLE_S",
    "CONGESTION_SPEED_CUT",
    "CONGESTION_ACCEL_MPS2",
    "CONGESTION_DECEL_MPS2",
    "apply_congestion",
    "WIND_QUANTUM_MPS",
    "WIND_SMOOTH_M",
    "wind_runs",
]
