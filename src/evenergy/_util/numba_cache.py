"""Keeping numba's disk cache honest.

Numba keys the cached machine code of a function on the file that defines it only, while the engines'
kernels inline functions from other files (the chain, the physics, the tables). :func:`drop_stale_cache`
removes a module's cached code whenever any of the sources it depends on changed since the cache was
written; :func:`inlined_sources` finds those sources from what the module takes from the package, so
that no module keeps a list of them by hand.

Compiling the kernels takes from seconds to minutes (a warm-up at install, ``evenergy warmup``, does it
once); whenever numba compiles one of the package's functions instead of loading it from the cache,
:func:`announce_compiles` (installed on import of this module, which every kernel module imports) says so,
once per process, on standard error.
"""

from __future__ import annotations

import hashlib
import os
import sys
import types
from collections.abc import Iterable
from pathlib import Path


def inlined_sources(module: types.ModuleType) -> list[str]:
    """Source files of the package's modules that ``module`` reaches, transitively, through its globals:
    the modules it imports and the modules that define the functions (compiled or not) it imports."""
    root = module.__name__.split(".")[0]
    seen: dict[str, str] = {}
    todo = [module]
    while todo:
        m = todo.pop()
        name = m.__name__
        if name in seen or not (name == root or name.startswith(root + ".")):
            continue
        seen[name] = getattr(m, "__file__", None) or ""
        for value in vars(m).values():
            if isinstance(value, types.ModuleType):
                todo.append(value)
                continue
            owner = getattr(value, "__module__", None)  # functions, classes, numba dispatchers
            if isinstance(owner, str) and owner in sys.modules:
                todo.append(sys.modules[owner])
    return sorted(f for f in seen.values() if f)


COMPILE_NOTICE = "compiling the engine (once after install)..."
"""The line written to standard error when a kernel of the package is compiled rather than loaded."""

_ROOT = __name__.split(".")[0]
_state = {"announced": False, "installed": False}


def _on_compile_start(dispatcher: object) -> None:
    if _state["announced"]:
        return
    module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
    if not (module == _ROOT or module.startswith(_ROOT + ".")):
        return  # numba's own helpers compile while one of ours does: ours announced it already
    _state["announced"] = True
    if os.environ.get("EVENERGY_QUIET_COMPILE"):
        return
    try:
        print(COMPILE_NOTICE, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # no usable standard error (closed, detached)
        pass


def announce_compiles() -> None:
    """Write :data:`COMPILE_NOTICE` to standard error the first time in this process that numba compiles
    (a cache miss, not a cache load) a function of this package. Idempotent."""
    from numba.core import event as numba_event

    if _state["installed"]:
        return

    class _Listener(numba_event.Listener):
        def on_start(self, event: numba_event.Event) -> None:
            _on_compile_start((event.data or {}).get("dispatcher"))

        def on_end(self, event: numba_event.Event) -> None:
            pass

    numba_event.register("numba:compile", _Listener())
    _state["installed"] = True


def drop_stale_cache(module_file: str, dependency_files: Iterable[str | None]) -> None:
    """Delete ``module_file``'s numba cache files if its own or its dependencies' sources changed.

    ``dependency_files`` are the modules' ``__file__``; None (a module without a source file) is skipped.
    """
    own = Path(module_file)
    h = hashlib.sha256()
    for f in [own, *sorted({Path(d) for d in dependency_files if d is not None} - {own})]:
        h.update(f.read_bytes())
    digest = h.hexdigest()
    cache = own.with_name("__pycache__")
    stamp = cache / f"{own.stem}.deps"
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return
        for f in cache.glob(f"{own.stem}.*.nb[ci]"):
            f.unlink()
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only installation: numba then caches elsewhere or not at all
        pass


def skip_blas_probe() -> None:
    """Spare the start-up numba's probe for a BLAS (importing ``scipy.linalg``, a third of a second or more).

    Numba imports ``scipy.linalg`` when it first sets up its CPU target (``numba.np.arraymath`` checks at
    import that a BLAS is there), before loading any cached kernel. The package's kernels call no BLAS; with
    ``scipy.linalg`` held out of that one import the check finds none, which only makes numba's compiled
    inner products use their own loop, and ``scipy.linalg`` imports as usual afterwards (``np.dot`` in
    compiled code imports it when it compiles). Where ``scipy.linalg`` or the target is loaded already, or
    numba is not importable, nothing changes.
    """
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    sys.modules["scipy.linalg"] = None  # type: ignore[assignment]  # import of it raises ImportError
    try:
        import numba.np.arraymath  # noqa: F401
    except ImportError:
        pass
    finally:
        if sys.modules.get("scipy.linalg", 0) is None:
            del sys.modules["scipy.linalg"]


skip_blas_probe()
announce_compiles()
