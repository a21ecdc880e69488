"""Motor and inverter, eq. 3: torque-speed envelope and a loss map over torque and speed.

The map holds the combined motor-and-inverter loss ``P_loss(T, w)`` (W) on a uniform grid covering the
motoring (T > 0) and generating (T < 0) quadrants. Electric power is ``P_elec = T w + P_loss``: in
traction the battery supplies the shaft power and the losses; in regeneration the losses are taken
from the recovered power. Storing losses rather than efficiencies keeps the map finite at zero torque.

Two sources of map:

* :func:`parametric_loss_map` -- copper losses ~ T^2, iron losses ~ w, windage ~ w^3 and a constant,
  in given shares at the rated corner point, scaled so that the best efficiency over the envelope equals
  a stated peak efficiency;
* :func:`load_efficiency_csv` -- a CSV grid with columns ``speed_rpm, torque_nm`` and either
  ``efficiency`` (0-1) or ``loss_w``;
* :func:`scaled_loss_map` -- the same loss terms with absolute coefficients that scale with the
  machine's peak torque and power (no rescaling to a peak efficiency), for a car known only from its
  spec sheet; its prior coefficients are in :mod:`evenergy.vehicle.priors`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from evenergy._util.tables import interp2
from evenergy.errors import VehicleFileError

if TYPE_CHECKING:
    from evenergy._util.typing import ArrayLike, FloatArray

N_SPEED = 56
N_TORQUE = 61


def max_torque(
    motor_speed_radps: ArrayLike, max_torque_nm: ArrayLike, max_power_w: ArrayLike, max_speed_radps: ArrayLike
) -> ArrayLike:
    """Envelope of eq. 3: constant torque up to the base speed P/T, constant power above, zero beyond
    the maximum speed."""
    w = np.abs(motor_speed_radps)
    t = np.minimum(max_torque_nm, max_power_w / np.maximum(w, 1e-9))
    return t * (w <= max_speed_radps)


def torque_demand(
    accel_command: ArrayLike,
    motor_speed_radps: ArrayLike,
    max_torque_nm: ArrayLike,
    max_power_w: ArrayLike,
    max_speed_radps: ArrayLike,
) -> ArrayLike:
    """Eq. 3, T_dem = T_max D_acc with the driver's command D_acc in 0..1 (the article's 0-100 %)."""
    d = np.minimum(np.maximum(accel_command, 0.0), 1.0)
    return d * max_torque(motor_speed_radps, max_torque_nm, max_power_w, max_speed_radps)


@dataclass(frozen=True)
class LossMap:
    """Motor-and-inverter losses on a uniform grid: ``loss_w[i, j]`` at ``torque_nm[i]``, ``speed_radps[j]``."""

    torque_nm: FloatArray
    speed_radps: FloatArray
    loss_w: FloatArray
    source: str = "parametric"

    def loss(self, torque_nm: ArrayLike, speed_radps: ArrayLike) -> ArrayLike:
        """Loss (W) at an operating point, bilinear, clamped at the grid's edges."""
        return interp2(self.torque_nm, self.speed_radps, self.loss_w, torque_nm, np.abs(speed_radps))

    def electric_power(self, torque_nm: ArrayLike, speed_radps: ArrayLike) -> ArrayLike:
        """P_elec = T w + P_loss (W), > 0 when the motor draws from the battery."""
        return torque_nm * speed_radps + self.loss(torque_nm, speed_radps)

    def efficiency(self, torque_nm: ArrayLike, speed_radps: ArrayLike) -> FloatArray:
        """Efficiency in the quadrant of the operating point: P_mech/P_elec motoring,
        P_elec/P_mech generating; NaN where the power is zero."""
        p = np.asarray(torque_nm * speed_radps, dtype=float)
        pe = self.electric_power(torque_nm, speed_radps)
        with np.errstate(divide="ignore", invalid="ignore"):
            eta = np.where(p > 0, p / pe, np.where(p < 0, pe / p, np.nan))
        return eta

    @property
    def grid(self) -> tuple[float, float, float, float]:
        """(torque origin, torque step, speed origin, speed step) of the uniform grid."""
        t, w = self.torque_nm, self.speed_radps
        return float(t[0]), float(t[1] - t[0]), float(w[0]), float(w[1] - w[0])


def parametric_loss_map(
    max_torque_nm: float,
    max_power_w: float,
    max_speed_radps: float,
    peak_efficiency: float,
    copper_share: float = 0.88,
    iron_share: float = 0.07,
    windage_share: float = 0.01,
    constant_share: float = 0.04,
    n_torque: int = N_TORQUE,
    n_speed: int = N_SPEED,
) -> LossMap:
    """Loss map from the loss model P_loss = s (k_cu T^2 + k_fe w + k_w w^3 + k_0).

    The shares fix the relative size of each term at the rated corner point (peak torque at the base
    speed w_b = P_max / T_max): k_cu = share_cu / T_max^2, k_fe = share_fe / w_b, k_w = share_w / w_b^3,
    k_0 = share_0. The scale ``s`` follows in closed form from the peak efficiency: with
    R = max over the envelope of T w / L(T, w), the best efficiency is R / (R + s), so
    s = R (1 - eta_peak) / eta_peak. The constant term is on only while the shaft turns.
    """
    t_max, p_max, w_max = float(max_torque_nm), float(max_power_w), float(max_speed_radps)
    w_b = p_max / t_max
    torque = np.linspace(-t_max, t_max, n_torque)
    speed = np.linspace(0.0, w_max, n_speed)
    tt, ww = np.meshgrid(torque, speed, indexing="ij")
    shape = (
        copper_share * (tt / t_max) ** 2
        + iron_share * (ww / w_b)
        + windage_share * (ww / w_b) ** 3
        + constant_share * (ww > 0)
    )
    # best efficiency: search the motoring envelope finely
    tf = np.linspace(t_max / 400, t_max, 400)
    wf = np.linspace(w_max / 400, w_max, 400)
    tfm, wfm = np.meshgrid(tf, wf, indexing="ij")
    inside = tfm <= max_torque(wfm, t_max, p_max, w_max)
    shape_f = (
        copper_share * (tfm / t_max) ** 2 + iron_share * (wfm / w_b) + windage_share * (wfm / w_b) ** 3 + constant_share
    )
    ratio = np.where(inside, tfm * wfm / shape_f, 0.0)
    r_max = float(ratio.max())
    s = r_max * (1.0 - peak_efficiency) / peak_efficiency
    return LossMap(torque, speed, s * shape, source="parametric")


def _cell(value: object) -> str:
    """A table cell as a message shows it: text quoted, a number plain."""
    return repr(value) if isinstance(value, str) else f"{float(value):g}"  # type: ignore[arg-type]


#: A map whose best motoring efficiency is below this is not one of a traction motor and inverter
#: (production EV drives peak at 0.90-0.97; the ORNL benchmark maps of the Leaf, i3, Bolt and Model 3).
MIN_MAP_PEAK_EFFICIENCY = 0.5


def load_efficiency_csv(path: str | Path, n_torque: int = N_TORQUE, n_speed: int = N_SPEED) -> LossMap:
    """Load a motor map from a CSV grid (``speed_rpm, torque_nm, efficiency|loss_w``).

    Torques may cover the motoring quadrant only (mirrored to generating) or both. The map is
    resampled onto a uniform grid for the compiled engines.
    """
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_csv(path, comment="#")
    except Exception as exc:  # pandas raises many kinds
        raise VehicleFileError(f"{path}: cannot read motor map CSV: {exc}") from None
    for col in ("speed_rpm", "torque_nm"):
        if col not in df.columns:
            raise VehicleFileError(f"{path}: motor map needs a column '{col}', found {list(df.columns)}")
    if "loss_w" not in df.columns and "efficiency" not in df.columns:
        raise VehicleFileError(f"{path}: motor map needs a column 'efficiency' or 'loss_w', found {list(df.columns)}")
    cols = ["speed_rpm", "torque_nm", "loss_w" if "loss_w" in df.columns else "efficiency"]
    for col in cols:
        num = pd.to_numeric(df[col], errors="coerce")
        bad_row = ~np.isfinite(num.to_numpy(float))
        if bad_row.any():
            k = int(np.argmax(bad_row))
            raise VehicleFileError(
                f"{path}, row {k + 1}, column '{col}': expected a finite number, found {_cell(df[col].iloc[k])}"
            )
        df[col] = num.astype(float)
    if (df["speed_rpm"] < 0).any():
        k = int(np.argmax((df["speed_rpm"] < 0).to_numpy()))
        raise VehicleFileError(
            f"{path}, row {k + 1}, column 'speed_rpm': expected speeds >= 0 rpm, found {df['speed_rpm'].iloc[k]:g}"
        )
    dup = df.duplicated(subset=["speed_rpm", "torque_nm"]).to_numpy()
    if dup.any():
        k = int(np.argmax(dup))
        raise VehicleFileError(
            f"{path}, row {k + 1}: expected one row per speed and torque, found a second row at "
            f"{df['speed_rpm'].iloc[k]:g} rpm, {df['torque_nm'].iloc[k]:g} N*m"
        )
    n_speeds, n_torques = df["speed_rpm"].nunique(), df.loc[df["torque_nm"] > 0, "torque_nm"].nunique()
    if n_speeds < 2 or n_torques < 2:
        raise VehicleFileError(
            f"{path}: expected a grid of at least two speeds and two driving (positive) torques, found "
            f"{n_speeds} speed(s) and {n_torques} driving torque(s) in {len(df)} rows"
        )
    if df["torque_nm"].min() >= 0:
        # motoring quadrant only: the generating quadrant mirrors it with the same efficiency (or loss)
        neg = df[df["torque_nm"] > 0].copy()
        neg["torque_nm"] = -neg["torque_nm"]
        df = pd.concat([neg, df], ignore_index=True)
    w = df["speed_rpm"].to_numpy(float) * np.pi / 30.0
    t = df["torque_nm"].to_numpy(float)
    if "loss_w" in df.columns:
        loss = df["loss_w"].to_numpy(float)
    else:
        eta = df["efficiency"].to_numpy(float)
        bad = ~((eta > 0) & (eta <= 1))
        if bad.any():
            k = int(np.argmax(bad))
            raise VehicleFileError(
                f"{path}: efficiency must be in (0, 1], found {eta[k]} at {df['speed_rpm'].iloc[k]} rpm, "
                f"{df['torque_nm'].iloc[k]} N*m"
            )
        p = np.abs(t * w)
        loss = np.where(t >= 0, p * (1.0 / eta - 1.0), p * (1.0 - eta))
    if not np.all(np.isfinite(loss)) or np.any(loss < 0):
        raise VehicleFileError(f"{path}: losses must be finite and non-negative")
    p_mech = np.abs(t * w)
    motoring = (t > 0) & (p_mech > 0)
    if motoring.any():
        best = float(np.max(p_mech[motoring] / (p_mech[motoring] + loss[motoring])))
        if best < MIN_MAP_PEAK_EFFICIENCY:
            raise VehicleFileError(
                f"{path}: expected the map of a traction motor (best efficiency at least "
                f"{MIN_MAP_PEAK_EFFICIENCY:g}), found a best efficiency of {best:.3g}"
            )
    tg, wg = np.unique(t), np.unique(w)
    if len(tg) * len(wg) != len(df):
        raise VehicleFileError(
            f"{path}: motor map must be a full grid of speed x torque: {len(wg)} speeds x {len(tg)} torques "
            f"expected {len(tg) * len(wg)} rows, found {len(df)}"
        )
    z = np.full((len(tg), len(wg)), np.nan)
    z[np.searchsorted(tg, t), np.searchsorted(wg, w)] = loss
    tmax = np.abs(tg).max()
    torque = np.linspace(-tmax, tmax, n_torque)
    speed = np.linspace(0.0, wg.max(), n_speed)
    tt, ww = np.meshgrid(torque, speed, indexing="ij")
    return LossMap(torque, speed, interp2(tg, wg, z, tt, ww), source=str(path))


# ---------------------------------------------------------------------------------------------------
# a loss model that scales with the machine


W_REF_RADPS = 1000.0  # reference speed of the windage term (rad/s), keeps its coefficient of order one


def scaled_loss_terms(
    max_torque_nm: float,
    max_power_w: float,
    *,
    constant_w_per_w: float,
    copper_w_per_nm: float,
    iron_w_per_nm_radps: float,
    windage_w_per_nm: float,
) -> dict[str, float]:
    """Absolute coefficients of the size-scaled loss model (see :func:`scaled_loss_map`).

    Returns ``k0_w`` (W), ``kcu_w_per_nm2`` (W/(N m)^2), ``kfe_w_per_radps`` (W/(rad/s)) and
    ``kw_w_per_radps3`` (W/(rad/s)^3) of ``P_loss = k0 [w > 0] + kcu T^2 + kfe w + kw w^3``.
    """
    t_r, p_r = float(max_torque_nm), float(max_power_w)
    if not (t_r > 0 and p_r > 0):
        raise VehicleFileError(f"scaled motor losses: expected torque and power > 0, found {t_r!r} N*m, {p_r!r} W")
    return {
        "k0_w": constant_w_per_w * p_r,
        "kcu_w_per_nm2": copper_w_per_nm / t_r,
        "kfe_w_per_radps": iron_w_per_nm_radps * t_r,
        "kw_w_per_radps3": windage_w_per_nm * t_r / W_REF_RADPS**3,
    }


def _scaled_grid_loss(terms: dict[str, float], tt: FloatArray, ww: FloatArray) -> FloatArray:
    loss: FloatArray = (
        terms["kcu_w_per_nm2"] * tt**2
        + terms["kfe_w_per_radps"] * ww
        + terms["kw_w_per_radps3"] * ww**3
        + terms["k0_w"] * (ww > 0)
    )
    return loss


def scaled_loss_map(
    max_torque_nm: float,
    max_power_w: float,
    max_speed_radps: float,
    *,
    constant_w_per_w: float,
    copper_w_per_nm: float,
    iron_w_per_nm_radps: float,
    windage_w_per_nm: float,
    n_torque: int = N_TORQUE,
    n_speed: int = N_SPEED,
) -> LossMap:
    """Motor-and-inverter losses that scale with the size of the machine, in W.

    ``P_loss(T, w) = a_0 P_r [w > 0] + a_cu T_r (T / T_r)^2 + a_fe T_r w + a_w T_r (w / w_ref)^3``

    with ``T_r`` the peak torque, ``P_r`` the peak power and ``w_ref`` = 1000 rad/s:

    * ``a_0 P_r`` -- inverter switching, gate drive and control while the drive is on, in proportion to
      the inverter's rating (``constant_w_per_w``, W per W of peak power);
    * ``a_cu T_r (T/T_r)^2`` -- stator copper and inverter conduction, ~ I^2 ~ T^2; at the same current
      density the loss at peak torque grows with the active volume, i.e. with ``T_r``
      (``copper_w_per_nm``, W per N m of peak torque, the loss at peak torque);
    * ``a_fe T_r w`` -- iron (hysteresis-dominated) losses, in proportion to the iron volume ~ ``T_r``
      and to the electrical frequency (``iron_w_per_nm_radps``);
    * ``a_w T_r (w/w_ref)^3`` -- windage and bearing friction (``windage_w_per_nm``).

    Unlike :func:`parametric_loss_map` nothing is rescaled to a peak efficiency: the loss at part load
    follows from the machine's size, so a large motor at a light cruise keeps its few hundred watts.
    The map is symmetric in torque (generating mirrors motoring). The coefficients of the project's
    prior, fitted to published part-load efficiencies, are in :mod:`evenergy.vehicle.priors`.
    """
    terms = scaled_loss_terms(
        max_torque_nm,
        max_power_w,
        constant_w_per_w=constant_w_per_w,
        copper_w_per_nm=copper_w_per_nm,
        iron_w_per_nm_radps=iron_w_per_nm_radps,
        windage_w_per_nm=windage_w_per_nm,
    )
    t_max, w_max = float(max_torque_nm), float(max_speed_radps)
    torque = np.linspace(-t_max, t_max, n_torque)
    speed = np.linspace(0.0, w_max, n_speed)
    tt, ww = np.meshgrid(torque, speed, indexing="ij")
    return LossMap(torque, speed, _scaled_grid_loss(terms, tt, ww), source="scaled")


__all__ = [
    "N_SPEED",
    "N_TORQUE",
    "max_torque",
    "torque_demand",
    "LossMap",
    "parametric_loss_map",
    "load_efficiency_csv",
    "W_REF_RADPS",
    "scaled_loss_terms",
    "scaled_loss_map",
]
