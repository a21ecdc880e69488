"""Table interpolation shared by the physics: bilinear on a grid, and its O(1) form on uniform grids."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numba import njit

if TYPE_CHECKING:
    from evenergy._util.typing import ArrayLike, FloatArray

_inline = njit(cache=True, nogil=True, inline="always")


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


@_inline
def uniform_lookup2r(x0: float, rdx: float, y0: float, rdy: float, z: FloatArray, x: float, y: float) -> float:
    """Bilinear interpolation of scalar ``(x, y)`` on the uniform grid ``x0 + i dx, y0 + j dy``, given
    the reciprocal steps ``rdx = 1/dx, rdy = 1/dy`` (no division per call). Clamped at the edges.
    Scalar-only, compiled: the engines call it in their per-step loops."""
    nx = z.shape[0]
    ny = z.shape[1]
    fx = (x - x0) * rdx
    fy = (y - y0) * rdy
    if fx < 0.0:
        fx = 0.0
    elif fx > nx - 1.0:
        fx = nx - 1.0
    if fy < 0.0:
        fy = 0.0
    elif fy > ny - 1.0:
        fy = ny - 1.0
    i = int(fx)
    j = int(fy)
    if i > nx - 2:
        i = nx - 2
    if j > ny - 2:
        j = ny - 2
    tx = fx - i
    ty = fy - j
    z0 = z[i, j] + (z[i + 1, j] - z[i, j]) * tx
    z1 = z[i, j + 1] + (z[i + 1, j + 1] - z[i, j + 1]) * tx
    return z0 + (z1 - z0) * ty


@_inline
def uniform_lookup2(x0: float, dx: float, y0: float, dy: float, z: FloatArray, x: float, y: float) -> float:
    """:func:`uniform_lookup2r` given the grid steps themselves."""
    return uniform_lookup2r(x0, 1.0 / dx, y0, 1.0 / dy, z, x, y)
