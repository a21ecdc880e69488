"""Knobs shared by the predictions: road surfaces, the prediction interval, the SOC checks.

Prediction interval
-------------------
From the residuals of the vehicle's calibration where a calibration file exists (see
:func:`energy_interval`), else a stated default: trip energy +-z sigma with sigma = 6 % of the trip
energy (+-9.9 % at 90 %). Fiori, Ahn & Rakha (2016), "Power-based electric vehicle energy consumption
model: model development and validation", Applied Energy 168, 257-268, report an average error of
5.9 % against measured trip energy for a calibrated physics model of this kind; a vehicle described from
data sheets and not calibrated is not better than that, so sigma = 6 % is a floor rather than a
pessimistic choice.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from dataclasses import replace as dc_replace
from pathlib import Path

import numpy as np

from evenergy import bounds as B
from evenergy._util.io import read_text_bounded
from evenergy.errors import ModelFileError, SimulationError
from evenergy.vehicle.temperature import CALIBRATION_SUFFIX, TemperatureModel, calibration_path

# ------------------------------------------------------------------------------------------------
# road surfaces

SURFACES: dict[str, tuple[float, str]] = {
    "dry-asphalt": (1.0, "the vehicle's own rolling resistance (tyres on dry asphalt or concrete)"),
    "concrete": (1.0, "as dry asphalt: Wong, Theory of Ground Vehicles (4th ed. 2008), Table 1.1: 0.013 for both"),
    "wet-asphalt": (
        1.2,
        "[assumption] a water film adds about 20 %; measured increases on wet pavement "
        "range from a few to 30 % with film depth",
    ),
    "gravel": (1.5, "Wong (2008), Table 1.1: rolled gravel 0.02 against 0.013 on asphalt"),
    "tarmacadam": (1.9, "Wong (2008), Table 1.1: tarmacadam 0.025 against 0.013"),
    "unpaved": (3.8, "Wong (2008), Table 1.1: unpaved road 0.05 against 0.013"),
    "snow": (2.5, "[assumption] a thin layer of packed snow; fresh or deep snow is higher"),
}
"""Road surfaces: factor on the vehicle's rolling-resistance coefficient (its value on dry asphalt)
and the source of the factor."""


def resolve_crr(spec, surface: str | float | None = None) -> float | None:
    """Rolling-resistance coefficient for a surface name or a value (None: the vehicle's own)."""
    if surface is None:
        return None
    if isinstance(surface, (int, float, np.floating)):
        val = float(surface)
    else:
        key = str(surface).strip().lower()
        if key in SURFACES:
            return spec.crr * SURFACES[key][0]
        try:
            val = float(key)
        except ValueError:
            raise SimulationError(
                f"surface: expected one of {', '.join(SURFACES)} or a rolling-resistance coefficient, found {surface!r}"
            ) from None
    B.check("crr", val, where="surface")
    return val


def ambient_road_load(spec, temp_c: float, crr: float | None, where: str = "trip"):
    """The vehicle and rolling resistance of a prediction at ambient ``temp_c``, as validated.

    ``calibrate`` and ``validate`` let the road load follow each trip's ambient temperature
    (:class:`~evenergy.vehicle.temperature.TemperatureModel`): the air density by the ideal-gas law from the
    vehicle file's value at 20 C (11.4 % denser at -10 C), and, for a calibrated vehicle whose record
    holds one, the rolling resistance's temperature coefficient. A prediction at ``temp_c`` does the
    same, so that a calibrated car is predicted with the model its held-out trips scored. ``crr``
    given (a ``surface``) is kept. ``temp_c`` is checked against its bounds first (``where`` names the
    call in the error). Returns ``(spec, crr)``; the spec keeps its ``source_file``.
    """
    B.check("temp_c", temp_c, where=where)
    tm = TemperatureModel.for_vehicle(spec)
    return tm.vehicle_at(spec, temp_c), tm.crr_at(spec, temp_c, crr)


# ------------------------------------------------------------------------------------------------
# prediction interval

DEFAULT_SIGMA_PCT = 6.0
"""Standard deviation of the trip-energy error of an uncalibrated vehicle, % (see the module doc)."""

MAX_RESIDUAL_PCT = 1000.0
"""Largest trip-energy residual a calibration record may hold [%]: a trip that used eleven times the
predicted energy says the calibration (or its log) is broken, not that the interval is that wide."""


def calibration_residuals(data: dict, where: str) -> np.ndarray:
    """Trip-energy residuals r = 100 (E_measured - E_predicted) / E_predicted (%) of a calibration record.

    Read from the key ``trip_energy_error_pct`` (a list of residuals), else from the held-out trips of
    ``validation.trips`` (rows with ``energy_measured_kwh`` and ``energy_predicted_kwh``, as written by
    :mod:`evenergy.realworld.calibration`).
    """
    if not isinstance(data, dict):
        raise ModelFileError(f"{where}: expected a JSON object, found {type(data).__name__}")
    res = data.get("trip_energy_error_pct")
    if res is None:
        rows = ((data.get("validation") or {}).get("trips") if isinstance(data.get("validation"), dict) else None) or []
        try:
            res = [
                100.0
                * (float(r["energy_measured_kwh"]) - float(r["energy_predicted_kwh"]))
                / float(r["energy_predicted_kwh"])
                for r in rows
                if float(r["energy_predicted_kwh"]) > 0
            ]
        except (KeyError, TypeError, ValueError):
            raise ModelFileError(
                f"{where}, key 'validation.trips': expected rows with energy_measured_kwh and energy_predicted_kwh"
            ) from None
    if not isinstance(res, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in res):
        raise ModelFileError(
            f"{where}, key 'trip_energy_error_pct': expected a list of numbers (residuals in %), "
            f"found {type(res).__name__}"
        )
    r = np.asarray(res, dtype=float)
    bad = ~np.isfinite(r) | (r <= -100) | (r > MAX_RESIDUAL_PCT)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise ModelFileError(
            f"{where}, key 'trip_energy_error_pct', entry {k + 1}: expected a residual in (-100, "
            f"{MAX_RESIDUAL_PCT:g}] %, found {r[k]:g}"
        )
    if r.size >= 3 and float(np.ptp(r)) == 0.0:
        raise ModelFileError(
            f"{where}, key 'trip_energy_error_pct': expected residuals with some spread, found {r.size} "
            f"equal values ({r[0]:g} %): an interval of zero width cannot be right"
        )
    return r


@dataclass(frozen=True)
class EnergyInterval:
    """A prediction interval as factors on the predicted energy: [E (1 + low_pct/100), E (1 + high_pct/100)]."""

    low_pct: float
    high_pct: float
    confidence: float
    source: str
    n_trips: int = 0

    def apply(self, energy):
        return energy * (1.0 + self.low_pct / 100.0), energy * (1.0 + self.high_pct / 100.0)


def _norm_ppf(p: float) -> float:
    """The standard normal quantile (the standard library's: importing scipy.stats takes seconds)."""
    from statistics import NormalDist

    return NormalDist().inv_cdf(p)


def energy_interval(spec=None, confidence: float = 0.9, calibration: str | Path | dict | None = None) -> EnergyInterval:
    """Prediction interval of trip energy at ``confidence``.

    The calibration interface: a JSON file beside the vehicle's TOML (:func:`calibration_path`, or given
    as ``calibration``) holding ``{"trip_energy_error_pct": [r1, r2, ...]}``, the residuals
    r = 100 (E_measured - E_predicted) / E_predicted of the calibrated model on trips it was checked
    against, or the held-out trips of a :mod:`evenergy.realworld.calibration` record (:func:`calibration_residuals`). With 20 residuals or more the interval is their
    empirical quantiles; with 3 to 19 it is the normal-theory prediction interval
    mean +- t(n-1) s sqrt(1 + 1/n); with fewer, or no file, the default +-z sigma, sigma = 6 %.
    """
    B.check("confidence", confidence)
    data, where = None, None
    if isinstance(calibration, dict):
        data, where = calibration, "calibration"
    else:
        path = Path(calibration) if calibration is not None else (calibration_path(spec) if spec is not None else None)
        if path is not None:
            if not path.is_file():
                raise ModelFileError(f"{path}: calibration file not found")
            try:
                data = json.loads(read_text_bounded(path, what="calibration sidecar"))
            except (OSError, ValueError) as exc:
                raise ModelFileError(f"{path}: not a readable JSON calibration file ({exc})") from None
            where = str(path)
    z = _norm_ppf(0.5 + confidence / 2.0)
    default = EnergyInterval(
        -z * DEFAULT_SIGMA_PCT,
        z * DEFAULT_SIGMA_PCT,
        confidence,
        f"default +-{z * DEFAULT_SIGMA_PCT:.1f} % (uncalibrated vehicle: sigma {DEFAULT_SIGMA_PCT:g} % of trip energy)",
    )
    if data is None:
        return default
    r = calibration_residuals(data, where or "calibration")
    n = len(r)
    if n >= 20:
        lo, hi = np.quantile(r, [0.5 - confidence / 2, 0.5 + confidence / 2])
        return EnergyInterval(
            float(lo), float(hi), confidence, f"calibration {where} ({n} trips, empirical quantiles)", n
        )
    if n >= 3:
        from scipy.special import stdtrit  # Student's t quantile, without importing scipy.stats

        q = float(stdtrit(n - 1, 0.5 + confidence / 2)) * float(r.std(ddof=1)) * math.sqrt(1 + 1 / n)
        m = float(r.mean())
        return EnergyInterval(m - q, m + q, confidence, f"calibration {where} ({n} trips, t interval)", n)
    # a calibration with too few held-out trips to say its own spread: the default, and why
    return dc_replace(
        default,
        source=f"default +-{z * DEFAULT_SIGMA_PCT:.1f} % (sigma {DEFAULT_SIGMA_PCT:g} % of trip energy): "
        f"{where} has only {n} held-out trip residual(s), 3 are needed for its own interval",
    )


# ------------------------------------------------------------------------------------------------
# states of charge


def _check_soc(soc0: float, reserve: float = 0.0) -> None:
    if isinstance(soc0, bool) or not isinstance(soc0, (int, float)):
        raise SimulationError(f"'soc0': expected a number, found {soc0!r}")
    B.check("soc0", soc0)
    B.check("reserve", reserve)


__all__ = [
    "SURFACES",
    "resolve_crr",
    "DEFAULT_SIGMA_PCT",
    "CALIBRATION_SUFFIX",
    "calibration_path",
    "calibration_residuals",
    "EnergyInterval",
    "energy_interval",
]
