"""evenergy reproduce: the report agrees with results.json, and renders in a real browser."""

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from evenergy import article
from evenergy.report.reproduction import fmt

ARTIFACTS = Path(__file__).resolve().parents[2] / "test-artifacts"


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    r = subprocess.run(
        [sys.executable, "-m", "evenergy.cli", "reproduce", "--out", str(out), "--quick"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return out


def _numbers(obj):
    """Every number in a nested structure."""
    if isinstance(obj, bool):
        return
    if isinstance(obj, (int, float)):
        yield obj
    elif isinstance(obj, dict):
        for v in obj.values():
            yield from _numbers(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _numbers(v)


def _table_cells(md: str):
    for line in md.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            yield from (c.strip() for c in line.strip("|").split("|"))


NUMBER = re.compile(r"^-?\d+(\.\d+)?(e[+-]?\d+)?$")


def test_every_number_in_the_report_comes_from_the_run_or_the_article(quick_report):
    results = json.loads((quick_report / "results.json").read_text())
    md = (quick_report / "report.md").read_text()
    ours = {fmt(x) for x in _numbers(results)} | {fmt(float(x)) for x in _numbers(results)}
    quoted = {
        fmt(x) for x in _numbers([article.TABLE_1, article.TABLE_2, article.TABLE_6, article.TABLE_7, article.TABLE_8])
    }
    quoted |= {fmt(float(x)) for x in _numbers([article.TABLE_1, article.TABLE_2])}
    cells = [c for c in _table_cells(md) if NUMBER.match(c)]
    assert len(cells) > 100
    stray = [c for c in cells if c not in ours and c not in quoted]
    assert not stray, f"numbers in report.md found neither in results.json nor in the article: {stray[:10]}"


def test_results_hold_the_sections(quick_report):
    results = json.loads((quick_report / "results.json").read_text())
    assert results["vehicle"]["table_1"]["curb_mass_kg"] == {"article": 1468, "ours": 1468.0, "diff_pct": 0.0}
    assert results["cycles"]["table_2"]["UDDS"]["duration_s"]["ours"] == 1369.0
    assert {r["cycle"] for r in results["cycle_energy"]} >= {"nedc", "udds", "hwfet", "wltc3b"}
    assert results["dataset"]["n_rows"] == sum(results["dataset"]["rows_per_mode"].values())
    html = (quick_report / "report.html").read_text()
    for f in (
        "Figure 1",
        "Figure 2",
        "Figure 3",
        "Figure 4",
        "Figure 5",
        "Figure 11",
        "Figure 12",
        "Figure 13",
        "Figure 14",
    ):
        assert f in html


LEGEND_NUMBER = re.compile(r"(?:R² = |RMSE = )(-?\d[\d.e+-]*)")


def test_every_figure_legend_number_is_the_number_of_its_table(quick_report):
    """Figures 11-14 print R² and RMSE in their legends; each must be, as printed, the value the report's
    table gives for the same fit (Table 6 test rows for Figure 11, Tables 7-8 all rows for 12-14)."""
    results = json.loads((quick_report / "results.json").read_text())
    md = (quick_report / "report.md").read_text()
    cells = set(_table_cells(md))
    figures = results["figures"]
    assert {"figure11", "figure12", "figure13", "figure14"} <= set(figures)
    for name, fig in figures.items():
        if fig["table"] == "table_6":
            rows = [r for r in results["table_6"]["rows"] if r["split"] == "test"]
            table_values = {fmt(r[k]) for r in rows for k in ("r2", "rmse_w")}
        else:
            fit = results["tables_7_8"][fig["table"].split(".", 1)[1]]["all_rows"]
            table_values = {fmt(fit["r2"]), fmt(fit["rmse"])}
        printed = [n for legend in fig["legend"] for n in LEGEND_NUMBER.findall(legend)]
        assert printed, f"{name}: no R² or RMSE in its legend {fig['legend']}"
        for n in printed:
            assert n in table_values, f"{name}: legend prints {n}, its table has {sorted(table_values)}"
            assert n in cells, f"{name}: legend prints {n}, which no table cell of report.md shows"


def test_figure_14_is_restricted_where_the_efficiency_is_defined(quick_report):
    results = json.loads((quick_report / "results.json").read_text())
    eta = results["tables_7_8"]["regen_efficiency"]
    assert eta["min_mech_power_w"] >= 1000.0
    md = (quick_report / "report.md").read_text()
    caption = next(line for line in md.splitlines() if line.startswith("*Figure 14"))
    assert f"|P_mech| > {eta['min_mech_power_w'] / 1000:g} kW" in caption


def test_inline_code_renders_as_code_not_backticks(quick_report):
    html = (quick_report / "report.html").read_text()
    body = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", html)
    assert "<code>" in body
    assert "`" not in body, "a literal backtick in report.html: Markdown left unrendered"


def test_energy_breakdown_closes_on_the_battery_energy(quick_report):
    """The energy chart's parts close the balance: the car starts and ends at rest on a flat road, so the
    net energy at the battery terminals is what drag, rolling, the motor, the driveline, the auxiliaries
    and the friction brakes dissipated (the battery's own resistance loss comes on top, inside the pack)."""
    results = json.loads((quick_report / "results.json").read_text())
    for row in results["cycle_energy"]:
        b = row["breakdown_wh_per_km"]
        assert b["regen_recovered"] < 0.0 and b["aero"] > 0 and b["rolling"] > 0
        outside_pack = sum(v for k, v in b.items() if k not in ("regen_recovered", "battery"))
        terminal = row["backward_wh_per_km"]
        assert outside_pack == pytest.approx(terminal, rel=0.03), (row["cycle"], b, terminal)


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.mark.requires_chromium
def test_report_renders_in_headless_chromium(quick_report, tmp_path):
    # a copy of the report with a probe that titles the page by whether every image decoded
    page = tmp_path / "probe.html"
    probe = (
        "<script>window.addEventListener('load',()=>{const i=[...document.images];"
        "document.title=(i.length>0&&i.every(x=>x.complete&&x.naturalWidth>0))?'IMAGES-OK-'+i.length:'IMAGES-BAD';});"
        "</script></body>"
    )
    page.write_text((quick_report / "report.html").read_text().replace("</body>", probe))
    flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        "--virtual-time-budget=10000",
    ]
    dom = subprocess.run(
        [_chromium(), *flags, "--dump-dom", page.as_uri()], capture_output=True, text=True, timeout=120
    )
    title = re.search(r"<title>(.*?)</title>", dom.stdout)
    n_figures = (quick_report / "report.html").read_text().count("<img ")
    assert title is not None and title.group(1) == f"IMAGES-OK-{n_figures}", dom.stderr[-500:]
    shown = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", dom.stdout)
    assert "<code>" in shown and "`" not in shown, "inline code must render as <code>, never as backticks"
    ARTIFACTS.mkdir(exist_ok=True)
    shot = ARTIFACTS / "report.png"
    subprocess.run(
        [
            _chromium(),
            *flags,
            "--window-size=1200,4000",
            f"--screenshot={shot}",
            (quick_report / "report.html").as_uri(),
        ],
        capture_output=True,
        timeout=120,
    )
    assert shot.exists() and shot.stat().st_size > 50_000


@pytest.mark.requires_shared_data
def test_eq17_fits_on_real_logs_where_the_efficiency_is_defined(shared_data):
    """With --logs the report fits the article's eq. 17 on the logs (the like-for-like Table 8 row): on
    the TUM i3 trips there are regenerating samples above the power threshold, and the fitted
    efficiency at a moderate deceleration is a physical one (between 0 and 1)."""
    from evenergy.realworld.trips import load_trips
    from evenergy.report.reproduction import _eta_on_logs
    from evenergy.vehicle.spec import load_vehicle

    files = sorted((shared_data / "bmw_i3_tum").glob("Trip*.csv"))[:2]
    fit = _eta_on_logs(load_trips(files), load_vehicle("bmw-i3-60ah"))
    assert fit is not None and fit.n >= 20
    eta_at_1 = float(fit.predict([-1.0])[0])
    assert 0.0 < eta_at_1 < 1.0
