"""Sizing sweeps: consumption and range across one or two vehicle parameters.

A parameter is given as ``name=start:stop:step`` (stop included when the steps reach it) or
``name=v1,v2,...``. Besides every numeric field of :class:`evenergy.vehicle.spec.VehicleSpec`, these have
a meaning of their own:

* ``battery_capacity_kwh``: the pack is resized (same cells, larger or smaller, see
  :meth:`VehicleSpec.replace`) and its mass follows: the pack's mass scales with its energy at the
  vehicle's own specific energy (``battery_mass_kg / battery_capacity_kwh``; where the vehicle file
  gives no pack mass, 7.1 kg per usable kWh [assumption: about 0.14 kWh/kg at pack level, typical of
  packs of the early 2020s]); the curb mass changes by the same amount.
* ``cda_m2``: the drag area Cd*A; the drag coefficient changes, the frontal area is kept (or, for a
  vehicle described by coast-down terms, the C term).
* ``curb_mass_kg``, ``motor_max_power_kw`` (the torque is kept: the base speed moves), and others as
  they are.

Each point runs the backward engine on the cycle (consumption) and the range of
:func:`evenergy.predict.range.predict_range`. A sweep of ``curb_mass_kg`` alone runs its consumption through
the batch engine (the extra mass as a payload column, one compiled parallel call).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from evenergy import bounds
from evenergy.errors import SimulationError

DEFAULT_KG_PER_KWH = 7.1
SPECIAL = ("battery_capacity_kwh", "cda_m2")


def parse_param(text: str) -> tuple[str, np.ndarray]:
    """``name=start:stop:step`` or ``name=v1,v2`` -> (name, values)."""
    if "=" not in text:
        raise SimulationError(f"--param {text!r}: expected name=start:stop:step or name=v1,v2,...")
    name, rng = (x.strip() for x in text.split("=", 1))
    try:
        if ":" in rng:
            parts = [float(x) for x in rng.split(":")]
            if len(parts) != 3:
                raise ValueError
            a, b, st = parts
            if st <= 0 or b < a:
                raise SimulationError(f"--param {text!r}: expected start <= stop and a step > 0")
            n = int(math.floor((b - a) / st + 1e-9)) + 1
            vals = a + st * np.arange(n)
        else:
            vals = np.array([float(x) for x in rng.split(",") if x.strip()])
    except ValueError:
        raise SimulationError(f"--param {text!r}: expected numbers as start:stop:step or v1,v2,...") from None
    if len(vals) == 0 or len(vals) > 200:
        raise SimulationError(f"--param {text!r}: expected 1 to 200 values, found {len(vals)}")
    if not np.all(np.isfinite(vals)):
        raise SimulationError(f"--param {text!r}: expected finite values")
    return name, vals


def vary(spec, changes: dict[str, float]):
    """A copy of ``spec`` with the sweep's changes applied (see the module doc for the special names)."""
    from evenergy.vehicle.spec import VehicleSpec

    fields = VehicleSpec.model_fields
    upd: dict[str, Any] = {}
    extra_mass = 0.0
    for name, val in changes.items():
        val = float(val)
        if name == "battery_capacity_kwh":
            kg_per_kwh = (
                (spec.battery_mass_kg / spec.battery_capacity_kwh) if spec.battery_mass_kg else DEFAULT_KG_PER_KWH
            )
            bounds.check("battery_capacity_kwh", val, where="--param")
            extra_mass += (val - spec.battery_capacity_kwh) * kg_per_kwh
            upd["battery_capacity_kwh"] = val
            upd["battery_mass_kg"] = val * kg_per_kwh
        elif name == "cda_m2":
            bounds.check("cda_m2", val, where="--param")
            if spec.frontal_area_m2 is not None and spec.drag_coefficient is not None:
                upd["drag_coefficient"] = val / spec.frontal_area_m2
            else:
                upd["coastdown_c_n_per_mps2"] = 0.5 * spec.air_density_kg_m3 * val
        elif name in fields:
            upd[name] = val
        else:
            raise SimulationError(
                f"--param '{name}': unknown vehicle parameter; expected a field of the vehicle file "
                f"or one of {', '.join(SPECIAL)}"
            )
    if extra_mass:
        upd["curb_mass_kg"] = upd.get("curb_mass_kg", spec.curb_mass_kg) + extra_mass
    from evenergy.errors import VehicleFileError

    try:
        return spec.replace(**upd)
    except VehicleFileError as exc:
        # blame the sweep's value, not the vehicle file it was applied to
        text = str(exc)
        detail = text[text.index("key ") :] if "key " in text else text
        given = ", ".join(f"{k}={float(v):g}" for k, v in changes.items())
        raise SimulationError(f"--param {given}: makes an invalid vehicle: {detail}") from None


def sweep(
    vehicle,
    params: list[tuple[str, np.ndarray]],
    *,
    cycle: str = "wltc3b",
    temp_c: float = 20.0,
    payload_kg: float = 0.0,
    soc0: float = 1.0,
    reserve: float = 0.0,
    hvac: bool = True,
    progress=None,
) -> pd.DataFrame:
    """One row per combination of the parameters: consumption on ``cycle``, its energy, and the range."""
    from evenergy.engine.simulation import Conditions, simulate, simulate_batch
    from evenergy.predict.range import predict_range
    from evenergy.vehicle.spec import load_vehicle

    if not 1 <= len(params) <= 2:
        raise SimulationError(f"sweep: expected one or two parameters, found {len(params)}")
    names = [p[0] for p in params]
    if len(set(names)) != len(names):
        raise SimulationError(f"sweep: parameter '{names[0]}' given twice")
    base = load_vehicle(vehicle)
    combos = list(itertools.product(*[p[1] for p in params]))
    cond = Conditions(payload_kg=payload_kg, temp_c=temp_c, soc0=soc0, hvac=hvac)
    batch = None
    if names == ["curb_mass_kg"]:
        extra = np.array([c[0] for c in combos]) - base.curb_mass_kg
        if np.any(payload_kg + extra < 0):
            batch = None  # lighter than the base: payload cannot be negative, run one by one
        else:
            sc = pd.DataFrame({"payload_kg": payload_kg + extra, "temp_c": temp_c, "soc0": soc0})
            batch = simulate_batch(base, sc, cycle=cycle, hvac=hvac)
    rows = []
    for k, combo in enumerate(combos):
        changes = dict(zip(names, combo))
        spec = vary(base, changes)
        if batch is not None:
            e, d = float(batch["energy_kwh"].iloc[k]), float(batch["distance_km"].iloc[k])
        else:
            sm = simulate(spec, cycle, "backward", cond).summary
            e, d = sm["energy_kwh"], sm["distance_km"]
        r = predict_range(
            spec, soc0=soc0, cycle=cycle, temp_c=temp_c, payload_kg=payload_kg, reserve=reserve, hvac=hvac
        )
        rows.append(
            {
                **changes,
                "mass_kg": spec.mass_kg + payload_kg,
                "battery_capacity_kwh_used": spec.battery_capacity_kwh,
                "energy_kwh": e,
                "consumption_wh_per_km": e * 1000.0 / d,
                "range_km": r.range_km,
                "range_low_km": r.interval_km[0],
                "range_high_km": r.interval_km[1],
            }
        )
        if progress is not None:
            progress(k + 1, len(combos))
    df = pd.DataFrame(rows)
    df.attrs.update(vehicle=base.name, cycle=str(cycle), params=names)
    return df


def plot_sweep(df: pd.DataFrame, path, params: list[str]) -> Path:
    """Consumption and range against the first parameter, one line per value of the second."""
    from evenergy._util.figures import save_figure, subplots

    x = params[0]
    fig, (a1, a2) = subplots(1, 2, figsize=(11, 4.2))
    groups = [(None, df)] if len(params) == 1 else list(df.groupby(params[1]))
    for key, g in groups:
        lab = None if key is None else f"{params[1]} = {key:g}"
        a1.plot(g[x], g["consumption_wh_per_km"], marker="o", label=lab)
        a2.plot(g[x], g["range_km"], marker="o", label=lab)
    a1.set_ylabel("consumption (Wh/km)")
    a2.set_ylabel("range (km)")
    for ax in (a1, a2):
        ax.set_xlabel(x)
        ax.grid(alpha=0.3)
        if len(params) > 1:
            ax.legend(fontsize=8)
    fig.suptitle(f"{df.attrs.get('vehicle', '')} on {df.attrs.get('cycle', '')}", fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


__all__ = [
    "DEFAULT_KG_PER_KWH",
    "SPECIAL",
    "parse_param",
    "vary",
    "sweep",
    "plot_sweep",
]
