"""A learned residual on top of the calibrated physics, kept only where it improves unseen trips.

The calibrated physics predicts the battery power of every 1 s bin of a trip. What it cannot represent
(an unmodelled load, a temperature effect outside its model form) stays in the residual
``measured - physics`` (W). :func:`evaluate_residual` fits a gradient-boosting regressor
(:class:`sklearn.ensemble.HistGradientBoostingRegressor`, small and regularised, fixed seed) to that
residual from physical features of each bin only (:data:`FEATURES`: speed, acceleration, grade, the
physics battery power and its traction and braking parts, the ambient temperature where the log has it,
else NaN, which the booster routes natively); no trip identity, no time of day.

**Kept or not, without the held-out trips.** The training trips are cross-validated *by trip*
(:class:`sklearn.model_selection.GroupKFold`, ``k = min(5, n_train_trips)``): each training trip is predicted
once by a booster fitted on the other folds, and the median |trip energy error| of the physics and of the
physics plus residual are compared over these out-of-fold trips. The residual is kept only if it lowers
that median by at least :data:`MIN_GAIN_PCT_POINTS` percentage points. With fewer than
:data:`MIN_TRAIN_TRIPS` training trips it is not evaluated, and the report says why.

**Held-out report.** A booster fitted on all training trips is then scored on the held-out trips beside
the pure physics: median and max |trip energy error| (%), R^2 of the 1 s battery power.

The residual is an evaluation of what a learned correction adds to the calibrated physics. The model is
not written anywhere (no file, no pickle) and :mod:`evenergy.predict` does not use it: predictions come
from the calibrated vehicle file alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from evenergy._util.jsonsafe import json_safe
from evenergy.realworld.trips import TripData
from evenergy.realworld.validation import power_metrics

__all__ = [
    "FEATURES",
    "MIN_GAIN_PCT_POINTS",
    "MIN_TRAIN_TRIPS",
    "MODEL_PARAMETERS",
    "ResidualReport",
    "evaluate_residual",
    "physics_power",
    "residual_features",
]

#: Physical features of one 1 s bin, in the order of the columns of :func:`residual_features`.
FEATURES = (
    "speed_mps",
    "accel_mps2",
    "grade_rad",
    "p_physics_w",
    "p_physics_traction_w",
    "p_physics_braking_w",
    "ambient_temp_c",
)
#: Training trips below which the residual is not evaluated (a cross-validation by trip needs them).
MIN_TRAIN_TRIPS = 3
#: Folds of the cross-validation by trip at most.
MAX_FOLDS = 5
#: Smallest lowering of the out-of-fold median |trip energy error| (percentage points) that keeps the residual.
MIN_GAIN_PCT_POINTS = 0.1
#: The booster: small, regularised, no early stopping (no random validation split), fixed seed.
MODEL_PARAMETERS: dict[str, Any] = {
    "max_iter": 200,
    "max_leaf_nodes": 15,
    "learning_rate": 0.05,
    "min_samples_leaf": 40,
    "l2_regularization": 1.0,
    "early_stopping": False,
    "random_state": 0,
}


def residual_features(trip: TripData, p_physics_w: np.ndarray) -> np.ndarray:
    """The :data:`FEATURES` of every 1 s bin of ``trip`` (shape ``(n, len(FEATURES))``).

    ``p_physics_w`` is the physics battery power of the bins (W). The ambient temperature is NaN where
    the log has none.
    """
    p = np.asarray(p_physics_w, float)
    if p.shape != (trip.n,):
        raise ValueError(f"{trip.name}: expected {trip.n} physics powers, found shape {p.shape}")
    amb = trip.ambient_temp_c
    amb = np.full(trip.n, np.nan) if amb is None else np.asarray(amb, float)
    return np.column_stack([trip.v_mean, trip.accel, trip.grade_mean, p, np.maximum(p, 0.0), np.minimum(p, 0.0), amb])


def physics_power(
    trips: Sequence[TripData], spec, temperature=None, mech_source: str = "speed"
) -> dict[str, np.ndarray]:
    """The calibrated physics battery power of every bin of each trip (W), by trip name: the engine run
    of :func:`evenergy.realworld.validation.validate` (the compiled step chain with the logged torque)."""
    from evenergy.realworld.validation import validate, validate_chain

    if not trips:
        return {}
    trips = list(trips)
    res = (
        validate_chain(trips, spec, temperature, mech_source)
        if mech_source == "torque"
        else validate(trips, spec, temperature=temperature)
    )
    return {name: ts["p_batt_w"].to_numpy(dtype=float) for name, ts in res.timeseries.items()}


def _energy_error_pct(trip: TripData, p: np.ndarray) -> float:
    return float(power_metrics(trip.p_batt_w, p, trip.dt_s)["energy_error_pct"])


def _scores(trips: Sequence[TripData], preds: Sequence[np.ndarray]) -> dict[str, Any]:
    err = np.array([_energy_error_pct(t, p) for t, p in zip(trips, preds)])
    a = np.abs(err[np.isfinite(err)])
    m = power_metrics(
        np.concatenate([t.p_batt_w for t in trips]),
        np.concatenate(list(preds)),
        np.concatenate([t.dt_s for t in trips]),
        np.concatenate([np.asarray(t.mode) for t in trips]),
    )
    return {
        "trip_energy_median_abs_pct": float(np.median(a)) if a.size else float("nan"),
        "trip_energy_max_abs_pct": float(np.max(a)) if a.size else float("nan"),
        "r2": m["r2"],
        "r2_traction": m["r2_traction"],
        "rmse_w": m["rmse_w"],
        "n_trips": len(trips),
        "trip_energy_error_pct": {t.name: float(e) for t, e in zip(trips, err)},
    }


@dataclass
class ResidualReport:
    """What a learned residual adds to the calibrated physics (module docstring).

    ``kept`` is decided on the out-of-fold training trips (``cv_*``); ``validation`` holds the held-out
    scores of ``physics`` and ``physics_residual`` side by side (None without held-out trips or when the
    residual was not evaluated).
    """

    kept: bool
    reason: str
    n_train_trips: int
    n_validate_trips: int
    cv_folds: int | None = None
    cv_physics_median_abs_pct: float | None = None
    cv_residual_median_abs_pct: float | None = None
    cv_gain_pct_points: float | None = None
    cv_trips: dict[str, dict[str, float]] = field(default_factory=dict)
    validation: dict[str, dict[str, Any]] | None = None
    features: list[str] = field(default_factory=lambda: list(FEATURES))  # those the logs carry
    model: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return json_safe(
            {
                "kept": self.kept,
                "reason": self.reason,
                "n_train_trips": self.n_train_trips,
                "n_validate_trips": self.n_validate_trips,
                "cv_folds": self.cv_folds,
                "cv_physics_median_abs_pct": self.cv_physics_median_abs_pct,
                "cv_residual_median_abs_pct": self.cv_residual_median_abs_pct,
                "cv_gain_pct_points": self.cv_gain_pct_points,
                "cv_trips": self.cv_trips,
                "validation": self.validation,
                "features": list(self.features),
                "model": dict(self.model),
                "min_gain_pct_points": MIN_GAIN_PCT_POINTS,
                "note": "an evaluation of a learned correction; the model is not stored and predict does not use it",
            }
        )

    def line(self) -> str:
        """One line: kept or not and why, and the held-out comparison."""
        head = f"learned residual ({'kept' if self.kept else 'not kept'}): {self.reason}"
        v = self.validation
        if v is None:
            return head
        p, h = v["physics"], v["physics_residual"]
        return (
            f"{head}; held-out trips ({p['n_trips']}): physics median {p['trip_energy_median_abs_pct']:.2f} % / "
            f"max {p['trip_energy_max_abs_pct']:.2f} % / R2 {p['r2']:.4f}, physics + residual median "
            f"{h['trip_energy_median_abs_pct']:.2f} % / max {h['trip_energy_max_abs_pct']:.2f} % / R2 {h['r2']:.4f}"
        )


def _fit(trips: Sequence[TripData], phys: Mapping[str, np.ndarray]):
    from sklearn.ensemble import HistGradientBoostingRegressor

    X = np.vstack([residual_features(t, phys[t.name]) for t in trips])
    y = np.concatenate([t.p_batt_w - phys[t.name] for t in trips])
    w = np.concatenate([t.dt_s for t in trips])
    ok = np.isfinite(y) & np.isfinite(w)
    # a feature no training bin carries (no ambient temperature in any log) cannot be binned: left out
    cols = np.isfinite(X[ok]).any(axis=0)
    model = HistGradientBoostingRegressor(**MODEL_PARAMETERS).fit(X[ok][:, cols], y[ok], sample_weight=w[ok])
    return model, cols


def _hybrid(fitted, trip: TripData, p: np.ndarray) -> np.ndarray:
    model, cols = fitted
    return p + model.predict(residual_features(trip, p)[:, cols])


def evaluate_residual(
    train_trips: Sequence[TripData],
    validate_trips: Sequence[TripData],
    physics: Mapping[str, np.ndarray],
) -> ResidualReport:
    """Cross-validate a learned residual by trip on ``train_trips``, then score it on ``validate_trips``.

    Parameters
    ----------
    train_trips, validate_trips : sequence of TripData
        The calibration's training and held-out trips (split by trip).
    physics : mapping of str to numpy.ndarray
        The calibrated physics battery power of every bin of each trip (W), by trip name
        (:func:`physics_power`).

    Returns
    -------
    ResidualReport
        ``kept`` (from the out-of-fold training trips only), the reason, the cross-validation medians
        (%) and the held-out scores of the physics and of the physics plus residual.
    """
    from sklearn.model_selection import GroupKFold

    train_trips, validate_trips = list(train_trips), list(validate_trips)
    n_tr, n_va = len(train_trips), len(validate_trips)
    model_desc = {"estimator": "sklearn.ensemble.HistGradientBoostingRegressor", **MODEL_PARAMETERS}
    if n_tr < MIN_TRAIN_TRIPS:
        return ResidualReport(
            False,
            f"not evaluated: {n_tr} training trip(s), at least {MIN_TRAIN_TRIPS} are needed for a "
            "cross-validation by trip",
            n_tr,
            n_va,
            model=model_desc,
        )
    missing = [t.name for t in [*train_trips, *validate_trips] if t.name not in physics]
    if missing:
        raise ValueError(f"expected the physics power of every trip, missing: {', '.join(missing)}")
    from evenergy.realworld.logs.sessions import log_name

    # one group per log: the drives cut from one log (at a gap or a charging stop) share a fold
    first: dict[str, int] = {}  # group labels in order of appearance (np.arange(n) where no log is cut)
    groups = np.array([first.setdefault(log_name(t.name), len(first)) for t in train_trips])
    k = min(MAX_FOLDS, len(first))
    if k < 2:
        return ResidualReport(
            False,
            f"not evaluated: the {n_tr} training trip(s) are drives of one log, and a cross-validation by "
            "log needs two logs or more",
            n_tr,
            n_va,
            model=model_desc,
        )
    oof: dict[str, dict[str, float]] = {}
    for fit_idx, test_idx in GroupKFold(n_splits=k).split(groups, groups=groups):
        model = _fit([train_trips[i] for i in fit_idx], physics)
        for i in test_idx:
            t = train_trips[i]
            p = physics[t.name]
            oof[t.name] = {
                "physics_pct": _energy_error_pct(t, p),
                "physics_residual_pct": _energy_error_pct(t, _hybrid(model, t, p)),
            }
    e_p = np.array([abs(v["physics_pct"]) for v in oof.values()])
    e_h = np.array([abs(v["physics_residual_pct"]) for v in oof.values()])
    ok = np.isfinite(e_p) & np.isfinite(e_h)
    if not ok.any():
        return ResidualReport(
            False, "not evaluated: no training trip with a nonzero measured energy", n_tr, n_va, k, model=model_desc
        )
    med_p, med_h = float(np.median(e_p[ok])), float(np.median(e_h[ok]))
    gain = med_p - med_h
    kept = gain >= MIN_GAIN_PCT_POINTS
    reason = (
        f"{k}-fold cross-validation by trip on the {n_tr} training trips: median |trip energy error| "
        f"{med_p:.2f} % (physics) -> {med_h:.2f} % (physics + residual), "
        + (
            f"{gain:.2f} points better"
            if kept
            else f"{'a gain of ' + format(gain, '.2f') + ' points' if gain > 0 else 'no gain'}, "
            f"below the {MIN_GAIN_PCT_POINTS:g} points that keep it"
        )
    )
    validation = None
    if validate_trips:
        model = _fit(train_trips, physics)
        used = [f for f, c in zip(FEATURES, model[1]) if c]
        ps = [physics[t.name] for t in validate_trips]
        hs = [_hybrid(model, t, p) for t, p in zip(validate_trips, ps)]
        validation = {"physics": _scores(validate_trips, ps), "physics_residual": _scores(validate_trips, hs)}
    else:
        used = [f for f, c in zip(FEATURES, model[1]) if c]
        reason += "; no held-out trips to score it on"
    return ResidualReport(kept, reason, n_tr, n_va, k, med_p, med_h, gain, oof, validation, used, model_desc)
