"""The learned maps of Section 5.2-5.3 fitted and written to a folder: Table 6, Tables 7-8 and
Figures 11-14, from a synthetic dataset and/or the article's per-mode fits on real-world logs.
"""

from __future__ import annotations

import contextlib
import json
from collections.abc import Sequence
from pathlib import Path

from evenergy.errors import FitError


def fit_maps(
    out,
    dataset=None,
    logs: Sequence | None = None,
    models: Sequence[str] = ("exp2", "gbm"),
    vehicle=None,
    plot_dir=None,
    split: str = "row",
    seed: int = 0,
    include_flagged: bool = False,
    mech_source: str = "auto",
) -> tuple[list[dict], str, list[Path]]:
    """Fit the maps and write them to ``out``; returns ``(rows, tables_text, files)``.

    With ``dataset`` (an evenergy dataset, Parquet): the acceleration-mode maps ``models`` (of
    :data:`evenergy.learn.maps.MAP_KINDS`) trained on the ``split`` (row: the article's 70/30 of rows;
    run: whole runs apart) with ``seed``, flagged rows left out unless ``include_flagged``
    (Table 6, ``map_exp2.json`` / ``map_gbm.zip``), the deceleration maps (eq. 16) and the
    regeneration efficiency (eq. 17) as JSON, and Figures 11-14 in ``plot_dir`` (default ``out``).
    With ``logs``: the article's per-mode fits on real data
    (:func:`evenergy.realworld.validation.fit_modes_on_logs`). ``rows`` are Table 6's rows (also in
    ``table6.json``), ``tables_text`` the printed tables (also in ``tables.txt``). Every file is
    written once everything is computed, each atomically.
    """
    from evenergy.learn import maps as M

    out = Path(out)
    dataset = None if dataset is None else Path(dataset)
    plot_dir = None if plot_dir is None else Path(plot_dir)
    if any(k not in M.MAP_KINDS for k in models):
        raise FitError(f"models: expected some of {', '.join(M.MAP_KINDS)}, found {', '.join(models)}")
    if dataset is None and not logs:
        raise FitError("fit map: expected --dataset FILE.parquet and/or --logs LOG, found neither")
    if dataset is not None and not dataset.is_file():
        raise FitError(f"{dataset}: file not found")
    rows: list[dict] = []
    texts: list[str] = []
    outputs: list = []  # (writer, path) pairs, written once everything is computed
    if dataset is not None:
        from evenergy.dataset.build import read_dataset

        try:
            df = read_dataset(dataset)
        except Exception as exc:  # pyarrow's errors on a file that is not Parquet
            raise FitError(f"{dataset}: cannot read a Parquet dataset ({type(exc).__name__}: {exc})") from None
        acc = M.fit_acceleration_maps(
            df, models=models, by=split, random_state=seed, exclude_flagged=not include_flagged
        )
        rows += [dict(r, source="synthetic") for r in acc.rows]
        texts.append("Table 6 layout (acceleration mode, synthetic dataset)\n" + acc.table())
        art = M.fit_article_maps(
            df, "synthetic", random_state=seed, exclude_flagged=not include_flagged, include_acceleration=False
        )
        texts.append(M.article_maps_tables(art))
        for k, est in acc.maps.items():
            outputs.append((est.save, out / f"map_{k}{'.zip' if k == 'gbm' else '.json'}"))
        for name, af in art.items():
            outputs.append((af.fit.to_json, out / f"fit_{name}.json"))
        figs = plot_dir or out
        outputs.append((lambda p, a=acc: M.plot_acceleration_map(a, p), figs / "figure11_synthetic_acceleration.png"))
        for af in art.values():
            outputs.append(
                (
                    lambda p, a=af: M.plot_article_fit(a, p, "synthetic"),
                    figs / f"figure{af.figure}_synthetic_{af.name}.png",
                )
            )
    if logs:
        from evenergy.realworld import validation as validate

        fit_modes = getattr(validate, "fit_modes_on_logs", None)
        if fit_modes is None:
            raise FitError("--logs: this installation has no evenergy.realworld.validation.fit_modes_on_logs")
        fits = fit_modes([str(p) for p in logs], vehicle=vehicle, source=mech_source)
        block = ["Per-mode fits on the logs (powers in kW, battery power with the article's sign)"]
        for mode_name, res in fits.items():
            block.append(f"{mode_name}:\n{res.table()}")
            rows.append(
                {
                    "model": f"{res.model}:{mode_name}",
                    "split": "logs",
                    "source": "logs",
                    "r2": float(res.r2),
                    "rmse_w": float(res.rmse) * 1000.0,
                    "n": int(res.n),
                }
            )
            outputs.append((res.to_json, out / f"fit_logs_{mode_name}.json"))
        texts.append("\n\n".join(block))
    table_text = "\n\n".join(texts) + "\n"

    def write_text(text: str):
        from evenergy._util.io import atomic_path

        def write(path: Path) -> None:
            with atomic_path(path) as tmp:
                tmp.write_text(text, encoding="utf-8")

        return write

    outputs.append((write_text(table_text), out / "tables.txt"))
    outputs.append((write_text(json.dumps(rows, indent=2) + "\n"), out / "table6.json"))
    _write_all(outputs, out, plot_dir)
    return rows, table_text, [path for _, path in outputs]


def _write_all(outputs, out: Path, plot_dir: Path | None) -> None:
    """Write every output into temporary folders beside ``out`` (and ``plot_dir``) and swap them in at
    the end (:func:`evenergy._util.io.atomic_dir`): a failure halfway leaves the old outputs untouched
    and no stray files."""
    from evenergy._util.io import atomic_dir

    out = Path(out)
    same = plot_dir is None or Path(plot_dir).resolve() == out.resolve()
    with contextlib.ExitStack() as stack:
        tmp_out = stack.enter_context(atomic_dir(out))
        tmp_plots = tmp_out if same else stack.enter_context(atomic_dir(Path(plot_dir)))  # type: ignore[arg-type]
        for write, path in outputs:
            path = Path(path)
            if path.parent.resolve() == out.resolve():
                write(tmp_out / path.name)
            else:
                write(tmp_plots / path.name)


__all__ = [
    "fit_maps",
]
