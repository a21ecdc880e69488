"""A speed trace is one a road vehicle can drive: at most 400 km/h, no slope beyond 30 degrees. Before,
one sample of 1e6 km/h in a trip file gave 6.9e8 kWh, and a 100 % grade (45 degrees) 35 kWh on the NEDC."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from evenergy.cycles import get_cycle
from evenergy.cycles.io import load_cycle_file
from evenergy.engine.simulation import Trace, simulate
from evenergy.errors import CycleError, SimulationError


def _nedc_file(tmp_path, **columns):
    nedc = get_cycle("nedc")
    df = pd.DataFrame({"time_s": nedc.time_s, "speed_kmh": np.asarray(nedc.speed_mps) * 3.6, **columns})
    f = tmp_path / "trip.csv"
    df.to_csv(f, index=False)
    return f, df


def test_a_speed_no_car_drives_names_its_row(tmp_path):
    f, df = _nedc_file(tmp_path)
    df.loc[500, "speed_kmh"] = 1e6
    df.to_csv(f, index=False)
    with pytest.raises(CycleError, match=r"trip\.csv, row 501: expected a speed of at most 400 in column 'speed_kmh'"):
        load_cycle_file(f)


def test_a_grade_steeper_than_any_road_names_its_row(tmp_path):
    f, _ = _nedc_file(tmp_path, grade_pct=100.0)
    with pytest.raises(CycleError, match=r"row 1: expected a road grade within \+-57\.74 in column 'grade_pct'"):
        load_cycle_file(f)


def test_the_steepest_street_and_the_log_grade_clip_are_accepted(tmp_path):
    # 35 % (Baldwin Street, about 19 degrees) and the 30 degrees at which the log grade is clipped
    # (arcsin of 0.5, as realworld.grade writes it into the table `import` saves)
    f, _ = _nedc_file(tmp_path, grade_pct=35.0)
    assert load_cycle_file(f).grade_rad[0] == pytest.approx(math.atan(0.35))
    f, _ = _nedc_file(tmp_path, grade_rad=float(np.arcsin(np.clip(0.9, -0.5, 0.5))))
    assert simulate("renault-zoe-q210", load_cycle_file(f)).summary["energy_kwh"] > 0


def test_a_trace_given_by_code_is_held_to_the_same_limits():
    t = np.arange(0.0, 10.0)
    fast = Trace(time_s=t, speed_mps=np.full(10, 500.0 / 3.6), name="fast")
    with pytest.raises(SimulationError, match=r"trace 'fast', row 1: expected a speed of at most 400 km/h"):
        simulate("renault-zoe-q210", fast)
    steep = Trace(time_s=t, speed_mps=np.full(10, 10.0), grade_rad=np.full(10, math.radians(31.0)), name="steep")
    with pytest.raises(
        SimulationError, match=r"trace 'steep', row 1: expected a road slope within \+-30 degrees, found 31"
    ):
        simulate("renault-zoe-q210", steep)


def _gpx(tmp_path, points, maxspeed=None, timed=False):
    pts = []
    for i, (lat, lon, ele) in enumerate(points):
        t = f"<time>2024-01-01T00:{i // 60:02d}:{i % 60:02d}Z</time>" if timed else ""
        x = f"<extensions><maxspeed>{maxspeed}</maxspeed></extensions>" if maxspeed is not None else ""
        pts.append(f'<trkpt lat="{lat}" lon="{lon}"><ele>{ele}</ele>{t}{x}</trkpt>')
    f = tmp_path / "route.gpx"
    f.write_text(
        '<?xml version="1.0"?><gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">'
        f"<trk><name>r</name><trkseg>{''.join(pts)}</trkseg></trk></gpx>",
        encoding="utf-8",
    )
    return f


NORTH = [(48.0 + i * 0.001, 11.0, 500.0) for i in range(50)]  # 50 points 111 m apart, due north


def test_a_route_at_one_elevation_out_of_this_world_is_an_error(tmp_path):
    from evenergy.cycles.gpx import read_gpx

    # every point at 1e300 m: the smoothing's rounding made a 25 % descent of it, and 5.4 km took 0.0017 kWh
    f = _gpx(tmp_path, [(lat, lon, 1e300) for lat, lon, _ in NORTH])
    with pytest.raises(CycleError, match=r"route\.gpx, point 1: expected an elevation within -500\.\.9000 m"):
        read_gpx(f, speed_kmh=50.0)
    # the same route at 500 m is flat
    assert np.all(read_gpx(_gpx(tmp_path, NORTH), speed_kmh=50.0).grade_rad == 0.0)


def test_a_speed_limit_no_road_has_is_an_error(tmp_path):
    from evenergy.cycles.gpx import read_gpx

    with pytest.raises(CycleError, match=r"point 1: expected a speed > 0 and <= 400 km/h, found 1e\+09"):
        read_gpx(_gpx(tmp_path, NORTH, maxspeed=1e9))


def test_a_timed_track_faster_than_a_car_names_the_point(tmp_path):
    from evenergy.cycles.gpx import read_gpx

    # fixes 11.1 km apart, one second apart: 40,000 km/h
    fast = [(48.0 + i * 0.1, 11.0, 500.0) for i in range(50)]
    with pytest.raises(CycleError, match=r"route\.gpx, point 2: the track moves at 40029 km/h"):
        read_gpx(_gpx(tmp_path, fast, timed=True))
    # 111 m a second is 400 km/h: at 11.1 m a second (40 km/h) the track reads
    slow = [(48.0 + i * 0.0001, 11.0, 500.0) for i in range(50)]
    trip = read_gpx(_gpx(tmp_path, slow, timed=True))
    assert np.max(trip.speed_mps) * 3.6 == pytest.approx(40.0, rel=0.01)


def test_an_elevation_column_in_another_unit_is_an_error(tmp_path):
    f, _ = _nedc_file(tmp_path, elevation_m=12_000.0)  # feet or cm would do this in the Alps
    with pytest.raises(CycleError, match=r"row 1: expected an elevation within -500\.\.9000 m in column 'elevation_m'"):
        load_cycle_file(f)


def _geojson(tmp_path, props, text=None):
    import json

    line = [[11.0, 48.0 + i * 0.001, 500.0] for i in range(50)]
    data = {"type": "Feature", "properties": props, "geometry": {"type": "LineString", "coordinates": line}}
    f = tmp_path / "route.geojson"
    f.write_text(text if text is not None else json.dumps(data), encoding="utf-8")
    return f


def test_a_geojson_speed_that_is_not_one_names_its_property(tmp_path):
    from evenergy.cycles.geojson import read_geojson_trip

    assert read_geojson_trip(_geojson(tmp_path, {"speed_kmh": 50})).speed_mps.max() * 3.6 == pytest.approx(50.0)
    # true was read as 1 km/h: the 5.4 km route took 5.4 hours
    with pytest.raises(
        CycleError, match=r"route\.geojson, the file, property 'speed_kmh': expected a speed in km/h, found true"
    ):
        read_geojson_trip(_geojson(tmp_path, {"speed_kmh": True}))
    with pytest.raises(CycleError, match=r"property 'maxspeed': expected a speed > 0 km/h, found -5"):
        read_geojson_trip(_geojson(tmp_path, {"maxspeed": -5}))
    # OpenStreetMap's text values give no limit, as before: the route then asks for a speed
    with pytest.raises(CycleError, match=r"no speed limits; give a speed"):
        read_geojson_trip(_geojson(tmp_path, {"maxspeed": "none"}))


def test_geojson_nested_too_deeply_is_an_error_not_a_crash(tmp_path):
    from evenergy.cycles.geojson import read_geojson_trip

    f = _geojson(tmp_path, {}, text="[" * 100_000 + "]" * 100_000)
    with pytest.raises(CycleError, match=r"route\.geojson: expected a GeoJSON route, found JSON nested too deeply"):
        read_geojson_trip(f)


def test_a_route_whose_elevation_jumps_says_its_slope_was_held(tmp_path):
    from evenergy.cycles.gpx import read_gpx

    # 800 m up between two fixes 111 m apart: the slope is held at 25 % over the window around the jump
    jump = [(lat, lon, 500.0 + (800.0 if i >= 25 else 0.0)) for i, (lat, lon, _) in enumerate(NORTH)]
    trip = read_gpx(_gpx(tmp_path, jump), speed_kmh=50.0)
    assert any("faster than a road" in w and "held at 25%" in w for w in trip.warnings), trip.warnings
    # a steady 5 % climb (5.6 m per 111 m) is a road
    climb = [(lat, lon, 500.0 + 5.56 * i) for i, (lat, lon, _) in enumerate(NORTH)]
    trip = read_gpx(_gpx(tmp_path, climb), speed_kmh=50.0)
    assert not any("faster than a road" in w for w in trip.warnings)
    assert np.nanmax(np.tan(trip.grade_rad)) == pytest.approx(0.05, abs=0.005)
