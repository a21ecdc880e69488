"""
Researcher: reproduce the article, then extend it
=================================================

The article (Mediouni et al., Energies 15 (2022) 6490) models a Renault Zoe Q210, drives it on the
standard cycles, builds a synthetic dataset over a grid of wind, slope, rolling resistance and mass
(its Table 4), and fits the maps of its equations 16 and 17 from mechanical to battery power. This
tutorial runs each step on a small scale, then changes the two things a researcher changes first: the
car and the grid.

Every number printed here is computed when the documentation is built.
"""

# %%
# The article's car and the cycles (Tables 1 and 2)
# -------------------------------------------------
# The preset ``renault-zoe-q210`` holds Table 1; :func:`evenergy.cycle_metrics` computes Table 2 from
# the official speed tables.
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd

from evenergy import article, build_dataset, cycle_metrics, load_vehicle, read_dataset, simulate
from evenergy.learn.maps import fit_article_maps

zoe = load_vehicle("renault-zoe-q210")
print({k: getattr(zoe, k) for k in article.TABLE_1})

table2 = pd.DataFrame(
    {
        label: {k: round(float(cycle_metrics(name)[k]), 2) for k in article.TABLE_2}
        for label, name in article.TABLE_2_CYCLES.items()
    }
)
table2

# %%
# Energy on the cycles, and a different car
# -----------------------------------------
# :func:`evenergy.simulate` runs the backward engine (the speed trace is followed exactly). The
# second car is the Peugeot e-208 preset: heavier, more powerful, a larger pack.
cars = ["renault-zoe-q210", "peugeot-e208"]
cycles = ["nedc", "wltc3b", "hwfet"]
rows = []
for car in cars:
    for cyc in cycles:
        s = simulate(car, cyc).summary
        rows.append(
            {
                "vehicle": car,
                "cycle": cyc,
                "Wh/km": round(s["consumption_wh_per_km"], 1),
                "regen kWh": round(s["regen_kwh"], 3),
                "motor losses kWh": round(s["loss_motor_kwh"], 3),
            }
        )
energy = pd.DataFrame(rows)
energy

# %%
fig, ax = plt.subplots(figsize=(6, 3))
energy.pivot(index="cycle", columns="vehicle", values="Wh/km").plot.bar(ax=ax, rot=0)
ax.set_ylabel("Wh/km at the battery")
ax.set_title("Consumption per cycle, two cars")
fig.tight_layout()

# %%
# A different grid for the synthetic dataset (eq. 15)
# ---------------------------------------------------
# The article's grid (Table 4) has 5 x 7 x 5 x 6 = 1050 scenarios. A grid is a dictionary of
# values per parameter; this one is small (2 x 3 x 2 x 2 = 24 scenarios) so that the build takes
# seconds, and it reaches further in slope than the article's 9 degrees would suggest for a city car.
grid = {
    "wind_mps": {"values": [0, 10]},
    "slope_deg": {"values": [-6, 0, 6]},
    "crr": {"values": [0.01, 0.03]},
    "mass_kg": {"values": [1468, 1768]},
}
workdir = Path(tempfile.mkdtemp(prefix="evenergy-tutorial-"))
summary = build_dataset(workdir / "zoe.parquet", vehicle=zoe, grid=grid)
print(summary.n_scenarios, "scenarios,", summary.n_rows, "one-second rows", summary.rows_per_mode)

# %%
# The article's fits on the new dataset (eq. 16 and 17, Tables 7 and 8)
# ---------------------------------------------------------------------
# :func:`evenergy.learn.maps.fit_article_maps` fits each mode with the article's functional form by
# trust-region least squares. The regeneration efficiency is fitted only where the mechanical power
# is large enough for the ratio to mean something (``min_mech_power_w``, 500 W by default).
df = read_dataset(workdir / "zoe.parquet")
fits = fit_article_maps(df, max_samples=3000)
pd.DataFrame(
    {
        name: {"model": f.fit.model, "R2": round(f.all_rows["r2"], 4), "rows": f.n_rows}
        | {k: float(f"{v:.4g}") for k, v in zip(f.fit.names, f.fit.values)}
        for name, f in fits.items()
    }
).T

# %%
# Beside the article's own coefficients of eq. 17 (Table 8, fitted on its car's real logs):
print({k: v[0] for k, v in article.TABLE_8["coefficients"].items()}, "R2", article.TABLE_8["r2"])
