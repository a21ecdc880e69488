"""Elevation from a DEM raster: GeoTIFFs built here with rasterio, in WGS84 and in a UTM zone.

Bilinear interpolation between cell centres gives a cell's own value at its centre and a plane's value
anywhere on a raster that is a plane; the expected heights are computed here from the cell values and
(for the projected raster) from pyproj's transformation, independently of the module's rasterio.warp.
"""

from __future__ import annotations

import numpy as np
import pytest

rasterio = pytest.importorskip("rasterio")
from affine import Affine  # noqa: E402

from evenergy.cycles.dem import DemError, elevation_from_dem  # noqa: E402
from evenergy.cycles.gpx import read_gpx  # noqa: E402

# a 40 x 50 cell raster of 0.001 deg cells, top-left corner at (11.50 E, 48.04 N)
W0, N0, CELL, NX, NY = 11.50, 48.04, 0.001, 50, 40


def from_origin(west, north, xsize, ysize):
    """The north-up affine transform of a raster whose top-left corner is (west, north)."""
    return Affine(xsize, 0.0, west, 0.0, -ysize, north)


def _tif(path, z, transform, crs, nodata=None):
    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=z.shape[0],
        width=z.shape[1],
        count=1,
        dtype="float32",
        crs=crs,
        transform=transform,
        nodata=nodata,
    ) as ds:
        ds.write(z.astype("float32"), 1)
    return path


def _centre(i, j):
    """(lat, lon) of the centre of cell row i, column j."""
    return N0 - (i + 0.5) * CELL, W0 + (j + 0.5) * CELL


@pytest.fixture
def cells(tmp_path):
    rng = np.random.default_rng(7)
    z = rng.integers(300, 900, size=(NY, NX)).astype(float)
    return _tif(tmp_path / "dem.tif", z, from_origin(W0, N0, CELL, CELL), "EPSG:4326"), z


def test_cell_centres_give_the_cell_values(cells):
    path, z = cells
    ij = [(0, 0), (3, 7), (20, 25), (39, 49), (10, 48)]
    lat, lon = zip(*(_centre(i, j) for i, j in ij))
    got = elevation_from_dem(path, lat, lon)
    assert got.tolist() == pytest.approx([z[i, j] for i, j in ij], abs=1e-3)


def test_bilinear_between_centres(cells):
    path, z = cells
    # a quarter of the way from the centre of (5, 5) to (5, 6), halfway down to row 6
    lat = N0 - (5 + 0.5 + 0.5) * CELL
    lon = W0 + (5 + 0.5 + 0.25) * CELL
    top = 0.75 * z[5, 5] + 0.25 * z[5, 6]
    bottom = 0.75 * z[6, 5] + 0.25 * z[6, 6]
    assert elevation_from_dem(path, [lat], [lon])[0] == pytest.approx(0.5 * top + 0.5 * bottom, abs=1e-3)


def test_plane_raster_is_exact_anywhere(tmp_path):
    j, i = np.meshgrid(np.arange(NX), np.arange(NY))
    lon_c, lat_c = W0 + (j + 0.5) * CELL, N0 - (i + 0.5) * CELL
    plane = lambda lat, lon: 400.0 + 2000.0 * (lon - 11.5) + 3000.0 * (lat - 48.0)
    path = _tif(tmp_path / "plane.tif", plane(lat_c, lon_c), from_origin(W0, N0, CELL, CELL), "EPSG:4326")
    rng = np.random.default_rng(1)
    lat = rng.uniform(N0 - (NY - 1) * CELL, N0 - CELL, 30)
    lon = rng.uniform(W0 + CELL, W0 + (NX - 1) * CELL, 30)
    assert elevation_from_dem(path, lat, lon) == pytest.approx(plane(lat, lon), abs=2e-3)


def test_projected_raster_transforms_the_points(tmp_path):
    pyproj = pytest.importorskip("pyproj")
    tr = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32632", always_xy=True)
    x0, y0 = tr.transform(11.50, 48.04)
    x0, y0 = float(np.floor(x0)), float(np.ceil(y0))
    res = 30.0
    nx, ny = 300, 200
    j, i = np.meshgrid(np.arange(nx), np.arange(ny))
    xc, yc = x0 + (j + 0.5) * res, y0 - (i + 0.5) * res
    plane = lambda x, y: 500.0 + 0.01 * (x - x0) - 0.02 * (y - y0)
    path = _tif(tmp_path / "utm.tif", plane(xc, yc), from_origin(x0, y0, res, res), "EPSG:32632")
    lat = np.array([48.035, 48.030, 48.020])
    lon = np.array([11.51, 11.53, 11.56])
    x, y = tr.transform(lon, lat)
    assert elevation_from_dem(path, lat, lon) == pytest.approx(plane(np.asarray(x), np.asarray(y)), abs=1e-3)


def _gpx(path, pts):
    body = "".join(
        f'<trkpt lat="{la:.7f}" lon="{lo:.7f}">' + (f"<ele>{e}</ele>" if e is not None else "") + "</trkpt>"
        for la, lo, e in pts
    )
    path.write_text(
        '<?xml version="1.0"?><gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">'
        f"<trk><name>t</name><trkseg>{body}</trkseg></trk></gpx>",
        encoding="utf-8",
    )
    return path


def test_gpx_without_elevation_takes_the_dem(cells, tmp_path):
    path, z = cells
    ij = [(30, 2), (28, 6), (25, 10), (22, 14), (18, 19), (15, 24), (12, 30)]
    pts = [(*_centre(i, j), None) for i, j in ij]
    g = read_gpx(_gpx(tmp_path / "r.gpx", pts), speed_kmh=50, dem=path)
    assert g.has_elevation
    assert g.point_elevation_m.tolist() == pytest.approx([z[i, j] for i, j in ij], abs=1e-3)
    # the samples at the points carry those heights
    at = np.searchsorted(g.distance_m, g.point_distance_m)
    assert g.elevation_m[at] == pytest.approx(g.point_elevation_m, abs=1e-3)
    assert any("from the DEM" in w and "bilinear" in w for w in g.warnings)


def test_only_missing_elevations_are_filled(cells, tmp_path):
    path, z = cells
    ij = [(30, 2), (28, 6), (25, 10)]
    pts = [(*_centre(*ij[0]), 1000.0), (*_centre(*ij[1]), None), (*_centre(*ij[2]), 1200.0)]
    g = read_gpx(_gpx(tmp_path / "r.gpx", pts), speed_kmh=50, dem=path)
    assert g.point_elevation_m.tolist() == pytest.approx([1000.0, z[28, 6], 1200.0], abs=1e-3)


def test_no_elevation_no_dem_is_driven_flat_and_says_so(tmp_path):
    pts = [(*_centre(30, 2), None), (*_centre(25, 10), None)]
    g = read_gpx(_gpx(tmp_path / "r.gpx", pts), speed_kmh=50)
    assert not g.has_elevation and np.all(g.grade_rad == 0)
    assert any("no DEM" in w and "driven flat" in w for w in g.warnings)


def test_point_outside_the_raster_is_named(cells, tmp_path):
    path, _ = cells
    pts = [(*_centre(30, 2), None), (48.10, 11.52, None), (*_centre(25, 10), None)]
    with pytest.raises(DemError) as ei:
        read_gpx(_gpx(tmp_path / "r.gpx", pts), speed_kmh=50, dem=path)
    msg = str(ei.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: point 2 of the route (lat 48.100000, lon 11.520000) lies outside the raster")


def test_nodata_cell_is_an_error(tmp_path):
    z = np.full((NY, NX), 500.0)
    z[10, 10] = -9999.0
    path = _tif(tmp_path / "nd.tif", z, from_origin(W0, N0, CELL, CELL), "EPSG:4326", nodata=-9999.0)
    lat, lon = _centre(10, 10)
    with pytest.raises(DemError) as ei:
        elevation_from_dem(path, [_centre(0, 0)[0], lat], [_centre(0, 0)[1], lon])
    assert "point 2 of the route" in str(ei.value) and "no-data" in str(ei.value)
    # next to it, the no-data cell has no weight
    la2, lo2 = _centre(12, 12)
    assert elevation_from_dem(path, [la2], [lo2])[0] == pytest.approx(500.0)


def test_unreadable_and_missing_rasters(tmp_path):
    bad = tmp_path / "bad.tif"
    bad.write_bytes(b"not a tiff")
    for p, expect in ((bad, "not a readable raster"), (tmp_path / "none.tif", "DEM raster not found")):
        with pytest.raises(DemError) as ei:
            elevation_from_dem(p, [48.0], [11.5])
        assert expect in str(ei.value) and "\n" not in str(ei.value)


def test_cli_predict_with_dem(cells, tmp_path, monkeypatch, capsys):
    import json
    import sys

    from evenergy.cli import main

    path, z = cells
    ij = [(35, 2), (30, 8), (25, 14), (20, 20), (15, 26), (10, 32), (5, 38)]
    g = _gpx(tmp_path / "r.gpx", [(*_centre(i, j), None) for i, j in ij])
    monkeypatch.setattr(sys, "argv", ["evenergy", "predict", str(g), "--speed-kmh", "40", "--dem", str(path), "--json"])
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = exc.code or 0
    o = capsys.readouterr()
    assert code == 0, o.err
    s = json.loads(o.out)
    assert any("from the DEM" in n for n in s["notes"]) and not any("driven flat" in n for n in s["notes"])
    # missing raster: one error line naming it
    monkeypatch.setattr(sys, "argv", ["evenergy", "predict", str(g), "--speed-kmh", "40", "--dem", "nope.tif"])
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = exc.code or 0
    o = capsys.readouterr()
    assert code != 0 and o.err.strip() == "error: nope.tif: DEM raster not found"
