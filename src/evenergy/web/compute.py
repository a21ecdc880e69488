"""What the web app computes, over the package's public API: each function takes files the server
stored and returns JSON-ready dictionaries (no NaN, no numpy scalars) for the page and the downloads.

* logs: :func:`evenergy.realworld.logs.read_log` (the importers' format detection) and its summary;
* calibration: :func:`evenergy.realworld.calibrate` and :func:`evenergy.realworld.write_calibration`,
  reported with what the calibration returns (fit statistics, held-out validation, the baseline, the
  parameters at a bound or not identified, and its own quality notes where it gives them);
* routes: GPX through :func:`evenergy.cycles.gpx.read_gpx` (its hardened XML parsing); a GeoJSON
  LineString is turned into a GPX track here (:func:`geojson_to_gpx`);
* prediction: :func:`evenergy.predict.predict_trip` on the route, the SOC band from its interval, the
  consumption along the route for the map, the energy at the plug and the cost
  (:func:`evenergy.predict.plug_energy`, :func:`evenergy.predict.cost_of`);
* charging plan: :func:`evenergy.predict.plan_route` with :func:`evenergy.predict.read_chargers`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import numpy as np
import pandas as pd

from evenergy.errors import EvEnergyError

MAP_PIECES = 300
"""The route on the map is cut into at most this many pieces, each coloured by its consumption."""
MIN_PIECE_M = 100.0
"""Shortest piece of the map's colouring (m): shorter ones give a noisy Wh/km."""
CHART_POINTS = 800
"""Points of the SOC chart (the prediction's time series, resampled on distance)."""


class WebInputError(EvEnergyError):
    """An upload or a form value the web app refuses (the message names the file or the field)."""


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars and arrays as Python values and non-finite floats as None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, Path):
        return obj.name
    return str(obj)


def scrub(obj: Any, folder: Path) -> Any:
    """``obj`` (JSON-ready) with the server's folder taken out of every string: results speak of the files
    by the names the server gave them (``vehicle-calibrated-2.toml``), never of where they are."""
    prefixes = [str(folder) + "/", str(folder) + "\\", str(folder)]
    if isinstance(obj, dict):
        return {k: scrub(v, folder) for k, v in obj.items()}
    if isinstance(obj, list):
        return [scrub(v, folder) for v in obj]
    if isinstance(obj, str):
        for p in prefixes:
            obj = obj.replace(p, "")
        return obj
    return obj


# ---------------------------------------------------------------------------------------------------
# logs and calibration


def import_log(path: Path, trip_name: str) -> tuple[pd.DataFrame, dict[str, Any]]:
    """Read a log (format detected), name its trip, and summarise it."""
    from evenergy.realworld.logs import add_derived, read_log, summary

    df = read_log(path)
    df.attrs["trip"] = trip_name
    s = summary(add_derived(df.copy()))
    s["trip"] = trip_name
    s["warnings"] = [str(w) for w in df.attrs.get("warnings") or []]
    s["signal_gaps"] = jsonable(df.attrs.get("signal_gaps") or [])
    s["columns"] = [str(c) for c in df.columns]
    return df, jsonable(s)


def calibration_report(res: Any) -> dict[str, Any]:
    """The calibration as the page shows it: fit statistics, validation, baseline, parameters, notes.

    ``verdict`` states what the calibration established: validated on held-out trips (with the trip
    energy error), or fitted only; ``quality_verdict`` is the calibration's own verdict where its record
    gives one (``quality``); ``warnings`` gather the calibration's own notes (where its record has
    ``warnings`` or ``quality``) and the parameters it reports at a bound or not identified.
    """
    d = res.to_dict()
    fit = d.get("fit") or {}
    params = []
    warnings: list[str] = []
    for name, p in (d.get("parameters") or {}).items():
        params.append(
            {
                "name": name,
                "base": p.get("base"),
                "value": p.get("value"),
                "std": p.get("std"),
                "lower_bound": p.get("lower_bound"),
                "upper_bound": p.get("upper_bound"),
                "at_bound": bool(p.get("at_bound")),
                "identified": bool(p.get("identified", True)),
            }
        )
        if p.get("at_bound"):
            warnings.append(f"{name}: at its bound ({p.get('value'):.4g})")
        if not p.get("identified", True):
            warnings.append(f"{name}: not identified by the logs (kept at {p.get('value'):.4g})")
    quality = d.get("quality")
    for key in ("warnings",):
        for w in d.get(key) or []:
            warnings.insert(0, str(w))
    if isinstance(quality, dict):
        for w in quality.get("warnings") or []:
            if str(w) not in warnings:
                warnings.insert(0, str(w))
    val = (d.get("validation") or {}).get("overall") if d.get("validation") else None
    base_val = (d.get("baseline") or {}).get("validation") if d.get("baseline") else None
    quality_verdict = None
    if isinstance(quality, dict) and quality.get("verdict"):
        quality_verdict = str(quality["verdict"])
    elif isinstance(quality, str):
        quality_verdict = quality
    if val:
        verdict = (
            f"validated on {val.get('n_trips')} held-out trip(s): R2 {val.get('r2', float('nan')):.3f}, trip energy "
            f"error median {val.get('trip_energy_median_abs_pct', float('nan')):.1f} %, max "
            f"{val.get('trip_energy_max_abs_pct', float('nan')):.1f} %"
        )
    else:
        verdict = (
            f"fitted on {len(d.get('train_trips') or [])} trip(s), not validated: no held-out trip "
            "(upload more logs to validate the calibration)"
        )
    if val and base_val and base_val.get("trip_energy_median_abs_pct") is not None:
        if base_val["trip_energy_median_abs_pct"] < (val.get("trip_energy_median_abs_pct") or math.inf):
            warnings.append("the plain baseline beats the physics model on held-out trip energy")
    return jsonable(
        {
            "vehicle": d.get("vehicle"),
            "base_vehicle": d.get("base_vehicle"),
            "train_trips": d.get("train_trips"),
            "validate_trips": d.get("validate_trips"),
            "fit": {k: fit.get(k) for k in ("r2", "rmse_w", "r2_traction", "n_samples", "n_parameters", "message")},
            "validation": val,
            "baseline_validation": base_val,
            "parameters": params,
            "hvac": d.get("hvac"),
            "quality": quality,
            "verdict": verdict,
            "quality_verdict": quality_verdict,
            "warnings": warnings,
        }
    )


# ---------------------------------------------------------------------------------------------------
# routes


def _coords_of(geom: Any, where: str) -> list[list[float]]:
    if not isinstance(geom, dict):
        raise WebInputError(f"{where}: expected a GeoJSON geometry object, found {type(geom).__name__}")
    kind = geom.get("type")
    lines: Any
    if kind == "LineString":
        lines = [geom.get("coordinates")]
    elif kind == "MultiLineString":
        lines = geom.get("coordinates")
    else:
        raise WebInputError(f"{where}: expected a LineString or MultiLineString, found {kind!r}")
    if not isinstance(lines, list):
        raise WebInputError(f"{where}: expected a list of coordinates, found {type(lines).__name__}")
    out: list[list[float]] = []
    for line in lines:
        if not isinstance(line, list):
            raise WebInputError(f"{where}: expected a list of positions, found {type(line).__name__}")
        for k, pos in enumerate(line, start=1):
            if not (isinstance(pos, list) and 2 <= len(pos) <= 3 and all(isinstance(x, (int, float)) for x in pos)):
                raise WebInputError(f"{where}, position {k}: expected [lon, lat] or [lon, lat, ele], found {pos!r}")
            vals = [float(x) for x in pos]
            if not all(math.isfinite(x) for x in vals):
                raise WebInputError(f"{where}, position {k}: expected finite numbers, found {pos!r}")
            if not (-180.0 <= vals[0] <= 180.0 and -90.0 <= vals[1] <= 90.0):
                raise WebInputError(
                    f"{where}, position {k}: expected lon in -180..180 and lat in -90..90, found {pos!r}"
                )
            out.append(vals)
    return out


def geojson_to_gpx(text: str, label: str) -> str:
    """A GeoJSON route (LineString, MultiLineString, a Feature or a FeatureCollection of them; RFC 7946
    positions ``[lon, lat, ele?]``) as the text of a GPX 1.1 track, its elevations kept where given."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise WebInputError(f"{label}: expected GeoJSON, found invalid JSON ({exc.msg} at line {exc.lineno})") from None
    name = Path(label).stem
    if isinstance(data, dict) and data.get("type") == "FeatureCollection":
        feats = data.get("features")
        if not isinstance(feats, list):
            raise WebInputError(f"{label}: expected a list of features, found {type(feats).__name__}")
        coords: list[list[float]] = []
        for k, f in enumerate(feats, start=1):
            g = f.get("geometry") if isinstance(f, dict) else None
            if isinstance(g, dict) and g.get("type") in ("LineString", "MultiLineString"):
                coords += _coords_of(g, f"{label}, feature {k}")
        if not coords:
            raise WebInputError(f"{label}: expected a LineString feature, found none among {len(feats)} feature(s)")
    elif isinstance(data, dict) and data.get("type") == "Feature":
        coords = _coords_of(data.get("geometry"), label)
        props = data.get("properties")
        if isinstance(props, dict) and isinstance(props.get("name"), str):
            name = props["name"]
    else:
        coords = _coords_of(data, label)
    if len(coords) < 2:
        raise WebInputError(f"{label}: expected a line of at least 2 positions, found {len(coords)}")
    pts = []
    for c in coords:
        ele = f"<ele>{c[2]:.2f}</ele>" if len(c) == 3 else ""
        pts.append(f'<trkpt lat="{c[1]:.7f}" lon="{c[0]:.7f}">{ele}</trkpt>')
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<gpx version="1.1" creator="evenergy web" '
        'xmlns="http://www.topografix.com/GPX/1/1">\n'
        f"<trk><name>{escape(name[:80])}</name><trkseg>\n" + "\n".join(pts) + "\n</trkseg></trk></gpx>\n"
    )


def check_gpx_text(text: str, label: str) -> None:
    """Refuse a GPX that declares a document type or entities before any XML parser sees it (GPX needs
    neither; external entities and entity expansion are the XXE and billion-laughs attacks)."""
    head = text.lstrip("\ufeff \t\r\n")
    if not head.startswith("<"):
        raise WebInputError(f"{label}: expected a GPX (XML) or GeoJSON route, found neither")
    low = text.lower()
    if "<!doctype" in low or "<!entity" in low:
        raise WebInputError(
            f"{label}: refused, the GPX declares a DOCTYPE or entities (not allowed: no external entities, "
            "no entity expansion)"
        )


def route_summary(path: Path, label: str, speed_kmh: float | None) -> dict[str, Any]:
    """Points, length, elevation and timing of a stored GPX route (read as the planner and predict read it)."""
    from evenergy.predict import route_from_gpx

    r = route_from_gpx(path, speed_kmh=speed_kmh)
    return jsonable(
        {
            "name": r.name,
            "file": label,
            "points": len(r.lat),
            "length_km": r.length_m / 1000.0,
            "has_elevation": r.elevation_m is not None,
            "climb_m": None if r.elevation_m is None else float(np.sum(np.maximum(np.diff(r.elevation_m), 0.0))),
            "duration_s": float(np.sum(r.duration_s)),
            "bounds": [[float(r.lat.min()), float(r.lon.min())], [float(r.lat.max()), float(r.lon.max())]],
            "line": [[float(a), float(b)] for a, b in zip(r.lat, r.lon)],
        }
    )


# ---------------------------------------------------------------------------------------------------
# prediction


def _pieces(s: np.ndarray) -> np.ndarray:
    """Indices of route points that cut it into at most :data:`MAP_PIECES` pieces of about equal length,
    none shorter than :data:`MIN_PIECE_M` (the last one may be)."""
    total = float(s[-1])
    step = max(total / MAP_PIECES, MIN_PIECE_M)
    marks = np.arange(0.0, total, step)
    idx = np.unique(np.concatenate([np.searchsorted(s, marks), [len(s) - 1]]))
    return idx[idx < len(s)]


def predict_route(
    vehicle: str,
    route_path: Path,
    *,
    soc0: float,
    temp_c: float,
    reserve: float,
    speed_kmh: float | None,
    price_per_kwh: float | None,
) -> tuple[dict[str, Any], pd.DataFrame, dict[str, Any]]:
    """Predict the trip along a stored GPX route: (page result, full time series with lat/lon, GeoJSON).

    The time series' distance is mapped onto the route's points in proportion (both come from the same
    GPX points; the trace's integrated distance differs from the points' by rounding only).
    """
    from evenergy.predict import cost_of, plug_energy, predict_trip, route_from_gpx
    from evenergy.vehicle import load_vehicle

    spec = load_vehicle(vehicle)
    # the vehicle as named (a preset, or the session's calibrated file whose sidecar gives the interval)
    pred = predict_trip(vehicle, route_path, soc0=soc0, temp_c=temp_c, reserve=reserve, speed_kmh=speed_kmh)
    sm, ts = dict(pred.summary), pred.timeseries
    r = route_from_gpx(route_path, speed_kmh=speed_kmh)
    d = ts["distance_m"].to_numpy()
    scale = float(d[-1]) / r.length_m if r.length_m > 0 else 1.0
    s_route = r.distance_m * scale
    e_route = np.interp(s_route, d, ts["energy_wh"].to_numpy())
    soc_route = np.interp(s_route, d, ts["soc"].to_numpy())
    # SOC band: the interval on the energy used so far, as the summary gives it at arrival
    used = soc0 - ts["soc"].to_numpy()
    used_end = soc0 - float(sm["soc_end"])
    lo_end, hi_end = sm.get("soc_end_interval") or [sm["soc_end"], sm["soc_end"]]
    k_lo = (soc0 - lo_end) / used_end if used_end else 1.0
    k_hi = (soc0 - hi_end) / used_end if used_end else 1.0
    lat_ts = np.interp(d, s_route, r.lat)
    lon_ts = np.interp(d, s_route, r.lon)
    full = ts.assign(
        latitude_deg=lat_ts,
        longitude_deg=lon_ts,
        soc_low=soc0 - used * k_lo,
        soc_high=soc0 - used * k_hi,
    )
    # the map: pieces coloured by consumption (Wh/km)
    cut = _pieces(r.distance_m)
    pieces = []
    for a, b in zip(cut[:-1], cut[1:]):
        ds = float(s_route[b] - s_route[a])
        de = float(e_route[b] - e_route[a])
        pieces.append(
            {
                "line": [[float(x), float(y)] for x, y in zip(r.lat[a : b + 1], r.lon[a : b + 1])],
                "wh_per_km": de / ds * 1000.0 if ds > 0 else 0.0,
                "from_km": float(s_route[a] / 1000.0),
                "to_km": float(s_route[b] / 1000.0),
                "soc": float(soc_route[b]),
            }
        )
    # the chart: resampled on distance
    grid = np.linspace(0.0, float(d[-1]), min(CHART_POINTS, len(d)))
    keep = np.concatenate([[True], np.diff(d) > 0])
    chart = {
        "distance_km": grid / 1000.0,
        "soc": np.interp(grid, d[keep], full["soc"].to_numpy()[keep]),
        "soc_low": np.interp(grid, d[keep], full["soc_low"].to_numpy()[keep]),
        "soc_high": np.interp(grid, d[keep], full["soc_high"].to_numpy()[keep]),
        "elevation_m": np.interp(grid, d[keep], full["elevation_m"].to_numpy()[keep]),
    }
    # energy at the plug and the cost: the predictor's own where it gives them, else the energy used
    # put back on AC (home charging) at the vehicle's AC efficiency
    e_batt = float(sm["energy_kwh"])
    e_plug = sm.get("energy_plug_kwh")
    plug_note = "from the prediction"
    if e_plug is None:
        e_plug = plug_energy(spec, max(e_batt, 0.0), "ac")
        plug_note = "the energy used put back on AC at the vehicle's charging efficiency"
    cost = sm.get("cost")
    if cost is None and price_per_kwh is not None:
        cost = cost_of(float(e_plug), price_per_kwh)
    result = {
        "summary": sm,
        "energy_plug_kwh": e_plug,
        "plug_note": plug_note,
        "price_per_kwh": price_per_kwh,
        "cost": cost,
        "chart": chart,
        "pieces": pieces,
        "bounds": [[float(r.lat.min()), float(r.lon.min())], [float(r.lat.max()), float(r.lon.max())]],
    }
    geo = prediction_geojson(full, sm, e_plug, cost)
    return jsonable(result), full, geo


def prediction_geojson(full: pd.DataFrame, summary: dict[str, Any], e_plug: Any, cost: Any) -> dict[str, Any]:
    """The predicted trip as GeoJSON (RFC 7946, [lon, lat]): the route line with the summary, and one
    Point per sample (thinned to at most 2000) with distance, SOC, battery power and cumulative energy."""
    n = len(full)
    idx = np.unique(np.linspace(0, n - 1, min(n, 2000)).round().astype(int))
    sub = full.iloc[idx]
    feats: list[dict[str, Any]] = [
        {
            "type": "Feature",
            "geometry": {
                "type": "LineString",
                "coordinates": [[lo, la] for la, lo in zip(sub["latitude_deg"], sub["longitude_deg"])],
            },
            "properties": {"kind": "trip", **summary, "energy_plug_kwh": e_plug, "cost": cost},
        }
    ]
    for row in sub.itertuples(index=False):
        feats.append(
            {
                "type": "Feature",
                "geometry": {"type": "Point", "coordinates": [row.longitude_deg, row.latitude_deg]},
                "properties": {
                    "time_s": row.time_s,
                    "distance_km": row.distance_m / 1000.0,
                    "soc": row.soc,
                    "p_batt_w": row.p_batt_w,
                    "energy_wh": row.energy_wh,
                    "elevation_m": row.elevation_m,
                },
            }
        )
    return jsonable({"type": "FeatureCollection", "features": feats})


# ---------------------------------------------------------------------------------------------------
# charging plan


def plan_trip(
    vehicle: str,
    route_path: Path,
    chargers: list[Any],
    *,
    soc0: float,
    min_arrival_soc: float,
    max_charge_soc: float,
    temp_c: float,
    speed_kmh: float | None,
    price_per_kwh: float | None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The fastest charging plan on the stored route: (page result, GeoJSON)."""
    from evenergy.predict import plan_route, route_from_gpx

    r = route_from_gpx(route_path, speed_kmh=speed_kmh)
    p = plan_route(
        vehicle,
        r,
        chargers,
        soc0,
        min_arrival_soc,
        max_charge_soc=max_charge_soc,
        temp_c=temp_c,
        price_per_kwh=price_per_kwh,
    )
    return jsonable(p.to_dict()), jsonable(p.to_geojson())


def chargers_summary(chargers: list[Any], label: str) -> dict[str, Any]:
    return jsonable(
        {
            "file": label,
            "count": len(chargers),
            "chargers": [
                {
                    "name": c.name,
                    "lat": c.lat,
                    "lon": c.lon,
                    "power_kw": c.power_kw,
                    "mode": c.mode,
                    "price_per_kwh": c.price_per_kwh,
                }  # fmt: skip
                for c in chargers
            ],
        }
    )


def plan_csv(plan: dict[str, Any]) -> str:
    """The plan's stops as CSV (one row per stop), then its totals as one row."""
    cols = [
        "name", "lat", "lon", "mode", "power_kw", "distance_km", "detour_km", "arrival_soc", "departure_soc",
        "charge_time_s", "energy_battery_kwh", "energy_plug_kwh", "price_per_kwh", "cost",
    ]  # fmt: skip
    stops = pd.DataFrame(plan.get("stops") or [], columns=cols)
    return stops.to_csv(index=False)


__all__ = [
    "MAP_PIECES",
    "MIN_PIECE_M",
    "CHART_POINTS",
    "WebInputError",
    "jsonable",
    "scrub",
    "import_log",
    "calibration_report",
    "geojson_to_gpx",
    "check_gpx_text",
    "route_summary",
    "predict_route",
    "prediction_geojson",
    "plan_trip",
    "chargers_summary",
    "plan_csv",
]
