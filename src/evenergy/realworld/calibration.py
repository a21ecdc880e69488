"""Calibration of a vehicle file to real-world logs, and the drift of the fitted values over time.

:func:`calibrate` fits the parameters that 1 Hz battery power identifies, from speed and elevation
alone (the logged heater and A/C power and the ambient and battery temperatures are inputs too; the
accelerometer and the motor torque are not used):

======================================  =====================================================
road load                               ``drag_coefficient`` (frontal area kept),
                                        ``rolling_resistance_coefficient`` and its temperature
                                        coefficient ``crr_temp_coeff_per_k``
                                        (:class:`evenergy.realworld.validation.TemperatureModel`, not a
                                        vehicle-file field: kept in the sidecar JSON); the air
                                        density follows the ambient temperature
effective mass                          ``payload_kg``, ``rotating_mass_factor``
efficiency map, scale and shape         ``motor_peak_efficiency``, ``motor_loss_iron_share``,
                                        ``motor_loss_windage_share``,
                                        ``motor_loss_constant_share`` (copper share kept: the
                                        shares only set ratios), ``driveline_efficiency``
regeneration                            ``motor_max_regen_power_kw``, ``regen_fade_start_kmh``,
                                        ``regen_fade_full_kmh``
auxiliaries                             ``aux_base_load_w``; HVAC power against ambient
                                        temperature (``hvac_*``) from the logged heater and
                                        A/C power, by a separate fit
======================================  =====================================================

**Method.** The residual is the battery power of each 1 s bin predicted by the backward engine's
step chain, the same compiled chain evaluated over all bins at once
(:func:`evenergy.engine.chain.battery_power_bins`), minus the measured ``V * I``.
It is minimised by :func:`scipy.optimize.least_squares` (trust-region reflective, robust
``soft_l1`` loss with a scale of :data:`F_SCALE_W`, every parameter inside physical bounds and
scaled to its bound interval). Trips are split into training and validation trips *by trip*, never
by sample. Standard errors come from the Jacobian at the solution, ``cov = s^2 (J^T J)^-1`` with
``s^2 = 2 cost / (n - p)``, inflated by ``(1 + r1) / (1 - r1)`` for the lag-1 autocorrelation
``r1`` of the residuals (1 Hz residuals are far from independent).

The calibrated vehicle is then validated with the real engine (:func:`evenergy.realworld.validation.validate`)
on the held-out trips, so that calibration and engine cannot disagree. A plain baseline, a road-load
regression with constant traction and regeneration efficiencies (:func:`fit_baseline`), is fitted on
the same training trips and scored on the same validation trips for comparison.

The calibrated file (:func:`write_calibration`) is the vehicle TOML with every fitted value
commented with its standard error and the provenance in the header, plus a sidecar JSON
``<file>.calibration.json`` with the full record (parameters, covariance, trips, metrics).

:func:`drift` calibrates each period's logs separately (e.g. the TUM summer A-trips and winter
B-trips) and tabulates the fitted values and a reference drivetrain efficiency, the article's use of
log updates to follow the degradation of powertrain components (Section 6).
"""

from __future__ import annotations

import datetime as _dt
import fnmatch
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evenergy.errors import EvEnergyError, FitError
from evenergy.realworld.trips import TripData, load_trips, prepare_trip
from evenergy.realworld.validation import ValidationResult, power_metrics, validate
from evenergy.units import G

__all__ = [
    "PARAMETERS",
    "BaselineResult",
    "CalibrationResult",
    "calibrate",
    "drift",
    "drift_by_month",
    "fit_baseline",
    "fit_hvac",
    "model_battery_power",
    "split_trips",
    "write_calibration",
]

#: Scale of the robust loss (W): residuals well above it weigh linearly, not quadratically.
F_SCALE_W = 1500.0


@dataclass(frozen=True)
class Parameter:
    """A fitted vehicle field with its physical bounds (absolute, in the field's unit)."""

    name: str
    lower: float
    upper: float
    what: str


#: The parameters :func:`calibrate` fits by default, with their bounds.
PARAMETERS: tuple[Parameter, ...] = (
    Parameter("drag_coefficient", 0.18, 0.60, "drag coefficient (frontal area kept)"),
    Parameter("rolling_resistance_coefficient", 0.004, 0.020, "rolling-resistance coefficient at 20 C"),
    Parameter("crr_temp_coeff_per_k", 0.0, 0.06, "rise of rolling resistance per K below 20 C (1/K)"),
    Parameter("payload_kg", 0.0, 400.0, "mass carried beyond the curb mass (occupants, load; kg)"),
    Parameter("rotating_mass_factor", 1.0, 1.20, "effective-mass factor of rotating parts"),
    Parameter("motor_peak_efficiency", 0.85, 0.975, "best motor-and-inverter efficiency"),
    Parameter("motor_loss_iron_share", 0.0, 0.6, "iron-loss share (copper share kept)"),
    Parameter("motor_loss_windage_share", 0.0, 0.3, "windage-loss share"),
    Parameter("motor_loss_constant_share", 0.0, 0.6, "constant-loss share"),
    Parameter("driveline_efficiency", 0.90, 0.995, "reduction-gear efficiency"),
    Parameter("motor_max_regen_power_kw", 5.0, 300.0, "regenerative power limit at the shaft (kW)"),
    Parameter("regen_fade_start_kmh", 0.0, 15.0, "speed below which regeneration stops (km/h)"),
    Parameter("regen_fade_full_kmh", 1.0, 40.0, "speed above which regeneration is full (km/h)"),
    Parameter("aux_base_load_w", 0.0, 1500.0, "12 V auxiliary load (W)"),
)
_BY_NAME = {p.name: p for p in PARAMETERS}


# ---------------------------------------------------------------------------------------------
# the engine's step chain over 1 s bins


@dataclass
class _Stack:
    """Training trips concatenated: per-bin inputs of the step chain and the measured power."""

    v: np.ndarray
    a: np.ndarray
    g: np.ndarray
    dt: np.ndarray
    p_meas: np.ndarray
    p_aux_log: np.ndarray  # logged heater + A/C per bin (0 where not logged)
    has_aux: np.ndarray  # bool per bin
    temp_c: np.ndarray  # trip-mean ambient temperature per bin (engine's HVAC input)
    aux_log_mean: np.ndarray  # trip mean of the logged auxiliaries per bin (engine's constant)
    soc_cell: np.ndarray  # trip initial cell SOC per bin
    t_batt: np.ndarray  # trip-mean battery temperature per bin
    mode: np.ndarray
    trip_index: np.ndarray

    @classmethod
    def of(cls, trips: Sequence[TripData], spec) -> _Stack:
        from evenergy.realworld.trips import trip_conditions

        parts: dict[str, list] = {k: [] for k in cls.__dataclass_fields__}
        for k, tr in enumerate(trips):
            n = tr.n
            cond = trip_conditions(tr, spec)
            parts["v"].append(tr.v_mean)
            parts["a"].append(tr.accel)
            parts["g"].append(tr.grade_mean)
            parts["dt"].append(tr.dt_s)
            parts["p_meas"].append(tr.p_batt_w)
            has = tr.p_aux_w is not None
            parts["p_aux_log"].append(tr.p_aux_w if has else np.zeros(n))
            parts["has_aux"].append(np.full(n, has))
            parts["temp_c"].append(np.full(n, cond.temp_c))
            parts["aux_log_mean"].append(np.full(n, cond.aux_extra_w))
            parts["soc_cell"].append(
                np.full(n, spec.battery_soc_min + cond.soc0 * (spec.battery_soc_max - spec.battery_soc_min))
            )
            parts["t_batt"].append(np.full(n, cond.temp_c if cond.battery_temp_c is None else cond.battery_temp_c))
            parts["mode"].append(tr.mode)
            parts["trip_index"].append(np.full(n, k))
        return cls(**{k: np.concatenate(v) for k, v in parts.items()})


def model_battery_power(
    spec, v, a, g, p_aux_w, p_aux_const_w=None, soc_cell=None, t_batt_c=25.0, loss_map=None, crr=None, rho=None
) -> np.ndarray:
    """Battery terminal power (W) of the backward engine's step, for arrays of steps.

    ``v`` step mean speed, ``a`` step acceleration, ``g`` grade (rad), ``p_aux_w`` the auxiliary
    draw of each step; ``p_aux_const_w`` the engine's constant auxiliary term that lowers the charge
    limit (default ``p_aux_w``); ``soc_cell`` (default the middle of the usable window) and ``t_batt_c``
    set the battery's state; ``crr`` and ``rho`` (scalars or per step) override the vehicle's rolling
    resistance and air density. ``loss_map`` is the vehicle's motor loss map where the caller keeps it
    (default: the one :func:`evenergy.engine.simulation.compile_vehicle` builds). The engine's own
    compiled chain, :func:`evenergy.engine.chain.battery_power_bins`, evaluates every step.
    """
    from evenergy.engine import chain

    if loss_map is None:
        from evenergy.engine.simulation import compile_vehicle

        cv = compile_vehicle(spec)
        loss_map, vp, ocv_tbl, r_tbl = cv.loss_map, cv.vp, cv.ocv_tbl, cv.r_tbl
    else:
        vp, ocv_tbl, r_tbl = chain.vehicle_arrays(spec, loss_map)
    v = np.require(v, float, ["C", "W"])

    def per_step(x, default=None):  # contiguous and writable: one compiled signature for every call
        x = default if x is None else x
        return np.require(np.broadcast_to(np.asarray(x, dtype=float), v.shape), float, ["C", "W"])

    aux = per_step(p_aux_w)
    return chain.battery_power_bins(
        v,
        per_step(a),
        per_step(g),
        per_step(crr, spec.crr),
        per_step(rho, spec.air_density_kg_m3),
        aux,
        per_step(p_aux_const_w, aux),
        per_step(soc_cell, 0.5 * (spec.battery_soc_min + spec.battery_soc_max)),
        per_step(t_batt_c),
        float(spec.mass_kg),
        vp,
        np.ascontiguousarray(loss_map.loss_w, dtype=float),
        ocv_tbl,
        r_tbl,
    )


def _aux_of(spec, stack: _Stack) -> tuple[np.ndarray, np.ndarray]:
    """Per-bin auxiliary draw and the engine's constant term, as the engine builds them."""
    from evenergy.physics import auxiliary

    base = auxiliary.aux_power(spec.aux_base_load_w, spec.aux_dcdc_efficiency, spec.aux_lv_battery_efficiency)
    hv = auxiliary.hvac_power(
        stack.temp_c,
        spec.hvac_comfort_low_c,
        spec.hvac_comfort_high_c,
        spec.hvac_heating_w_per_k,
        spec.hvac_cooling_w_per_k,
        spec.hvac_max_heating_w,
        spec.hvac_max_cooling_w,
    )
    per_bin = base + np.where(stack.has_aux, stack.p_aux_log, hv)
    const = base + np.where(stack.has_aux, stack.aux_log_mean, hv)
    return per_bin, const


def _stack_power(spec, stack: _Stack, loss_map=None, temperature=None) -> np.ndarray:
    from evenergy.realworld.trips import TemperatureModel

    tm = temperature or TemperatureModel()
    aux, aux_c = _aux_of(spec, stack)
    rho = tm.rho(spec, stack.temp_c)
    crr = np.clip(tm.crr(spec, stack.temp_c), 0.0, 0.2)
    return model_battery_power(
        spec, stack.v, stack.a, stack.g, aux, aux_c, stack.soc_cell, stack.t_batt, loss_map, crr=crr, rho=rho
    )


# ---------------------------------------------------------------------------------------------
# splitting trips


def _trip_number(name: str) -> int | None:
    m = re.search(r"(\d+)(?!.*\d)", name)
    return int(m.group(1)) if m else None


def split_trips(
    names: Sequence[str],
    holdout_fraction: float = 0.3,
    seed: int = 0,
    train: Sequence[str] | str | None = None,
    validate: Sequence[str] | str | None = None,
    split: str | None = None,
) -> tuple[list[str], list[str]]:
    """Training and validation trip names, split by trip.

    ``split='odd-even'``: trips whose (last) number is odd train, even validate. ``train`` /
    ``validate``: glob patterns (or lists of them) on trip names or file names; with only one given,
    the other set is the rest. Otherwise a seeded random share ``holdout_fraction`` of the trips
    validates (at least one when there are two trips or more).
    """
    names = list(names)
    if len(set(names)) != len(names):
        raise FitError("trips: expected unique trip names, found duplicates")

    def match(pats, option):
        pats = [pats] if isinstance(pats, str) else list(pats)
        for p in pats:
            if not any(fnmatch.fnmatch(n, p) or fnmatch.fnmatch(Path(n).stem, p) for n in names):
                raise FitError(
                    f"{option} '{p}': matches none of the {len(names)} trip(s) "
                    f"({', '.join(names[:5])}{', ...' if len(names) > 5 else ''})"
                )
        return [n for n in names if any(fnmatch.fnmatch(n, p) or fnmatch.fnmatch(Path(n).stem, p) for p in pats)]

    if split is not None:
        if split.strip().lower().replace("_", "-") != "odd-even":
            raise FitError(f"split: expected 'odd-even', found {split!r}")
        nums = {n: _trip_number(n) for n in names}
        bad = [n for n, k in nums.items() if k is None]
        if bad:
            raise FitError(f"split odd-even: expected a number in every trip name, found none in '{bad[0]}'")
        tr = [n for n in names if nums[n] % 2 == 1]
        va = [n for n in names if nums[n] % 2 == 0]
    elif train is not None or validate is not None:
        tr = match(train, "--train") if train is not None else None
        va = match(validate, "--validate") if validate is not None else None
        if tr is None:
            tr = [n for n in names if n not in set(va)]
        if va is None:
            va = [n for n in names if n not in set(tr)]
        both = set(tr) & set(va)
        if both:
            raise FitError(f"trip '{sorted(both)[0]}' matches both the training and the validation patterns")
    else:
        if not 0.0 <= holdout_fraction < 1.0:
            raise FitError(f"holdout_fraction: expected a value in [0, 1), found {holdout_fraction}")
        n_val = int(round(holdout_fraction * len(names)))
        if holdout_fraction > 0 and len(names) >= 2:
            n_val = min(max(n_val, 1), len(names) - 1)
        rng = np.random.default_rng(seed)
        order = rng.permutation(len(names))
        va_set = {names[i] for i in order[:n_val]}
        tr = [n for n in names if n not in va_set]
        va = [n for n in names if n in va_set]
    if not tr:
        raise FitError("calibration: expected at least one training trip, found none")
    return tr, va


# ---------------------------------------------------------------------------------------------
# HVAC from logged heater and A/C power


def fit_hvac(trips: Sequence[TripData], base) -> dict[str, float]:
    """HVAC power against ambient temperature from the logged heater + A/C power of ``trips``.

    Fits the comfort band and the heating and cooling slopes of
    :func:`evenergy.physics.auxiliary.hvac_power` to the trip means (one point per trip with logged
    auxiliaries and ambient temperature; the model is linear within a trip's narrow temperature
    range). Returns the fitted fields, or an empty dict where fewer than three trips qualify.
    """
    from scipy.optimize import least_squares

    from evenergy.physics import auxiliary

    pts = [
        (tr.mean_of("ambient_temp_c"), tr.aux_mean_w())
        for tr in trips
        if tr.p_aux_w is not None and tr.mean_of("ambient_temp_c") is not None
    ]
    if len(pts) < 3:
        return {}
    T = np.array([p[0] for p in pts])
    P = np.array([p[1] for p in pts])
    s = base

    def f(q):
        lo, width, kh, kc = q
        return auxiliary.hvac_power(T, lo, lo + width, kh, kc, s.hvac_max_heating_w, s.hvac_max_cooling_w) - P

    q0 = [
        s.hvac_comfort_low_c,
        s.hvac_comfort_high_c - s.hvac_comfort_low_c,
        s.hvac_heating_w_per_k,
        s.hvac_cooling_w_per_k,
    ]
    q0 = [
        min(max(q0[0], 5.0), 25.0),
        min(max(q0[1], 0.0), 15.0),
        min(max(q0[2], 0.0), 1000.0),
        min(max(q0[3], 0.0), 1000.0),
    ]
    r = least_squares(f, q0, bounds=([5.0, 0.0, 0.0, 0.0], [25.0, 15.0, 1000.0, 1000.0]), loss="soft_l1", f_scale=200.0)
    lo, width, kh, kc = (float(x) for x in r.x)
    return {
        "hvac_comfort_low_c": lo,
        "hvac_comfort_high_c": lo + width,
        "hvac_heating_w_per_k": kh,
        "hvac_cooling_w_per_k": kc,
    }


# ---------------------------------------------------------------------------------------------
# baseline


@dataclass
class BaselineResult:
    """Road-load regression with constant efficiencies:
    ``P = max(Pw, 0) / eta_t + min(Pw, 0) eta_r + P_aux + P_0``."""

    cda_m2: float
    crr: float
    eta_traction: float
    eta_regen: float
    p0_w: float
    mass_kg: float
    rotating_mass_factor: float
    rho: float

    def predict(self, trip: TripData) -> np.ndarray:
        v, a, g = trip.v_mean, trip.accel, trip.grade_mean
        m = self.mass_kg
        f = (
            m * self.rotating_mass_factor * a
            + 0.5 * self.rho * self.cda_m2 * v * v
            + m * G * (self.crr * np.cos(g) + np.sin(g))
        )
        pw = f * v
        aux = trip.p_aux_w if trip.p_aux_w is not None else 0.0
        return np.maximum(pw, 0.0) / self.eta_traction + np.minimum(pw, 0.0) * self.eta_regen + aux + self.p0_w

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


def fit_baseline(trips: Sequence[TripData], base) -> BaselineResult:
    """Least-squares fit of :class:`BaselineResult` (CdA, Crr, the two efficiencies, a constant)."""
    from scipy.optimize import least_squares

    from evenergy.vehicle.spec import load_vehicle

    spec = load_vehicle(base)
    proto = BaselineResult(
        spec.cda_m2, spec.crr, 0.85, 0.65, 300.0, spec.mass_kg, spec.rotating_mass_factor, spec.air_density_kg_m3
    )
    y = np.concatenate([t.p_batt_w for t in trips])

    def f(q):
        b = BaselineResult(*q, proto.mass_kg, proto.rotating_mass_factor, proto.rho)
        return np.concatenate([b.predict(t) for t in trips]) - y

    q0 = [proto.cda_m2, proto.crr, 0.85, 0.65, 300.0]
    r = least_squares(
        f,
        q0,
        bounds=([0.1, 0.0, 0.3, 0.0, -5000.0], [2.0, 0.05, 1.0, 1.0, 5000.0]),
        x_scale=[0.1, 0.002, 0.05, 0.05, 100.0],
    )
    return BaselineResult(*r.x, proto.mass_kg, proto.rotating_mass_factor, proto.rho)


def score_baseline(baseline: BaselineResult, trips: Sequence[TripData]) -> dict[str, Any]:
    """Per-trip and overall metrics of the baseline, in the form of :class:`ValidationResult`."""
    from evenergy.realworld.validation import overall_metrics

    rows, frames = [], []
    for t in trips:
        p = baseline.predict(t)
        rows.append({"trip": t.name, **power_metrics(t.p_batt_w, p, t.dt_s, t.mode)})
        frames.append(pd.DataFrame({"p_batt_measured_w": t.p_batt_w, "p_batt_w": p, "mode": t.mode}))
    return {"overall": overall_metrics(frames, rows), "trips": rows}


# ---------------------------------------------------------------------------------------------
# calibration


@dataclass
class CalibrationResult:
    """A calibrated vehicle, the fit behind it and its validation on held-out trips."""

    vehicle: Any  # VehicleSpec
    base_vehicle: str
    parameters: dict[str, dict[str, Any]]
    train_trips: list[str]
    validate_trips: list[str]
    fit: dict[str, Any]
    validation: ValidationResult | None
    baseline: dict[str, Any] | None
    provenance: dict[str, Any]
    hvac: dict[str, float] = field(default_factory=dict)
    temperature: Any = None  # evenergy.realworld.validation.TemperatureModel

    def to_dict(self) -> dict[str, Any]:
        val = self.validation.to_dict() if self.validation is not None else None
        if val is not None:
            val["overall"].update(
                {
                    k: _clean(self.validation.overall[k])
                    for k in ("trip_energy_median_abs_pct", "trip_energy_max_abs_pct", "rmse_traction_w")
                }
            )
        return {
            "vehicle": self.vehicle.name,
            "base_vehicle": self.base_vehicle,
            "parameters": _clean(self.parameters),
            "hvac": self.hvac,
            "temperature_model": {
                "crr_temp_coeff_per_k": self.temperature.crr_temp_coeff_per_k,
                "air_density_from_temp": self.temperature.air_density_from_temp,
                "reference_temperature_c": 20.0,
            },
            "train_trips": self.train_trips,
            "validate_trips": self.validate_trips,
            "fit": _clean(self.fit),
            "validation": val,
            "baseline": _clean(self.baseline),
            "provenance": self.provenance,
        }

    def table(self) -> str:
        lines = [
            f"calibrated {self.vehicle.name} from {self.base_vehicle} on {len(self.train_trips)} training trip(s), "
            f"{self.fit['n_samples']} samples of 1 s ({self.fit['message']})",
            f"{'parameter':<34}{'base':>10}{'fitted':>12}{'std err':>11}  bounds",
        ]
        for name, p in self.parameters.items():
            flag = ("  at bound" if p["at_bound"] else "") + ("" if p["identified"] else "  not identified by the logs")
            lines.append(
                f"{name:<34}{p['base']:>10.4g}{p['value']:>12.5g}{p['std']:>11.2g}  "
                f"[{p['lower_bound']:g}, {p['upper_bound']:g}]{flag}"
            )
        for k, v in self.hvac.items():
            lines.append(f"{k:<34}{'':>10}{v:>12.5g}  (HVAC fit on logged heater + A/C power)")
        f = self.fit
        lines.append(f"training fit: R2 {f['r2']:.4f}, RMSE {f['rmse_w']:.0f} W, R2 traction {f['r2_traction']:.4f}")
        if self.validation is not None:
            o = self.validation.overall
            lines.append(
                f"validation with the engine on {o['n_trips']} held-out trip(s): R2 {o['r2']:.4f}, RMSE {o['rmse_w']:.0f} W, "
                f"R2 traction {o['r2_traction']:.4f}, trip energy error median {o['trip_energy_median_abs_pct']:.2f} %, "
                f"max {o['trip_energy_max_abs_pct']:.2f} %"
            )
        if self.baseline is not None and self.baseline.get("validation") is not None:
            o = self.baseline["validation"]
            lines.append(
                f"baseline (road load + constant efficiencies) on the same trips: R2 {o['r2']:.4f}, "
                f"R2 traction {o['r2_traction']:.4f}, trip energy error median {o['trip_energy_median_abs_pct']:.2f} %, "
                f"max {o['trip_energy_max_abs_pct']:.2f} %"
            )
        return "\n".join(lines)

    def to_toml(self) -> str:
        """The calibrated vehicle file: TOML with the fitted values commented and the provenance."""
        from evenergy.vehicle.spec import dumps_toml

        comments = {
            k: (
                f"calibrated: {p['value']:.6g} +- {p['std']:.2g} (1 sigma); base {p['base']:.6g}"
                if p["identified"]
                else f"not identified by the logs: kept at {p['value']:.6g}"
            )
            + (" ; at its bound" if p["at_bound"] else "")
            for k, p in self.parameters.items()
            if k not in _NOT_SPEC
        }
        for k in self.hvac:
            comments[k] = "calibrated on the logged heater + A/C power against ambient temperature"
        prov = self.provenance
        head = [
            f"# Calibrated by evenergy {prov['evenergy_version']} on {prov['date']} from the base vehicle "
            f"'{self.base_vehicle}'.",
            f"# Method: {prov['method']}",
            f"# Training trips ({len(self.train_trips)}): {', '.join(self.train_trips)}",
            f"# Validation trips ({len(self.validate_trips)}): {', '.join(self.validate_trips) or 'none'}",
            "# Files:",
            *[f"#   {p}" for p in prov["files"]],
        ]
        if self.validation is not None:
            o = self.validation.overall
            head.append(
                f"# Validation (engine, held-out trips): R2 {o['r2']:.4f}, R2 traction {o['r2_traction']:.4f}, "
                f"RMSE {o['rmse_w']:.0f} W, trip energy error median {o['trip_energy_median_abs_pct']:.2f} %, "
                f"max {o['trip_energy_max_abs_pct']:.2f} %"
            )
        tm = self.temperature
        if tm is not None:
            head.append(
                f"# Temperature model (sidecar JSON, read by evenergy validate): air density ~ 1/T from "
                f"{self.vehicle.air_density_kg_m3:g} kg/m^3 at 20 C; Crr(T) = Crr (1 + "
                f"{tm.crr_temp_coeff_per_k:.4g} (20 - T))."
            )
        head.append(
            "# Uncertainties: standard errors from the Jacobian, inflated for the autocorrelation of "
            "the 1 Hz residuals; the full record is in the sidecar .calibration.json."
        )
        return "\n".join(head) + "\n" + dumps_toml(self.vehicle.to_dict(), comments)


def _clean(obj):
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


def _bounds_for(spec, names):
    lb, ub = [], []
    for n in names:
        p = _BY_NAME.get(n)
        if p is None:
            raise FitError(f"parameter '{n}': expected one of {', '.join(_BY_NAME)}")
        lo, hi = p.lower, p.upper
        if n == "motor_max_regen_power_kw":
            hi = min(hi, spec.motor_max_power_kw)
        lb.append(lo)
        ub.append(hi)
    return np.array(lb), np.array(ub)


_NOT_SPEC = ("crr_temp_coeff_per_k",)


def _apply(base, names, values, rescale_pack=False):
    changes = {k: float(x) for k, x in zip(names, values) if k not in _NOT_SPEC}
    if "regen_fade_start_kmh" in changes or "regen_fade_full_kmh" in changes:
        s = changes.get("regen_fade_start_kmh", base.regen_fade_start_kmh)
        f_ = changes.get("regen_fade_full_kmh", base.regen_fade_full_kmh)
        if f_ < s + 1.0:
            changes["regen_fade_full_kmh"] = s + 1.0
    return base.replace(rescale_pack=rescale_pack, **changes)


def _prepare(logs, spec, lag_s=None) -> list[TripData]:
    if isinstance(logs, list) and logs and all(isinstance(x, TripData) for x in logs):
        return list(logs)
    return [prepare_trip(df, spec, lag_s) for df in load_trips(logs)]


def _fit_parameters(
    base, trips: Sequence[TripData], names: Sequence[str], max_nfev: int = 200, air_density_from_temp: bool = True
):
    from scipy.optimize import least_squares

    stack = _Stack.of(trips, base)
    sw = np.sqrt(stack.dt)
    lb, ub = _bounds_for(base, names)
    x0_phys = np.array(
        [
            0.0 if n in _NOT_SPEC else float(getattr(base, n)) if getattr(base, n) is not None else 0.5 * (l + u)
            for n, l, u in zip(names, lb, ub)
        ]
    )
    base_vals = x0_phys.copy()
    if "motor_max_regen_power_kw" in names and base.motor_max_regen_power_kw is None:
        base_vals[list(names).index("motor_max_regen_power_kw")] = base.regen_power_limit_w / 1000.0
    if "motor_max_regen_power_kw" in names:
        # a limit above every regeneration in the logs has no gradient: start below the logged peak
        peak_kw = -float(np.quantile(stack.p_meas, 0.001)) / 1000.0
        k = list(names).index("motor_max_regen_power_kw")
        x0_phys[k] = min(base.regen_power_limit_w / 1000.0, 0.9 * peak_kw) if peak_kw > 0 else x0_phys[k]
    span = ub - lb
    x0 = np.clip((x0_phys - lb) / span, 1e-3, 1 - 1e-3)
    cache: dict[tuple, Any] = {}

    from evenergy.realworld.trips import TemperatureModel

    def spec_of(x):
        return _apply(base, names, lb + span * np.clip(x, 0.0, 1.0))

    def temp_of(x):
        q = dict(zip(names, lb + span * np.clip(x, 0.0, 1.0)))
        return TemperatureModel(float(q.get("crr_temp_coeff_per_k", 0.0)), air_density_from_temp)

    def resid(x):
        spec = spec_of(x)
        key = (
            spec.motor_peak_efficiency,
            spec.motor_loss_copper_share,
            spec.motor_loss_iron_share,
            spec.motor_loss_windage_share,
            spec.motor_loss_constant_share,
        )
        lm = cache.get(key)
        if lm is None:
            if len(cache) > 64:
                cache.clear()
            from evenergy.engine.simulation import compile_vehicle

            lm = cache[key] = compile_vehicle(spec).loss_map
        return (_stack_power(spec, stack, lm, temp_of(x)) - stack.p_meas) * sw

    r = least_squares(
        resid,
        x0,
        bounds=(0.0, 1.0),
        loss="soft_l1",
        f_scale=F_SCALE_W,
        x_scale=1.0,
        diff_step=1e-4,
        max_nfev=max_nfev,
        method="trf",
    )
    spec = spec_of(r.x)
    tmod = temp_of(r.x)
    n, p = r.fun.size, len(names)
    # residuals and their lag-1 autocorrelation (within trips)
    res_plain = _stack_power(spec, stack, None, tmod) - stack.p_meas
    same = stack.trip_index[1:] == stack.trip_index[:-1]
    r1 = float(np.corrcoef(res_plain[1:][same], res_plain[:-1][same])[0, 1]) if same.sum() > 10 else 0.0
    r1 = min(max(r1, 0.0), 0.99)
    inflation = (1.0 + r1) / (1.0 - r1)
    s2 = 2.0 * float(r.cost) / max(n - p, 1)
    J = r.jac
    try:
        cov_x = np.linalg.pinv(J.T @ J) * s2 * inflation
    except np.linalg.LinAlgError:
        cov_x = np.full((p, p), np.nan)
    cov = cov_x * np.outer(span, span)
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    # a parameter the residuals do not depend on at the solution is not identified by these logs
    col = np.linalg.norm(J, axis=0)
    unidentified = col <= 1e-9 * max(float(col.max()), 1e-300)
    std[unidentified] = np.nan
    params = {}
    for k, name in enumerate(names):
        at = bool(r.x[k] < 1e-3 or r.x[k] > 1 - 1e-3)
        value = float(getattr(spec, name)) if name not in _NOT_SPEC else float(lb[k] + span[k] * r.x[k])
        params[name] = {
            "value": value,
            "std": float(std[k]),
            "base": float(base_vals[k]),
            "start": float(x0_phys[k]),
            "lower_bound": float(lb[k]),
            "upper_bound": float(ub[k]),
            "at_bound": at,
            "identified": bool(not unidentified[k]),
            "what": _BY_NAME[name].what,
        }
    tr = stack.mode == "traction"
    sst = float(np.sum((stack.p_meas - stack.p_meas.mean()) ** 2))
    sst_t = float(np.sum((stack.p_meas[tr] - stack.p_meas[tr].mean()) ** 2))
    fit = {
        "r2": 1.0 - float(np.sum(res_plain**2)) / sst,
        "rmse_w": float(np.sqrt(np.mean(res_plain**2))),
        "r2_traction": 1.0 - float(np.sum(res_plain[tr] ** 2)) / sst_t if sst_t > 0 else float("nan"),
        "n_samples": int(n),
        "n_parameters": p,
        "cost": float(r.cost),
        "nfev": int(r.nfev),
        "status": int(r.status),
        "message": str(r.message).rstrip("."),
        "residual_lag1_autocorrelation": r1,
        "loss": "soft_l1",
        "f_scale_w": F_SCALE_W,
        "correlation": _clean(cov / np.outer(np.where(std > 0, std, np.nan), np.where(std > 0, std, np.nan))),
        "parameter_order": list(names),
    }
    return spec, params, fit, tmod


def calibrate(
    logs,
    base_vehicle,
    holdout_fraction: float = 0.3,
    seed: int = 0,
    *,
    train: Sequence[str] | str | None = None,
    validate_on: Sequence[str] | str | None = None,
    split: str | None = None,
    parameters: Sequence[str] | None = None,
    lag_s: float | None = None,
    fit_hvac_from_logs: bool = True,
    run_baseline: bool = True,
    name: str | None = None,
    max_nfev: int = 200,
    air_density_from_temp: bool = True,
) -> CalibrationResult:
    """Calibrate ``base_vehicle`` to ``logs`` by robust least squares on the battery power (module docstring).

    Parameters
    ----------
    logs : sequence of str, pathlib.Path or pandas.DataFrame
        The logged trips (files, or DataFrames from :func:`evenergy.realworld.logs.read_log`).
    base_vehicle : VehicleSpec or str
        The vehicle to start from: a preset name, a vehicle file or a :class:`VehicleSpec`.
    holdout_fraction : float
        Share of the trips held out for validation [-] when no other split is given.
    seed : int
        Seed of that random split.
    train, validate_on : str or sequence of str, optional
        Trip names or file-name patterns of the training and validation trips.
    split : str, optional
        ``"odd-even"``: trips with odd numbers in their names train, even ones validate.
    parameters : sequence of str, optional
        The fitted fields among :data:`PARAMETERS` (default all), e.g. ``drag_coefficient`` [-],
        ``rolling_resistance_coefficient`` [-], ``payload_kg`` [kg], ``aux_base_load_w`` [W].
    lag_s : float, optional
        Time alignment of the logged battery power [s]; None estimates it per trip.
    fit_hvac_from_logs : bool
        Fit the HVAC model to the logged heater and A/C power first, where the logs have it.
    run_baseline : bool
        Also fit and score the linear baseline model.
    name : str, optional
        Name of the calibrated vehicle (default ``<base>-calibrated``).
    max_nfev : int
        Cap on the solver's function evaluations [-].
    air_density_from_temp : bool
        Let the air density follow each trip's ambient temperature
        (:class:`evenergy.realworld.validation.TemperatureModel`).

    Returns
    -------
    CalibrationResult
        The calibrated ``vehicle``, each fitted parameter's ``value``, ``std``, bounds and base (in the
        parameter's unit), the training and validation trips, the fit statistics and ``validation``, the
        engine run of the calibrated vehicle on the held-out trips (:func:`write_calibration` writes it).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from evenergy import simulate
    >>> folder = Path(tempfile.mkdtemp())
    >>> def write_log(name, cycle):  # a simulated trip standing in for a logged one
    ...     ts = simulate("renault-zoe-q210", cycle).timeseries
    ...     log = ts.rename(columns={"v_batt_v": "voltage_v", "i_batt_a": "current_a"})
    ...     log[["time_s", "speed_mps", "voltage_v", "current_a"]].to_csv(folder / name, index=False)
    ...     return folder / name
    >>> from evenergy import calibrate
    >>> logs = [write_log(f"trip{i}.csv", c) for i, c in enumerate(["ece15", "eudc", "ece15", "udds"], 1)]
    >>> cal = calibrate(logs, "renault-zoe-q210", split="odd-even", run_baseline=False,
    ...                 parameters=["rolling_resistance_coefficient", "aux_base_load_w"])
    >>> cal.train_trips, cal.validate_trips
    (['trip1', 'trip3'], ['trip2', 'trip4'])
    >>> abs(cal.parameters["aux_base_load_w"]["value"] - 250.0) < 25.0  # [W]: the preset's 250 W
    True
    """
    from evenergy.vehicle.spec import load_vehicle
    from evenergy.version import __version__

    base = load_vehicle(base_vehicle)
    names = list(parameters) if parameters is not None else [p.name for p in PARAMETERS]
    if base.frontal_area_m2 is None and "drag_coefficient" in names:
        names.remove("drag_coefficient")
    if base.rolling_resistance_coefficient is None and "rolling_resistance_coefficient" in names:
        names.remove("rolling_resistance_coefficient")
    if base.motor_efficiency_map_file:
        names = [n for n in names if not n.startswith("motor_loss_") and n != "motor_peak_efficiency"]
    trips = _prepare(logs, base, lag_s)
    by_name = {t.name: t for t in trips}
    tr_names, va_names = split_trips(list(by_name), holdout_fraction, seed, train, validate_on, split)
    train_trips = [by_name[n] for n in tr_names]
    val_trips = [by_name[n] for n in va_names]
    # HVAC first (an input of the power fit only where a trip lacks logged auxiliaries)
    hv = fit_hvac(train_trips, base) if fit_hvac_from_logs else {}
    base_fit = base.replace(rescale_pack=False, **hv) if hv else base
    spec, params, fit, tmod = _fit_parameters(
        base_fit, train_trips, names, max_nfev=max_nfev, air_density_from_temp=air_density_from_temp
    )
    new_name = name or f"{base.name}-calibrated"
    spec = spec.replace(
        rescale_pack=False, name=new_name, description=f"{base.name} calibrated on {len(tr_names)} logged trip(s)"
    )
    validation = validate(val_trips, spec, temperature=tmod) if val_trips else None
    baseline = None
    if run_baseline:
        b = fit_baseline(train_trips, base)
        baseline = {
            "parameters": b.to_dict(),
            "fit": score_baseline(b, train_trips)["overall"],
            "validation": score_baseline(b, val_trips)["overall"] if val_trips else None,
            "validation_trips": score_baseline(b, val_trips)["trips"] if val_trips else None,
        }
    provenance = {
        "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "evenergy_version": __version__,
        "base_vehicle": base.source_file or base.name,
        "files": [t.source_file for t in trips],
        "train_files": [t.source_file for t in train_trips],
        "lags_s": {t.name: t.lag_s for t in trips},
        "method": (
            "robust least squares (scipy.optimize.least_squares, trf, soft_l1, f_scale "
            f"{F_SCALE_W:g} W) on 1 s battery power V*I of the training trips, split by trip; inputs: "
            "speed, grade from elevation, ambient and battery temperature, logged heater + A/C power"
        ),
        "start_datetimes": {t.name: t.start_datetime for t in trips},
    }
    return CalibrationResult(
        spec, base.name, params, tr_names, va_names, fit, validation, baseline, provenance, hv, temperature=tmod
    )


def write_calibration(result: CalibrationResult, path) -> tuple[Path, Path]:
    """Write the calibrated TOML and its sidecar ``<path>.calibration.json``; both or neither."""
    from evenergy._util.io import atomic_path
    from evenergy.vehicle.spec import load_vehicle_file

    path = Path(path)
    if path.suffix.lower() != ".toml":
        raise EvEnergyError(f"{path}: expected a .toml output file, found '{path.suffix or 'no suffix'}'")
    if not path.parent.exists():
        raise EvEnergyError(f"{path}: folder {path.parent} does not exist")
    side = path.with_name(path.name + ".calibration.json")
    text = result.to_toml()
    record = json.dumps(result.to_dict(), indent=2, allow_nan=False)
    with atomic_path(side) as tmp_j:
        tmp_j.write_text(record, encoding="utf-8")
        with atomic_path(path) as tmp_t:
            tmp_t.write_text(text, encoding="utf-8")
            load_vehicle_file(tmp_t)  # the file reads back as a valid vehicle
    return path, side


# ---------------------------------------------------------------------------------------------
# drift


def reference_efficiency(spec, speed_kmh: float = 50.0, p_wheel_w: float = 10_000.0) -> float:
    """Battery-to-wheel efficiency of the drivetrain (motor map and reduction) at one operating point."""
    v = np.array([speed_kmh / 3.6])
    f = p_wheel_w / v
    a = (f - 0.0) / (spec.mass_kg * spec.rotating_mass_factor)
    # a flat-road point whose wheel power is p_wheel_w once drag and rolling are paid
    from evenergy.physics import dynamics

    f_res = dynamics.road_load_force(
        v,
        0.0,
        0.0,
        spec.mass_kg,
        spec.cda_m2,
        spec.crr,
        0.0,
        spec.air_density_kg_m3,
        spec.rotating_mass_factor,
        spec.road_load_b_n_per_mps,
    )
    a = (f - f_res) / (spec.mass_kg * spec.rotating_mass_factor)
    p = model_battery_power(spec.replace(rescale_pack=False, aux_base_load_w=0.0), v, a, np.zeros(1), np.zeros(1))
    return float(p_wheel_w / p[0])


def drift(
    logs_by_period: dict[str, Any], base, parameters: Sequence[str] | None = None, max_nfev: int = 200
) -> pd.DataFrame:
    """Calibrate each period's logs separately and tabulate the fitted values (one row per period).

    Columns: ``period``, ``n_trips``, ``start`` (first trip date where known), for every fitted
    parameter its value and ``<name>_std``, the fit's R^2, and ``eta_ref_50kmh_10kw`` (battery-to-wheel
    efficiency at 50 km/h and 10 kW at the wheels, :func:`reference_efficiency`). Temperature-driven
    differences (HVAC, battery) are inputs, so what changes is the powertrain itself.
    """
    rows = []
    for period, logs in logs_by_period.items():
        res = calibrate(logs, base, holdout_fraction=0.0, parameters=parameters, run_baseline=False, max_nfev=max_nfev)
        starts = sorted(s for s in res.provenance["start_datetimes"].values() if s)
        row: dict[str, Any] = {
            "period": period,
            "n_trips": len(res.train_trips),
            "start": starts[0] if starts else None,
        }
        for k, p in res.parameters.items():
            row[k] = p["value"]
            row[f"{k}_std"] = p["std"]
        row["r2"] = res.fit["r2"]
        row["eta_ref_50kmh_10kw"] = reference_efficiency(res.vehicle)
        rows.append(row)
    return pd.DataFrame(rows)


def drift_by_month(logs, base, parameters: Sequence[str] | None = None, max_nfev: int = 200) -> pd.DataFrame:
    """:func:`drift` with the trips grouped by the calendar month of their start (``YYYY-MM``, from
    each log's ``start_datetime``), months in order. ``logs``: DataFrames of :func:`load_trips`."""
    groups: dict[str, list] = {}
    for df in logs:
        start = df.attrs.get("start_datetime")
        if not start:
            raise FitError(f"{df.attrs.get('source_file')}: --drift-by month needs the trip's date, found none")
        groups.setdefault(str(start)[:7], []).append(df)
    return drift(dict(sorted(groups.items())), base, parameters=parameters, max_nfev=max_nfev)
