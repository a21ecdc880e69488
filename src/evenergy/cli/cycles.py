"""``evenergy cycles`` and ``evenergy cycles show``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from evenergy.cli.common import (
    FIGURE_SUFFIXES,
    PLAIN_HELP,
    _check_outputs,
    _print_json,
    _table,
)

cycles_app = typer.Typer(
    help="Standard drive cycles and their metrics.", invoke_without_command=True, rich_markup_mode=PLAIN_HELP
)


def _cycle_columns() -> list[str]:
    """The table's columns: the name and the metrics (imported when a command runs: --help stays light)."""
    from evenergy.cycles.metrics import METRIC_KEYS

    return ["name", *METRIC_KEYS]


@cycles_app.callback()
def cycles_cmd(ctx: typer.Context, as_json: bool = typer.Option(False, "--json", help="print JSON")) -> None:
    """List the standard drive cycles with their metrics (or `show` one of them)."""
    if ctx.invoked_subcommand is not None:
        return
    from evenergy.cycles import metrics_table

    df = metrics_table()
    rows = [{c: r[c] for c in _cycle_columns()} for r in df.to_dict(orient="records")]
    if as_json:
        _print_json(rows)
    else:
        _cycles_table(rows)


def _cycles_table(rows: list[dict]) -> None:
    from rich.console import Console
    from rich.table import Table

    heads = {
        "name": "cycle",
        "duration_s": "duration\ns",
        "distance_km": "distance\nkm",
        "max_speed_kmh": "v max\nkm/h",
        "mean_speed_kmh": "v mean\nkm/h",
        "mean_moving_speed_kmh": "v moving\nkm/h",
        "idle_fraction": "idle\n%",
        "max_accel_mps2": "a max\nm/s²",
        "max_decel_mps2": "a min\nm/s²",
        "rms_accel_mps2": "a rms\nm/s²",
        "pke_m_per_s2": "PKE\nm/s²",
    }
    t = Table(title="standard drive cycles")
    for c in _cycle_columns():
        t.add_column(heads[c], justify="left" if c == "name" else "right")
    for r in rows:
        t.add_row(
            r["name"],
            f"{r['duration_s']:g}",
            f"{r['distance_km']:.3f}",
            f"{r['max_speed_kmh']:.1f}",
            f"{r['mean_speed_kmh']:.2f}",
            f"{r['mean_moving_speed_kmh']:.2f}",
            f"{100 * r['idle_fraction']:.1f}",
            f"{r['max_accel_mps2']:.3f}",
            f"{r['max_decel_mps2']:.3f}",
            f"{r['rms_accel_mps2']:.3f}",
            f"{r['pke_m_per_s2']:.3f}",
        )
    console = Console()
    if not console.is_terminal:
        console = Console(width=120)
    console.print(t)


@cycles_app.command("show")
def cycles_show(
    name: str = typer.Argument(..., help="cycle name (udds, wltc3b, ...) or path to a .csv/.parquet cycle file"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
    plot: Optional[Path] = typer.Option(None, "--plot", help="write the speed trace to this image file"),
) -> None:
    """Print one cycle's metrics, and draw its speed trace with --plot."""
    from evenergy.cycles import cycle_metrics, get_cycle, plot_cycle

    _check_outputs(("--plot", plot, FIGURE_SUFFIXES))
    cyc = get_cycle(name)
    d = {
        "name": cyc.name,
        "title": cyc.title,
        **{k: v for k, v in cycle_metrics(cyc).items() if k != "name"},
        "samples": len(cyc),
        "source": cyc.source,
    }
    if plot is not None:
        d["plot"] = str(plot_cycle(cyc, plot))
    if as_json:
        _print_json(d)
        return
    _table(cyc.title, ["key", "value"], [[k, v] for k, v in d.items()])


__all__ = [
    "cycles_app",
    "cycles_cmd",
    "cycles_show",
]
