"""The grid of the synthetic dataset (the article's Table 4): ranges of the profiles and of the
scenarios (mass, slope, rolling resistance, wind), read from TOML or a dict.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from evenergy._util.io import read_text_bounded
from evenergy.bounds import BOUNDS, check_size
from evenergy.cycles.synthetic import MODES, ZOE_0_100_S, ProfileRanges, frange
from evenergy.errors import GridError

# --------------------------------------------------------------------------------------------------
# grid

_RANGE_KEYS = {
    # key: (lower bound, upper bound, inclusive lower, inclusive upper, meaning)
    # the trip conditions' bounds are the simulation's (evenergy.bounds)
    **{
        k: (BOUNDS[k].lo, BOUNDS[k].hi, BOUNDS[k].lo_inclusive, BOUNDS[k].hi_inclusive, BOUNDS[k].expected)
        for k in ("wind_mps", "slope_deg", "crr")
    },
    "mass_kg": (0.0, 50_000.0, False, True, "a total mass in (0, 50000] kg"),
    "accel_v0_kmh": (0.0, 500.0, True, True, "an initial speed in 0..500 km/h"),
    "accel_mps2": (0.0, 20.0, False, True, "an acceleration in (0, 20] m/s^2"),
    "cruise_speed_kmh": (0.0, 500.0, False, True, "a cruise speed in (0, 500] km/h"),
    "decel_v0_kmh": (0.0, 500.0, False, True, "an initial speed in (0, 500] km/h"),
    "decel_mps2": (-20.0, 0.0, True, False, "a deceleration in [-20, 0) m/s^2"),
}
_SCALAR_KEYS = ("duration_s", "soc0", "temp_c", "hvac", "rotating_mass_factor", "accel_0_100_s", "beyond", "modes")


@dataclass(frozen=True)
class Grid:
    """The dataset's grid: Table 4 (conditions), Table 3 (profiles) and the run settings.

    Defaults are the article's: wind 0-40 m/s step 10, slope -9..9 degrees step 3, C_rr 0-0.08 step
    0.02, total mass 1468-1968 kg step 100; profiles of Table 3 for ``duration_s`` seconds.
    ``rotating_mass_factor`` None keeps the vehicle's; ``accel_0_100_s`` None disables the rated
    acceleration check; ``beyond`` is "flag" or "drop".
    """

    wind_mps: tuple[float, ...] = frange(0, 40, 10)
    slope_deg: tuple[float, ...] = frange(-9, 9, 3)
    crr: tuple[float, ...] = frange(0, 0.08, 0.02)
    mass_kg: tuple[float, ...] = frange(1468, 1968, 100)
    accel_v0_kmh: tuple[float, ...] = ProfileRanges.accel_v0_kmh
    accel_mps2: tuple[float, ...] = ProfileRanges.accel_mps2
    cruise_speed_kmh: tuple[float, ...] = ProfileRanges.cruise_speed_kmh
    decel_v0_kmh: tuple[float, ...] = ProfileRanges.decel_v0_kmh
    decel_mps2: tuple[float, ...] = ProfileRanges.decel_mps2
    duration_s: int = ProfileRanges.duration_s
    soc0: float = 0.9
    temp_c: float = 20.0
    hvac: bool = True
    rotating_mass_factor: float | None = None
    accel_0_100_s: float | None = ZOE_0_100_S
    beyond: str = "flag"
    modes: tuple[str, ...] = MODES
    source: str = field(default="grid", compare=False)

    def __post_init__(self) -> None:
        for key in _RANGE_KEYS:
            object.__setattr__(self, key, tuple(float(x) for x in getattr(self, key)))
        object.__setattr__(self, "modes", tuple(self.modes))
        self.validate()

    # sizes
    @property
    def n_scenarios(self) -> int:
        return len(self.wind_mps) * len(self.slope_deg) * len(self.crr) * len(self.mass_kg)

    def profile_ranges(self) -> ProfileRanges:
        on = set(self.modes)
        return ProfileRanges(
            self.accel_v0_kmh if "acceleration" in on else (),
            self.accel_mps2,
            self.cruise_speed_kmh if "cruise" in on else (),
            self.decel_v0_kmh if "deceleration" in on else (),
            self.decel_mps2,
            self.duration_s,
        )

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d.pop("source")
        return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}

    def validate(self) -> Grid:
        src = self.source
        check_size(
            "scenarios",
            float(np.prod([float(len(getattr(self, k))) for k in ("wind_mps", "slope_deg", "crr", "mass_kg")])),
            f"{src}: the ranges wind_mps x slope_deg x crr x mass_kg",
            GridError,
        )
        for key, (lo, hi, inc_lo, inc_hi, expected) in _RANGE_KEYS.items():
            vals = getattr(self, key)
            if len(vals) == 0:
                raise GridError(f"{src}, key '{key}': expected a non-empty range, found no values")
            for v in vals:
                ok = math.isfinite(v) and (v >= lo if inc_lo else v > lo) and (v <= hi if inc_hi else v < hi)
                if not ok:
                    raise GridError(f"{src}, key '{key}': expected {expected}, found {v:g}")
            if len(set(vals)) != len(vals):
                raise GridError(f"{src}, key '{key}': expected distinct values, found a repeated one in {list(vals)}")
        checks = [
            (
                "duration_s",
                isinstance(self.duration_s, (int, np.integer))
                and not isinstance(self.duration_s, bool)
                and 1 <= self.duration_s <= 3600,
                "an integer number of seconds in 1..3600",
                self.duration_s,
            ),
            ("soc0", _num(self.soc0) and bool(BOUNDS["soc0"].ok(self.soc0)), BOUNDS["soc0"].expected, self.soc0),
            (
                "temp_c",
                _num(self.temp_c) and bool(BOUNDS["temp_c"].ok(self.temp_c)),
                BOUNDS["temp_c"].expected,
                self.temp_c,
            ),
            ("hvac", isinstance(self.hvac, bool), "true or false", self.hvac),
            (
                "rotating_mass_factor",
                self.rotating_mass_factor is None
                or (_num(self.rotating_mass_factor) and 1.0 <= self.rotating_mass_factor <= 1.5),
                "a rotating-mass factor in 1.0..1.5",
                self.rotating_mass_factor,
            ),
            (
                "accel_0_100_s",
                self.accel_0_100_s is None or (_num(self.accel_0_100_s) and 0 < self.accel_0_100_s <= 100),
                "a 0-100 km/h time in (0, 100] s",
                self.accel_0_100_s,
            ),
            ("beyond", self.beyond in ("flag", "drop"), "'flag' or 'drop'", self.beyond),
            (
                "modes",
                len(self.modes) > 0 and all(m in MODES for m in self.modes) and len(set(self.modes)) == len(self.modes),
                f"a non-empty list of distinct modes among {', '.join(MODES)}",
                list(self.modes),
            ),
        ]
        for key, ok, expected, found in checks:
            if not ok:
                raise GridError(f"{src}, key '{key}': expected {expected}, found {found!r}")
        return self


def _num(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)


def _range_values(src: str, key: str, spec: Any) -> tuple[float, ...]:
    if isinstance(spec, list):
        spec = {"values": spec}
    if not isinstance(spec, dict):
        raise GridError(f"{src}, key '{key}': expected a table with min, max, step or values, found {spec!r}")
    unknown = set(spec) - {"min", "max", "step", "values"}
    if unknown:
        bad = sorted(unknown)[0]
        raise GridError(f"{src}, key '{key}.{bad}': unknown key, expected min, max, step or values")
    if "values" in spec:
        if set(spec) != {"values"}:
            raise GridError(f"{src}, key '{key}': expected either values or min/max/step, found both")
        vals = spec["values"]
        if not isinstance(vals, list) or not all(_num(v) for v in vals):
            raise GridError(f"{src}, key '{key}.values': expected a list of numbers, found {vals!r}")
        if not vals:
            raise GridError(f"{src}, key '{key}.values': expected a non-empty range, found []")
        return tuple(float(v) for v in vals)
    for part in ("min", "max", "step"):
        if part not in spec:
            raise GridError(f"{src}, key '{key}.{part}': missing, expected min, max and step (or values)")
        if not _num(spec[part]):
            raise GridError(f"{src}, key '{key}.{part}': expected a number, found {spec[part]!r}")
    lo, hi, step = float(spec["min"]), float(spec["max"]), float(spec["step"])
    if step == 0:
        raise GridError(f"{src}, key '{key}.step': expected a step > 0, found 0")
    if step < 0:
        raise GridError(f"{src}, key '{key}.step': expected a step > 0 (ranges go from min up to max), found {step:g}")
    if hi < lo:
        raise GridError(f"{src}, key '{key}': expected a non-empty range (min <= max), found min {lo:g} > max {hi:g}")
    check_size("range_values", math.floor((hi - lo) / step) + 1, f"{src}, key '{key}.step' ({step:g})", GridError)
    vals = frange(lo, hi, step)
    if key == "decel_v0_kmh":
        vals = tuple(reversed(vals))
    return vals


def grid_from_dict(data: dict[str, Any], source: str = "grid") -> Grid:
    """A :class:`Grid` from a mapping laid out as the TOML file (ranges as tables or lists)."""
    known = list(_RANGE_KEYS) + list(_SCALAR_KEYS)
    kw: dict[str, Any] = {}
    for key, spec in data.items():
        if key not in known:
            import difflib

            near = difflib.get_close_matches(key, known, n=1)
            hint = f" (did you mean '{near[0]}'?)" if near else ""
            raise GridError(f"{source}, key '{key}': unknown key{hint}, expected one of {', '.join(known)}")
        if key in _RANGE_KEYS:
            kw[key] = _range_values(source, key, spec)
        elif key == "modes":
            if not isinstance(spec, list):
                raise GridError(f"{source}, key 'modes': expected a list of modes, found {spec!r}")
            kw[key] = tuple(spec)
        else:
            kw[key] = spec
    return Grid(**kw, source=source)


def load_grid(path: str | Path) -> Grid:
    """Read a grid TOML file. Ranges are tables, every key optional (the article's value otherwise)::

        duration_s = 10
        beyond = "flag"               # or "drop"
        [wind_mps]
        min = 0
        max = 40
        step = 10
        [mass_kg]
        values = [1468, 1668, 1968]   # total masses (kg)

    Keys: wind_mps, slope_deg, crr, mass_kg, accel_v0_kmh, accel_mps2, cruise_speed_kmh, decel_v0_kmh,
    decel_mps2 (ranges); duration_s, soc0, temp_c, hvac, rotating_mass_factor, accel_0_100_s, beyond,
    modes (scalars). Bad input raises :class:`GridError` naming the file and key.
    """
    path = Path(path)
    try:
        raw = tomllib.loads(read_text_bounded(path, what="grid file"))
    except FileNotFoundError:
        raise GridError(f"{path}: grid file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise GridError(f"{path}: not valid TOML: {exc}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GridError(f"{path}: cannot read grid file: {exc}") from None
    return grid_from_dict(raw, str(path))


def as_grid(grid: Grid | str | Path | dict | None) -> Grid:
    if grid is None:
        return Grid()
    if isinstance(grid, Grid):
        return grid
    if isinstance(grid, dict):
        return grid_from_dict(grid)
    return load_grid(grid)


__all__ = [
    "Grid",
    "grid_from_dict",
    "load_grid",
    "as_grid",
]
