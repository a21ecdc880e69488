"""``evenergy dataset``: the synthetic dataset of Section 4, in process or on a Dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from evenergy.cli.common import (
    _check_outputs,
    _distributed_target,
    _opt_resume,
    _opt_scheduler,
    _opt_workers,
    _partition_progress,
    _print_distributed,
    _print_json,
    _table,
)


def dataset_cmd(
    out: Path = typer.Option(..., "--out", help="output Parquet file"),
    vehicle: str = typer.Option("renault-zoe-q210", "--vehicle", help="preset name or vehicle TOML file"),
    grid: Optional[Path] = typer.Option(None, "--grid", help="grid TOML file (default: Tables 3-4 of the article)"),
    engine: str = typer.Option("backward", "--engine", help="backward | forward"),
    wind_model: str = typer.Option("paper", "--wind-model", help="paper (eq. 11) | relative airspeed"),
    as_json: bool = typer.Option(False, "--json", help="print the summary as JSON"),
    scheduler: Optional[str] = _opt_scheduler("build"),
    workers: Optional[int] = _opt_workers("build"),
    resume: bool = _opt_resume(),
    partition_rows: Optional[int] = typer.Option(
        None, "--partition-rows", help="rows per partition (distributed build)"
    ),
    partition_on: str = typer.Option(
        "mode", "--partition-on", help="hive partition column of the output directory, or 'none'"
    ),
) -> None:
    """Build the synthetic dataset of Section 4 (profiles of Table 3 x grid of Table 4) to Parquet."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from evenergy.dataset.build import build_dataset, load_grid

    target = _distributed_target(scheduler, workers, resume)
    _check_outputs(("--out", out, "dir" if target is not None else (".parquet",)))
    g = load_grid(grid) if grid is not None else None
    if target is not None:
        from evenergy.distributed import DEFAULT_PARTITION_ROWS, build_dataset_distributed

        with _partition_progress("building dataset", as_json) as step:
            s = build_dataset_distributed(
                out,
                vehicle=vehicle,
                grid=g,
                engine=engine,
                wind_model=wind_model,
                client=target,
                partition_rows=partition_rows or DEFAULT_PARTITION_ROWS,
                partition_on=None if partition_on.lower() == "none" else partition_on,
                resume=resume,
                progress=step,
            )
        _print_distributed(s, as_json)
        return
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:,.0f} rows"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        transient=True,
        disable=as_json,
    ) as bar:
        task = bar.add_task("building dataset", total=None)
        summary = build_dataset(
            out,
            vehicle=vehicle,
            grid=g,
            engine=engine,
            wind_model=wind_model,
            progress=lambda done, total: bar.update(task, completed=done, total=total),
        )
    info = summary.to_dict()
    if as_json:
        _print_json(info)
        return
    rows = [
        ["file", info["path"]],
        ["vehicle", info["vehicle"]],
        ["engine / wind", f"{engine} / {wind_model}"],
        ["scenarios", f"{info['n_scenarios']:,}"],
        ["profiles", f"{info['n_profiles']:,} ({info['n_profiles_cut']} cut at 0 or top speed)"],
        ["runs written", f"{info['n_runs']:,}"],
        ["rows", f"{info['n_rows']:,}"],
    ]
    rows += [[f"rows {m}", f"{n:,}"] for m, n in info["rows_per_mode"].items()]
    verb = "dropped" if info["beyond"] == "drop" else "flagged"
    rows += [
        [f"runs beyond the vehicle ({verb})", f"{info['n_runs_beyond']:,} ({info['n_rows_beyond']:,} intervals)"],
        [
            "rows flagged motor / adhesion / battery",
            f"{info['n_rows_flag_motor']:,} / {info['n_rows_flag_adhesion']:,} / {info['n_rows_flag_battery']:,}",
        ],
        ["file size", f"{info['file_size_bytes'] / 1e6:,.1f} MB"],
        ["time", f"{info['seconds']:.2f} s"],
    ]
    _table("dataset", ["key", "value"], rows)


__all__ = [
    "dataset_cmd",
]
