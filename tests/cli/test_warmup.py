"""``evenergy warmup`` compiles (or loads) every numba kernel the commands use, and a compile says so."""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

KERNEL_MODULES = (
    "evenergy.engine.kernels",
    "evenergy.engine.chain",
    "evenergy.predict.segment_kernels",
    "evenergy.dataset.kernels",
)


def _entry_kernels():
    """The numba dispatchers of the kernel modules that Python calls: compiled as functions of their own (not
    inlined) and not called from another compiled function (a callee's code is part of its caller's cache
    entry, so loading the caller leaves the callee without a signature of its own)."""
    from numba.core.registry import CPUDispatcher

    found = {}
    called = set()
    for name in KERNEL_MODULES:
        mod = importlib.import_module(name)
        for attr, value in vars(mod).items():
            if isinstance(value, CPUDispatcher):
                called.update(value.py_func.__code__.co_names)
                if value.__module__ == name and value.targetoptions.get("inline", "never") == "never":
                    found[f"{name}.{attr}"] = value
    return {k: d for k, d in found.items() if k.rsplit(".", 1)[1] not in called}


@pytest.mark.slow
def test_warmup_reaches_every_kernel():
    from evenergy.cli.warmup import warmup

    times = warmup(processes=1)
    assert set(times) == {
        "bytecode",
        "single-run",
        "segments-aot",
        "backward",
        "forward",
        "segments",
        "dataset",
        "calibration",
    }
    missing = [k for k, d in _entry_kernels().items() if not d.signatures]
    assert not missing, f"kernels that evenergy warmup does not compile: {missing}"


def test_compile_notice_once(tmp_path):
    """With an empty cache the first compile of one of the package's functions prints the notice, once."""
    code = (
        "from evenergy._util import numba_cache\n"
        "from numba import njit\n"
        "import types, sys\n"
        "m = types.ModuleType('evenergy._probe'); sys.modules['evenergy._probe'] = m\n"
        "def f(x):\n    return x + 1\n"
        "f.__module__ = 'evenergy._probe'\n"
        "g = njit(f)\n"
        "g(1); g(2.0)\n"
    )
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2] / "src"), NUMBA_CACHE_DIR=str(tmp_path))
    env.pop("EVENERGY_QUIET_COMPILE", None)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("compiling the engine (once after install)...") == 1, r.stderr
