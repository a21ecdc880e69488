"""Table interpolation shared by the physics: bilinear on a grid, and its O(1) form on uniform grids
(the uniform ones are :func:`evenergy._util.jitable.jitable`: the compiled chain inlines them)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from evenergy._util.jitable import jitable

if TYPE_CHECKING:
    from evenergy._util.typing import ArrayLike, FloatArray


def interp2(xg: FloatArray, yg: FloatArray, z: FloatArray, x: ArrayLike, y: ArrayLike) -> FloatArray:
    """Bilinear interpolation of ``z[i, j]`` on the grid ``xg[i], yg[j]``, clamped at the edges."""
    xg = np.asarray(xg, dtype=float)
    yg = np.asarray(yg, dtype=float)
    z = np.asarray(z, dtype=float)
    x = np.clip(np.asarray(x, dtype=float), xg[0], xg[-1])
    y = np.clip(np.asarray(y, dtype=float), yg[0], yg[-1])
    if len(xg) == 1:
        return np.interp(y, yg, z[0])
    i = np.clip(np.searchsorted(xg, x, side="right") - 1, 0, len(xg) - 2)
    j = np.clip(np.searchsorted(yg, y, side="right") - 1, 0, len(yg) - 2)
    tx = (x - xg[i]) / (xg[i + 1] - xg[i])
    ty = (y - yg[j]) / (yg[j + 1] - yg[j])
    return (
        z[i, j] * (1 - tx) * (1 - ty)
        + z[i + 1, j] * tx * (1 - ty)
        + z[i, j + 1] * (1 - tx) * ty
        + z[i + 1, j + 1] * tx * ty
    )


@jitable
def uniform_lookup2r(x0: float, rdx: float, y0: float, rdy: float, z: FloatArray, x: float, y: float) -> float:
    """Bilinear interpolation of scalar ``(x, y)`` on the uniform grid ``x0 + i dx, y0 + j dy``, given
    the reciprocal steps ``rdx = 1/dx, rdy = 1/dy`` (no division per call). Clamped at the edges.
    Scalar-only, compiled: the engines call it in their per-step loops."""
    nx = z.shape[0]
    ny = z.shape[1]
    fx = min(max((x - x0) * rdx, 0.0), nx - 1.0)
    fy = min(max((y - y0) * rdy, 0.0), ny - 1.0)
    i = min(int(fx), nx - 2)
    j = min(int(fy), ny - 2)
    tx = fx - i
    ty = fy - j
    z0 = z[i, j] + (z[i + 1, j] - z[i, j]) * tx
    z1 = z[i, j + 1] + (z[i + 1, j + 1] - z[i, j + 1]) * tx
    return z0 + (z1 - z0) * ty


@jitable
def uniform_lookup2(x0: float, dx: float, y0: float, dy: float, z: FloatArray, x: float, y: float) -> float:
    """:func:`uniform_lookup2r` given the grid steps themselves."""
    return uniform_lookup2r(x0, 1.0 / dx, y0, 1.0 / dy, z, x, y)
