"""A log recorded from a simulation: a drive whose battery power is known, in the columns a logger writes."""

from __future__ import annotations

from typing import Any

import pandas as pd

#: The engine's columns as a generic log names them (``evenergy.realworld.logs.read_log`` reads them back).
LOG_COLUMNS = {"time_s": "time_s", "speed_mps": "speed_mps", "v_batt_v": "voltage_v", "i_batt_a": "current_a"}


def simulated_log(vehicle: Any, cycle: Any) -> pd.DataFrame:
    """The time, speed, battery voltage and current of ``vehicle`` driving ``cycle`` in the engine, as a log.

    A stand-in for a logged trip where none is at hand (examples, tests of a pipeline): written with
    ``to_csv(path, index=False)`` it is a generic CSV log that :func:`~evenergy.realworld.logs.read_log`,
    ``evenergy calibrate`` and ``evenergy validate`` read as they are.

    Parameters
    ----------
    vehicle : str, path or VehicleSpec
        A preset name, a vehicle file or a spec.
    cycle : str or Cycle
        A standard cycle's name or a speed trace.

    Returns
    -------
    pandas.DataFrame
        ``time_s`` [s], ``speed_mps`` [m/s], ``voltage_v`` [V] and ``current_a`` [A] (> 0 in discharge).

    Examples
    --------
    >>> log = simulated_log("renault-zoe-q210", "ece15")
    >>> list(log.columns), len(log)
    (['time_s', 'speed_mps', 'voltage_v', 'current_a'], 196)
    """
    from evenergy.engine.simulation import simulate

    ts = simulate(vehicle, cycle).timeseries
    return ts[list(LOG_COLUMNS)].rename(columns=LOG_COLUMNS).reset_index(drop=True)


__all__ = ["LOG_COLUMNS", "simulated_log"]
