"""A FASTSim 3 battery-electric vehicle file (YAML) as a vehicle file of this project (TOML).

FASTSim (NREL's Future Automotive Systems Technology Simulator, version 3, https://github.com/NREL/fastsim)
describes a vehicle in YAML: ``chassis`` (drag, frontal area, rolling resistance, wheels, adhesion),
``pt_type.BEV`` (``res``: the battery; ``em``: the motor and inverter, whose efficiency is a curve over
the fraction of its rated output power; ``transmission``), the total ``mass_kilograms`` and the
auxiliary load ``pwr_aux_base_watts``. :func:`import_fastsim` reads such a file and writes a vehicle
TOML in which every key says where its value comes from:

* ``[FS] key`` - taken (or computed, the formula shown) from that key of the FASTSim file;
* ``[FS3.1]`` - what FASTSim 3.1 does with the file, observed in its simulation, not written in it;
* ``[AS]`` - an assumption of this importer where FASTSim has no such parameter (FASTSim limits the motor
  by power only, has no top speed, no cell tables); chosen so that it does not bind on the standard cycles.

The motor's efficiency goes to a speed x torque map (CSV, next to the TOML) evaluated on FASTSim's curve at
the output power of each point; regeneration takes the curve's first value, as FASTSim 3.1 does (it
evaluates the curve at a non-positive fraction when regenerating). FASTSim's thermal models (cabin, HVAC,
battery temperature) and its battery efficiency are not mapped: the file written has no HVAC load, and
energies compare at the battery terminals.

    evenergy vehicle import fastsim "2020 Chevrolet Bolt EV thrml.yaml" -o bolt.toml
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from evenergy.errors import VehicleFileError

MAX_SPEED_KMH = 150.0
"""[AS] top speed of an imported vehicle (FASTSim has none); above every standard cycle's 129 km/h."""
CORNER_SPEED_KMH = 30.0
"""[AS] the speed below which the motor is limited by torque: T_max = P_max / w(30 km/h)."""
GEAR_RATIO = 9.0
"""[AS] single reduction (FASTSim has no gear ratio; only the motor speed scale depends on it)."""
CELLS_SERIES = 96
"""[AS] cells in series (a 350 V class pack; FASTSim models the pack as one energy store)."""
CELL_NOMINAL_V = 3.65
"""[AS] nominal NMC cell voltage."""
MAP_SPEEDS = 57
MAP_TORQUES = 99

# [AS] a generic NMC cell: open-circuit voltage (V) over SOC x temperature, and the resistance (ohm) of a
# 78 Ah cell, scaled to the imported cell's capacity (the resistance does not enter terminal energies).
_OCV_SOC = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
_OCV_ROW = [3.30, 3.46, 3.54, 3.59, 3.63, 3.68, 3.75, 3.83, 3.92, 4.02, 4.16]
_OCV_SHIFT = [-0.02, -0.01, 0.0, 0.0]
_R_SOC = [0.0, 0.1, 0.2, 0.5, 0.8, 1.0]
_R_78AH = [
    [0.0050, 0.0040, 0.0034, 0.0032, 0.0033, 0.0035],
    [0.0025, 0.0020, 0.0017, 0.0016, 0.00165, 0.00175],
    [0.00125, 0.0010, 0.00085, 0.0008, 0.00083, 0.00088],
    [0.00105, 0.00085, 0.00073, 0.00068, 0.0007, 0.00075],
]
_TEMPS = [-20.0, 0.0, 25.0, 45.0]


@dataclass(frozen=True)
class ImportedVehicle:
    """The vehicle read from a FASTSim file: the values of the TOML (key -> (value, comment)) by table,
    and the motor map's rows."""

    name: str
    title: str
    tables: dict[str, list[tuple[str, object, str]]]
    motor_map: list[tuple[float, float, float]] = field(repr=False)
    motor_curve: tuple[list[float], list[float], str]


class _Reader:
    """Typed look-ups in the parsed YAML, each failure one error naming the file and the key."""

    def __init__(self, path: Path, data: Mapping[str, Any]) -> None:
        self.path = path
        self.data = data

    def get(self, dotted: str, required: bool = True) -> Any:
        node: Any = self.data
        for part in dotted.split("."):
            if not isinstance(node, Mapping) or part not in node:
                if required:
                    raise VehicleFileError(f"{self.path}, key '{dotted}': expected in a FASTSim 3 BEV file, not found")
                return None
            node = node[part]
        if node is None and required:
            raise VehicleFileError(f"{self.path}, key '{dotted}': expected a value, found none (~)")
        return node

    def number(self, dotted: str, lo: float, hi: float, required: bool = True) -> float | None:
        v = self.get(dotted, required)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise VehicleFileError(f"{self.path}, key '{dotted}': expected a number, found {v!r}")
        x = float(v)
        if not (math.isfinite(x) and lo <= x <= hi):
            raise VehicleFileError(f"{self.path}, key '{dotted}': expected a number in [{lo:g}, {hi:g}], found {v!r}")
        return x

    def req(self, dotted: str, lo: float, hi: float) -> float:
        x = self.number(dotted, lo, hi, True)
        assert x is not None
        return x

    def curve(self, dotted: str) -> tuple[list[float], list[float], str]:
        """A FASTSim 1-D interpolator (``data: {grid: [[x...]], values: [y...]}, strategy: ...``) or a
        constant, with its strategy: "linear", "lower", "higher" or "nearest" (FASTSim's ``Step``)."""
        node = self.get(dotted)
        if isinstance(node, (int, float)) and not isinstance(node, bool):
            return [0.0, 1.0], [float(node), float(node)], "linear"
        if isinstance(node, Mapping) and "Constant" in node:
            c = self.req(f"{dotted}.Constant", 0.01, 1.0)
            return [0.0, 1.0], [c, c], "linear"
        strategy = self.get(f"{dotted}.strategy", required=False)
        if strategy is None or strategy == "Linear":
            mode = "linear"
        elif isinstance(strategy, Mapping) and strategy.get("Step") in ("Lower", "Higher", "Nearest"):
            mode = str(strategy["Step"]).lower()
        else:
            raise VehicleFileError(
                f"{self.path}, key '{dotted}.strategy': expected Linear or Step (Lower, Higher, Nearest), "
                f"found {strategy!r}"
            )
        grid = self.get(f"{dotted}.data.grid")
        values = self.get(f"{dotted}.data.values")
        if (
            not isinstance(grid, Sequence)
            or len(grid) != 1
            or not isinstance(grid[0], Sequence)
            or not isinstance(values, Sequence)
        ):
            raise VehicleFileError(
                f"{self.path}, key '{dotted}': expected a one-dimensional curve (data.grid [[x...]], data.values [y...])"
            )
        xs, ys = list(grid[0]), list(values)
        ok = (
            len(xs) == len(ys) >= 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs + ys)
            and all(math.isfinite(float(v)) for v in xs + ys)
        )
        if not ok:
            raise VehicleFileError(
                f"{self.path}, key '{dotted}': expected as many finite grid points as values (at least 2), "
                f"found {len(xs)} and {len(ys)}"
            )
        fx, fy = [float(v) for v in xs], [float(v) for v in ys]
        if any(b <= a for a, b in zip(fx, fx[1:])):
            raise VehicleFileError(f"{self.path}, key '{dotted}.data.grid': expected increasing points")
        if not all(0.3 <= y <= 1.0 for y in fy):
            bad = next(y for y in fy if not 0.3 <= y <= 1.0)
            raise VehicleFileError(
                f"{self.path}, key '{dotted}.data.values': expected efficiencies in [0.3, 1], found {bad:g}"
            )
        return fx, fy, mode


def _interp(x: float, xs: list[float], ys: list[float], mode: str = "linear") -> float:
    """FASTSim's 1-D interpolation: linear, or a step taking the lower, higher or nearest grid point."""
    if x <= xs[0]:
        return ys[0]
    if x >= xs[-1]:
        return ys[-1]
    for i in range(1, len(xs)):
        if x < xs[i] or (x == xs[i] and mode != "lower"):
            if x == xs[i]:
                return ys[i]
            f = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            if mode == "lower":
                return ys[i - 1]
            if mode == "higher":
                return ys[i]
            if mode == "nearest":
                return ys[i] if f >= 0.5 else ys[i - 1]
            return ys[i - 1] + f * (ys[i] - ys[i - 1])
    return ys[-1]  # pragma: no cover


def slug(text: str) -> str:
    """A preset-style name: lower case, words joined by hyphens."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "fastsim-vehicle"


def read_fastsim(path: str | Path) -> ImportedVehicle:
    """Read a FASTSim 3 BEV YAML file into the values of a vehicle TOML (see the module's notes)."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise VehicleFileError(f"{path}: expected a UTF-8 YAML file, found byte at offset {exc.start}") from None
    except OSError as exc:
        raise VehicleFileError(f"{path}: expected a readable FASTSim file, found: {(exc.strerror or exc)}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        where = getattr(exc, "problem_mark", None)
        line = f" at line {where.line + 1}" if where is not None else ""
        raise VehicleFileError(f"{path}: expected valid YAML, found a syntax error{line}") from None
    if not isinstance(data, Mapping):
        raise VehicleFileError(f"{path}: expected a FASTSim vehicle (a YAML mapping), found {type(data).__name__}")
    r = _Reader(path, data)
    pt = r.get("pt_type")
    if not isinstance(pt, Mapping) or "BEV" not in pt:
        kinds = ", ".join(map(str, pt)) if isinstance(pt, Mapping) else repr(pt)
        raise VehicleFileError(f"{path}, key 'pt_type': expected a battery-electric vehicle (BEV), found {kinds}")

    title = str(r.get("name", required=False) or path.stem)
    mass = r.req("mass_kilograms", 100.0, 50_000.0) if r.get("mass_kilograms", False) is not None else None
    if mass is None:
        raise VehicleFileError(
            f"{path}, key 'mass_kilograms': expected the vehicle's total mass (FASTSim's derived mass), found none; "
            "load and save the file with FASTSim (Vehicle.from_file(...).to_file(...)) to fill it in"
        )
    cargo = r.number("chassis.cargo_mass_kilograms", 0.0, mass / 2, required=False) or 0.0
    cd = r.req("chassis.drag_coef", 0.01, 2.0)
    area = r.req("chassis.frontal_area_square_meters", 0.1, 20.0)
    crr = r.req("chassis.wheel_rr_coef", 0.0, 0.1)
    radius = r.req("chassis.wheel_radius_meters", 0.1, 1.5)
    inertia = r.number("chassis.wheel_inertia_kilogram_square_meters", 0.0, 1000.0, required=False) or 0.0
    n_wheels = r.number("chassis.num_wheels", 0, 64, required=False) or 4.0
    mu = r.number("chassis.wheel_fric_coef", 0.05, 1.5, required=False)
    p_motor = r.req("pt_type.BEV.em.pwr_out_max_watts", 1000.0, 2.0e6)
    fx, fy, mode = r.curve("pt_type.BEV.em.eff_interp_achieved")
    _, eta_tr_y, _ = r.curve("pt_type.BEV.transmission.eff_interp")
    eta_tr = sum(eta_tr_y) / len(eta_tr_y)
    e_j = r.req("pt_type.BEV.res.energy_capacity_joules", 3.6e6, 3.6e9)
    soc_min = r.number("pt_type.BEV.res.min_soc", 0.0, 0.99, required=False) or 0.0
    soc_max = r.number("pt_type.BEV.res.max_soc", 0.01, 1.0, required=False) or 1.0
    if soc_max <= soc_min:
        raise VehicleFileError(
            f"{path}, key 'pt_type.BEV.res.max_soc': expected above min_soc {soc_min:g}, found {soc_max:g}"
        )
    p_res = r.number("pt_type.BEV.res.pwr_out_max_watts", 1000.0, 1.0e8, required=False)
    aux = r.number("pwr_aux_base_watts", 0.0, 50_000.0, required=False)

    # derived values
    v_top = MAX_SPEED_KMH / 3.6
    w_max_rpm = v_top / radius * GEAR_RATIO * 60.0 / (2.0 * math.pi) * 1.01
    w_corner = CORNER_SPEED_KMH / 3.6 / radius * GEAR_RATIO
    t_max = p_motor / w_corner
    rmf = 1.0 + n_wheels * inertia / radius**2 / mass
    usable_kwh = e_j * (soc_max - soc_min) / 3.6e6
    cell_ah = e_j / 3600.0 / (CELLS_SERIES * CELL_NOMINAL_V)
    p_res_kw = (p_res if p_res is not None else max(2.0 * p_motor, 1.0e6)) / 1000.0
    regen_eta = fy[0]
    curve_txt = f"fraction {fx} -> efficiency {[round(y, 4) for y in fy]}, {mode}"

    # a step curve on the map's grid: this project resamples the map to a uniform grid and interpolates its
    # losses linearly, which cannot hold FASTSim's steps; each step's value is put at the middle of its
    # interval and the curve taken as linear between those points (the same mean over each interval)
    mx, my = fx, fy
    if mode in ("lower", "higher"):
        mids = [0.5 * (a + b) for a, b in zip(fx, fx[1:])]
        vals = fy[:-1] if mode == "lower" else fy[1:]
        mx, my = [fx[0], *mids, fx[-1]], [vals[0], *vals, fy[-1] if mode == "lower" else vals[-1]]
    motor_map: list[tuple[float, float, float]] = []
    w_step = w_max_rpm / (MAP_SPEEDS - 1)
    half = (MAP_TORQUES - 1) // 2
    for i in range(MAP_SPEEDS):
        rpm = i * w_step
        w = rpm * 2.0 * math.pi / 60.0
        for j in range(-half, half + 1):
            t = t_max * j / half
            if t < 0:
                eta = regen_eta
            else:
                eta = _interp(min(t * w, p_motor) / p_motor, mx, my, "linear" if mode != "nearest" else mode)
            motor_map.append((rpm, t, eta))

    fs = "[FS]"
    tables: dict[str, list[tuple[str, object, str]]] = {
        "body": [
            ("curb_mass_kg", mass - cargo, f"{fs} mass_kilograms {mass:g} less chassis.cargo_mass_kilograms {cargo:g}"),
            ("payload_kg", cargo, f"{fs} chassis.cargo_mass_kilograms (0 if absent): curb + payload = FASTSim's mass"),
            ("frontal_area_m2", area, f"{fs} chassis.frontal_area_square_meters"),
            ("drag_coefficient", cd, f"{fs} chassis.drag_coef"),
            ("wheel_radius_m", radius, f"{fs} chassis.wheel_radius_meters"),
            (
                "rotating_mass_factor",
                rmf,
                f"{fs} 1 + num_wheels {n_wheels:g} x wheel_inertia {inertia:g} kg*m^2 / r^2 / mass "
                "(FASTSim counts the wheels' inertia only)",
            ),
            ("max_speed_kmh", MAX_SPEED_KMH, "[AS] FASTSim has no top speed; above every standard cycle"),
            (
                "adhesion_coefficient",
                mu if mu is not None else 0.8,
                f"{fs} chassis.wheel_fric_coef" if mu is not None else "[AS] chassis.wheel_fric_coef absent",
            ),
            ("air_density_kg_m3", 1.2, "[FS3.1] the air density of FASTSim's simulation state at sea level"),
        ],
        "road_load": [("rolling_resistance_coefficient", crr, f"{fs} chassis.wheel_rr_coef")],
        "motor": [
            ("motor_max_power_kw", p_motor / 1000.0, f"{fs} pt_type.BEV.em.pwr_out_max_watts"),
            (
                "motor_max_torque_nm",
                t_max,
                f"[AS] FASTSim limits power only: P_max / w at {CORNER_SPEED_KMH:g} km/h through gear_ratio",
            ),
            (
                "motor_max_speed_rpm",
                w_max_rpm,
                f"[AS] {MAX_SPEED_KMH:g} km/h through gear_ratio on wheel_radius_m, +1 %",
            ),
            (
                "motor_efficiency_map_file",
                "",  # set by the writer: the CSV's name next to the TOML
                f"{fs} pt_type.BEV.em.eff_interp_achieved ({curve_txt}) at P = T w on a speed x torque grid; "
                f"[FS3.1] {regen_eta:g} (the curve's first point) when generating",
            ),
            ("motor_max_regen_power_kw", p_motor / 1000.0, f"{fs} the same pwr_out_max_watts in regeneration"),
            ("regen_fade_start_kmh", 0.0, "[FS3.1] FASTSim regenerates down to standstill"),
            ("regen_fade_full_kmh", 0.0, "[FS3.1]"),
        ],
        "driveline": [
            ("gear_ratio", GEAR_RATIO, "[AS] single reduction; FASTSim has no ratio (the map is scaled to it)"),
            (
                "driveline_efficiency",
                eta_tr,
                f"{fs} pt_type.BEV.transmission.eff_interp"
                + (" (constant)" if len(set(eta_tr_y)) == 1 else " (mean of its values)"),
            ),
        ],
        "battery": [
            (
                "battery_capacity_kwh",
                usable_kwh,
                f"{fs} res.energy_capacity_joules {e_j:g} x (max_soc {soc_max:g} - min_soc {soc_min:g}) / 3.6e6",
            ),
            ("battery_cells_series", CELLS_SERIES, "[AS] FASTSim models the pack as one energy store"),
            ("battery_cells_parallel", 1, "[AS]"),
            (
                "battery_cell_capacity_ah",
                cell_ah,
                f"{fs} res.energy_capacity_joules / 3600 / ({CELLS_SERIES} cells x {CELL_NOMINAL_V} V)",
            ),
            ("battery_cell_nominal_voltage_v", CELL_NOMINAL_V, "[AS] NMC cell"),
            ("battery_cell_voltage_min_v", 3.0, "[AS]"),
            ("battery_cell_voltage_max_v", 4.2, "[AS]"),
            ("battery_soc_max", soc_max, f"{fs} pt_type.BEV.res.max_soc"),
            (
                "battery_max_discharge_power_kw",
                p_res_kw,
                f"{fs} pt_type.BEV.res.pwr_out_max_watts" if p_res is not None else "[AS] no battery power limit given",
            ),
            (
                "battery_max_charge_power_kw",
                p_res_kw,
                f"{fs} pt_type.BEV.res.pwr_out_max_watts (FASTSim's limit holds both ways)"
                if p_res is not None
                else "[AS]",
            ),
        ],
        "auxiliary": [
            (
                "aux_base_load_w",
                aux if aux is not None else 0.0,
                f"{fs} pwr_aux_base_watts, drawn from the traction battery" if aux is not None else "[AS] none given",
            ),
            ("aux_dcdc_efficiency", 1.0, f"{fs} FASTSim's auxiliary load is already at the traction battery"),
            ("aux_lv_battery_efficiency", 1.0, f"{fs}"),
        ],
        "hvac": [
            ("hvac_comfort_low_c", 18.0, "[AS] unused: no HVAC power below"),
            ("hvac_comfort_high_c", 24.0, "[AS] unused"),
            (
                "hvac_heating_w_per_k",
                0.0,
                "[AS] FASTSim's thermal models (cabin, HVAC, battery temperature) are not mapped: no HVAC load",
            ),
            ("hvac_cooling_w_per_k", 0.0, "[AS] as above"),
            ("hvac_max_heating_w", 0.0, "[AS]"),
            ("hvac_max_cooling_w", 0.0, "[AS]"),
        ],
    }
    return ImportedVehicle(slug(title), title, tables, motor_map, (fx, fy, mode))


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(round(v, 9))
    s = str(v).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{s}"'


def render_toml(veh: ImportedVehicle, source: Path, map_name: str) -> str:
    """The vehicle file's text: every key with its value and the comment that says where it comes from."""
    lines = [
        f"# {veh.title}, imported from the FASTSim 3 vehicle file {source.name} by `evenergy vehicle import fastsim`.",
        "# Sources:",
        f"#  [FS]    FASTSim 3 (NREL, https://github.com/NREL/fastsim) vehicle file {source.name}: the key named",
        "#  [FS3.1] what FASTSim 3.1 does with the file in its simulation (not a key of the file)",
        "#  [AS]    an assumption of the importer where FASTSim has no such parameter",
        "# Not mapped: FASTSim's battery efficiency (energies compare at the battery terminals), its thermal",
        "# models (cabin, HVAC, battery temperature) and its battery power and SOC buffers.",
        f'name = "{veh.name}"',
        f'description = "{veh.title} (imported from FASTSim: {source.name})"',
        "",
    ]
    for table, rows in veh.tables.items():
        lines.append(f"[{table}]")
        for key, value, comment in rows:
            if key == "motor_efficiency_map_file":
                value = map_name
            lines.append(f"{key} = {_toml_value(value)}  # {comment}")
        lines.append("")
    cell_ah = next(float(str(v)) for k, v, _ in veh.tables["battery"] if k == "battery_cell_capacity_ah")
    scale = 78.0 / cell_ah
    lines += [
        "# Cell open-circuit voltage (V). [AS] a generic NMC curve around the 3.65 V nominal: it sets the current",
        "# and the battery's own losses, not the terminal energy.",
        "[battery_cell_ocv]",
        f"soc = {_OCV_SOC}",
        f"temperature_c = {_TEMPS}",
        "values = [",
        *[f"  {[round(v + d, 3) for v in _OCV_ROW]}," for d in _OCV_SHIFT],
        "]",
        "",
        f"# Cell internal resistance (ohm). [AS] 0.8 mOhm at 25 C mid-SOC for a 78 Ah cell, scaled by 78 Ah / {cell_ah:.1f} Ah,",
        "# rising at low SOC and in the cold.",
        "[battery_cell_resistance]",
        f"soc = {_R_SOC}",
        f"temperature_c = {_TEMPS}",
        "values = [",
        *[f"  {[round(v * scale, 7) for v in row]}," for row in _R_78AH],
        "]",
        "",
    ]
    return "\n".join(lines)


def render_map(veh: ImportedVehicle, source: Path) -> str:
    fx, fy, mode = veh.motor_curve
    how = {
        "linear": "linear between the points",
        "lower": "the value of the point below (FASTSim's Step: Lower)",
        "higher": "the value of the point above (FASTSim's Step: Higher)",
        "nearest": "the value of the nearest point (FASTSim's Step: Nearest)",
    }[mode]
    head = [
        f"# Motor-and-inverter efficiency of {veh.title} as FASTSim models it.",
        f"# Source: FASTSim 3 vehicle file {source.name}, pt_type.BEV.em.eff_interp_achieved: efficiency over the",
        "#   fraction of the rated output power,",
        f"#   fraction = {fx}",
        f"#   efficiency = {[round(y, 5) for y in fy]}",
        f"# Motoring (T >= 0): that curve at P = T w (clamped at the rated power), {how}.",
        f"# Generating (T < 0): a constant {fy[0]:.5g}, the curve's first point, as FASTSim 3.1 evaluates it when",
        "# regenerating.",
        "speed_rpm,torque_nm,efficiency",
    ]
    return "\n".join(head + [f"{w:.1f},{t:.4f},{e:.5f}" for w, t, e in veh.motor_map]) + "\n"


def import_fastsim(source: str | Path, out: str | Path, name: str | None = None) -> Path:
    """Write the vehicle TOML ``out`` (and its motor map ``<out stem>-motor.csv`` next to it) from the FASTSim 3
    BEV file ``source``; returns the TOML's path. The vehicle written is validated by loading it back.

    Raises :class:`~evenergy.errors.VehicleFileError` (one line naming the file and the key) for a file that
    is not a FASTSim BEV or holds a value out of range.
    """
    from evenergy._util.io import atomic_write_text
    from evenergy.vehicle.spec import load_vehicle_file

    source, out = Path(source), Path(out)
    if out.suffix.lower() != ".toml":
        raise VehicleFileError(f"{out}: expected a .toml path for the vehicle file, found '{out.suffix or 'none'}'")
    veh = read_fastsim(source)
    if name:
        veh = ImportedVehicle(slug(name), veh.title, veh.tables, veh.motor_map, veh.motor_curve)
    map_path = out.with_name(f"{out.stem}-motor.csv")
    atomic_write_text(map_path, render_map(veh, source))
    atomic_write_text(out, render_toml(veh, source, map_path.name))
    load_vehicle_file(out)  # what was written is a valid vehicle
    return out


__all__ = [
    "ImportedVehicle",
    "import_fastsim",
    "read_fastsim",
    "render_map",
    "render_toml",
    "slug",
]
