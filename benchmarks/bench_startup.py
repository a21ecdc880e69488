"""Start-up and end-to-end times of the ``evenergy`` command, each in a fresh process.

* ``evenergy --help``;
* ``evenergy simulate --cycle udds`` with numba's compile cache warm (the default cache, filled by an
  untimed run first) and cold (``NUMBA_CACHE_DIR`` pointed at a new empty folder for every run, so
  every kernel the command needs is compiled again);
* ``evenergy reproduce``, once, where the command exists (``--skip-reproduce`` leaves it out).

    python benchmarks/bench_startup.py [--repeats 7] [--cold-repeats 3]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import emit, load_average, log, machine_info, stats  # noqa: E402

SIMULATE_TARGET_S = 0.8


def evenergy_command() -> list[str]:
    """The installed console script next to this interpreter, else on PATH, else ``python -c``."""
    here = Path(sys.executable).parent / ("evenergy.exe" if os.name == "nt" else "evenergy")
    if here.exists():
        return [str(here)]
    found = shutil.which("evenergy")
    if found:
        return [found]
    return [sys.executable, "-c", "from evenergy.cli import main; main()"]


def timed_run(argv: list[str], env: dict | None = None, cwd: str | None = None, timeout: float = 600) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        tail = (r.stderr.strip().splitlines() or ["no message"])[-1]
        raise RuntimeError(f"{' '.join(argv[-3:])} exited {r.returncode}: {tail}")
    return dt


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--cold-repeats", type=int, default=3)
    ap.add_argument("--skip-reproduce", action="store_true")
    ap.add_argument("--reproduce-repeats", type=int, default=3)
    args = ap.parse_args(argv)
    cmd = evenergy_command()
    base_env = dict(os.environ)
    base_env.pop("NUMBA_CACHE_DIR", None)
    out = {
        "benchmark": "startup",
        "machine": machine_info(),
        "command": cmd[0],
        "load_average_start": load_average(),
        "results": {},
    }
    sim = cmd + ["simulate", "--cycle", "udds"]

    log(f"evenergy --help x {args.repeats}")
    timed_run(cmd + ["--help"], env=base_env)
    out["results"]["help"] = stats([timed_run(cmd + ["--help"], env=base_env) for _ in range(args.repeats)])

    log(f"evenergy simulate --cycle udds, warm cache, x {args.repeats}")
    timed_run(sim, env=base_env)  # fills the default cache if it was empty
    warm = stats([timed_run(sim, env=base_env) for _ in range(args.repeats)])
    warm["target_s"] = SIMULATE_TARGET_S
    warm["meets_target"] = bool(warm["median"] <= SIMULATE_TARGET_S)
    out["results"]["simulate_udds_warm"] = warm

    log(f"evenergy simulate --cycle udds, cold cache (empty NUMBA_CACHE_DIR), x {args.cold_repeats}")
    cold = []
    for _ in range(args.cold_repeats):
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as tmp:
            cold.append(timed_run(sim, env=dict(base_env, NUMBA_CACHE_DIR=tmp)))
    out["results"]["simulate_udds_cold"] = stats(cold)

    if not args.skip_reproduce:
        for key, extra, n in (
            ("reproduce", [], args.reproduce_repeats),
            ("reproduce_quick", ["--quick"], args.reproduce_repeats),
        ):
            runs = []
            for _ in range(n):
                with tempfile.TemporaryDirectory(prefix="evenergy-reproduce-") as tmp:
                    argv_r = cmd + ["reproduce", "--out", str(Path(tmp) / "out"), *extra]
                    log(f"evenergy reproduce {' '.join(extra)}")
                    try:
                        runs.append(timed_run(argv_r, env=base_env, cwd=tmp, timeout=3600))
                    except (RuntimeError, subprocess.TimeoutExpired) as exc:
                        out["results"][key] = {"skipped": f"evenergy reproduce {' '.join(extra)} failed: {exc}"}
                        break
            else:
                out["results"][key] = stats(runs)
    for k, v in out["results"].items():
        if "median" in v:
            log(f"  {k}: median {v['median']:.3f} s (min {v['min']:.3f}, max {v['max']:.3f})")
    return out


if __name__ == "__main__":
    emit(main())
