"""Charging: power at the plug and into the battery against state of charge, and the time a charge takes.

Pure functions on numbers and numpy arrays; they know nothing of vehicle files (the predict layer reads
the ``[charging]`` table of a :class:`evenergy.vehicle.VehicleSpec` and passes the lists here).

Model
-----
Powers are at the plug, as charging tests measure them at the charger. With ``s`` the displayed state of
charge (a fraction, 0-1), ``P_curve(s)`` the vehicle's charging curve (piecewise linear through its points,
held flat beyond the first and last), ``f(T)`` the temperature derating of the battery (piecewise linear
over battery temperature, flat beyond the ends, 1 where none is given) and ``P_lim`` the smaller of the
charger's power and, on AC, the on-board charger's power::

    P_plug(s) = min(P_lim, f(T) * P_curve(s))
    P_batt(s) = eta * P_plug(s)          (eta: plug-to-battery efficiency of the mode)

The energy per SOC step into the battery is the usable capacity ``C`` times ``ds``, so the time from
``a`` to ``b`` is ``t = C * integral_a^b ds / P_batt(s)``. ``P_plug`` is piecewise linear between the
curve's points and the points where the curve crosses ``P_lim``; on each such piece ``p(s) = p0 + k (s -
s0)`` and the integral has the closed form ``(s1 - s0) * ln(p1 / p0) / (p1 - p0)`` (``(s1 - s0) / p0``
where ``p1 = p0``), which :func:`cumulative_time_h` sums exactly. A piece that reaches zero power takes
an infinite time.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeAlias

import numpy as np

from evenergy._util.typing import ArrayLike, FloatArray

Curve: TypeAlias = Sequence[float] | FloatArray
"""The points of a charging curve or a derating table: a list of floats or an array."""


def curve_at(curve_soc: Curve, curve_kw: Curve, soc: ArrayLike) -> FloatArray:
    """The charging curve at ``soc`` (kW): linear between its points, flat beyond its ends."""
    out: FloatArray = np.interp(
        np.asarray(soc, dtype=float), np.asarray(curve_soc, dtype=float), np.asarray(curve_kw, dtype=float)
    )
    return out


def derating_factor(temperature_c: ArrayLike, temps_c: Curve | None = None, factors: Curve | None = None) -> FloatArray:
    """Factor on the charging curve at a battery temperature (1 where no derating is given)."""
    t = np.asarray(temperature_c, dtype=float)
    if temps_c is None or factors is None:
        return np.ones_like(t)
    out: FloatArray = np.interp(t, np.asarray(temps_c, dtype=float), np.asarray(factors, dtype=float))
    return out


def plug_power_kw(
    soc: ArrayLike,
    limit_kw: float,
    curve_soc: Curve | None = None,
    curve_kw: Curve | None = None,
    derate: float = 1.0,
) -> FloatArray:
    """Power drawn at the plug at ``soc`` (kW): ``min(limit_kw, derate * curve(soc))``.

    Without a curve the power is ``limit_kw`` at every SOC (``limit_kw = inf`` then is an error of the
    caller: there is nothing to bound the power).
    """
    s = np.asarray(soc, dtype=float)
    if curve_soc is None or curve_kw is None:
        return np.full_like(s, float(limit_kw))
    p: FloatArray = np.minimum(float(limit_kw), derate * curve_at(curve_soc, curve_kw, s))
    return p


def battery_power_kw(p_plug_kw: ArrayLike, efficiency: float) -> FloatArray:
    """Power into the battery from the power at the plug (kW)."""
    return np.asarray(p_plug_kw, dtype=float) * efficiency


def plug_energy_kwh(battery_energy_kwh: ArrayLike, efficiency: float) -> FloatArray:
    """Energy drawn at the plug for an energy into the battery: ``E_batt / eta``."""
    return np.asarray(battery_energy_kwh, dtype=float) / efficiency


def _knots(
    limit_kw: float, curve_soc: Curve | None, curve_kw: Curve | None, derate: float
) -> tuple[FloatArray, FloatArray]:
    """SOC points over 0..1 between which the plug power is linear, and the power at each."""
    if curve_soc is None or curve_kw is None:
        s = np.array([0.0, 1.0])
        return s, np.full(2, float(limit_kw))
    cs = np.clip(np.asarray(curve_soc, dtype=float), 0.0, 1.0)
    s = np.unique(np.concatenate([[0.0, 1.0], cs]))
    p = derate * curve_at(curve_soc, curve_kw, s)
    if np.isfinite(limit_kw):
        # the points where the derated curve crosses the limit
        d = p - limit_kw
        cross = np.flatnonzero(d[:-1] * d[1:] < 0)
        if cross.size:
            x = s[cross] + (s[cross + 1] - s[cross]) * d[cross] / (d[cross] - d[cross + 1])
            s = np.unique(np.concatenate([s, x]))
            p = derate * curve_at(curve_soc, curve_kw, s)
    return s, np.minimum(p, float(limit_kw))


def _piece_time(ds_: ArrayLike, p0_: ArrayLike, p1_: ArrayLike) -> FloatArray:
    """``integral ds / p`` over a piece on which ``p`` goes linearly from ``p0`` to ``p1`` (units of ds / p)."""
    ds = np.asarray(ds_, dtype=float)
    p0 = np.asarray(p0_, dtype=float)
    p1 = np.asarray(p1_, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        same = np.abs(p1 - p0) <= 1e-12 * np.maximum(np.abs(p0), np.abs(p1))
        log_form = ds * (np.log(p1) - np.log(p0)) / (p1 - p0)
        flat = ds / p0
        out = np.where(same, flat, log_form)
    out = np.where(ds <= 0, 0.0, out)
    zero = (np.minimum(p0, p1) <= 0) & (ds > 0)
    res: FloatArray = np.where(zero, np.inf, out)
    return res


def time_between_h(
    soc_from: ArrayLike,
    soc_to: ArrayLike,
    capacity_kwh: float,
    limit_kw: float,
    efficiency: float,
    curve_soc: Curve | None = None,
    curve_kw: Curve | None = None,
    derate: float = 1.0,
) -> FloatArray:
    """Time (h) to charge from ``soc_from`` to ``soc_to`` (arrays that broadcast; 0 where ``soc_to <= soc_from``).

    Exact for the piecewise-linear model: whole pieces between the two points by the closed form, and on
    the pieces holding the ends the part from the end point to the piece's edge. A piece whose power
    reaches zero inside the span gives ``inf``.
    """
    a = np.clip(np.asarray(soc_from, dtype=float), 0.0, 1.0)
    b = np.clip(np.asarray(soc_to, dtype=float), 0.0, 1.0)
    a, b = np.broadcast_arrays(a, b)
    ks, kp = _knots(limit_kw, curve_soc, curve_kw, derate)
    n = len(ks) - 1
    piece = _piece_time(np.diff(ks), kp[:-1], kp[1:])
    inf = ~np.isfinite(piece)
    fin_cum = np.concatenate([[0.0], np.cumsum(np.where(inf, 0.0, piece))])
    inf_cum = np.concatenate([[0], np.cumsum(inf)])
    ia = np.clip(np.searchsorted(ks, a, side="right") - 1, 0, n - 1)
    ib = np.clip(np.searchsorted(ks, b, side="right") - 1, 0, n - 1)
    pa, pb = np.interp(a, ks, kp), np.interp(b, ks, kp)
    # a to the right edge of its piece, the left edge of b's piece to b
    right_a = _piece_time(ks[ia + 1] - a, pa, kp[ia + 1])
    left_b = _piece_time(b - ks[ib], kp[ib], pb)
    # whole pieces strictly between
    mid_fin = fin_cum[ib] - fin_cum[np.minimum(ia + 1, ib)]
    mid_inf = (inf_cum[ib] - inf_cum[np.minimum(ia + 1, ib)]) > 0
    with np.errstate(invalid="ignore"):
        apart = right_a + mid_fin + left_b
        apart = np.where(mid_inf, np.inf, apart)
        # both ends on one piece: integrate between them directly
        same = _piece_time(b - a, pa, pb)
    t = np.where(ia == ib, same, apart)
    t = np.where(b <= a, 0.0, t)
    t = np.where(np.isnan(t), np.inf, t)
    return t * capacity_kwh / efficiency


def cumulative_time_h(
    soc: ArrayLike,
    capacity_kwh: float,
    limit_kw: float,
    efficiency: float,
    curve_soc: Curve | None = None,
    curve_kw: Curve | None = None,
    derate: float = 1.0,
) -> FloatArray:
    """Time (h) to charge from a displayed SOC of 0 to ``soc`` (array): :func:`time_between_h` from 0
    (``inf`` past a piece of zero power)."""
    return time_between_h(0.0, soc, capacity_kwh, limit_kw, efficiency, curve_soc, curve_kw, derate)


def charge_time_h(
    soc_from: float,
    soc_to: float,
    capacity_kwh: float,
    limit_kw: float,
    efficiency: float,
    curve_soc: Curve | None = None,
    curve_kw: Curve | None = None,
    derate: float = 1.0,
) -> float:
    """Time (h) to charge from ``soc_from`` to ``soc_to`` (fractions; 0 where ``soc_to <= soc_from``)."""
    return float(time_between_h(soc_from, soc_to, capacity_kwh, limit_kw, efficiency, curve_soc, curve_kw, derate))


__all__ = [
    "curve_at",
    "derating_factor",
    "plug_power_kw",
    "battery_power_kw",
    "plug_energy_kwh",
    "time_between_h",
    "cumulative_time_h",
    "charge_time_h",
]
