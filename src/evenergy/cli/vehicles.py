"""``evenergy vehicles``, ``evenergy vehicle show`` and ``evenergy vehicle import fastsim``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from evenergy.cli.common import (
    PLAIN_HELP,
    _print_json,
    _table,
)

vehicle_app = typer.Typer(help="Vehicle files and presets.", no_args_is_help=True, rich_markup_mode=PLAIN_HELP)


def vehicles_cmd(as_json: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """List the vehicle presets."""
    from evenergy.vehicle.spec import preset_summaries

    rows = preset_summaries()
    if as_json:
        _print_json(rows)
    else:
        _table("vehicle presets", list(rows[0].keys()), [list(r.values()) for r in rows])


@vehicle_app.command("show")
def vehicle_show(
    name: str = typer.Argument(..., help="preset name or path to a vehicle TOML file"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
) -> None:
    """Print one vehicle spec (a preset or a file)."""
    from evenergy.vehicle.spec import load_vehicle

    spec = load_vehicle(name)
    d = spec.summary_dict()
    if as_json:
        _print_json(d)
        return
    rows = [[k, v] for k, v in d.items() if not isinstance(v, dict)]
    _table(spec.name, ["key", "value"], rows)


vehicle_import_app = typer.Typer(
    help="Turn another tool's vehicle file into a vehicle file.", no_args_is_help=True, rich_markup_mode=PLAIN_HELP
)
vehicle_app.add_typer(vehicle_import_app, name="import")


@vehicle_import_app.command("fastsim")
def vehicle_import_fastsim(
    source: Path = typer.Argument(..., help="FASTSim 3 vehicle file (YAML) of a battery-electric vehicle"),
    out: Path = typer.Option(..., "--out", "-o", help="vehicle TOML to write (its motor map CSV goes next to it)"),
    name: Optional[str] = typer.Option(None, "--name", help="vehicle name (default: from the FASTSim file)"),
) -> None:
    """Import a FASTSim 3 BEV file: every mapped value and every assumption commented in the TOML."""
    from evenergy.vehicle.fastsim_import import import_fastsim
    from evenergy.vehicle.spec import load_vehicle_file

    path = import_fastsim(source, out, name=name)
    spec = load_vehicle_file(path)
    typer.echo(f"{source} -> {path} ({spec.name}, motor map {Path(str(spec.motor_efficiency_map_file)).name})")


from evenergy.cli.vehicle_new import vehicle_new  # noqa: E402  (its own module: the spec-sheet options are many)

vehicle_app.command("new")(vehicle_new)


__all__ = [
    "vehicle_app",
    "vehicle_import_app",
    "vehicle_import_fastsim",
    "vehicles_cmd",
    "vehicle_show",
]
