"""
Fleet developer: a million road segments, then a Dask cluster
=============================================================

A routing or fleet service asks for the energy of many road segments at once: one call of
:func:`evenergy.predict_segments` takes a table of segments (length, travel speed, grade, stops) and
returns the battery energy of each, through the same compiled powertrain chain as the engines. This
tutorial times a million segments in one process, then spreads a batch over a small local Dask cluster
with :func:`evenergy.distributed.predict_segments_distributed`.
"""

# %%
# A million synthetic segments
# ----------------------------
# Lengths of 50 m to 2 km, speeds of an urban-to-motorway mix, grades of a hilly region, a stop now and
# then; seeded, so that every build predicts the same table.
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from evenergy import predict_segments

rng = np.random.default_rng(7)
n = 1_000_000
segments = pd.DataFrame(
    {
        "length_m": rng.uniform(50.0, 2000.0, n),
        "speed_kmh": rng.choice([30.0, 50.0, 80.0, 110.0, 130.0], n, p=[0.2, 0.35, 0.25, 0.15, 0.05]),
        "grade_pct": np.clip(rng.normal(0.0, 2.5, n), -10.0, 10.0),
        "stops": rng.poisson(0.2, n).astype(float),
    }
)
segments.head()

# %%
# One call, one process
# ---------------------
t0 = time.perf_counter()
energies = predict_segments(segments, "renault-zoe-q210", temp_c=10.0)
seconds = time.perf_counter() - t0
print(f"{n:,} segments in {seconds:.2f} s ({n / seconds / 1e6:.2f} million per second)")
energies.head()

# %%
# Energy per kilometre against the travel speed and the grade:
per_km = energies["energy_wh"] / (segments["length_m"] / 1000.0)
fig, ax = plt.subplots(figsize=(6, 3))
for v, g in segments.assign(wh_per_km=per_km).groupby("speed_kmh"):
    b = g.groupby(pd.cut(g["grade_pct"], np.arange(-10, 11, 2)), observed=True)["wh_per_km"].median()
    ax.plot([iv.mid for iv in b.index], b.to_numpy(), marker="o", label=f"{v:g} km/h")
ax.set_xlabel("grade (%)")
ax.set_ylabel("Wh/km (median)")
ax.legend(fontsize=7)
fig.tight_layout()

# %%
# The same on a Dask cluster
# --------------------------
# A local cluster of two workers in this process (``processes=False``: threads, no new interpreters)
# stands in for a real one; with a scheduler address instead, the same call runs on remote workers.
# The batch is split into partitions of rows; each runs the same compiled kernels on a worker and the
# results come back as one table (or are written as Parquet parts with ``out_dir``).
from distributed import Client, LocalCluster

from evenergy.distributed import predict_segments_distributed

batch = segments.iloc[:200_000]
with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
    with Client(cluster) as client:
        t0 = time.perf_counter()
        dist = predict_segments_distributed(
            batch, "renault-zoe-q210", client=client, partition_rows=50_000, temp_c=10.0
        )
        print(f"{len(batch):,} segments on 2 workers in {time.perf_counter() - t0:.2f} s")

# %%
# The cluster's answer is the single process's, segment for segment:
same = np.allclose(
    dist.sort_values("segment_id")["energy_wh"].to_numpy() if "segment_id" in dist else dist["energy_wh"].to_numpy(),
    energies["energy_wh"].to_numpy()[: len(batch)],
)
print("identical to the single-process result:", same)
assert same
