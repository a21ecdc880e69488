"""``evenergy vehicle new``: a complete vehicle file from a spec sheet (see :mod:`evenergy.vehicle.new`)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from evenergy.errors import EvEnergyError


def _numbers(text: str, what: str, n: int) -> tuple[float, ...]:
    parts = [p for p in str(text).replace(";", ",").split(",") if p.strip()]
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != n:
        raise EvEnergyError(f"--{what}: expected {n} comma-separated numbers, found {text!r}")
    return values


def vehicle_new(
    name: str = typer.Option(..., "--name", help="vehicle name"),
    mass_kg: float = typer.Option(..., "--mass-kg", help="test mass: kerb mass plus driver and load (kg)"),
    motor_kw: float = typer.Option(..., "--motor-kw", help="peak motor power (kW)"),
    motor_nm: float = typer.Option(..., "--motor-nm", help="peak motor torque (N m)"),
    battery_kwh: float = typer.Option(..., "--battery-kwh", help="usable battery energy (kWh)"),
    voltage_v: float = typer.Option(..., "--voltage-v", help="nominal pack voltage (V)"),
    out: Path = typer.Option(..., "--out", help="vehicle file to write (TOML)"),
    coastdown: Optional[str] = typer.Option(None, "--coastdown", help="coast-down A,B,C (see --coastdown-units)"),
    coastdown_units: str = typer.Option("si", "--coastdown-units", help="si (N, N/(m/s), N/(m/s)^2) or lbf-mph"),
    test_mass_kg: Optional[float] = typer.Option(None, "--test-mass-kg", help="mass of the coast-down test (kg)"),
    cd: Optional[float] = typer.Option(None, "--cd", help="drag coefficient"),
    area_m2: Optional[float] = typer.Option(None, "--area-m2", help="frontal area (m^2)"),
    crr: Optional[float] = typer.Option(None, "--crr", help="rolling-resistance coefficient (with --cd)"),
    tyre: str = typer.Option("235/45R18", "--tyre", help="tyre size, e.g. 235/45R18"),
    heat_pump: bool = typer.Option(False, "--heat-pump", help="the car heats with a heat pump"),
    top_speed_kmh: Optional[float] = typer.Option(None, "--top-speed-kmh", help="top speed (km/h)"),
    motor_max_rpm: Optional[float] = typer.Option(None, "--motor-max-rpm", help="maximum motor speed (rpm)"),
    gear_ratio: Optional[float] = typer.Option(None, "--gear-ratio", help="reduction ratio"),
) -> None:
    """Build a complete vehicle file from spec-sheet values and cited priors."""
    from evenergy._util.io import atomic_path
    from evenergy.cli.common import _check_outputs
    from evenergy.vehicle.new import vehicle_from_specs

    _check_outputs(("--out", out, (".toml",)))
    abc: tuple[float, float, float] | None = None
    if coastdown is not None:
        a_n, b_n, c_n = _numbers(coastdown, "coastdown", 3)
        abc = (a_n, b_n, c_n)
    new = vehicle_from_specs(
        name,
        mass_kg,
        motor_kw,
        motor_nm,
        battery_kwh,
        voltage_v,
        coastdown=abc,
        test_mass_kg=test_mass_kg,
        cd=cd,
        area_m2=area_m2,
        crr=crr,
        tyre=tyre,
        heat_pump=heat_pump,
        top_speed_kmh=top_speed_kmh,
        motor_max_rpm=motor_max_rpm,
        gear_ratio=gear_ratio,
        coastdown_units=coastdown_units,
    )
    text = new.to_toml()
    with atomic_path(out) as tmp:
        tmp.write_text(text, encoding="utf-8")
    typer.echo(f"wrote {out}: {new.spec.name}, {new.spec.mass_kg:g} kg, {new.spec.motor_max_power_kw:g} kW")


__all__ = [
    "vehicle_new",
]
