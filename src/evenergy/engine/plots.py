"""Figures of simulations (matplotlib figures of their own, no backend switch): written atomically as PNG."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from evenergy._util.figures import save_figure, subplots

if TYPE_CHECKING:
    import pandas as pd


def plot_simulation(ts: pd.DataFrame, summary: dict[str, Any], path: str | Path) -> Path:
    """Speed, wheel and battery power, and SOC of one simulation, one panel each."""
    path = Path(path)
    t = ts["time_s"].to_numpy()
    fig, ax = subplots(3, 1, figsize=(10, 7.5), sharex=True)
    ax[0].plot(t, ts["speed_mps"] * 3.6, color="tab:blue", lw=1)
    ax[0].set_ylabel("speed (km/h)")
    ax[1].plot(t, ts["p_wheel_w"] / 1000, lw=0.8, label="wheels")
    ax[1].plot(t, ts["p_batt_w"] / 1000, lw=0.8, label="battery (terminals)")
    ax[1].plot(t, ts["p_brake_friction_w"] / 1000, lw=0.8, label="friction brakes")
    ax[1].axhline(0, color="k", lw=0.5)
    ax[1].set_ylabel("power (kW)")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[2].plot(t, ts["soc"] * 100, color="tab:green")
    ax[2].set_ylabel("SOC (%)")
    ax[2].set_xlabel("time (s)")
    cons = summary["consumption_wh_per_km"]
    fig.suptitle(
        f"{summary['vehicle']} on {summary['cycle']} ({summary['engine']}): "
        + (f"{cons:.1f} Wh/km, " if cons is not None else "")
        + f"{summary['energy_kwh']:.3f} kWh"
    )
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


def plot_consumption_bars(rows: list[dict[str, Any]], path: str | Path, title: str) -> Path:
    """Consumption (Wh/km) per cycle and engine, as grouped bars."""
    path = Path(path)
    cycles = list(dict.fromkeys(r["cycle"] for r in rows))
    engines = list(dict.fromkeys(r["engine"] for r in rows))
    x = np.arange(len(cycles))
    w = 0.8 / max(len(engines), 1)
    fig, ax = subplots(figsize=(10, 4.5))
    for k, e in enumerate(engines):
        vals = [
            next((r["consumption_wh_per_km"] for r in rows if r["cycle"] == c and r["engine"] == e), np.nan)
            for c in cycles
        ]
        ax.bar(x + k * w, vals, w, label=e)
    ax.set_xticks(x + w * (len(engines) - 1) / 2, cycles)
    ax.set_ylabel("consumption at the battery (Wh/km)")
    ax.set_xlabel("drive cycle")
    ax.set_title(title)
    ax.legend()
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)


__all__ = [
    "plot_simulation",
    "plot_consumption_bars",
]
