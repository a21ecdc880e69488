"""Pure functions that call one another, compiled by numba as they are.

A compiled function may call another only if numba knows how to compile the callee. :func:`jitable`
marks a plain function so (``numba.extending.register_jitable``, inlined into the compiled caller, which
gives it the caller's options, fast math included) and returns it unchanged: called from Python it is the
same numpy function as before.

Marking a function does not import numba: the functions marked before numba is first needed are
registered by :func:`register_pending`, which every module that compiles code calls after its imports
(through :func:`njit`). Code that only evaluates the physics in numpy, or runs the precompiled engine
(:mod:`evenergy.engine.aot`), never loads numba.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, TypeVar

F = TypeVar("F", bound=Callable)

_PENDING: list[Callable] = []
_ACTIVE = False


def _register(fn: Callable) -> None:
    from numba.extending import register_jitable

    register_jitable(inline="always")(fn)


def jitable(fn: F) -> F:
    """``fn`` itself, callable from numba-compiled code (inlined there)."""
    if _ACTIVE:
        _register(fn)
    else:
        _PENDING.append(fn)
    return fn


def register_pending() -> None:
    """Make every function marked by :func:`jitable` so far known to numba (imports numba); later ones
    are registered as they are marked."""
    global _ACTIVE
    while _PENDING:
        _register(_PENDING.pop(0))
    _ACTIVE = True


if TYPE_CHECKING:  # to the type checker, numba's own (typed) decorator
    from numba import njit
else:

    def njit(*args: Any, **kwargs: Any) -> Any:
        """``numba.njit`` after :func:`register_pending`: what a module that compiles code uses, so that
        the functions it calls are known to numba before anything is compiled."""
        register_pending()
        from numba import njit as _njit

        return _njit(*args, **kwargs)


__all__ = ["jitable", "register_pending", "njit"]
