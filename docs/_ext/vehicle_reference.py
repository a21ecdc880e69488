"""Sphinx extension: the vehicle-file reference generated from :class:`evenergy.vehicle.VehicleSpec`.

``.. vehicle-keys::`` writes one table row per field of the model: the key, the TOML table it is
written in, its unit (read from the key's suffix, the project's naming rule), the range the model
validates, the default (or *required*) and the field's description. A field added to ``VehicleSpec``
appears here at the next build; a key whose unit suffix is unknown fails the build, so the table cannot
silently lose a unit.
"""

from __future__ import annotations

from typing import Any

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from pydantic_core import PydanticUndefined
from sphinx.util.nodes import nested_parse_with_titles

# key suffix -> unit as printed (the longest suffix that matches wins)
UNITS = {
    "_kg_m3": "kg/m³",
    "_n_per_mps2": "N/(m/s)²",
    "_n_per_mps": "N/(m/s)",
    "_w_per_k": "W/K",
    "_kg": "kg",
    "_m2": "m²",
    "_m": "m",
    "_kmh": "km/h",
    "_rpm": "rpm",
    "_kw": "kW",
    "_kwh": "kWh",
    "_nm": "N·m",
    "_n": "N",
    "_ah": "Ah",
    "_v": "V",
    "_a": "A",
    "_w": "W",
    "_c": "°C",
}
# keys without a unit suffix: dimensionless quantities (or text), named here so that a new key needs a decision
DIMENSIONLESS = {
    "name": "text",
    "description": "text",
    "source_file": "text",
    "motor_efficiency_map_file": "path",
    "motor_loss_model": "text",
    "battery_cell_ocv": "V (cell table)",
    "battery_cell_resistance": "Ω (cell table)",
    "battery_cells_series": "count",
    "battery_cells_parallel": "count",
    "gear_ratio": "-",
    "driver_kp": "1/(m/s)",
    "driver_ki": "1/m",
    "battery_soc_max": "fraction 0-1",
    "charging_ac_soc": "fraction 0-1",
    "charging_dc_soc": "fraction 0-1",
    "charging_ac_power_kw": "kW",
    "charging_dc_power_kw": "kW",
    "charging_derate_temperature_c": "°C",
    "charging_derate_factor": "-",
}


def unit_of(key: str) -> str:
    """The unit of a vehicle-file key, from its suffix (or the table of dimensionless keys)."""
    if key in DIMENSIONLESS:
        return DIMENSIONLESS[key]
    for suffix in sorted(UNITS, key=len, reverse=True):
        if key.endswith(suffix):
            return UNITS[suffix]
    if key.endswith(("_coefficient", "_efficiency", "_share", "_factor")):
        return "-"
    raise ValueError(f"vehicle key {key!r}: no unit suffix and not listed as dimensionless in {__file__}")


def range_of(field: Any) -> str:
    """The bounds pydantic validates, as ``lo < x <= hi``."""
    lo, hi = "", ""
    for m in field.metadata:
        for attr, sym, side in (("gt", "<", "lo"), ("ge", "≤", "lo"), ("lt", "<", "hi"), ("le", "≤", "hi")):
            v = getattr(m, attr, None)
            if v is not None:
                if side == "lo":
                    lo = f"{v:g} {sym} "
                else:
                    hi = f" {sym} {v:g}"
    if field.annotation is not None and "list" in str(field.annotation):
        kind = "list"
    else:
        kind = "x"
    return f"{lo}{kind}{hi}" if (lo or hi) else ""


def default_of(field: Any) -> str:
    if field.default is PydanticUndefined and field.default_factory is None:
        return "*required*"
    if field.default is None:
        return "none"
    return f"``{field.default!r}``"


def rows() -> list[dict[str, str]]:
    """One dict per ``VehicleSpec`` field: key, table, unit, range, default, description."""
    from evenergy.vehicle.spec import VehicleSpec, _group

    out = []
    for key, f in VehicleSpec.model_fields.items():
        table = "top level" if key in ("name", "description", "source_file") else f"[{_group(key)}]"
        out.append(
            {
                "key": f"``{key}``",
                "table": table,
                "unit": unit_of(key),
                "range": range_of(f),
                "default": default_of(f),
                "description": (f.description or "").replace("\n", " "),
            }
        )
    return out


class VehicleKeys(Directive):
    has_content = False

    def run(self) -> list[nodes.Node]:
        lines = [
            ".. list-table:: Vehicle-file keys (generated from ``evenergy.vehicle.VehicleSpec``)",
            "   :header-rows: 1",
            "   :widths: 30 10 10 18 10 22",
            "",
            "   * - key",
            "     - table",
            "     - unit",
            "     - range",
            "     - default",
            "     - note",
        ]
        for r in rows():
            lines.append(f"   * - {r['key']}")
            for k in ("table", "unit", "range", "default", "description"):
                lines.append(f"     - {r[k] or ' '}")
        node = nodes.section()
        nested_parse_with_titles(self.state, StringList(lines, source="vehicle-keys"), node)
        return node.children


def setup(app: Any) -> dict[str, Any]:
    app.add_directive("vehicle-keys", VehicleKeys)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
