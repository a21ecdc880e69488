"""Write the synthetic owner log of examples/owner/log/: four drives of "my Zoe", as an app would export them.

The car is the renault-zoe-q210 preset with a road load that differs from the preset's (rolling
resistance x 1.15 -- winter tyres, say -- and drag coefficient x 1.06 -- a roof rack's fixings): that is
what a calibration on these logs should find. Each drive is a standard cycle simulated by evenergy's
backward engine at its own ambient temperature; the battery voltage and current get seeded Gaussian
noise (0.5 V, 1.5 A) as a logger's quantisation and sampling would. The files are written the way the
Car Scanner app exports them (:mod:`evenergy.realworld.logs.carscanner`): a header
``time,"<PID> (<unit>)",...``, one row per reading with the time of day and the one PID read then
(the PIDs read in turn, staggered by 0.25 s: each once a second, the ambient temperature every 10 s), the date in the file name.
Run from the repository root:

    python examples/owner/make_log.py

Same seed, same files (byte for byte).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evenergy.engine.simulation import Conditions, simulate
from evenergy.vehicle.spec import load_vehicle

HERE = Path(__file__).resolve().parent
SEED = 2026
# (file, cycle, ambient temperature deg C, SOC at the start)
DRIVES = [
    ("2026-03-02_07-41-10.csv", "wltc3b", 8.0, 0.92),
    ("2026-03-05_17-12-44.csv", "udds", 14.0, 0.85),
    ("2026-03-09_08-03-02.csv", "hwfet", 21.0, 0.78),
    ("2026-03-14_10-30-51.csv", "wltc3b", 17.0, 0.70),
]
PIDS = [
    ("Vehicle speed (km/h)", "speed_kmh", 1),
    ("Battery DC voltage (V)", "voltage_v", 2),
    ("Battery DC current (A)", "current_a", 2),
    ("State of charge (%)", "soc_pct", 2),
    ("Ambient air temperature (℃)", "ambient_c", 1),
]


def main() -> None:
    base = load_vehicle("renault-zoe-q210")
    car = base.replace(
        rolling_resistance_coefficient=base.rolling_resistance_coefficient * 1.15,
        drag_coefficient=base.drag_coefficient * 1.06,
        name="my-zoe (synthetic)",
    )
    rng = np.random.default_rng(SEED)
    out = HERE / "log"
    out.mkdir(exist_ok=True)
    for name, cycle, temp_c, soc0 in DRIVES:
        ts = simulate(car, cycle, "backward", Conditions(temp_c=temp_c, soc0=soc0)).timeseries
        n = len(ts)
        values = {
            "speed_kmh": ts["speed_mps"].to_numpy() * 3.6,
            "voltage_v": ts["v_batt_v"].to_numpy() + rng.normal(0.0, 0.5, n),
            "current_a": ts["i_batt_a"].to_numpy() + rng.normal(0.0, 1.5, n),  # > 0 discharging, as the app
            "soc_pct": ts["soc"].to_numpy() * 100.0,
            "ambient_c": np.full(n, temp_c),
        }
        h, m, sec = (int(x) for x in name[11:19].split("-"))
        t0 = h * 3600 + m * 60 + sec
        header = "time," + ",".join(f'"{pid}"' for pid, _, _ in PIDS)
        lines = [header]
        t = ts["time_s"].to_numpy()
        for k in range(n):
            for j, (_, key, dec) in enumerate(PIDS):
                if key == "ambient_c" and k % 10:
                    continue  # the ambient temperature is read every 10 s
                tod = t0 + t[k] + 0.25 * j
                hh, rem = divmod(tod, 3600.0)
                mm, ss = divmod(rem, 60.0)
                cells = [""] * len(PIDS)
                cells[j] = f"{values[key][k]:.{dec}f}"
                lines.append(f"{int(hh):02d}:{int(mm):02d}:{ss:06.3f}," + ",".join(cells))
        (out / name).write_text("\n".join(lines) + "\n", encoding="utf-8")
        print(f"log/{name}: {cycle}, {n} s, {temp_c:g} C")


if __name__ == "__main__":
    main()
