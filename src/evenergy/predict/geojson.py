"""Trip outputs as GeoJSON (RFC 7946): the route as a LineString with per-point values.

:func:`trip_geojson` writes a :class:`~evenergy.predict.trip.TripPrediction` of a route with coordinates
(GPX, GeoJSON, router) as a FeatureCollection of one LineString Feature: coordinates
``[longitude, latitude, elevation_m]`` (RFC 7946 section 3.1.1: WGS84, longitude first), the trip's
summary in its ``properties``, and per point, in ``properties.coordinateProperties`` (arrays parallel to
the coordinates, the convention of Mapbox's ``togeojson``): ``time_s``, ``distance_km``, ``speed_kmh``,
``soc_pct``, ``p_batt_kw`` (battery power, > 0 discharging) and ``energy_kwh`` (cumulative battery energy
from the start). A standstill's repeated samples collapse into one point (its last sample).

A charging plan's GeoJSON is :meth:`evenergy.predict.plan.RoutePlan.to_geojson` (the same line with per-point
values, and the stops as Point features). :func:`write_geojson` writes either atomically.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from evenergy._util.jsonsafe import json_safe
from evenergy.errors import SimulationError


def trip_geojson(pred) -> dict:
    """A FeatureCollection of the trip's route with per-point SOC, power and cumulative energy."""
    ts = pred.timeseries
    if "lat_deg" not in ts.columns or "lon_deg" not in ts.columns:
        raise SimulationError(
            f"GeoJSON: trip '{pred.summary.get('trip')}' has no coordinates (a standard cycle or a speed-time "
            f"table); a GPX or GeoJSON route or --router gives them"
        )
    s = ts["distance_m"].to_numpy()
    # the last sample at each place: drop samples followed by one at the same distance
    keep = np.concatenate([np.diff(s) > 0, [True]])
    sub = ts[keep]
    coords = np.column_stack([sub["lon_deg"], sub["lat_deg"], sub["elevation_m"]]).round(7)
    per_point = {
        "time_s": sub["time_s"].round(3),
        "distance_km": (sub["distance_m"] / 1000.0).round(6),
        "speed_kmh": (sub["speed_mps"] * 3.6).round(3),
        "soc_pct": (sub["soc"] * 100.0).round(5),
        "p_batt_kw": (sub["p_batt_w"] / 1000.0).round(4),
        "energy_kwh": (sub["energy_wh"] / 1000.0).round(6),
    }
    props = dict(pred.summary)
    props["coordinateProperties"] = {k: v.to_numpy() for k, v in per_point.items()}
    feat = {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": coords},
        "properties": props,
    }
    return json_safe({"type": "FeatureCollection", "features": [feat]})


def write_geojson(obj: dict, path) -> Path:
    """Write a GeoJSON object to ``path`` (through a temporary file, then renamed)."""
    from evenergy._util.io import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(json_safe(obj), separators=(",", ":"), allow_nan=False), encoding="utf-8")
    return path


__all__ = [
    "trip_geojson",
    "write_geojson",
]
