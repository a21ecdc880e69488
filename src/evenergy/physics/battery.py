"""Battery pack, eq. 4-6: Ns x Np cells with OCV(SOC, T) and R(SOC, T) tables.

Pack voltage V_bat = Ns V_cell (eq. 4), current I_bat = Np I_cell (eq. 5), SOC by coulomb counting
(eq. 6). The pack is an open-circuit voltage behind an internal resistance: the terminal power is
P = (OCV - I R) I, so for a power demand the current is the smaller root
I = (OCV - sqrt(OCV^2 - 4 R P)) / (2 R); a demand above OCV^2 / (4 R), the most the pack can give, has
no solution and is flagged.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from evenergy._util.typing import ArrayLike, BoolArray


def pack_ocv(cell_ocv_v: ArrayLike, cells_series: ArrayLike) -> ArrayLike:
    """Eq. 4: pack open-circuit voltage from the cell's."""
    return cell_ocv_v * cells_series


def pack_current(cell_current_a: ArrayLike, cells_parallel: ArrayLike) -> ArrayLike:
    """Eq. 5: the pack current of Np strings in parallel, each carrying the cell current [A]. Over time
    the same holds for charge, so the pack's capacity is Np cell capacities and eq. 6 gives one SOC for
    the pack and for each of its cells (:func:`soc_step`)."""
    return cell_current_a * cells_parallel


def pack_resistance(cell_resistance_ohm: ArrayLike, cells_series: ArrayLike, cells_parallel: ArrayLike) -> ArrayLike:
    """Pack internal resistance: Ns cells in series of Np in parallel."""
    return cell_resistance_ohm * cells_series / cells_parallel


def max_discharge_power(ocv_v: ArrayLike, resistance_ohm: ArrayLike) -> ArrayLike:
    """The most power the terminals can deliver, OCV^2 / (4 R), at I = OCV / (2 R)."""
    return ocv_v * ocv_v / (4.0 * resistance_ohm)


def current_from_power(
    p_batt_w: ArrayLike, ocv_v: ArrayLike, resistance_ohm: ArrayLike
) -> tuple[ArrayLike, bool | BoolArray]:
    """Terminal current (A, > 0 discharging) for a terminal power demand (W, > 0 discharging).

    Returns ``(current_a, feasible)``; where the demand exceeds :func:`max_discharge_power` the current
    is that of the maximum-power point, OCV / (2 R), and ``feasible`` is False. The resistance is > 0.
    """
    disc = ocv_v * ocv_v - 4.0 * resistance_ohm * p_batt_w
    feasible = disc >= 0.0
    root = np.sqrt(np.maximum(disc, 0.0))
    # (OCV - root) / 2R written in the form that keeps precision for small P. It never exceeds the
    # maximum-power current OCV / 2R where the demand is feasible, and 2P / OCV exceeds it exactly where
    # it is not: the minimum is the branch-free choice of the two, for scalars and arrays (and numba) alike.
    current = np.minimum(2.0 * p_batt_w / (ocv_v + root), 0.5 * ocv_v / resistance_ohm)
    return current, feasible


def terminal_voltage(ocv_v: ArrayLike, current_a: ArrayLike, resistance_ohm: ArrayLike) -> ArrayLike:
    """V = OCV - I R."""
    return ocv_v - current_a * resistance_ohm


def joule_loss(current_a: ArrayLike, resistance_ohm: ArrayLike) -> ArrayLike:
    """Ohmic loss inside the pack, I^2 R (W)."""
    return current_a * current_a * resistance_ohm


def soc_step(soc: ArrayLike, current_a: ArrayLike, dt_s: ArrayLike, pack_capacity_ah: ArrayLike) -> ArrayLike:
    """Eq. 6 over one step: SOC falls by I dt / C (with C and I of the pack, or of one cell alike)."""
    return soc - current_a * dt_s / (3600.0 * pack_capacity_ah)


__all__ = [
    "pack_ocv",
    "pack_current",
    "pack_resistance",
    "max_discharge_power",
    "current_from_power",
    "terminal_voltage",
    "joule_loss",
    "soc_step",
]
