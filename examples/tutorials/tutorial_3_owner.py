"""
Owner: import your logs, calibrate, check, predict and plan a trip
==================================================================

An owner has a few trips logged by an OBD app and wants to know what the next trip will cost. This
tutorial imports four such logs (small synthetic ones shipped in ``examples/tutorials/data/``, made by
``examples/tutorials/make_data.py``: see ``examples/README.md``), calibrates the article's Renault Zoe
preset on three of them, checks the calibration on the fourth, then predicts a trip and plans its
charging stops.
"""

# %%
# Import the logs through a column map
# ------------------------------------
# The app's columns are named in its own way; ``logs.toml`` maps them onto the normalized columns
# (the unit is in the target's name: ``speed_kmh``, ``soc_pct``). Every reader returns SI units and the
# project's sign convention, ``p_batt_w > 0`` while the battery discharges.
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from evenergy import calibrate, predict_trip, read_log
from evenergy.predict.plan import plan_route, read_chargers, route_from_table

try:
    DATA = Path(__file__).resolve().parent / "data"
except NameError:  # run inside the documentation build, from the tutorials' folder
    DATA = Path("data").resolve()
files = sorted(DATA.glob("trip*.csv"))
logs = [read_log(f, format="csv", column_map=DATA / "logs.toml") for f in files]
pd.DataFrame(
    {
        "trip": [f.stem for f in files],
        "minutes": [round(df["time_s"].iloc[-1] / 60, 1) for df in logs],
        "km": [round((df["speed_mps"] * df["time_s"].diff().fillna(0)).sum() / 1000, 2) for df in logs],
        "kWh from the battery": [
            round((df["p_batt_w"] * df["time_s"].diff().fillna(0)).sum() / 3.6e6, 3) for df in logs
        ],
    }
)

# %%
fig, ax = plt.subplots(2, 1, figsize=(7, 4), sharex=True)
ax[0].plot(logs[0]["time_s"], logs[0]["speed_mps"] * 3.6)
ax[0].set_ylabel("km/h")
ax[1].plot(logs[0]["time_s"], logs[0]["p_batt_w"] / 1000)
ax[1].set_ylabel("battery kW")
ax[1].set_xlabel("s")
ax[0].set_title(files[0].stem)
fig.tight_layout()

# %%
# Calibrate on three trips, validate on the fourth
# ------------------------------------------------
# :func:`evenergy.calibrate` fits the road load, mass, auxiliary load and efficiencies to the logged
# battery power, trip by trip, and validates the calibrated car with the engine on the trips it did not
# see.
names = [f.stem for f in files]
result = calibrate(
    logs,
    "renault-zoe-q210",
    train=names[:3],
    validate_on=names[3:],
    parameters=["rolling_resistance_coefficient", "aux_base_load_w", "payload_kg"],
    run_baseline=False,
)
pd.DataFrame(
    {
        k: {"base": v.get("base"), "calibrated": v.get("value"), "std": v.get("std")}
        for k, v in result.parameters.items()
    }
).T

# %%
# The quality verdict
# -------------------
# How well does the calibrated car reproduce a trip it was not fitted on? The validation compares the
# simulated battery power with the logged one second by second, and the trip energies. The calibration's
# quality gate then says what the logs could not decide: parameters at a bound or not determined,
# parameters the logs tie together, too few held-out trips, a plain regression that does better. Each
# warning widens the prediction intervals that use this calibration.
overall = result.validation.overall
print(f"held-out trip: R2 {overall['r2']:.3f}, trip energy error {overall['trip_energy_mape_pct']:.2f} %")
for w in result.warnings:
    print(f"warning [{w['code']}]: {w['message']}")
print(f"{len(result.warnings)} warning(s): prediction intervals widened x{result.interval_widening:.2f}")

# %%
# Predict a trip with the calibrated car
# --------------------------------------
# First a mixed commute (the WLTC class 3b cycle as the trip) on a cold morning at 80 % charge: the
# energy, the consumption and the charge left.
car = result.vehicle
pred = predict_trip(car, "wltc3b", soc0=0.8, temp_c=5.0)
print({k: round(pred.summary[k], 3) for k in ("energy_kwh", "consumption_wh_per_km", "soc_end") if k in pred.summary})

# %%
# Plan the charging stops
# -----------------------
# Then a 60 km route (``route.csv``: points with elevation and the speed of each section) at 60 %
# charge: too far for the 22 kWh pack on a cold day, so :func:`evenergy.predict.plan.plan_route` picks
# the chargers of ``chargers.csv`` (AC ones: the Q210 has no DC inlet) that get the car there with
# 10 % to spare.
route = route_from_table(pd.read_csv(DATA / "route.csv"), name="to the coast")
chargers = read_chargers(DATA / "chargers.csv")
plan = plan_route(car, route, chargers, soc0=0.6, min_arrival_soc=0.10, temp_c=5.0)
print({k: round(float(v), 3) for k, v in plan.totals.items() if isinstance(v, (int, float))})
pd.DataFrame(plan.legs)
