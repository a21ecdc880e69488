"""The reproduction report: the article end to end, its tables beside ours, its figures redrawn.

:func:`reproduce` runs every part of the method (vehicle, cycles, synthetic profiles and dataset,
learned maps and curve fits, the energy on every standard cycle with both engines, and, given logs,
the real-world validation), collects every number it shows in one ``results`` dictionary, and renders
``report.md`` and a self-contained ``report.html`` (figures embedded) from that dictionary alone, so the
report and ``results.json`` cannot disagree. Values quoted from the article come from
:mod:`evenergy.article` and are marked as such.
"""

from __future__ import annotations

import base64
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from evenergy import article
from evenergy._util.io import atomic_dir, atomic_path
from evenergy.version import __version__

#: Figure 14 and Table 8: the regeneration efficiency P_batt / |P_mech| is fitted and drawn only where the
#: mechanical braking power exceeds this (W); below it the auxiliary draw on the battery dominates the ratio.
ETA_MIN_MECH_POWER_W = 5000.0

QUICK_GRID = {
    "wind_mps": {"values": [0, 20, 40]},
    "slope_deg": {"values": [-9, 0, 9]},
    "crr": {"values": [0.0, 0.04, 0.08]},
    "mass_kg": {"values": [1468, 1968]},
}


@dataclass
class Section:
    """One part of the report: prose, tables (rows of dicts) and figures (PNG paths, relative)."""

    key: str
    title: str
    text: list[str] = field(default_factory=list)
    tables: list[dict[str, Any]] = field(default_factory=list)
    figures: list[dict[str, str]] = field(default_factory=list)

    def table(self, caption: str, columns: list[str], rows: list[list[Any]], note: str = "") -> None:
        self.tables.append({"caption": caption, "columns": columns, "rows": rows, "note": note})

    def figure(self, path: Path, caption: str, root: Path) -> None:
        self.figures.append({"path": str(Path(path).relative_to(root)), "caption": caption})


def fmt(x: Any) -> str:
    """How a number is printed in the report (and how the agreement test finds it)."""
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if not math.isfinite(x):
            return "-"
        if x == 0:
            return "0"
        a = abs(x)
        if a >= 1e5 or a < 1e-3:
            return f"{x:.4g}"
        if a >= 100:
            return f"{x:.1f}"
        if 0.999 < a < 1.0:  # R2 close to 1: enough digits to tell the models apart
            return f"{x:.6f}"
        return f"{x:.4g}"
    return str(x)


def _rel_diff_pct(ours: float, theirs: float) -> float | None:
    if theirs is None or ours is None or theirs == 0:
        return None
    return round((ours - theirs) / abs(theirs) * 100.0, 2)


# ---------------------------------------------------------------------------------------------------
# the sections


def _vehicle_section(spec, results: dict) -> Section:
    sec = Section("vehicle", "Vehicle (Table 1)")
    sec.text.append(
        f"The vehicle is `{spec.name}` ({spec.description}). The article gives nine parameters (Table 1); "
        "the rest of the model (pack layout, motor map, transmission, auxiliaries) comes from the preset's "
        "named sources or is marked there as an assumption."
    )
    rows, res = [], {}
    for key, theirs in article.TABLE_1.items():
        ours = getattr(spec, key)
        diff = _rel_diff_pct(float(ours), float(theirs))
        res[key] = {"article": theirs, "ours": ours, "diff_pct": diff}
        rows.append([key, theirs, ours, diff])
    results["vehicle"] = {"name": spec.name, "table_1": res, "battery_gross_kwh": spec.battery_gross_kwh}
    sec.table(
        "Table 1: article (quoted) vs this run's vehicle file", ["parameter", "article", "this run", "diff %"], rows
    )
    return sec


def _cycles_section(root: Path, results: dict) -> Section:
    from evenergy.cycles import all_cycles_figure, cycle_metrics

    sec = Section("cycles", "Standard drive cycles (Table 2, Figure 1)")
    sec.text.append(
        "Each metric is computed from the 1 Hz speed table of the cycle (sources in the package's cycle "
        "data). Where the article departs from the official definition, the reason is given."
    )
    rows, res = [], {}
    for label, name in article.TABLE_2_CYCLES.items():
        m = cycle_metrics(name)
        res[label] = {}
        for key, by_cycle in article.TABLE_2.items():
            theirs = by_cycle[label]
            ours = float(m[key])
            note = article.TABLE_2_DEPARTURES.get((key, label), (None, ""))[1]
            diff = _rel_diff_pct(ours, theirs)
            res[label][key] = {"article": theirs, "ours": ours, "diff_pct": diff}
            rows.append([label, key, theirs, ours, diff, note])
    results["cycles"] = {"table_2": res}
    sec.table(
        "Table 2: article (quoted) vs computed from the official tables",
        ["cycle", "metric", "article", "this run", "diff %", "why they differ"],
        rows,
    )
    fig = all_cycles_figure(root / "figure1_cycles.png")
    sec.figure(fig, "Figure 1: speed-time profiles of the standard cycles", root)
    return sec


def _profiles_section(spec, root: Path, results: dict) -> Section:
    from evenergy.cycles.synthetic import plot_all_profiles, plot_construction, synthetic_profiles

    sec = Section("profiles", "Synthetic speed profiles (Table 3, Figures 2-5)")
    profs = synthetic_profiles(max_speed_kmh=spec.max_speed_kmh)
    counts: dict[str, int] = {}
    for p in profs:
        counts[p.mode] = counts.get(p.mode, 0) + 1
    n_cut = sum(1 for p in profs if p.cut)
    n_beyond = sum(1 for p in profs if p.beyond_rated)
    results["profiles"] = {
        "counts": counts,
        "n_cut": n_cut,
        "n_beyond_rated": n_beyond,
        "duration_s": profs[0].duration_s if profs else 0,
    }
    sec.text.append(
        f"{len(profs)} profiles of {profs[0].duration_s} s: the ranges of Table 3, each cut at standstill "
        f"or at the top speed of {spec.max_speed_kmh:g} km/h ({n_cut} cut). {n_beyond} acceleration profiles "
        "exceed the rated 0-100 km/h mean acceleration and are flagged in the dataset."
    )
    sec.table("Profiles per mode", ["mode", "profiles"], [[k, v] for k, v in counts.items()])
    sec.figure(
        plot_construction(root / "figure2_construction.png"),
        "Figure 2: a piece of a synthetic profile, initial speed and constant acceleration",
        root,
    )
    for f, (num, mode) in zip(
        plot_all_profiles(profs, root, stem="figure"), [(3, "acceleration"), (4, "cruise"), (5, "deceleration")]
    ):
        sec.figure(f, f"Figure {num}: synthetic {mode} profiles", root)
    return sec


def _dataset_section(spec, root: Path, quick: bool, results: dict) -> tuple[Section, Path]:
    from evenergy.dataset.build import build_dataset

    sec = Section("dataset", "Synthetic dataset (Table 4, eq. 15)")
    path = root / "dataset.parquet"
    grid = QUICK_GRID if quick else None
    s = build_dataset(path, vehicle=spec, grid=grid)
    results["dataset"] = {
        "grid": "quick" if quick else "article (Table 4)",
        "n_scenarios": s.n_scenarios,
        "n_profiles": s.n_profiles,
        "n_rows": s.n_rows,
        "rows_per_mode": s.rows_per_mode,
        "n_rows_beyond": s.n_rows_beyond,
        "file_size_mb": s.file_size_bytes / 1e6,
        "seconds": s.seconds,
    }
    sec.text.append(
        f"{s.n_scenarios} scenarios of wind x slope x rolling resistance x mass "
        f"({'a coarse grid for a quick look' if quick else 'the grid of Table 4'}) crossed with {s.n_profiles} "
        f"profiles: {s.n_rows} one-second rows, {s.n_rows_beyond} of them flagged beyond the vehicle. "
        "The article's eq. 11 wind form is used, as in the article."
    )
    sec.table("Rows per mode", ["mode", "rows"], [[k, v] for k, v in s.rows_per_mode.items()])
    return sec, path


def _cycle_energy_section(spec, root: Path, results: dict) -> Section:
    from evenergy.cycles import list_cycles
    from evenergy.engine.simulation import simulate

    sec = Section("energy", "Energy on the standard cycles, both engines")
    table, breakdown = [], {}
    for c in list_cycles():
        rb = simulate(spec, c, "backward")
        b = rb.summary
        f = simulate(spec, c, "forward").summary
        breakdown[c] = energy_breakdown(rb.timeseries, b)
        table.append(
            [
                c,
                b["distance_km"],
                b["energy_kwh"],
                b["consumption_wh_per_km"],
                f["consumption_wh_per_km"],
                _rel_diff_pct(f["energy_kwh"], b["energy_kwh"]),
                f["speed_rms_error_kmh"],
                b["regen_kwh"],
                b["n_infeasible"],
            ]
        )
    results["cycle_energy"] = [
        dict(
            zip(
                [
                    "cycle",
                    "distance_km",
                    "energy_kwh",
                    "backward_wh_per_km",
                    "forward_wh_per_km",
                    "forward_vs_backward_pct",
                    "forward_rms_error_kmh",
                    "regen_kwh",
                    "n_infeasible",
                ],
                r,
            )
        )
        for r in table
    ]
    sec.text.append(
        "Battery energy at the terminals (20 C, 90 % initial SOC, HVAC model on). The article gives no "
        "per-cycle energies; for scale, the Zoe Q210's homologated NEDC figure of 146 Wh/km is measured at "
        "the plug and includes 10-15 % of charging losses."
    )
    sec.table(
        "Consumption per cycle",
        [
            "cycle",
            "km",
            "kWh",
            "backward Wh/km",
            "forward Wh/km",
            "forward vs backward %",
            "forward RMS speed error km/h",
            "regen kWh",
            "infeasible steps",
        ],
        table,
    )
    for r in results["cycle_energy"]:
        r["breakdown_wh_per_km"] = breakdown[r["cycle"]]
    fig = plot_energy_breakdown(breakdown, root / "energy_breakdown.png", spec.name)
    sec.figure(
        fig,
        "Where the energy goes on each cycle (backward engine, Wh/km): above zero what is dissipated (drag, rolling, "
        "net grade, motor and inverter, driveline, battery resistance, auxiliaries, friction brakes; their sum is the "
        "battery's chemical energy), below zero what regeneration recovered and the battery took back",
        root,
    )
    return sec


def plot_eta_dependence(df, path: Path, fade_full_kmh: float) -> tuple[Path, dict[str, float]]:
    """What the synthetic regeneration efficiency depends on: eta = P_batt,recovered / |P_mech| of the
    decelerating rows (|P_mech| above :data:`ETA_MIN_MECH_POWER_W`) against speed and braking power,
    coloured by deceleration. Returns the figure and the share of eta's variance that speed and power
    bins explain beside the share deceleration bins explain."""
    import numpy as np

    from evenergy._util.figures import save_figure, subplots
    from evenergy.learn.maps import flagged
    from evenergy.units import battery_power_article_sign

    p_mech = df["p_mech_w"].to_numpy(float)
    accel = df["accel_mps2"].to_numpy(float)
    v = df["speed_mps"].to_numpy(float)
    m = (df["mode"].astype(str).to_numpy() == "deceleration") & (p_mech < -ETA_MIN_MECH_POWER_W) & (accel < 0)
    m &= ~flagged(df)
    eta = battery_power_article_sign(df["p_batt_w"].to_numpy(float)[m]) / (-p_mech[m])
    a, vk, pk = accel[m], v[m] * 3.6, -p_mech[m] / 1000.0

    def explained(groups) -> float:
        total = float(np.var(eta)) or 1.0
        _, inv = np.unique(groups, return_inverse=True)
        means = np.bincount(inv, eta) / np.bincount(inv)
        return float(1.0 - np.var(eta - means[inv]) / total)

    why = {
        "n_rows": int(m.sum()),
        "explained_by_deceleration": explained(np.round(a * 2) / 2),
        "explained_by_speed_and_power": explained(np.round(vk / 10) * 1000 + np.round(pk / 5)),
        "fade_full_kmh": float(fade_full_kmh),
    }
    rng = np.random.default_rng(0)
    i = rng.permutation(eta.size)[:20_000]
    fig, ax = subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for k, (x, label) in enumerate(((vk, "speed (km/h)"), (pk, "braking power at the wheels |P_mech| (kW)"))):
        sc = ax[k].scatter(x[i], eta[i], c=a[i], s=3, cmap="viridis", rasterized=True)
        ax[k].set_xlabel(label)
        ax[k].grid(True, alpha=0.3)
    ax[0].set_ylabel("regeneration efficiency eta (-)")
    fig.colorbar(sc, ax=ax, label="deceleration (m/s²)")
    fig.suptitle("What the synthetic regeneration efficiency depends on", fontsize=10)
    return save_figure(fig, path), why


#: the parts of :func:`energy_breakdown`, in the order they are stacked
BREAKDOWN_PARTS = (
    "aero",
    "rolling",
    "grade",
    "motor_inverter",
    "driveline",
    "battery",
    "aux",
    "friction_brakes",
    "regen_recovered",
)


def energy_breakdown(ts, summary: dict) -> dict[str, float]:
    """Wh/km of each destination of the energy over a run (:data:`BREAKDOWN_PARTS`): the road loads from
    the time series (force x speed, integrated), the losses and the recovered energy from the summary.
    ``regen_recovered`` is negative (energy that came back); the other parts add up to the battery's
    chemical energy over the run when the car ends at rest."""
    import numpy as np

    t = ts["time_s"].to_numpy(float)
    dt = np.diff(t, append=t[-1])
    v = ts["speed_mps"].to_numpy(float)
    km = max(summary["distance_km"], 1e-9)

    def wh_per_km(power_w) -> float:
        return float(np.sum(power_w * dt) / 3600.0 / km)

    kwh = 1000.0 / km
    return {
        "aero": wh_per_km(ts["f_aero_n"].to_numpy(float) * v),
        "rolling": wh_per_km(ts["f_roll_n"].to_numpy(float) * v),
        "grade": wh_per_km(ts["f_grade_n"].to_numpy(float) * v),
        "motor_inverter": summary["loss_motor_kwh"] * kwh,
        "driveline": summary["loss_driveline_kwh"] * kwh,
        "battery": summary["loss_battery_kwh"] * kwh,
        "aux": summary["aux_kwh"] * kwh,
        "friction_brakes": summary["brake_friction_kwh"] * kwh,
        "regen_recovered": -summary["regen_kwh"] * kwh,
    }


def plot_energy_breakdown(breakdown: dict[str, dict[str, float]], path: Path, vehicle: str) -> Path:
    """Stacked bars per cycle of :func:`energy_breakdown` (Wh/km)."""
    import matplotlib

    from evenergy._util.figures import save_figure, subplots

    cycles = list(breakdown)
    fig, ax = subplots(figsize=(9, 4.8))
    colors = [matplotlib.colormaps["tab10"](i) for i in range(10)]
    pos = [0.0] * len(cycles)
    for i, part in enumerate(BREAKDOWN_PARTS):
        vals = [breakdown[c][part] for c in cycles]
        if part == "regen_recovered":
            ax.bar(cycles, vals, color="0.75", hatch="//", edgecolor="0.4", label="regeneration recovered")
            continue
        ax.bar(
            cycles,
            vals,
            bottom=pos,
            color=colors[i % 10],
            label=part.replace("_", " / " if part == "motor_inverter" else " "),
        )
        pos = [p + max(v, 0.0) for p, v in zip(pos, vals)]
    ax.axhline(0, color="k", lw=0.8)
    ax.set_ylabel("Wh/km")
    ax.set_title(f"{vehicle}: where the energy goes per cycle (backward engine)", fontsize=10)
    ax.legend(fontsize=7, ncol=3, loc="upper left")
    ax.grid(True, axis="y", alpha=0.3)
    for label in ax.get_xticklabels():
        label.set_rotation(30)
        label.set_horizontalalignment("right")
    fig.tight_layout()
    return save_figure(fig, path)


# ---------------------------------------------------------------------------------------------------
# rendering


def _environment(autoescape: bool):
    """The Jinja2 environment of the report templates (package data in ``evenergy/report/templates``).

    Filters: ``cell`` prints a table value with :func:`fmt`; ``md`` renders a paragraph of Markdown to
    HTML (markdown-it-py, CommonMark: inline code becomes ``<code>``) and ``md_inline`` a caption; the
    test ``number_cell`` tells numbers (right-aligned) from text."""
    import jinja2
    from markdown_it import MarkdownIt
    from markupsafe import Markup

    md = MarkdownIt("commonmark", {"html": False})
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("evenergy.report", "templates"),
        autoescape=autoescape,
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=False,
    )
    env.filters["cell"] = fmt
    env.filters["md"] = lambda text: Markup(md.render(str(text)))
    env.filters["md_inline"] = lambda text: Markup(md.renderInline(str(text)))
    env.tests["number_cell"] = lambda x: x is None or (isinstance(x, (int, float)) and not isinstance(x, bool))
    return env


def _context(title: str, sections: list[Section], results: dict) -> dict[str, Any]:
    return {
        "title": title,
        "version": __version__,
        "citation": article.CITATION,
        "sections": sections,
        "meta": results["meta"],
    }


def render_markdown(title: str, sections: list[Section], results: dict) -> str:
    """``report.md`` from the template ``report.md.j2``: the sections' prose, tables and figures."""
    return _environment(autoescape=False).get_template("report.md.j2").render(**_context(title, sections, results))


def render_html(title: str, sections: list[Section], results: dict, root: Path) -> str:
    """``report.html`` from the template ``report.html.j2``: self-contained (figures embedded as PNG data),
    the prose rendered from Markdown."""
    ctx = _context(title, sections, results)
    ctx["sections"] = [
        Section(
            s.key,
            s.title,
            s.text,
            s.tables,
            [dict(f, data=base64.b64encode((root / f["path"]).read_bytes()).decode("ascii")) for f in s.figures],
        )
        for s in sections
    ]
    return _environment(autoescape=True).get_template("report.html.j2").render(**ctx)


# ---------------------------------------------------------------------------------------------------
# the orchestration

STEPS = ("vehicle", "cycles", "profiles", "dataset", "maps", "energy", "logs", "render")


def reproduce(
    out_dir: str | Path,
    vehicle: str = "renault-zoe-q210",
    logs: list[str] | None = None,
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the article end to end into ``out_dir``; returns the results dictionary (also results.json).

    The steps (:data:`STEPS`): the vehicle, the cycles (Table 2), the profiles, the dataset (Tables 3-5),
    the maps (Tables 6-8), the energy comparisons, the logs (where given) and the rendering of
    ``report.md`` and ``report.html``. The full run takes minutes (``quick=True``: a coarser grid).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        Folder for ``results.json``, ``report.md``, ``report.html`` and the figures (created).
    vehicle : str
        The vehicle (a preset name or a vehicle file).
    logs : list of str, optional
        Real-world logs for the validation part.
    quick : bool
        A coarser dataset grid for a fast look.
    progress : callable, optional
        ``progress(step_name)``, called as each step starts.

    Returns
    -------
    dict
        The results: per table and figure the values computed here next to the article's, with the
        units in the keys (``..._kwh``, ``..._w``, ``..._pct``), and ``meta`` (version, date, the run's
        duration ``seconds`` [s]).

    Examples
    --------
    >>> from evenergy import reproduce
    >>> results = reproduce("results", quick=True)  # doctest: +SKIP
    >>> sorted(results)[:3]  # doctest: +SKIP
    ['cycle_energy', 'cycles', 'dataset']
    """
    from evenergy.vehicle.spec import load_vehicle

    t0 = time.perf_counter()
    spec = load_vehicle(vehicle)
    if logs:  # read every log first: a bad one fails now, not after minutes of work
        from evenergy.realworld.logs import read_log

        for p in logs:
            read_log(p)
    # the whole report is built in a temporary folder beside out_dir and swapped in at the end: a
    # failure leaves the old report untouched and no stray files
    with atomic_dir(out_dir) as out:
        return _reproduce_into(out, spec, logs, quick, progress, t0)


def _reproduce_into(out: Path, spec, logs, quick: bool, progress, t0: float) -> dict[str, Any]:
    say = progress or (lambda step: None)
    results: dict[str, Any] = {
        "meta": {
            "version": __version__,
            "vehicle": spec.name,
            "quick": quick,
            "date": time.strftime("%Y-%m-%d %H:%M:%S"),
            "article": article.CITATION,
        }
    }
    sections = []
    say("vehicle")
    sections.append(_vehicle_section(spec, results))
    say("cycles")
    sections.append(_cycles_section(out, results))
    say("profiles")
    sections.append(_profiles_section(spec, out, results))
    say("dataset")
    sec, dataset_path = _dataset_section(spec, out, quick, results)
    sections.append(sec)
    say("maps")
    sections += _maps_sections(dataset_path, out, results)
    say("energy")
    sections.append(_cycle_energy_section(spec, out, results))
    if logs:
        say("logs")
        sections += _logs_sections(logs, spec, out, results)
    say("render")
    results["meta"]["seconds"] = time.perf_counter() - t0
    title = f"Reproduction: {article.CITATION.split(',')[1].strip()} ({spec.name})"
    with atomic_path(out / "results.json") as tmp:
        tmp.write_text(json.dumps(results, indent=2, default=_json_default))
    with atomic_path(out / "report.md") as tmp:
        tmp.write_text(render_markdown(title, sections, results))
    with atomic_path(out / "report.html") as tmp:
        tmp.write_text(render_html(title, sections, results, out))
    return results


def _json_default(o):
    import numpy as np

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, Path):
        return str(o)
    raise TypeError(type(o).__name__)


def _logs_sections(logs: list[str], spec, root: Path, results: dict) -> list[Section]:
    """The real-world part: each trip re-simulated and compared with its log (Figures 7-10), and the
    article's per-mode fits on the logged data (Table 7 is on real data in the article)."""
    from evenergy.realworld.trips import load_trips
    from evenergy.realworld.validation import fit_modes_on_logs, validate, write_report
    from evenergy.vehicle.spec import load_vehicle, preset_names

    trips = load_trips(logs)
    hint = trips[0].attrs.get("vehicle_hint") if trips else None
    veh = load_vehicle(hint) if hint in preset_names() else spec
    res = validate(trips, veh)
    d = res.to_dict()
    folder = root / "logs"
    write_report(res, veh, folder)
    sec = Section("logs", "Real-world logs (Section 5.1, Figures 7-10)")
    o = d["overall"]
    sec.text.append(
        f"{o['n_trips']} trips re-simulated with `{veh.name}` from their own speed, elevation, temperatures and "
        "logged auxiliary power, compared with the battery power measured as V*I at 1 Hz. The article's "
        "own logs are not public, so its real-world numbers (Table 6, second row) are set beside these."
    )
    sec.table(
        "Agreement with the logs (1 Hz battery power)",
        ["", "article (own car)", "this run"],
        [
            ["R2 (all modes)", None, o["r2"]],
            ["R2 (traction)", article.TABLE_6["real_world"]["r2"], o["r2_traction"]],
            ["RMSE (W)", article.TABLE_6["real_world"]["rmse_w"], o["rmse_w"]],
            ["trip energy MAPE (%)", None, o["trip_energy_mape_pct"]],
        ],
    )
    sec.table(
        "Per trip",
        ["trip", "R2", "RMSE W", "measured kWh", "predicted kWh", "error %"],
        [
            [
                t["trip"],
                t["r2"],
                t["rmse_w"],
                t["energy_measured_kwh"],
                t["energy_predicted_kwh"],
                t["energy_error_pct"],
            ]
            for t in d["trips"]
        ],
    )
    for png in sorted(folder.glob("*.png")):
        sec.figure(png, _LOG_FIGURES.get(png.stem, png.stem.replace("_", " ")), root)
    fits = fit_modes_on_logs(trips, veh)
    fit_rows, fit_res = [], {}
    for mode, fr in fits.items():
        fit_res[mode] = {"model": fr.model, "coefficients": fr.coefficients, "r2": fr.r2, "rmse_kw": fr.rmse, "n": fr.n}
        fit_rows.append([mode, fr.model, fr.r2, fr.rmse * 1000.0, fr.n])
        fit_res[mode]["rmse_w"] = fr.rmse * 1000.0
    t7 = article.TABLE_7
    sec.table(
        "Per-mode fits of battery against mechanical power on the logs (article's sign, eq. 16)",
        ["mode", "model", "R2", "RMSE W", "samples"],
        fit_rows,
        note=(
            f"Article, Table 7: with braking R2 {t7['with_braking']['r2']} and RMSE {t7['with_braking']['rmse_w']} W; "
            f"without braking R2 {t7['without_braking']['r2']} and RMSE {t7['without_braking']['rmse_w']} W, "
            "on the article's own car and logs."
        ),
    )
    results["logs"] = {"vehicle": veh.name, "validation": d, "mode_fits": fit_res}
    eta = _eta_on_logs(trips, veh)
    if eta is not None:
        q = article.TABLE_8
        rows = [[k, q["coefficients"][k][0], v] for k, v in zip(eta.names, eta.values)]
        rows += [["R2", q["r2"], eta.r2], ["RMSE", q["rmse"], eta.rmse]]
        sec.table(
            f"Table 8 like for like: eq. 17 fitted on the logs ({eta.n} decelerating 1 s samples, "
            f"|P_mech| > {ETA_MIN_MECH_POWER_W / 1000:g} kW)",
            ["coefficient", "article (own car's logs)", "these logs"],
            rows,
            note="Both rows are fits on real logs: the article's on its own car, these on the logs given.",
        )
        results["logs"]["table_8"] = {
            "coefficients": dict(zip(eta.names, map(float, eta.values))),
            "r2": eta.r2,
            "rmse": eta.rmse,
            "n": eta.n,
            "min_mech_power_w": ETA_MIN_MECH_POWER_W,
        }
    return [sec]


def _eta_on_logs(trips, veh):
    """Eq. 17 on real logs: eta = P_batt,recovered / |P_mech| (battery power net of the logged auxiliaries,
    the article's sign) against the deceleration, on the regenerating 1 s samples with |P_mech| above
    :data:`ETA_MIN_MECH_POWER_W`; None when fewer than 20 such samples exist."""
    import numpy as np

    from evenergy.errors import EvEnergyError
    from evenergy.learn.fitting import fit_curve
    from evenergy.realworld.trips import TripData, prepare_trip
    from evenergy.realworld.validation import mechanical_power
    from evenergy.units import battery_power_article_sign

    xs, ys = [], []
    for t in trips:
        td = t if isinstance(t, TripData) else prepare_trip(t, veh)
        pm, _ = mechanical_power(td, veh)
        pb = td.p_batt_w - (td.p_aux_w if td.p_aux_w is not None else 0.0)
        a = td.accel
        sel = np.isin(td.mode, ("regen_braking", "regen_coasting")) & (pm < -ETA_MIN_MECH_POWER_W) & (a < 0)
        sel &= np.isfinite(pm) & np.isfinite(pb)
        xs.append(a[sel])
        ys.append(battery_power_article_sign(pb[sel]) / (-pm[sel]))
    x, y = np.concatenate(xs), np.concatenate(ys)
    if x.size < 20:
        return None
    try:
        return fit_curve(x, y, "exp2", names=["k7", "k8", "k9", "k10"])
    except EvEnergyError:
        return None


_LOG_FIGURES = {
    "fig07_timeseries": "Figure 7: speed, force at the wheels, battery voltage and current of one trip",
    "measured_vs_predicted": "Battery power, measured against predicted, all trips",
    "fig08_traction": "Figure 8: battery against mechanical power in traction, logs, with the exp2 fit",
    "fig09_regen_braking": "Figure 9: deceleration with the brake pedal (regeneration and friction), logs, exp2 fit",
    "fig10_regen_coasting": "Figure 10: deceleration without the brake pedal, logs, linear fit",
    "fig11_acceleration": "Figure 11: battery against mechanical power in acceleration mode, logs, exp2 fit",
}


def _maps_sections(dataset_path: Path, root: Path, results: dict) -> list[Section]:
    """Tables 6, 7 and 8 on the synthetic dataset, with Figures 11-14; the maps saved in ``models/``."""
    from evenergy.dataset.build import read_dataset
    from evenergy.learn.maps import fit_acceleration_maps, fit_article_maps, plot_acceleration_map, plot_article_maps

    df = read_dataset(dataset_path)
    am = fit_acceleration_maps(df)
    models_dir = root / "models"
    models_dir.mkdir(exist_ok=True)
    for kind, est in am.maps.items():
        est.save(models_dir / (f"acceleration_{kind}.json" if kind == "exp2" else f"acceleration_{kind}.zip"))
    sec6 = Section("table6", "Acceleration mode: mechanical to battery power (Section 5.2.1, Table 6, Figure 11)")
    info = am.data_info
    sec6.text.append(
        f"Trained on {1 - am.split['test_size']:.0%} of the {info['n_mode'] - (info['n_flagged'] if info['excluded_flagged'] else 0)} "
        f"feasible acceleration rows of the dataset (seed {am.split['random_state']}), tested on the rest. "
        "exp2 is the article's map on mechanical power alone; gbm is gradient boosting on mechanical power, "
        "speed, acceleration, slope and mass. The article's R2 and RMSE are not a target: they depend on how "
        "much the powertrain's efficiency varies with speed and torque, which this model keeps physical."
    )
    a6 = article.TABLE_6["synthetic"]
    rows = [[r["model"], r["split"], r["r2"], r["rmse_w"], r["n"]] for r in am.rows]
    rows.append(["article (Table 6, quoted)", "test", a6["r2"], a6["rmse_w"], None])
    sec6.table(
        "Table 6: performance on the synthetic dataset",
        ["model", "split", "R2", "RMSE W", "rows"],
        rows,
        note="Why they differ: the article's synthetic model is not published; here the motor-and-inverter "
        "losses vary with torque and speed, so a map of mechanical power alone (exp2) leaves that "
        "spread as error, while the learned map with the operating point removes it.",
    )
    test = {r["model"]: r for r in am.rows if r["split"] == "test"}
    labels = {}
    if "gbm" in test:
        labels["gbm"] = f"gradient-boosted map (test R² = {fmt(test['gbm']['r2'])})"
    if "exp2" in test:
        labels["exp2"] = f"exp2 map (test R² = {fmt(test['exp2']['r2'])}, RMSE = {fmt(test['exp2']['rmse_w'])} W)"
    results.setdefault("figures", {})["figure11"] = {
        "legend": list(labels.values()),
        "table": "table_6",
        "values": {k: {"r2": test[k]["r2"], "rmse_w": test[k]["rmse_w"]} for k in labels},
    }
    fig = plot_acceleration_map(am, root / "figure11_acceleration_map.png", labels=labels)
    sec6.figure(
        fig,
        "Figure 11: battery against mechanical power in acceleration mode (synthetic test rows) with the maps",
        root,
    )
    results["table_6"] = {"rows": am.rows, "fit_seconds": am.fit_seconds, "data": info}

    fits = fit_article_maps(df, "synthetic", min_eta_power_w=ETA_MIN_MECH_POWER_W)
    sec7 = Section("table7", "Deceleration and regeneration efficiency (Sections 5.2.2-5.3, Tables 7-8, Figures 12-14)")
    sec7.text.append(
        "The article's functional forms fitted by trust-region least squares with 95 % bounds, battery power "
        "with the article's sign (positive while charging). The article fits its own car's real logs; these "
        "fits are on the synthetic dataset (the real-world section fits the logs given)."
    )
    res7 = {}
    for name, _key, quoted in (
        ("decel_braking", "with_braking", article.TABLE_7["with_braking"]),
        ("decel_coasting", "without_braking", article.TABLE_7["without_braking"]),
        ("regen_efficiency", None, article.TABLE_8),
    ):
        af = fits[name]
        fr = af.fit
        rows = []
        for cname, v, lo, hi in zip(fr.names, fr.values, fr.lower, fr.upper):
            q = quoted["coefficients"][cname]
            rows.append([cname, q[0], q[1], q[2], float(v), float(lo), float(hi)])
        rmse_q = quoted.get("rmse_w", quoted.get("rmse"))
        rows.append(["R2", quoted["r2"], None, None, af.all_rows["r2"], None, None])
        rows.append(["RMSE", rmse_q, None, None, af.all_rows["rmse"], None, None])
        table_no = "Table 8" if name == "regen_efficiency" else "Table 7"
        sec7.table(
            f"{table_no}: {af.title} ({af.n_rows} rows, Figure {af.figure})",
            ["coefficient", "article", "article lower", "article upper", "this run", "lower", "upper"],
            rows,
            note="Why they differ: the article fits the real logs of its own car, which are not public; "
            "these coefficients come from the synthetic dataset of this model, whose regeneration "
            "limits (motor, battery, low-speed fade) and efficiencies are those of the vehicle file.",
        )
        res7[name] = {
            "fit": fr.to_dict(),
            "all_rows": af.all_rows,
            "n_rows": af.n_rows,
            "n_fit": af.n_fit,
            "coefficients": [r[:1] + r[4:] for r in rows[:-2]],
        }
    # the legends print the numbers of the tables (all rows of each fit), formatted as the tables print them
    fit_labels, figures = {}, results.setdefault("figures", {})
    for name, r in res7.items():
        unit = "" if name == "regen_efficiency" else " W"
        fit_labels[name] = (
            f"{r['fit']['model']} fit (R² = {fmt(r['all_rows']['r2'])}, RMSE = {fmt(r['all_rows']['rmse'])}{unit})"
        )
        figures[f"figure{fits[name].figure}"] = {
            "legend": [fit_labels[name]],
            "table": f"tables_7_8.{name}",
            "values": {"r2": r["all_rows"]["r2"], "rmse": r["all_rows"]["rmse"]},
        }
    for path in plot_article_maps({k: v for k, v in fits.items() if k != "acceleration"}, root, fit_labels=fit_labels):
        num = path.stem.split("_")[0].replace("figure", "")
        caption = f"Figure {num}: {path.stem.split('_', 2)[-1].replace('_', ' ')} (synthetic dataset) with its fit"
        if num == "14":
            caption += (
                f"; only decelerating rows with |P_mech| > {ETA_MIN_MECH_POWER_W / 1000:g} kW, where the efficiency "
                "P_batt / |P_mech| is defined (near zero mechanical power the auxiliary draw makes the ratio "
                f"meaningless): {res7['regen_efficiency']['n_rows']} rows"
            )
        sec7.figure(path, caption, root)
    results["tables_7_8"] = res7
    results["tables_7_8"]["regen_efficiency"]["min_mech_power_w"] = ETA_MIN_MECH_POWER_W
    from evenergy.dataset.build import dataset_metadata

    fade = dataset_metadata(dataset_path)["vehicle"]["regen_fade_full_kmh"]
    fig, why = plot_eta_dependence(df, root / "figure14b_eta_dependence.png", fade)
    results["tables_7_8"]["regen_efficiency"]["dependence"] = why
    sec7.text.append(
        "Why Table 8's R2 is low on the synthetic dataset: in this model the regeneration efficiency is not a "
        "function of the deceleration alone. At the same deceleration it falls towards zero below "
        f"{why['fade_full_kmh']:g} km/h (the regeneration fade of the vehicle file), is capped where the braking power "
        "exceeds the motor's regeneration limit or the battery's charge limit (the friction brakes take the rest), "
        "and is lowered at small braking powers by the auxiliary draw that the battery power also carries. The "
        "figure below shows the efficiency against speed and against braking power: most of its spread is "
        f"explained by those, not by the deceleration: bins of deceleration explain "
        f"{fmt(100 * why['explained_by_deceleration'])} % of its variance, bins of speed and braking power "
        f"{fmt(100 * why['explained_by_speed_and_power'])} %. The article's 0.9785 is on its own car's real logs; "
        "with `reproduce --logs` the same eq. 17 is fitted on the logs given (real-world section)."
    )
    sec7.figure(
        fig,
        "Figure 14b: the synthetic regeneration efficiency against speed (left) and braking power (right), "
        f"coloured by deceleration; rows with |P_mech| > {ETA_MIN_MECH_POWER_W / 1000:g} kW",
        root,
    )
    return [sec6, sec7]


__all__ = [
    "ETA_MIN_MECH_POWER_W",
    "QUICK_GRID",
    "Section",
    "fmt",
    "BREAKDOWN_PARTS",
    "energy_breakdown",
    "plot_energy_breakdown",
    "plot_eta_dependence",
    "render_markdown",
    "render_html",
    "STEPS",
    "reproduce",
]
