"""How a vehicle's road load follows the ambient temperature: the air density by the ideal-gas law and
the rolling resistance's temperature coefficient of its calibration record.

``calibrate`` fits the coefficient and writes it beside the calibrated file (``<file>.calibration.json``,
key ``temperature_model``); ``validate`` and the predictions (trip, range, segments) read it from there.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from evenergy._util.io import read_text_bounded
from evenergy._util.typing import ArrayLike
from evenergy.errors import LogFormatError

CALIBRATION_SUFFIX = ".calibration.json"


def calibration_path(spec: Any) -> Path | None:
    """The calibration file of a vehicle loaded from a TOML file, beside it: ``NAME.toml.calibration.json``
    (as :func:`evenergy.realworld.calibration.write_calibration` writes it) or ``NAME.calibration.json``.
    ``spec``: a vehicle (its ``source_file``) or the vehicle file's path."""
    src = str(spec) if isinstance(spec, (str, Path)) else getattr(spec, "source_file", None)
    if not src:
        return None
    p = Path(src)
    for cand in (p.with_name(p.name + CALIBRATION_SUFFIX), p.with_name(p.stem + CALIBRATION_SUFFIX)):
        if cand.is_file():
            return cand
    return None


#: Reference temperature (C) of the vehicle file's air density and rolling resistance.
T_REF_C = 20.0
#: Largest temperature coefficient of the rolling resistance a calibration record may hold [1/K]
#: (calibrate fits it within 0..0.06; ISO 28580's for passenger-car tyres is 0.008).
MAX_CRR_TEMP_COEFF_PER_K = 0.1
#: Air densities a vehicle file may hold [kg/m^3] (:class:`~evenergy.vehicle.spec.VehicleSpec`'s bounds,
#: inside them): the density at a trip's temperature is clipped to them.
AIR_DENSITY_BOUNDS_KG_M3 = (0.51, 1.6)


@dataclass(frozen=True)
class TemperatureModel:
    """How the road load follows the ambient temperature of a trip.

    * air density by the ideal-gas law at constant pressure, ``rho(T) = rho_ref (T_ref + 273.15) /
      (T + 273.15)`` with ``rho_ref`` the vehicle file's ``air_density_kg_m3`` at ``T_REF_C``;
    * rolling resistance ``Crr(T) = Crr_ref (1 + k (T_REF_C - T))``, clipped to ``>= 0.5 Crr_ref``:
      cold tyres (and, in a season's logs, winter tyres and wet roads) roll harder. ``k`` (1/K) is
      fitted by :func:`evenergy.realworld.calibration.calibrate`; 0 keeps the vehicle file's value.
    """

    crr_temp_coeff_per_k: float = 0.0
    air_density_from_temp: bool = True

    def rho(self, spec: Any, temp_c: ArrayLike) -> Any:
        """Air density (kg/m^3) at ``temp_c`` (C) of ``spec`` (a :class:`~evenergy.vehicle.spec.VehicleSpec`)."""
        if not self.air_density_from_temp:
            return spec.air_density_kg_m3 + 0.0 * np.asarray(temp_c, float)
        return spec.air_density_kg_m3 * (T_REF_C + 273.15) / (np.asarray(temp_c, float) + 273.15)

    def crr(self, spec: Any, temp_c: ArrayLike) -> Any:
        """Rolling-resistance coefficient at ``temp_c`` (C) of ``spec``."""
        f = 1.0 + self.crr_temp_coeff_per_k * (T_REF_C - np.asarray(temp_c, float))
        return spec.crr * np.maximum(f, 0.5)

    def vehicle_at(self, spec: Any, temp_c: float) -> Any:
        """``spec`` with the air density at ``temp_c`` (C), within the vehicle file's bounds on it
        (:data:`AIR_DENSITY_BOUNDS_KG_M3`: only below about -53 C does the ideal gas leave them); ``spec``
        itself where the density does not change. Keeps its ``source_file``."""
        if not self.air_density_from_temp:
            return spec
        rho = float(np.clip(self.rho(spec, float(temp_c)), *AIR_DENSITY_BOUNDS_KG_M3))
        if rho == spec.air_density_kg_m3:
            return spec
        return spec.replace(rescale_pack=False, air_density_kg_m3=rho, source_file=spec.source_file)

    def crr_at(self, spec: Any, temp_c: float, crr: float | None = None) -> float | None:
        """The rolling-resistance coefficient at ``temp_c`` for the engine's ``Conditions.crr``: ``crr``
        where one is given (a surface), else the file's value at ``temp_c`` where the coefficient is not
        0, else None (the file's value)."""
        if crr is not None or self.crr_temp_coeff_per_k == 0.0:
            return crr
        return float(np.clip(self.crr(spec, float(temp_c)), 0.0, 0.2))

    @classmethod
    def for_vehicle(cls, vehicle: Any) -> TemperatureModel:
        """The model stored beside a calibrated vehicle file (``<file>.calibration.json`` or
        ``<stem>.calibration.json``), else the default."""
        side = calibration_path(vehicle)
        if side is None:
            return cls()
        try:
            record = json.loads(read_text_bounded(side, what="calibration sidecar"))
        except (OSError, ValueError):
            raise LogFormatError(f"{side}: expected the JSON record of a calibration, found unreadable text") from None
        d = record.get("temperature_model", {}) if isinstance(record, dict) else None
        if not isinstance(d, dict):
            raise LogFormatError(f"{side}, key 'temperature_model': expected a JSON object")
        k = d.get("crr_temp_coeff_per_k", 0.0)
        if isinstance(k, bool) or not isinstance(k, (int, float)) or not (0.0 <= k <= MAX_CRR_TEMP_COEFF_PER_K):
            raise LogFormatError(
                f"{side}, key 'temperature_model.crr_temp_coeff_per_k': expected a number in "
                f"0..{MAX_CRR_TEMP_COEFF_PER_K:g} per K, found {k!r}"
            )
        rho_flag = d.get("air_density_from_temp", True)
        if not isinstance(rho_flag, bool):
            raise LogFormatError(
                f"{side}, key 'temperature_model.air_density_from_temp': expected true or false, found {rho_flag!r}"
            )
        return cls(float(k), rho_flag)


__all__ = [
    "AIR_DENSITY_BOUNDS_KG_M3",
    "CALIBRATION_SUFFIX",
    "MAX_CRR_TEMP_COEFF_PER_K",
    "T_REF_C",
    "TemperatureModel",
    "calibration_path",
]
