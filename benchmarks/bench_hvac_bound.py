"""How well can any model of the ambient temperature predict a trip's heater and A/C energy? The TUM logs.

The TUM BMW i3 logs (Steinstraeter, Heinrich, Lienkamp, IEEE DataPort, DOI 10.21227/6jr9-5235) carry the
heater and A/C power. Models of the HVAC energy of a trip are fitted on the logged power of the odd trips
and scored on the even ones, as the share of each held-out trip's measured battery energy that the HVAC
alone gets wrong: the error that a calibration without heater power carries even where everything else
is exact. The model family is generous on purpose:

    E_hvac = D (c_0 + k_h max(T_low - T, 0) + k_c max(T - T_high, 0))
             + w_h max(T_low - T, 0) + w_c max(T - T_high, 0)

with ``D`` the trip's duration and ``T`` its mean ambient temperature (a constant draw, a heating and a
cooling slope, and a warm-up or cool-down energy per trip), non-negative least squares on the trip
energies weighted by 1 / the trip's battery energy, for every comfort band ``T_low`` in 8..22 C and
``T_high`` in ``T_low``..30 C on a 1 K grid. The rows "band with the least held-out ... error" pick the band
by the held-out score itself: optimistic bounds that no calibration can reach.

    python benchmarks/bench_hvac_bound.py [--write]

``--write`` replaces its section in BENCHMARKS.md. Prints one JSON line (the rows) as its last line.
"""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np

from _common import REPO_ROOT, cpu_model, log

DATA = REPO_ROOT.parent / "shared" / "data" / "bmw_i3_tum"
SECTION = "## Calibration: heater and A/C energy from the temperature alone"


def trips() -> list[dict]:
    """Per TUM trip with logged heater and A/C power: name, mean ambient temperature, duration, HVAC and
    battery energy (J), on the 1 s bins of the calibration."""
    from bench_calibration_ablation import tum_frames
    from evenergy.realworld.trips import prepare_trip
    from evenergy.vehicle.spec import load_vehicle

    spec = load_vehicle("bmw-i3-60ah")
    out = []
    for df in tum_frames():
        tr = prepare_trip(df, spec, mech_source="speed")
        if tr.p_aux_w is None or tr.mean_of("ambient_temp_c") is None:
            continue
        out.append(
            {
                "trip": tr.name,
                "ambient_c": float(tr.mean_of("ambient_temp_c")),
                "duration_s": float(np.sum(tr.dt_s)),
                "hvac_j": float(np.sum(tr.p_aux_w * tr.dt_s)),
                "battery_j": float(np.sum(tr.p_batt_w * tr.dt_s)),
            }
        )
    return out


def _features(d: dict, lo: float, hi: float) -> np.ndarray:
    h, c = max(lo - d["ambient_c"], 0.0), max(d["ambient_c"] - hi, 0.0)
    return np.array([d["duration_s"], h * d["duration_s"], c * d["duration_s"], h, c])


def fit_and_score(train: list[dict], held: list[dict], lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients fitted on ``train`` and each held-out trip's HVAC error in % of its battery energy."""
    from scipy.optimize import nnls

    a = np.array([_features(d, lo, hi) for d in train])
    w = 1.0 / np.array([d["battery_j"] for d in train])
    x, _ = nnls(a * w[:, None], np.array([d["hvac_j"] for d in train]) * w)
    err = np.array([(_features(d, lo, hi) @ x - d["hvac_j"]) / d["battery_j"] * 100.0 for d in held])
    return x, err


def run(data: list[dict]) -> list[dict]:
    odd = [d for d in data if int(d["trip"][5:]) % 2 == 1]
    even = [d for d in data if int(d["trip"][5:]) % 2 == 0]
    log(f"{len(odd)} training, {len(even)} held-out trips with logged heater and A/C power")
    rows = []
    best: dict[str, tuple] = {}
    for lo in np.arange(8.0, 22.5, 1.0):
        for hi in np.arange(lo, 30.5, 1.0):
            x, err = fit_and_score(odd, even, lo, hi)
            for key, score in (("median", float(np.median(np.abs(err)))), ("max", float(np.max(np.abs(err))))):
                if key not in best or score < best[key][0]:
                    best[key] = (score, lo, hi, x, err)
            if (lo, hi) == (18.0, 24.0):
                rows.append(_row("the vehicle's band 18-24 C", lo, hi, x, err, even))
    for key in ("median", "max"):
        _, lo, hi, x, err = best[key]
        rows.append(_row(f"band with the least held-out {key} error", lo, hi, x, err, even))
    return rows


def _row(label, lo, hi, x, err, held) -> dict:
    worst = int(np.argmax(np.abs(err)))
    return {
        "model": label,
        "band_c": [float(lo), float(hi)],
        "constant_w": float(x[0]),
        "heating_w_per_k": float(x[1]),
        "cooling_w_per_k": float(x[2]),
        "warmup_kj_per_k": float(x[3] / 1000.0),
        "cooldown_kj_per_k": float(x[4] / 1000.0),
        "median_pct": float(np.median(np.abs(err))),
        "max_pct": float(np.max(np.abs(err))),
        "worst_trip": held[worst]["trip"],
        "worst_pct": float(err[worst]),
    }


def spread_note(rows: list[dict], data: list[dict]) -> str:
    """The worst trip's mean HVAC power beside the other trips within 2 K of its temperature."""
    by = {d["trip"]: d for d in data}
    w = by[rows[0]["worst_trip"]]
    near = [d["hvac_j"] / d["duration_s"] for d in data if d is not w and abs(d["ambient_c"] - w["ambient_c"]) <= 2.0]
    return (
        f"at {w['ambient_c']:.1f} C {w['trip']} drew {w['hvac_j'] / w['duration_s'] / 1000.0:.2f} kW of heater and "
        f"A/C power on average, the {len(near)} other trips within 2 K of it "
        f"{min(near) / 1000.0:.2f}-{max(near) / 1000.0:.2f} kW"
    )


def markdown(rows: list[dict], spread: str) -> str:
    lines = [
        SECTION,
        "",
        f"`python benchmarks/bench_hvac_bound.py --write`, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
        f"on {cpu_model()} ({os.cpu_count()} cores; not a speed benchmark):",
        "models of a trip's heater and A/C energy from its mean ambient temperature and duration (a constant",
        "draw, heating and cooling slopes, a warm-up energy per trip; the script's docstring), fitted on the",
        "logged heater and A/C power of the odd TUM trips and scored on the even ones. The error is the HVAC",
        "model's, in % of each held-out trip's measured battery energy: what a calibration from logs without",
        "heater power carries even where the rest of its model is exact.",
        "",
        "| model | band C | constant W | heating W/K | cooling W/K | warm-up kJ/K | median % | max % | worst trip |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['model']} | {r['band_c'][0]:g}-{r['band_c'][1]:g} | {r['constant_w']:.0f} | "
            f"{r['heating_w_per_k']:.1f} | {r['cooling_w_per_k']:.1f} | {r['warmup_kj_per_k']:.1f} | "
            f"{r['median_pct']:.2f} | {r['max_pct']:.2f} | {r['worst_trip']} {r['worst_pct']:+.1f} % |"
        )
    lines += [
        "",
        f"The largest error is set by one trip whatever the band: {spread}.",
        f"The least largest error over every band is {rows[-1]['max_pct']:.1f} % and the least median",
        f"{rows[-2]['median_pct']:.2f} %, each with the band picked on the held-out trips themselves: against",
        "the must-show target of the TUM split without heater power (median 4 %, largest 10 %), the largest",
        "trip error is out of reach of any model of this family on these logs before the traction side adds",
        "its own error (the speed path with the logged heater power: median 4.76 %, largest 11.85 %).",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    if not DATA.exists():
        print(json.dumps({"skipped": f"{DATA} is absent"}))
        return
    data = trips()
    rows = run(data)
    if "--write" in sys.argv:
        from bench_calibration_ablation import write_section

        write_section(markdown(rows, spread_note(rows, data)), section=SECTION, marker=None)
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
