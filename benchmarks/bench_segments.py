"""Throughput of evenergy.predict.segments.predict_segments: road segments per second.

Plain Python; prints one JSON line per size with the median of the repeats. The segments are random
but reproducible (seed 0): lengths 50 m - 5 km, speeds 20-130 km/h, grades -8..8 %, a per-segment
ambient temperature, and 0-3 stops on a third of them. The first call (numba compilation, or loading
the on-disk cache) is not timed. ``--kernels numba`` (the default) times numba's parallel kernels,
``--kernels precompiled`` the one-thread precompiled ones (``evenergy warmup`` builds them) for the sizes
they serve (:data:`evenergy.predict.segment_layout.AOT_MAX_ROWS`); each line says which ran.

    .venv/bin/python benchmarks/bench_segments.py [--sizes 1000000,10000000] [--repeats 5] [--kernels numba]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np
import pandas as pd


def make_segments(n: int, seed: int = 0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    stops = rng.integers(0, 4, n).astype(float)
    stops[rng.random(n) > 1 / 3] = 0.0
    return pd.DataFrame(
        {
            "length_m": rng.uniform(50.0, 5000.0, n),
            "speed_kmh": rng.uniform(20.0, 130.0, n),
            "grade_pct": rng.uniform(-8.0, 8.0, n),
            "temp_c": rng.uniform(-10.0, 35.0, n),
            "stops": stops,
        }
    )


def main() -> None:
    from evenergy.predict.segments import predict_segments

    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1000000,10000000")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--vehicle", default="renault-zoe-q210")
    ap.add_argument(
        "--no-flags", action="store_true", help="leave the feasibility flags out (the energies alone, as before them)"
    )
    ap.add_argument("--kernels", choices=("numba", "precompiled"), default="numba")
    args = ap.parse_args()
    kw = {"flags": False} if args.no_flags else {}
    from evenergy.engine import aot
    from evenergy.predict import segment_layout as SL
    from evenergy.predict import segments as PS

    if args.kernels == "numba":
        import evenergy.predict.segment_kernels  # noqa: F401  # loaded: every call takes numba's kernels
    elif aot.load(unit=SL.SEGMENTS) is None:
        sys.exit(f"error: no current precompiled segment kernels ({aot.status(unit=SL.SEGMENTS)}); run evenergy warmup")
    predict_segments(make_segments(1000), args.vehicle)  # compile / load cache
    for n in (int(x) for x in args.sizes.split(",")):
        df = make_segments(n)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            out = predict_segments(df, args.vehicle, **kw)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        print(
            json.dumps(
                {
                    "benchmark": "predict_segments",
                    "vehicle": args.vehicle,
                    "segments": n,
                    "flags": not args.no_flags,
                    "kernels": "precompiled" if PS.kernels(n).__name__ == SL.SEGMENTS.name else "numba",
                    "repeats": args.repeats,
                    "median_s": round(med, 4),
                    "min_s": round(min(times), 4),
                    "segments_per_s": round(n / med),
                    "segments_per_s_best": round(n / min(times)),
                    "energy_wh_total": float(out["energy_wh"].sum()),
                    "cpus": os.cpu_count(),
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
