"""Values made ready for ``json.dumps(..., allow_nan=False)``: the one converter of reports, sidecars and GeoJSON."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def json_safe(obj: Any) -> Any:
    """``obj`` with numpy scalars and arrays as Python numbers and lists, tuples as lists, mapping keys as
    strings and every non-finite float (NaN, +-inf) as None; other values unchanged.

    Examples
    --------
    >>> json_safe({"r2": np.float64(0.98), 1: [np.nan, np.int64(3)], "ok": np.bool_(True)})
    {'r2': 0.98, '1': [None, 3], 'ok': True}
    >>> json_safe((-np.inf, np.arange(2), "kWh"))
    [None, [0, 1], 'kWh']
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_safe(v) for v in obj.tolist()]
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


__all__ = ["json_safe"]
