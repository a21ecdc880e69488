"""The single-run engines compiled ahead of time: a C extension built once, loaded without numba.

A single :func:`evenergy.engine.simulation.simulate` spends far less time in its kernel (about a
millisecond for a UDDS) than in starting numba: importing it, setting up its CPU target and loading the
cached machine code take well over a second of every process. So the two kernels of a single run,
``backward_record`` and ``forward_record`` of ``evenergy.engine.kernels``, are
also compiled ahead of time (``numba.pycc``, from the same Python functions and so the same chain) into
an extension module that imports with numpy alone. ``evenergy warmup`` (which the installation runs)
builds it; a single run uses it when it is there and current, and the numba kernels otherwise. Batches,
segments and datasets keep the numba kernels (parallel, and their start-up is small beside their work).

The module sits in ``EVENERGY_AOT_DIR``, else next to numba's cache where ``NUMBA_CACHE_DIR`` is set
(``NUMBA_CACHE_DIR/evenergy-aot``), else in the per-user cache of compiled code
(``evenergy._util.cache_dir.cache_root()``, ``~/.cache/evenergy/aot``), so that every checkout and
environment of the same code shares one build, else in ``__pycache__`` beside this file; a manifest beside
it holds the SHA-256 of every source the kernels inline and the numpy version it was built against, and a
module whose manifest does not match is not loaded (a checkout of other code then rebuilds it at its
warm-up). ``EVENERGY_AOT=0`` turns it off. It is compiled for the machine's architecture family
(generic code, not the build host's extensions), so a copy runs on any CPU of that family.

The same machinery builds other such modules, each a :class:`Unit` (a name, the kernel module whose
functions it exports, their signatures): every function here takes the unit, the single run's
(:data:`ENGINE`) by default. The segment kernels' unit is
:data:`evenergy.predict.segment_layout.SEGMENTS`.
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType

from evenergy._util.io import read_text_bounded
from evenergy.errors import EvEnergyError


@dataclass(frozen=True)
class Unit:
    """One precompiled module: its name (the ``PyInit_`` symbol), the kernel module whose functions it
    exports (imported only to build it), and export name -> (function of that module, signature).
    ``use_nrt=False`` builds it without numba's runtime: its functions then allocate nothing (outputs
    are passed in) and carry no reference counts on the arrays they touch, which in a loop that hands
    arrays to inlined helpers costs more than the work (measured 2.6x on the segment kernel)."""

    name: str
    kernels: str
    exports: dict[str, tuple[str, str]] = field(hash=False)
    use_nrt: bool = True
    error_model: str = "python"
    """numba's error model for the exports: ``"numpy"`` (a division by zero gives inf or NaN) is the one
    numba compiles the bodies of parallel loops with, so a unit whose kernels are parallel numba loops
    needs it to give their results (``"python"`` raises ZeroDivisionError instead)."""

    def __post_init__(self) -> None:
        _UNITS[self.name] = self


_UNITS: dict[str, Unit] = {}
"""Every unit defined, by name: the build's own interpreter finds its unit here."""


_ARGS = "f8[::1], f8[::1], f8[::1], f8[::1], f8[::1], f8[:, ::1], f8[:, ::1], f8[:, ::1]"
ENGINE = Unit(
    "evenergy_engine_aot",
    "evenergy.engine.kernels",
    {
        "backward_record": ("backward_record", f"Tuple((f8[::1], f8[:, ::1]))({_ARGS})"),
        "forward_record": ("forward_record", f"Tuple((f8[::1], f8[:, ::1]))({_ARGS}, i8)"),
    },
)
"""The single run: kernels of :mod:`evenergy.engine.kernels` and their one signature each (time, speed,
grade, vehicle and scenario vectors, loss map, OCV and resistance tables; the forward one also the
sub-steps)."""

NAME = ENGINE.name
"""Name of the single run's extension module."""
EXPORTS = {k: sig for k, (_, sig) in ENGINE.exports.items()}
"""The single run's kernels -> their signatures."""

_MANIFEST_MAX_BYTES = 1 << 20
_loaded: dict[tuple[str, str], ModuleType | None] = {}


def directory() -> Path:
    """Where the module is built and looked for."""
    own = os.environ.get("EVENERGY_AOT_DIR")
    if own:
        return Path(own)
    cache = os.environ.get("NUMBA_CACHE_DIR")
    if cache:
        return Path(cache) / "evenergy-aot"
    from evenergy._util.cache_dir import cache_root

    root = cache_root()
    return Path(__file__).with_name("__pycache__") if root is None else root / "aot"


def _so_name(unit: Unit) -> str:
    return unit.name + importlib.machinery.EXTENSION_SUFFIXES[0]


def _files(where: Path | None, unit: Unit) -> tuple[Path, Path, Path]:
    """The folder (``where``, default :func:`directory`), the module and the manifest in it."""
    dest = Path(where) if where is not None else directory()
    return dest, dest / _so_name(unit), dest / (unit.name + ".json")


def _package_root() -> Path:
    return Path(__file__).resolve().parents[1]


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _platform() -> dict[str, str]:
    import numpy as np

    return {"numpy": np.__version__, "python": sys.implementation.cache_tag or "", "machine": platform.machine()}


@contextmanager
def _export_flags(**options: object) -> Iterator[None]:
    """While it lasts, the compiler flags ``numba.pycc`` gives every export carry ``options`` (numba's names
    of its compiler flags): pycc creates them afresh per build and takes no options of its own."""
    import numba.pycc.compiler as pycc_compiler

    base = pycc_compiler.Flags

    class _Flags(base):  # type: ignore[misc, valid-type]
        def __init__(self, *args: object, **kwargs: object) -> None:
            super().__init__(*args, **kwargs)
            for name, value in options.items():
                setattr(self, name, value)

    pycc_compiler.Flags = _Flags  # type: ignore[misc]
    try:
        yield
    finally:
        pycc_compiler.Flags = base  # type: ignore[misc]


def build(where: Path | None = None, unit: Unit = ENGINE) -> Path:
    """Compile ``unit``'s kernels into ``where`` (default :func:`directory`); returns the module's path.

    Needs numba and a C compiler. The module is compiled in a temporary folder, then the old manifest is
    removed and the module and its new manifest are written whole (``evenergy._util.io``), in that order,
    so that a reader never finds a partial module listed.
    Raises OSError or the compiler's error when the build cannot be made.
    """
    import importlib

    from evenergy._util.io import atomic_write_bytes, atomic_write_text
    from evenergy._util.numba_cache import inlined_sources

    K = importlib.import_module(unit.kernels)
    dest, so, manifest = _files(where, unit)
    dest.mkdir(parents=True, exist_ok=True)
    root = _package_root()
    sources = {}
    for f in inlined_sources(K):
        p = Path(f).resolve()
        sources[p.relative_to(root).as_posix()] = _digest(p)
    with tempfile.TemporaryDirectory(prefix=".aot-", dir=dest) as tmp:
        _compile_apart(unit, Path(tmp))
        built = Path(tmp) / _so_name(unit)
        if not built.is_file():
            raise OSError(f"the ahead-of-time build wrote no {built.name} in {tmp}")
        manifest.unlink(missing_ok=True)  # unlisted while the module changes
        atomic_write_bytes(so, built.read_bytes())
    atomic_write_text(manifest, json.dumps({"sources": sources, **_platform()}, indent=1, sort_keys=True))
    _loaded.clear()
    return so


def _compile_apart(unit: Unit, out: Path) -> None:
    """Compile ``unit`` into ``out`` in an interpreter of its own whose numba cache is an empty folder.

    ``numba.pycc`` links the functions a kernel calls as their dispatchers hand them over; a dispatcher
    that finds a just-in-time compilation of the same sources in the cache (made with numba's runtime,
    by any command run before the build) hands over that one, and a unit built without the runtime then
    fails to load (``undefined symbol: NRT_MemInfo_call_dtor``) and every call falls back to numba. A
    fresh interpreter with its own cache compiles every callee for the build itself."""
    cache = out / "numba-cache"
    env = dict(os.environ, EVENERGY_CACHE_DIR=str(cache), NUMBA_CACHE_DIR=str(cache))
    code = "import sys; from evenergy.engine.aot import _compile_here; _compile_here(*sys.argv[1:])"
    proc = subprocess.run(
        [sys.executable, "-c", code, unit.kernels, unit.name, str(out)],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        raise OSError(f"the ahead-of-time build of {unit.name} failed: {lines[-1] if lines else 'no message'}")


def _compile_here(kernels: str, name: str, out: str) -> None:
    """The build itself (in the interpreter :func:`_compile_apart` starts): unit ``name``, whose kernels
    are module ``kernels``, into folder ``out``."""
    import importlib

    from numba.pycc import CC

    K = importlib.import_module(kernels)
    unit = _UNITS[name]
    cc = CC(unit.name)  # type: ignore[no-untyped-call]
    cc.output_dir = out
    cc.verbose = False
    cc.use_nrt = unit.use_nrt
    for export, (attr, sig) in unit.exports.items():
        cc.export(export, sig)(getattr(K, attr).py_func)  # type: ignore[no-untyped-call]
    with _export_flags(error_model=unit.error_model):
        cc.compile()


def status(where: Path | None = None, unit: Unit = ENGINE) -> str:
    """``"current"`` when ``unit``'s module in ``where`` (default :func:`directory`) matches this
    installation, else why it does not (``"missing"``, ``"stale: <file>"``, ...)."""
    _, so, manifest = _files(where, unit)
    if not (so.is_file() and manifest.is_file()):
        return "missing"
    try:
        info = json.loads(read_text_bounded(manifest, what="manifest", limit=_MANIFEST_MAX_BYTES))
        if not isinstance(info, dict) or not isinstance(info.get("sources"), dict):
            return "stale: unreadable manifest"
        for key, value in _platform().items():
            if info.get(key) != value:
                return f"stale: built for {key} {info.get(key)}"
        root = _package_root()
        for rel, digest in info["sources"].items():
            p = (root / str(rel)).resolve()
            if root not in p.parents or not p.is_file() or _digest(p) != digest:
                return f"stale: {rel}"
    except EvEnergyError:
        return "stale: oversized manifest"
    except (OSError, ValueError):
        return "stale: unreadable manifest"
    return "current"


def load(where: Path | None = None, unit: Unit = ENGINE) -> ModuleType | None:
    """``unit``'s compiled module, or None (missing, stale, turned off by ``EVENERGY_AOT=0``, or not
    loadable): the caller then uses the numba kernels. Checked once per process, unit and directory."""
    if os.environ.get("EVENERGY_AOT", "1") == "0":
        return None
    dest, so, _ = _files(where, unit)
    key = (unit.name, str(dest))
    if key not in _loaded:
        module: ModuleType | None = None
        if status(dest, unit) == "current":
            try:
                loader = importlib.machinery.ExtensionFileLoader(unit.name, str(so))
                spec = importlib.util.spec_from_file_location(unit.name, so, loader=loader)
                if spec is not None:
                    module = importlib.util.module_from_spec(spec)
                    loader.exec_module(module)
            except (ImportError, OSError):
                module = None
        _loaded[key] = module
    return _loaded[key]


def remove(where: Path | None = None, unit: Unit = ENGINE) -> None:
    """Delete ``unit``'s built module and its manifest (the numba kernels are then used)."""
    dest, so, manifest = _files(where, unit)
    for f in (manifest, so):
        f.unlink(missing_ok=True)
    _loaded.pop((unit.name, str(dest)), None)


def have_compiler() -> bool:
    """Whether a C compiler is on the path (what :func:`build` needs besides numba)."""
    return any(shutil.which(c) for c in (os.environ.get("CC", ""), "cc", "gcc", "clang") if c)


__all__ = ["Unit", "ENGINE", "NAME", "EXPORTS", "directory", "build", "status", "load", "remove", "have_compiler"]
