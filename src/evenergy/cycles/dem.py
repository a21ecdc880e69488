"""Elevation from a local digital elevation model (DEM) raster, for routes that carry none.

:func:`elevation_from_dem` reads band 1 of a raster (GeoTIFF or any format GDAL reads) with ``rasterio``
and returns its height at points given as latitude/longitude (WGS84, EPSG:4326). Where the raster is in
another coordinate reference system (a UTM zone, a national grid), the points are transformed into it
first (``rasterio.warp.transform``, PROJ underneath); the raster's CRS must be known.

Interpolation is **bilinear** between the centres of the four nearest cells (a cell's value belongs to
its centre, GDAL's convention for "area" rasters); in the outer half cell along the raster's edge the
nearest edge values are used. At a cell centre the result is that cell's value; on a raster that is a
plane, it is the plane's value anywhere inside.

A point outside the raster, or on a no-data cell, is an error naming the point and the raster
(the heights of a route are never made up).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evenergy.errors import CycleError


class DemError(CycleError):
    """A DEM raster is unreadable, has no CRS, or does not cover a point of the route."""


def elevation_from_dem(path, lat_deg, lon_deg, *, first_point=None) -> np.ndarray:
    """Heights (m, the raster's units) at the points, bilinear between cell centres (module doc).

    ``first_point``: the 0-based indices of the points in the caller's route, for the messages
    (default 0, 1, 2, ...).
    """
    import rasterio
    from rasterio.errors import RasterioError
    from rasterio.warp import transform
    from rasterio.windows import Window

    path = Path(path)
    lat = np.atleast_1d(np.asarray(lat_deg, dtype=float))
    lon = np.atleast_1d(np.asarray(lon_deg, dtype=float))
    ids = np.arange(len(lat)) if first_point is None else np.asarray(first_point)
    if not path.is_file():
        raise DemError(f"{path}: DEM raster not found")
    try:
        ds = rasterio.open(path)
    except (RasterioError, OSError) as exc:
        raise DemError(f"{path}: not a readable raster ({' '.join(str(exc).split())})") from None
    with ds:
        if ds.crs is None:
            raise DemError(f"{path}: the raster has no coordinate reference system; expected one (e.g. EPSG:4326)")
        if ds.crs.to_epsg() == 4326:
            x, y = lon, lat
        else:
            xs, ys = transform("EPSG:4326", ds.crs, lon.tolist(), lat.tolist())
            x, y = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
        inv = ~ds.transform
        # fractional pixel coordinates (0, 0 = the top-left corner of the raster)
        col = inv.a * x + inv.b * y + inv.c
        row = inv.d * x + inv.e * y + inv.f
        out = ~((col >= 0) & (col <= ds.width) & (row >= 0) & (row <= ds.height) & np.isfinite(col + row))
        if out.any():
            k = int(np.argmax(out))
            b = ds.bounds
            raise DemError(
                f"{path}: point {int(ids[k]) + 1} of the route (lat {lat[k]:.6f}, lon {lon[k]:.6f}) lies outside "
                f"the raster (bounds {b.left:g}, {b.bottom:g} .. {b.right:g}, {b.top:g} in {ds.crs})"
            )
        # the window of cells the points need, plus one cell around
        c0 = int(max(np.floor(col.min() - 1), 0))
        r0 = int(max(np.floor(row.min() - 1), 0))
        c1 = int(min(np.ceil(col.max() + 1), ds.width))
        r1 = int(min(np.ceil(row.max() + 1), ds.height))
        band = ds.read(1, window=Window(c0, r0, c1 - c0, r1 - r0), masked=True)
        z = np.ma.filled(band.astype(float), np.nan)
    # centres of the cells at integer + 0.5: shift so that centre (i, j) sits at (i, j)
    cc = np.clip(col - 0.5 - c0, 0.0, z.shape[1] - 1)
    rr = np.clip(row - 0.5 - r0, 0.0, z.shape[0] - 1)
    j0 = np.minimum(np.floor(cc).astype(int), max(z.shape[1] - 2, 0))
    i0 = np.minimum(np.floor(rr).astype(int), max(z.shape[0] - 2, 0))
    j1 = np.minimum(j0 + 1, z.shape[1] - 1)
    i1 = np.minimum(i0 + 1, z.shape[0] - 1)
    fx = cc - j0
    fy = rr - i0
    h = _bilinear_masked(z, i0, j0, i1, j1, fx, fy)
    bad = ~np.isfinite(h)
    if bad.any():
        k = int(np.argmax(bad))
        raise DemError(
            f"{path}: point {int(ids[k]) + 1} of the route (lat {lat[k]:.6f}, lon {lon[k]:.6f}) falls on a "
            f"no-data cell of the raster; expected a height"
        )
    return h


def _bilinear_masked(z, i0, j0, i1, j1, fx, fy) -> np.ndarray:
    """Bilinear value; cells of zero weight are left out (a no-data neighbour a point does not touch)."""
    total = np.zeros(len(fx))
    for ii, jj, w in (
        (i0, j0, (1 - fx) * (1 - fy)),
        (i0, j1, fx * (1 - fy)),
        (i1, j0, (1 - fx) * fy),
        (i1, j1, fx * fy),
    ):
        v = z[ii, jj]
        total = total + np.where(w > 0, w * np.where(np.isfinite(v), v, np.nan), 0.0)
    return total


__all__ = [
    "DemError",
    "elevation_from_dem",
]
