"""``evenergy charge``: time, energy at the plug and cost of one charging session."""

from __future__ import annotations

from typing import Optional, overload

import typer

from evenergy.errors import EvEnergyError


@overload
def percent(option: str, value: float) -> float: ...
@overload
def percent(option: str, value: None) -> None: ...
def percent(option: str, value: float | None) -> float | None:
    """A SOC option given in percent (0-100) as a fraction; a one-line error outside that range."""
    if value is None:
        return None
    if not (0.0 <= value <= 100.0):
        raise EvEnergyError(f"{option}: expected a state of charge in percent (0-100), found {value:g}")
    if option == "--soc":
        from evenergy.cli.common import _refuse_fraction

        _refuse_fraction(option, value)
    return value / 100.0


def register(app: typer.Typer) -> None:
    """Add the ``charge`` command to ``app``."""

    @app.command("charge")
    def charge_cmd(
        vehicle: str = typer.Option(..., "--vehicle", "-v", help="preset name or vehicle TOML file"),
        soc_from: float = typer.Option(10.0, "--from", help="SOC at the start, percent (0-100)"),
        soc_to: float = typer.Option(80.0, "--to", help="SOC at the end, percent (0-100)"),
        power_kw: Optional[float] = typer.Option(None, "--power-kw", help="charger power at the plug, kW"),
        charger: Optional[str] = typer.Option(None, "--charger", help="charger by name: dc150, dc50, ac22, ac11, ..."),
        mode: Optional[str] = typer.Option(
            None, "--mode", help="ac or dc with --power-kw (default dc if the car has it)"
        ),
        temp_c: Optional[float] = typer.Option(None, "--temp-c", help="battery temperature, deg C (derating)"),
        price: Optional[float] = typer.Option(None, "--price-per-kwh", help="price of the energy at the plug"),
        curve: bool = typer.Option(False, "--curve", help="print the power and time at every 5 % of SOC"),
        as_json: bool = typer.Option(False, "--json", help="print JSON (with the per-SOC curve)"),
    ) -> None:
        """Charge a vehicle from one SOC to another: time, energy into the battery and at the plug, cost."""
        from evenergy.cli.common import _print_json, _table
        from evenergy.predict.charging import charge_session

        s = charge_session(
            vehicle,
            percent("--from", soc_from),
            percent("--to", soc_to),
            power_kw=power_kw,
            charger=charger,
            temp_c=temp_c,
            mode=mode.lower() if mode else None,
            price_per_kwh=price,
        )
        if as_json:
            _print_json(s.to_dict())
            return
        d = s.to_dict(curve=False)
        rows = [
            [k, "unlimited" if v is None and k == "charger_kw" else v]
            for k, v in d.items()
            if v is not None or k == "charger_kw"
        ]
        _table(f"{s.vehicle}: {100 * s.soc_from:g} -> {100 * s.soc_to:g} % ({s.mode.upper()})", ["key", "value"], rows)
        if curve:
            c = s.curve
            c = c[(c["soc_pct"].round(6) % 5 == 0) | (c.index == len(c) - 1) | (c.index == 0)]
            cols = ["soc_pct", "plug_power_kw", "battery_power_kw", "time_s", "energy_plug_kwh"]
            _table("charging curve", cols, c[cols].values.tolist())


__all__ = [
    "percent",
    "register",
]
