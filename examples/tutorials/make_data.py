"""Write the small inputs of the tutorials into ``examples/tutorials/data/`` (run from the repository root).

Nothing here is measured: each log is the project's own forward simulation of a standard cycle with a
"true" car that differs from the preset (more rolling resistance, a heavier auxiliary load, a driver and
passenger aboard), sampled at 1 Hz with measurement noise of a fixed seed, and written in the layout of a
generic OBD app export (column names with units in brackets, current positive while discharging).
Calibrating the preset on these logs should move it towards the true car; that is what the owner
tutorial checks. The route is a hand-made straight-line trip of about 60 km through invented
coordinates, with an elevation profile, and the charger file lists two chargers along it.

    PYTHONPATH=src python examples/tutorials/make_data.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from evenergy import Conditions, load_vehicle, simulate

OUT = Path(__file__).resolve().parent / "data"
#: the car that "drove" the logs: the preset with these changes
TRUE_CAR = {"rolling_resistance_coefficient": 0.0125, "aux_base_load_w": 450.0, "payload_kg": 150.0}
#: cycle, ambient temperature (degC) and initial SOC of each trip
TRIPS = [("udds", 12.0, 0.90), ("hwfet", 15.0, 0.80), ("nedc", 9.0, 0.85), ("wltc2", 14.0, 0.75)]
SEED = 20221006


def write_logs() -> None:
    rng = np.random.default_rng(SEED)
    car = load_vehicle("renault-zoe-q210").replace(name="zoe-true", **TRUE_CAR)
    for i, (cycle, temp_c, soc0) in enumerate(TRIPS, start=1):
        ts = simulate(car, cycle, "forward", Conditions(temp_c=temp_c, soc0=soc0)).timeseries
        ts = ts[np.isclose(ts["time_s"] % 1.0, 0.0)]  # 1 Hz
        n = len(ts)
        log = pd.DataFrame(
            {
                "Time [s]": ts["time_s"].to_numpy(),
                "Speed [km/h]": np.round(np.maximum(ts["speed_mps"].to_numpy() * 3.6 + rng.normal(0, 0.3, n), 0), 1),
                "Pack voltage [V]": np.round(ts["v_batt_v"].to_numpy() + rng.normal(0, 0.5, n), 1),
                "Pack current [A]": np.round(ts["i_batt_a"].to_numpy() + rng.normal(0, 0.8, n), 1),
                "SoC [%]": np.round(ts["soc"].to_numpy() * 100, 1),
                "Ambient [C]": temp_c,
            }
        )
        log.to_csv(OUT / f"trip{i:02d}_{cycle}.csv", index=False)


def write_route() -> None:
    n = 61  # a point per km, heading north-east
    km = np.arange(n, dtype=float)
    lat = 48.0 + km * 0.0064
    lon = 2.0 + km * 0.0095
    elevation = 120.0 + 80.0 * np.sin(km / 9.0) + 0.8 * km
    speed = np.where((km < 8) | (km > 52), 50.0, 110.0)
    pd.DataFrame(
        {"lat": lat.round(6), "lon": lon.round(6), "elevation_m": elevation.round(1), "speed_kmh": speed}
    ).to_csv(OUT / "route.csv", index=False)
    pd.DataFrame(
        {
            "name": ["Aire de la Plaine", "Centre commercial"],
            "lat": [lat[22], lat[41]],
            "lon": [lon[22], lon[41]],
            "power_kw": [43.0, 22.0],
            "connector": ["type2", "type2"],
            "price_per_kwh": [0.49, 0.35],
        }
    ).to_csv(OUT / "chargers.csv", index=False)


if __name__ == "__main__":
    OUT.mkdir(exist_ok=True)
    write_logs()
    write_route()
