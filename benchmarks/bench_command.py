"""Whole commands, each timed as one process, beside FASTSim's best single-process loop in the same run.

* ``evenergy simulate --scenarios S.csv --cycle udds --out R.parquet`` on N UDDS scenarios (default
  100,000; payloads and winds as bench_engines.py), backward and forward: interpreter start, imports,
  cache load, CSV in, kernels, Parquet out, exit. Throughput in vehicle-seconds per wall-clock second;
* FASTSim 3.1's best single-process loop (``SimDrive.walk()``, history off: the best of bench_peers.py's
  configurations) on ``--fastsim-n`` UDDS runs of its Zoe, timed in this process between our repeats
  (interleaved, so that a change of the machine's load hits both);
* start-up: ``evenergy --help`` and one warm ``evenergy simulate --cycle udds``; the first
  ``evenergy predict --segments`` on 10^6 rows (CSV in, Parquet out);
* the backward step in ns per vehicle-second per thread (the kernel alone, one thread), beside an estimate
  of this CPU's limit for it (see ``cpu_limit``);
* ``--cold``: ``evenergy warmup`` into an empty NUMBA_CACHE_DIR (what an installation pays once).

Every row carries the load average when it was measured and its target.

    python benchmarks/bench_command.py [--n 100000] [--repeats 3] [--fastsim-n 300] [--cold]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import (  # noqa: E402
    CROSS_CHECK_VEHICLE,
    FASTSIM_VEHICLE,
    batch_payloads_winds,
    emit,
    load_average,
    log,
    machine_info,
    stats,
)
from bench_startup import evenergy_command  # noqa: E402

TARGETS = {
    "help_s": 0.3,
    "simulate_warm_s": 0.8,
    "first_simulate_s": 3.0,
    "first_segments_s": 3.0,
    "backward_vs_fastsim": 50.0,
    "forward_vs_fastsim": 10.0,
}
UDDS_S = 1369.0


CPU: list[float] = []
"""CPU seconds (user + system) of each command run, in order: on a loaded machine the wall time is mostly
waiting for a core, the CPU time what the command itself costs."""


def run(argv: list[str], env: dict | None = None, timeout: float = 1800) -> float:
    import resource

    c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True, env=env, timeout=timeout)
    dt = time.perf_counter() - t0
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append((c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime))
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["no message"])[-1]
        raise RuntimeError(f"{' '.join(argv[1:4])} exited {r.returncode}: {tail}")
    return dt


def with_load(values: list[float], loads: list[float], cpu: list[float] | None = None, **extra) -> dict:
    out = stats(values)
    out["load_average_1min"] = [round(x, 2) for x in loads]
    if cpu:
        out["cpu_seconds"] = stats(cpu)
    out.update(extra)
    return out


def cpu_limit() -> dict:
    """An estimate of the backward step's cost at this CPU's limit, per scenario-step.

    Operations per step on the common (traction) path of :func:`evenergy.engine.chain.step_core`, counted
    from its source: road load 12 flops; wheel power 1; battery state (a linear look-up on the SOC grid, two
    rows) 11 flops + 4 loads; shaft power 1; motor loss (a bilinear look-up on the uniform loss map) 16 flops
    + 4 loads; flags 7; battery response (the current from P = (OCV - R I) I) 13 flops + 1 sqrt + 1 divide;
    SOC 3; the summary's 15 sums 27 flops: about 92 flops, 1 sqrt, 1 divide, 2 table look-ups (8 gathered
    loads) and ~35 loads/stores of parameters and sums.

    * scalar: 2 FP ports (FMA), so 92 / 2 = 46 cycles of arithmetic, the square root and division (~4-6
      cycles of throughput each) and the loads (2 ports) overlapping them: ~46-50 cycles;
    * vectorised across scenarios at the SIMD width W (the SOC recurrence is per scenario: independent
      across scenarios, serial in time): 92 / W cycles of arithmetic, the 8 gathered loads at ~1 cycle per
      lane each, the vector square root and division ~2 cycles per lane each, the loads / W.
    """
    flags = ""
    mhz = 0.0
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("flags") and not flags:
                flags = line
            if line.startswith("cpu MHz") and not mhz:
                mhz = float(line.split(":")[1])
    except OSError:
        pass
    f = set(flags.split())
    width = 8 if "avx512f" in f else 4 if "avx2" in f or "avx" in f else 2
    ghz = (mhz or 2000.0) / 1000.0
    flops, loads, gathers = 92, 35, 8
    scalar_cycles = max(flops / 2.0, loads / 2.0)  # 2 FP ports, 2 load ports, sqrt and divide overlapped
    simd_cycles = flops / width + gathers * 1.0 + 4.0 + loads / 2.0 / width  # per scenario-step
    return {
        "simd_width_doubles": width,
        "isa": "avx512f" if width == 8 else "avx2" if width == 4 else "sse2",
        "clock_ghz": ghz,
        "flops_per_step": flops,
        "table_lookups_per_step": 2,
        "gathered_loads_per_step": gathers,
        "scalar_limit_ns": scalar_cycles / ghz,
        "simd_limit_ns": simd_cycles / ghz,
    }


def kernel_ns_per_step(n: int = 1000, repeats: int = 9) -> dict:
    """The backward batch kernel alone, one thread: ns per vehicle-second (one UDDS step is one second)."""
    import numba
    import pandas as pd

    from evenergy.engine.simulation import simulate_batch

    payload, wind = batch_payloads_winds(n)
    scen = pd.DataFrame({"payload_kg": payload, "wind_mps": wind})
    simulate_batch(CROSS_CHECK_VEHICLE, scen.head(16), cycle="udds")
    numba.set_num_threads(1)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        simulate_batch(CROSS_CHECK_VEHICLE, scen, cycle="udds")
        times.append(time.perf_counter() - t0)
    st = stats([t / (n * UDDS_S) * 1e9 for t in times])
    st["load_average_1min"] = load_average()[0] if load_average() else None
    return st


def fastsim_loop(n: int):
    """FASTSim's best single-process loop (walk, history off) as a timing function, or the reason it is absent."""
    try:
        from bench_peers import _fastsim_loop, _fastsim_vehicles, _import_fastsim

        fsim = _import_fastsim()
    except ImportError as exc:
        return None, f"fastsim not installed ({exc}); pip install -e .[bench]"
    payloads, _ = batch_payloads_winds(n)
    vehicles, _ = _fastsim_vehicles(fsim, payloads, history=False)
    cyc = fsim.Cycle.from_resource("udds.csv")
    _fastsim_loop(fsim, vehicles[:5], cyc, "walk")

    def timed() -> float:
        c0, t0 = time.process_time(), time.perf_counter()
        _fastsim_loop(fsim, vehicles, cyc, "walk")
        CPU.append(time.process_time() - c0)
        return time.perf_counter() - t0

    return timed, f"FASTSim {fsim.__version__} SimDrive.walk(), history off, {FASTSIM_VEHICLE}, {n} x udds.csv"


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=100_000, help="scenarios of the simulate --scenarios command")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--fastsim-n", type=int, default=300, help="UDDS runs of FASTSim's loop per repeat")
    ap.add_argument("--segments", type=int, default=1_000_000)
    ap.add_argument("--startup-repeats", type=int, default=7)
    ap.add_argument("--cold", action="store_true", help="also time evenergy warmup into an empty cache")
    args = ap.parse_args(argv)
    import numpy as np
    import pandas as pd

    cmd = evenergy_command()
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)
    out: dict = {
        "benchmark": "command",
        "machine": machine_info(),
        "load_average_start": load_average(),
        "targets": TARGETS,
        "n_scenarios": args.n,
        "results": {},
    }
    res = out["results"]
    la = lambda: (load_average() or [float("nan")])[0]  # noqa: E731
    with tempfile.TemporaryDirectory(prefix="evenergy-bench-") as tmp:
        t = Path(tmp)
        payload, wind = batch_payloads_winds(args.n)
        scen = t / "scenarios.csv"
        pd.DataFrame({"payload_kg": payload, "wind_mps": wind}).to_csv(scen, index=False)
        rng = np.random.default_rng(7)
        segs = t / "segments.parquet"
        m = args.segments
        pd.DataFrame(
            {
                "length_m": rng.uniform(50, 2000, m),
                "speed_kmh": rng.uniform(10, 120, m),
                "grade_pct": rng.uniform(-6, 6, m),
            }
        ).to_parquet(segs)
        sim = [*cmd, "simulate", "--vehicle", CROSS_CHECK_VEHICLE, "--scenarios", str(scen), "--cycle", "udds"]
        # warm the cache (an installation's evenergy warmup does this once)
        run([*cmd, "warmup"], env=env, timeout=3600)

        log("start-up: --help, simulate --cycle udds")
        run([*cmd, "--help"], env=env)
        h, hl, hc = [], [], []
        for _ in range(args.startup_repeats):
            hl.append(la())
            h.append(run([*cmd, "--help"], env=env))
            hc.append(CPU[-1])
        res["help"] = with_load(h, hl, hc, target_s=TARGETS["help_s"])
        s, sl, sc = [], [], []
        for _ in range(args.startup_repeats):
            sl.append(la())
            s.append(run([*cmd, "simulate", "--cycle", "udds"], env=env))
            sc.append(CPU[-1])
        res["simulate_udds_warm"] = with_load(s, sl, sc, target_s=TARGETS["simulate_warm_s"])
        p, pl, pc = [], [], []
        for _ in range(args.repeats):
            pl.append(la())
            p.append(run([*cmd, "predict", "--segments", str(segs), "--out", str(t / "seg_out.parquet")], env=env))
            pc.append(CPU[-1])
        res["predict_segments_1e6"] = with_load(p, pl, pc, rows=m, target_s=TARGETS["first_segments_s"])

        timed_fs, fs_note = fastsim_loop(args.fastsim_n)
        out["fastsim"] = fs_note
        walls: dict[str, list[float]] = {"backward": [], "forward": [], "fastsim": []}
        loads: dict[str, list[float]] = {k: [] for k in walls}
        cpus: dict[str, list[float]] = {k: [] for k in walls}
        for i in range(args.repeats):
            if timed_fs is not None:
                loads["fastsim"].append(la())
                walls["fastsim"].append(timed_fs())
                cpus["fastsim"].append(CPU[-1])
            for engine in ("backward", "forward"):
                log(f"simulate --scenarios {args.n:,} ({engine}), repeat {i + 1}/{args.repeats}")
                loads[engine].append(la())
                walls[engine].append(
                    run([*sim, "--engine", engine, "--out", str(t / f"out_{engine}.parquet")], env=env, timeout=3600)
                )
                cpus[engine].append(CPU[-1])
        fs_rate = None
        if walls["fastsim"]:
            fs_rates = [args.fastsim_n * UDDS_S / w for w in walls["fastsim"]]
            fs_rate = float(np.median(fs_rates))
            res["fastsim_loop"] = with_load(
                walls["fastsim"],
                loads["fastsim"],
                cpus["fastsim"],
                vehicle_seconds_per_second=stats(fs_rates),
                runs=args.fastsim_n,
            )
        for engine in ("backward", "forward"):
            rates = [args.n * UDDS_S / w for w in walls[engine]]
            row = with_load(walls[engine], loads[engine], cpus[engine], vehicle_seconds_per_second=stats(rates))
            if fs_rate:
                row["ratio_vs_fastsim"] = float(np.median(rates)) / fs_rate
                row["ratio_range"] = [min(rates) / max(fs_rates), max(rates) / min(fs_rates)]
            row["target_ratio"] = TARGETS[f"{engine}_vs_fastsim"]
            res[f"scenarios_{engine}"] = row

        if args.cold:
            with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
                cold_env = dict(env, NUMBA_CACHE_DIR=cache)
                l0 = la()
                w = run([*cmd, "warmup"], env=cold_env, timeout=3600)
                res["warmup_cold"] = with_load([w], [l0], [CPU[-1]])
                l1 = la()
                first = run([*cmd, "simulate", "--cycle", "udds"], env=cold_env)
                res["first_simulate_after_warmup"] = with_load(
                    [first], [l1], [CPU[-1]], target_s=TARGETS["first_simulate_s"]
                )
                l2 = la()
                first_seg = run(
                    [*cmd, "predict", "--segments", str(segs), "--out", str(t / "seg_cold.parquet")], env=cold_env
                )
                res["first_segments_after_warmup"] = with_load(
                    [first_seg], [l2], [CPU[-1]], rows=m, target_s=TARGETS["first_segments_s"]
                )

    log("backward kernel, one thread")
    res["backward_ns_per_vehicle_second_1thread"] = kernel_ns_per_step()
    out["cpu_limit"] = cpu_limit()
    out["load_average_end"] = load_average()
    for k, v in res.items():
        if "median" in v:
            log(f"  {k}: median {v['median']:.4g} (load {v.get('load_average_1min')})")
    return out


if __name__ == "__main__":
    emit(main())
