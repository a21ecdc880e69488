"""``evenergy reproduce``: the article end to end and the reproduction report."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def reproduce_cmd(
    out: Path = typer.Option(Path("results"), "--out", help="folder for report.html, report.md, results.json, figures"),
    vehicle: str = typer.Option("renault-zoe-q210", "--vehicle", "-v", help="preset name or vehicle TOML file"),
    logs: Optional[list[Path]] = typer.Option(None, "--logs", help="real-world logs for the validation part"),
    quick: bool = typer.Option(False, "--quick", help="a coarser dataset grid for a fast look"),
) -> None:
    """Run the article end to end and write the reproduction report."""
    from rich.progress import Progress

    from evenergy.cli.common import _check_outputs
    from evenergy.report.reproduction import STEPS, reproduce

    _check_outputs(("--out", out, "dir"))
    with Progress(transient=True) as bar:
        task = bar.add_task("reproducing", total=len(STEPS))
        done = {"n": 0}

        def step(name: str) -> None:
            bar.update(task, completed=done["n"], description=f"reproducing: {name}")
            done["n"] += 1

        res = reproduce(out, vehicle=vehicle, logs=[str(p) for p in logs] if logs else None, quick=quick, progress=step)
    typer.echo(f"report: {out / 'report.html'} ({res['meta']['seconds']:.1f} s)")


__all__ = [
    "reproduce_cmd",
]
