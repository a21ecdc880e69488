"""Log importers against the real logs in ../shared/data/ and the hand-made CanZE files.

Every energy check integrates V*I in the test itself, from the raw file read independently of the
package (plain pandas or the csv module and a trapezoid written here).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import SHARED_DATA
from evenergy.realworld.logs import detect_format, read_log, read_logs, summary

DATA = SHARED_DATA
CANZE = Path(__file__).resolve().parents[1] / "data" / "canze"
TUM = DATA / "bmw_i3_tum"
CARSCANNER = DATA / "peugeot_e208_carscanner"
LEAFSPY = DATA / "nissan_leaf_leafspy"


def _files(folder: Path, pattern: str):
    if not folder.is_dir():
        return [pytest.param(None, marks=pytest.mark.skip(reason=f"data folder {folder} is absent"))]
    return [pytest.param(p, id=str(p.relative_to(folder))) for p in sorted(folder.glob(pattern))]


def trap(t, y) -> float:
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    return float(np.sum((y[1:] + y[:-1]) * (t[1:] - t[:-1])) / 2.0)


# ------------------------------------------------------------------------------------------------
# TUM BMW i3


@pytest.mark.parametrize("path", _files(TUM, "Trip*.csv"))
def test_tum_every_file(path):
    df = read_log(path)
    raw = pd.read_csv(
        path,
        sep=";",
        encoding="latin-1",
        usecols=lambda c: c.strip() in ("Time [s]", "Velocity [km/h]", "Battery Voltage [V]", "Battery Current [A]"),
    )
    raw.columns = [c.strip() for c in raw.columns]
    t = raw["Time [s]"].to_numpy()
    # The dataset counts current negative in discharge: discharge energy is -V*I.
    e_ref_kwh = trap(t, -raw["Battery Voltage [V]"] * raw["Battery Current [A]"]) / 3.6e6
    d_ref_km = trap(t, raw["Velocity [km/h]"] / 3.6) / 1000.0
    s = summary(df)
    assert s["energy_kwh"] > 0.2
    assert s["energy_kwh"] == pytest.approx(e_ref_kwh, rel=5e-3)
    assert s["distance_km"] == pytest.approx(d_ref_km, rel=5e-3)
    assert df.attrs["format"] == "tum" and df.attrs["vehicle_hint"] == "bmw-i3-60ah"
    assert df["time_s"].iloc[0] == 0.0 and np.all(np.diff(df["time_s"]) > 0)
    # SI and signs: speed in m/s, SOC in 0..1, mostly discharging while driving.
    assert df["speed_mps"].max() < 160 / 3.6
    assert 0.0 <= df["soc"].min() and df["soc"].max() <= 1.0
    assert not df["soc"].isna().any(), "short SoC gaps must be filled"
    assert {
        "elevation_m",
        "motor_torque_nm",
        "throttle_pct",
        "accel_logged_mps2",
        "regen_signal",
        "p_aux_w",
        "ambient_temp_c",
    } <= set(df.columns)


def test_tum_distance_matches_overview_table():
    """The campaign's Overview.xlsx lists each trip's distance: an independent published number."""
    if not (TUM / "Overview.xlsx").is_file():
        pytest.skip(f"{TUM}/Overview.xlsx is absent")
    ov = pd.read_excel(TUM / "Overview.xlsx")
    ov = ov.set_index(ov.columns[0])
    for name in ("TripA01", "TripA06", "TripB02", "TripB27"):
        if not (TUM / f"{name}.csv").is_file():
            continue
        d = summary(read_log(TUM / f"{name}.csv"))["distance_km"]
        assert d == pytest.approx(float(ov.loc[name, "Distance [km]"]), rel=5e-3), name


def test_tum_winter_gaps_are_reported():
    path = TUM / "TripB13.csv"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    df = read_log(path)
    g = df.attrs["gaps"]["soc"]
    assert g["filled"] == 13 and g["left"] == 0  # 13 missing SoC samples at the end of the file
    assert df.attrs["start_datetime"] == "2020-01-03T13:23:24"


def test_tum_summer_heater_can_signal_is_not_used():
    path = TUM / "TripA06.csv"  # Heating Power CAN stuck at 5.3 kW for the whole summer trip
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    df = read_log(path)
    raw = pd.read_csv(path, sep=";", encoding="latin-1", usecols=["AirCon Power [kW]"])
    np.testing.assert_allclose(df["p_aux_w"].to_numpy(), raw["AirCon Power [kW]"].to_numpy() * 1000.0)


# ------------------------------------------------------------------------------------------------
# Car Scanner (Peugeot e-208)


def _carscanner_reference(path: Path) -> tuple[float, float]:
    """Energy (kWh) and distance (km) from the raw readings with the csv module.

    Each current reading is multiplied by the last voltage read before it; speed and V*I are
    integrated with the trapezoid rule on their own reading times.
    """
    with open(path, encoding="utf-8", newline="") as fh:
        r = csv.reader(fh)
        header = next(r)
        iv = next(i for i, h in enumerate(header) if h.startswith("Battery DC Voltage"))
        ii = next(i for i, h in enumerate(header) if h.startswith("Battery DC Current"))
        isp = next(i for i, h in enumerate(header) if h.startswith("Vehicle speed"))
        tp, p, ts, sp = [], [], [], []
        last_v = None
        day = 0.0
        prev = None
        for row in r:
            if not row:
                continue
            hh, mm, ss = row[0].split(":")
            t = int(hh) * 3600 + int(mm) * 60 + float(ss)
            if prev is not None and t < prev - 43200:
                day += 86400.0
            prev = t
            t += day
            if row[iv]:
                last_v = float(row[iv])
            if row[ii] and last_v is not None:
                tp.append(t)
                p.append(last_v * float(row[ii]))
            if row[isp]:
                ts.append(t)
                sp.append(float(row[isp]) / 3.6)
    return trap(tp, p) / 3.6e6, trap(ts, sp) / 1000.0


@pytest.mark.parametrize("path", _files(CARSCANNER, "**/*.csv"))
def test_carscanner_every_file(path):
    assert detect_format(path) == "carscanner"
    df = read_log(path)
    e_ref, d_ref = _carscanner_reference(path)
    s = summary(df)
    assert abs(e_ref) > 0.5
    assert s["energy_kwh"] == pytest.approx(e_ref, rel=5e-3)
    assert s["distance_km"] == pytest.approx(d_ref, rel=5e-3, abs=0.01)
    assert df.attrs["vehicle_hint"] == "peugeot-e208"
    assert df.attrs["start_datetime"][:10] == path.name[:10]
    # The car's own HV power PID (kW, discharge positive) integrates to the same energy as V*I.
    ok = df["p_batt_logged_w"].notna().to_numpy()
    e_logged = trap(df["time_s"][ok], df["p_batt_logged_w"][ok]) / 3.6e6
    assert e_logged == pytest.approx(s["energy_kwh"], rel=2e-2)


# Trip table of the data's author (peugeot_e208_carscanner/README.md): distance in km.
AUTHOR_DISTANCE_KM = {
    "Trip_2024-03-02_06-47-09/2024-03-02_06-47-09_01-drive.csv": 157.67,
    "Trip_2024-03-02_06-47-09/2024-03-02_06-47-09_03-drive.csv": 110.89,
    "2024-02-26_18-40-37.csv": 9.5,
    "2024-01-21_08-56-39.csv": 55.22,
    "2024-01-05_14-04-13_100kmh-test.csv": 31.39,
    "2024-01-05_11-26-58_150kmh-test.csv": 25.15,
    "2023-12-22_10-51-32.csv": 21.72,
}


def test_carscanner_distances_match_the_authors_table():
    if not CARSCANNER.is_dir():
        pytest.skip(f"{CARSCANNER} is absent")
    for rel, km in AUTHOR_DISTANCE_KM.items():
        d = summary(read_log(CARSCANNER / rel))["distance_km"]
        assert d == pytest.approx(km, rel=5e-3), rel


def test_carscanner_fast_charging_stop_is_negative_energy():
    path = CARSCANNER / "Trip_2024-03-02_06-47-09" / "2024-03-02_06-47-09_02-charging.csv"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    s = summary(read_log(path))
    assert s["energy_kwh"] < -20.0  # about 26 kWh put into a 50 kWh pack
    assert s["soc_end"] - s["soc_start"] > 0.5
    assert s["distance_km"] < 1.0


def test_carscanner_midnight_crossing(tmp_path):
    p = tmp_path / "2024-01-31_23-59-50.csv"
    p.write_text(
        'time,"Battery DC Current (A)","Battery DC Voltage (V)","Vehicle speed (km/h)",\n'
        "23:59:58.000,10,,,\n23:59:58.500,,400,,\n23:59:59.000,,,36,\n"
        "00:00:00.000,10,,,\n00:00:00.500,,400,,\n00:00:01.000,,,36,\n"
        "00:00:02.000,10,,,\n00:00:02.500,,400,,\n00:00:03.000,,,36,\n",
        encoding="utf-8",
    )
    df = read_log(p)
    # Grid from 23:59:59.000 (all three PIDs read) to 00:00:02.000, every 0.5 s.
    assert df["time_s"].iloc[-1] == pytest.approx(3.0)
    assert df.attrs["start_datetime"] == "2024-01-31T23:59:59.000"
    np.testing.assert_allclose(df["p_batt_w"], 4000.0)
    np.testing.assert_allclose(df["speed_mps"], 10.0)


# ------------------------------------------------------------------------------------------------
# Leaf Spy (Nissan Leaf)


@pytest.mark.parametrize("path", _files(LEAFSPY, "*.csv"))
def test_leafspy_every_file(path):
    assert detect_format(path) == "leafspy"
    df = read_log(path)
    with open(path, encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    t = [float(r["epoch time"]) for r in rows]
    p = [float(r["Pack Volts"]) * float(r["Pack Amps"]) for r in rows]  # amps positive in discharge
    v = [float(r["Speed"]) * 0.44704 for r in rows]
    s = summary(df)
    assert s["energy_kwh"] == pytest.approx(trap(t, p) / 3.6e6, rel=5e-3)
    assert s["distance_km"] == pytest.approx(trap(t, v) / 1000.0, rel=5e-3)
    # Degrees and decimal minutes, by hand: "34 11.28809" -> 34 + 11.28809/60.
    lat0, lon0 = rows[0]["Lat"].split(), rows[0]["Long"].split()
    assert df["latitude_deg"].iloc[0] == pytest.approx(float(lat0[0]) + float(lat0[1]) / 60.0, abs=1e-9)
    assert df["longitude_deg"].iloc[0] == pytest.approx(
        math.copysign(abs(float(lon0[0])) + float(lon0[1]) / 60.0, float(lon0[0])), abs=1e-9
    )
    assert df["elevation_m"].iloc[0] == pytest.approx(float(rows[0]["Elv"]) * 0.3048)
    assert df["soc"].iloc[0] == pytest.approx(float(rows[0]["SOC"]) / 1e6)


def test_leafspy_sample_trip_is_the_published_one():
    path = LEAFSPY / "LeafSpy_Log.csv"
    if not path.is_file():
        pytest.skip(f"{path} is absent")
    df = read_log(path)
    s = summary(df)
    # Published description: about 140 km of mostly highway driving, about 330 m of net descent.
    assert 130.0 < s["distance_km"] < 150.0
    assert -380.0 < df["elevation_m"].iloc[-1] - df["elevation_m"].iloc[0] < -280.0
    assert df.attrs["vehicle_hint"] == "nissan-leaf-40kwh"
    # Ambient 77.9 (°F) at the start is 25.5 °C.
    assert df["ambient_temp_c"].iloc[0] == pytest.approx((77.9 - 32) * 5 / 9)


# ------------------------------------------------------------------------------------------------
# CanZE (hand-made files, see tests/data/canze/README.md)


def _canze_reference(path: Path):
    t, p, v = [], [], []
    for line in path.read_text(encoding="utf-8").splitlines():
        f = line.split(";")
        t.append(int(f[0]) * 256 / 1000.0)  # the logger writes epoch milliseconds >> 8
        volt = float(f[5].replace(",", "."))
        amp = float(f[6].replace(",", "."))
        p.append(volt * amp)
        v.append(float(f[2].replace(",", ".")) / 3.6)
    return t, p, v


@pytest.mark.parametrize("name", ["data-2024-05-12-10-30-00.log", "data-2024-05-12-10-30-00-fr.log"])
def test_canze_hand_made_files(name):
    path = CANZE / name
    assert detect_format(path) == "canze"
    df = read_log(path)
    t, p, v = _canze_reference(path)
    sign = -1.0 if name.endswith("-fr.log") else 1.0  # the French file counts current negative in discharge
    assert summary(df)["energy_kwh"] == pytest.approx(sign * trap(t, p) / 3.6e6, rel=1e-7)
    assert summary(df)["distance_km"] == pytest.approx(trap(t, v) / 1000.0, rel=1e-7)
    assert df.attrs["vehicle_hint"] == "renault-zoe-q210"
    assert df.attrs["start_datetime"] == "2024-05-12T10:30:00"
    assert len(df) == 18
    # Line 5: 45 km/h, 377.8 V, 42.5 A in discharge.
    assert df["speed_mps"].iloc[4] == pytest.approx(12.5)
    assert df["p_batt_w"].iloc[4] == pytest.approx(377.8 * 42.5)
    assert df["time_s"].iloc[4] == pytest.approx(
        ((1715502600000 + 20000 + 148) >> 8) * 0.256 - (1715502600000 >> 8) * 0.256
    )


def test_canze_locale_and_sign_variants_agree():
    a = read_log(CANZE / "data-2024-05-12-10-30-00.log")
    b = read_log(CANZE / "data-2024-05-12-10-30-00-fr.log")
    assert b.attrs["current_sign_source"] == "discharge-negative"
    assert b.attrs["decimal_comma"] is True
    np.testing.assert_allclose(a["p_batt_w"], b["p_batt_w"])
    np.testing.assert_allclose(a["speed_mps"], b["speed_mps"])
    assert np.isnan(a["soc"].iloc[0]) and b["soc"].iloc[0] == pytest.approx(0.824)


def test_read_logs_concatenates_with_trip_column():
    files = [CANZE / "data-2024-05-12-10-30-00.log", CANZE / "data-2024-05-12-10-30-00-fr.log"]
    long = read_logs(files, concat=True)
    assert list(long["trip"].unique()) == [f.stem for f in files]
    assert len(long) == 36
    assert len(read_logs(files)) == 2


def test_format_detected_behind_a_byte_order_mark_whatever_the_encoding_after_it(tmp_path):
    # a TUM header (latin-1 degree sign) behind a UTF-8 byte-order mark that an editor added
    path = tmp_path / "TripX.csv"
    path.write_bytes(b"\xef\xbb\xbfTime [s];Velocity [km/h];Ambient Temperature [\xb0C]\n0;0;5\n")
    assert detect_format(path) == "tum"


def test_carscanner_file_resaved_in_a_windows_code_page_reads_as_the_app_wrote_it(tmp_path):
    # the app writes UTF-8 with the sign U+2103; a spreadsheet re-saving the file in Windows-1252 writes
    # "°C" as the single byte 0xb0: the same columns and values either way
    rows = []
    for k in range(120):
        t = f"12:00:{k // 2:02d}.{(k % 2) * 500:03d}"
        rows.append([t, "7.5", "", "", ""] if k % 4 == 0 else [t, "", f"{20 + k % 7}", "", ""])
        rows.append([t, "", "", "395.5", f"{36 + k % 5}"])

    def write(path, sign, enc):
        head = f'time,"Ambient temperature ({sign})","Battery DC Current (A)","Battery DC Voltage (V)","Vehicle speed (km/h)",'
        path.write_bytes(("\n".join([head, *(",".join(r) + "," for r in rows)]) + "\n").encode(enc))

    utf8, cp = tmp_path / "2024-01-05_12-00-00.csv", tmp_path / "w" / "2024-01-05_12-00-00.csv"
    cp.parent.mkdir()
    write(utf8, "\u2103", "utf-8")
    write(cp, "\u00b0C", "cp1252")
    a, b = read_log(utf8), read_log(cp)
    assert detect_format(cp) == "carscanner"
    assert list(a.columns) == list(b.columns) and "ambient_temp_c" in b.columns
    pd.testing.assert_frame_equal(a, b)


def test_table_with_rows_without_a_trip_name_or_a_true_false_signal_is_an_error(tmp_path):
    from evenergy.errors import LogFormatError
    from evenergy.realworld.trips import load_trips

    t = np.arange(0.0, 120.0, 1.0)
    a = pd.DataFrame({"time_s": t, "speed_mps": 10.0, "p_batt_w": 8000.0})
    table = pd.concat([a.assign(trip=None), a.assign(trip="b")], ignore_index=True)
    table.to_parquet(tmp_path / "two.parquet")
    # grouping by trip would drop the unnamed rows and go on with one trip
    with pytest.raises(LogFormatError, match="row 1, column 'trip': expected a trip name"):
        load_trips([tmp_path / "two.parquet"])
    a.assign(speed_mps=a["speed_mps"] > 5.0).to_parquet(tmp_path / "flag.parquet")
    with pytest.raises(LogFormatError, match="column 'speed_mps': expected speed_mps as numbers, found true/false"):
        read_log(tmp_path / "flag.parquet")
    # a brake flag stays a flag
    a.assign(brake=np.arange(t.size) % 10 == 0).to_parquet(tmp_path / "brake.parquet")
    assert read_log(tmp_path / "brake.parquet")["brake"].sum() == 12
