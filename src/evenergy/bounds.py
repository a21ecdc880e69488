"""The one table of physical bounds on the conditions a simulation or prediction accepts.

Every validator (:class:`evenergy.engine.Conditions`, the scenario columns of ``simulate_batch``, the
segment table of ``predict_segments`` and its compiled check, the trip-prediction arguments and the
sweeps) takes its limits from :data:`BOUNDS` and raises through :func:`check` or
:func:`check_column`: one line naming the place, the field, the accepted range with its unit, and
the value found. A value must be finite; ``lo = -inf`` or ``hi = inf`` leaves that side open.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from evenergy.errors import EvEnergyError, SimulationError

INF = math.inf


@dataclass(frozen=True)
class Bound:
    """Accepted range of one quantity: ``lo``..``hi`` in ``unit`` with inclusive flags, and its words."""

    lo: float
    hi: float
    unit: str
    text: str
    lo_inclusive: bool = True
    hi_inclusive: bool = True
    percent: bool = False  # a fraction 0..1 also shown in percent

    def ok(self, x):
        """True where ``x`` (a number or an array) is finite and inside the range."""
        x = np.asarray(x, dtype=float)
        with np.errstate(invalid="ignore"):
            above = (x >= self.lo) if self.lo_inclusive else (x > self.lo)
            below = (x <= self.hi) if self.hi_inclusive else (x < self.hi)
        return np.isfinite(x) & above & below

    def _u(self, v: float) -> str:
        return f"{v:g} {self.unit}" if self.unit else f"{v:g}"

    @property
    def expected(self) -> str:
        """``"an initial SOC in [0, 1] (0..100 %)"``: the words and the range with its unit."""
        lo, hi, u = self.lo, self.hi, (f" {self.unit}" if self.unit else "")
        if math.isinf(lo) and math.isinf(hi):
            rng = "a finite value"
        elif math.isinf(hi):
            rng = f"{'>=' if self.lo_inclusive else '>'} {self._u(lo)}"
        elif math.isinf(lo):
            rng = f"{'<=' if self.hi_inclusive else '<'} {self._u(hi)}"
        elif lo == -hi and self.lo_inclusive and self.hi_inclusive:
            rng = f"within +-{self._u(hi)}"
        else:
            rng = f"in {'[' if self.lo_inclusive else '('}{lo:g}, {hi:g}{']' if self.hi_inclusive else ')'}{u}"
        if self.percent and not (math.isinf(lo) or math.isinf(hi)):
            rng += f" ({lo * 100:g}..{hi * 100:g} %)"
        return f"{self.text} {rng}"

    def found(self, value) -> str:
        try:
            v = float(value)
        except (TypeError, ValueError):
            return repr(value)
        return self._u(v) + (f" ({v * 100:g} %)" if self.percent and math.isfinite(v) else "")


#: Fastest and steepest a speed trace may be (a cycle file, a trip, a trace given by code): beyond 400 km/h
#: no road vehicle drives, and no road is steeper than 30 degrees (57.7 %; the steepest streets are about
#: 35 %). The elevation-derived grades clip well inside this (25 % and 30 degrees).
TRACE_MAX_SPEED_MPS = 400.0 / 3.6
TRACE_MAX_SLOPE_RAD = math.asin(0.5)  # 30 degrees, the sine at which the log grade is clipped
#: Lowest and highest a road can be (m above sea level): the Dead Sea shore road at about -430 m, the
#: highest passes at about 5,800 m; beyond is an elevation in another unit (feet, cm) or a bad fix.
ELEVATION_RANGE_M = (-500.0, 9000.0)

#: name -> bound. Names are the keyword or column names the user gives.
BOUNDS: dict[str, Bound] = {
    # trip conditions (engine.Conditions and the scenario columns of simulate_batch)
    # a payload up to the heaviest road vehicle's curb mass (the vehicle file's own bound); 1e308 kg
    # overflowed the engine and 1e6 kg was simulated
    "payload_kg": Bound(0.0, 50_000.0, "kg", "a payload"),
    "soc0": Bound(0.0, 1.0, "", "an initial displayed SOC", percent=True),
    "temp_c": Bound(-60.0, 70.0, "C", "an ambient temperature"),
    "battery_temp_c": Bound(-60.0, 80.0, "C", "a battery temperature"),
    "slope_deg": Bound(-45.0, 45.0, "deg", "a slope", lo_inclusive=False, hi_inclusive=False),
    "wind_mps": Bound(-100.0, 100.0, "m/s", "a head-wind component"),
    "crr": Bound(0.0, 0.2, "", "a rolling-resistance coefficient"),
    # 100 kW: ten times the largest heater and A/C of a car (the log readers' bound); 1e308 W gave an
    # infinite energy
    "aux_extra_w": Bound(0.0, 100_000.0, "W", "an extra auxiliary load"),
    # road segments (predict_segments; the compiled check reads these through limits())
    "length_m": Bound(0.0, INF, "m", "a segment length"),
    "speed_kmh": Bound(0.0, 400.0, "km/h", "a segment speed", lo_inclusive=False),
    "grade_pct": Bound(-50.0, 50.0, "%", "a segment grade"),
    "stops": Bound(0.0, 1e9, "", "a stop count", hi_inclusive=False),
    "idle_s": Bound(0.0, INF, "s", "an idle time per stop"),
    "accel_mps2": Bound(0.0, 10.0, "m/s^2", "an acceleration", lo_inclusive=False),
    "decel_mps2": Bound(0.0, 10.0, "m/s^2", "a deceleration (magnitude)", lo_inclusive=False),
    "stop_idle_s": Bound(0.0, INF, "s", "an idle time per stop"),
    # trip prediction
    "style": Bound(0.7, 1.5, "", "a driving-style factor (eco .. aggressive)"),
    "reserve": Bound(0.0, 1.0, "", "a reserve SOC", hi_inclusive=False, percent=True),
    "confidence": Bound(0.5, 1.0, "", "a confidence level", hi_inclusive=False),
    "congestion": Bound(0.0, 1.0, "", "a congestion level (free flow .. heavy)"),
    "wind_from_deg": Bound(0.0, 360.0, "deg", "a compass bearing"),
    "wind_speed_mps": Bound(0.0, 60.0, "m/s", "a wind speed"),
    # vehicle changes of a sweep
    "battery_capacity_kwh": Bound(0.0, INF, "kWh", "a battery capacity", lo_inclusive=False),
    "cda_m2": Bound(0.0, INF, "m^2", "a drag area", lo_inclusive=False),
}


def check(name: str, value, where: str | None = None, error: type[EvEnergyError] = SimulationError, bound=None):
    """Raise ``error`` unless ``value`` is inside ``BOUNDS[name]`` (or ``bound``); returns ``value``.

    The message is one line: ``"{where} '{name}': expected {words and range with unit}, found {value}"``
    (``where`` None: ``"'{name}': ..."``).
    """
    b = bound if bound is not None else BOUNDS[name]
    try:
        good = bool(b.ok(value))
    except (TypeError, ValueError):
        good = False
    if not good:
        place = f"{where} '{name}'" if where else f"'{name}'"
        raise error(f"{place}: expected {b.expected}, found {b.found(value)}")
    return value


def check_column(
    name: str,
    values,
    where: str = "table",
    error: type[EvEnergyError] = SimulationError,
    allow_nan: bool = False,
    bound=None,
) -> None:
    """Raise ``error`` for the first row of ``values`` outside ``BOUNDS[name]``:
    ``"{where}, row {k}, column '{name}': expected ..., found ..."`` (``k`` 1-based). ``allow_nan``
    lets NaN (a default) through."""
    b = bound if bound is not None else BOUNDS[name]
    x = np.asarray(values, dtype=float)
    good = b.ok(x)
    if allow_nan:
        good = good | np.isnan(x)
    if not np.all(good):
        row = int(np.argmax(~good))
        raise error(f"{where}, row {row + 1}, column '{name}': expected {b.expected}, found {b.found(x[row])}")


def limits(names) -> np.ndarray:
    """``(len(names), 2)`` float array ``[lo, hi]`` of closed, finite intervals for compiled checks:
    ``lo <= x <= hi`` holds exactly where :meth:`Bound.ok` does, for every float64 ``x``. An exclusive
    end moves to the next float inside the range (no float lies between the two), an infinite end to
    the largest finite float (so infinities fail), and NaN fails every comparison. The compiled check
    then makes two comparisons per value and no branch on the inclusive flags."""
    big = np.finfo(np.float64).max
    rows = []
    for b in (BOUNDS[n] for n in names):
        lo = b.lo if b.lo_inclusive else np.nextafter(b.lo, np.inf)
        hi = b.hi if b.hi_inclusive else np.nextafter(b.hi, -np.inf)
        rows.append((min(max(lo, -big), big), min(max(hi, -big), big)))
    return np.array(rows, dtype=np.float64).reshape(-1, 2)


__all__ = [
    "INF",
    "TRACE_MAX_SPEED_MPS",
    "TRACE_MAX_SLOPE_RAD",
    "ELEVATION_RANGE_M",
    "Bound",
    "BOUNDS",
    "check",
    "check_column",
    "limits",
    "SIZE_LIMITS",
    "size_limit",
    "check_size",
]


# ------------------------------------------------------------------------------------------------
# sizes: estimated before anything is allocated

#: name -> (default limit, environment variable that overrides it, what is counted)
SIZE_LIMITS: dict[str, tuple[int, str, str]] = {
    "range_values": (100_000, "EVENERGY_MAX_RANGE_VALUES", "values in one range"),
    "scenarios": (50_000_000, "EVENERGY_MAX_SCENARIOS", "scenarios"),
    "trace_samples": (5_000_000, "EVENERGY_MAX_TRACE_SAMPLES", "samples in one trace"),
    "resampled_rows": (20_000_000, "EVENERGY_MAX_RESAMPLED_ROWS", "resampled rows"),
    # text inputs read whole: vehicle and grid TOML, column maps, JSON sidecars
    "text_bytes": (16 * 1024 * 1024, "EVENERGY_MAX_TEXT_BYTES", "bytes of text"),
}


def size_limit(name: str) -> int:
    """The limit of ``SIZE_LIMITS[name]``, or the whole number its environment variable gives."""
    import os

    default, env, _ = SIZE_LIMITS[name]
    raw = os.environ.get(env)
    if raw is None:
        return default
    try:
        value = int(float(raw))
    except ValueError:
        raise EvEnergyError(f"{env}: expected a whole number, found {raw!r}") from None
    if value <= 0:
        raise EvEnergyError(f"{env}: expected a positive whole number, found {raw!r}")
    return value


def check_size(name: str, estimate: float, where: str, error: type[EvEnergyError] = EvEnergyError) -> None:
    """Raise ``error`` when ``estimate`` (computed before allocating) exceeds the limit ``name``:
    ``"{where}: would make {estimate} {what}, more than the limit {limit} (set {ENV} to raise it)"``."""
    limit = size_limit(name)
    _, env, what = SIZE_LIMITS[name]
    if not (estimate <= limit):  # NaN included
        shown = f"{estimate:,.0f}" if math.isfinite(estimate) and estimate < 1e15 else f"{estimate:.3g}"
        raise error(f"{where}: would make {shown} {what}, more than the limit {limit:,} (set {env} to raise it)")
