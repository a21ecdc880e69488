"""A segment energy table (:func:`evenergy.predict.segments.segment_energy_table`) as an ONNX model.

Routers that run their cost functions in an inference runtime (RouteE Compass loads its energy models
through ONNX Runtime, for instance) can take the table as a model: inputs ``speed_kmh`` [km/h],
``grade_pct`` [%] and ``temp_c`` [degC], three vectors of one length (float64); output
``consumption_wh_per_km`` [Wh/km] of that length. The graph is the trilinear interpolation of
:func:`~evenergy.predict.segments.interpolate_segment_energy`, clamped at the grid's edges, on any
increasing axes: each point's cell is found by counting the inner grid nodes at or below it (no search
operator is needed), and the eight corners are gathered from the table held as a constant. Its answer equals
the Python interpolation to rounding.

The model is written with the ``onnx`` package (``pip install evenergy[onnx]``); reading it needs only an
ONNX runtime. The vehicle, units and grid are in the model's metadata (``evenergy.segment_table``).
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd

from evenergy.errors import EvEnergyError

#: inputs of the model, in order, and their units
INPUTS = (("speed_kmh", "km/h"), ("grade_pct", "%"), ("temp_c", "degC"))
OUTPUT = ("consumption_wh_per_km", "Wh/km")
OPSET = 17


def _onnx():
    try:
        import onnx
    except ImportError:
        raise EvEnergyError(
            "an ONNX segment table needs the onnx package: pip install 'evenergy[onnx]' (or write .parquet)"
        ) from None
    return onnx


def table_cube(table: pd.DataFrame) -> tuple[list[np.ndarray], np.ndarray]:
    """The axes (speed, grade, temperature) of a segment table and its consumption as a cube over them."""
    cols = [c for c, _ in INPUTS]
    missing = [c for c in [*cols, OUTPUT[0]] if c not in table.columns]
    if missing:
        raise EvEnergyError(f"segment table: missing column(s) {', '.join(missing)}")
    axes = [np.unique(table[c].to_numpy(dtype=float)) for c in cols]
    shape = tuple(len(a) for a in axes)
    if int(np.prod(shape)) != len(table):
        raise EvEnergyError(f"segment table: {len(table)} rows are not a full grid of {' x '.join(map(str, shape))}")
    for c, a in zip(cols, axes):
        if len(a) < 2:
            raise EvEnergyError(
                f"segment table: the {c} axis needs at least 2 values for an ONNX model, found {len(a)}"
            )
    cube = table.sort_values(cols)[OUTPUT[0]].to_numpy(dtype=float)
    if not np.isfinite(cube).all():
        raise EvEnergyError("segment table: its consumption has non-finite values")
    return axes, cube.reshape(shape)


def segment_table_model(table: pd.DataFrame, metadata: dict | None = None):
    """The ONNX ``ModelProto`` that interpolates ``table`` (module docstring)."""
    onnx = _onnx()
    from onnx import TensorProto, helper, numpy_helper

    axes, cube = table_cube(table)
    nodes: list = []
    inits: list = []

    def const(name: str, value) -> str:
        arr = np.asarray(value)
        inits.append(numpy_helper.from_array(arr.astype(np.int64 if arr.dtype.kind in "iu" else np.float64), name))
        return name

    def op(kind: str, ins: list[str], out: str, **attrs) -> str:
        nodes.append(helper.make_node(kind, ins, [out], **attrs))
        return out

    const("one_i", np.array(1, dtype=np.int64))
    const("one_f", np.array(1.0))
    const("ax1", np.array([1], dtype=np.int64))
    idx, frac = [], []
    for (name, _), a in zip(INPUTS, axes):
        lo_c, hi_c = const(f"{name}_min", np.array(a[0])), const(f"{name}_max", np.array(a[-1]))
        x = op("Min", [op("Max", [name, lo_c], f"{name}_lo"), hi_c], f"{name}_c")
        # the cell: how many inner nodes lie at or below x (0 ... n - 2)
        inner = const(f"{name}_inner", a[1:-1].reshape(1, -1) if len(a) > 2 else np.full((1, 1), np.inf))
        ge = op("GreaterOrEqual", [op("Unsqueeze", [x, "ax1"], f"{name}_col"), inner], f"{name}_ge")
        k = op("ReduceSum", [op("Cast", [ge], f"{name}_gei", to=TensorProto.INT64), "ax1"], f"{name}_k", keepdims=0)
        nodes_ax = const(f"{name}_axis", a)
        a0 = op("Gather", [nodes_ax, k], f"{name}_a0")
        a1 = op("Gather", [nodes_ax, op("Add", [k, "one_i"], f"{name}_k1")], f"{name}_a1")
        f = op("Div", [op("Sub", [x, a0], f"{name}_dx"), op("Sub", [a1, a0], f"{name}_da")], f"{name}_f")
        idx.append(k)
        frac.append(f)
    _, ng, nt = cube.shape
    flat = const("cube", cube.ravel())
    terms = []
    for di in (0, 1):
        for dj in (0, 1):
            for dk in (0, 1):
                tag = f"{di}{dj}{dk}"
                ii = [
                    op("Add", [k, "one_i"], f"k{m}_{tag}") if d else k
                    for m, (k, d) in enumerate(zip(idx, (di, dj, dk)))
                ]
                ij = op(
                    "Add", [op("Mul", [ii[0], const(f"ng_{tag}", np.array(ng))], f"i_ng_{tag}"), ii[1]], f"ij_{tag}"
                )
                pos = op(
                    "Add", [op("Mul", [ij, const(f"nt_{tag}", np.array(nt))], f"ij_nt_{tag}"), ii[2]], f"pos_{tag}"
                )
                w = None
                for m, d in enumerate((di, dj, dk)):
                    wm = frac[m] if d else op("Sub", ["one_f", frac[m]], f"g{m}_{tag}")
                    w = wm if w is None else op("Mul", [w, wm], f"w{m}_{tag}")
                assert w is not None
                terms.append(op("Mul", [w, op("Gather", [flat, pos], f"v_{tag}")], f"t_{tag}"))
    acc = terms[0]
    for n, t in enumerate(terms[1:]):
        acc = op("Add", [acc, t], OUTPUT[0] if n == len(terms) - 2 else f"acc_{n}")
    graph = helper.make_graph(
        nodes,
        "evenergy_segment_table",
        [helper.make_tensor_value_info(n, TensorProto.DOUBLE, ["n"]) for n, _ in INPUTS],
        [helper.make_tensor_value_info(OUTPUT[0], TensorProto.DOUBLE, ["n"])],
        initializer=inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="evenergy")
    model.ir_version = 8  # readable by ONNX Runtime 1.12 and later
    meta = {
        "inputs": dict(INPUTS),
        "output": dict([OUTPUT]),
        "interpolation": "trilinear on the grid, clamped at its edges",
        "grid": {n: [float(a[0]), float(a[-1]), len(a)] for (n, _), a in zip(INPUTS, axes)},
        **(metadata or {}),
    }
    helper.set_model_props(model, {"evenergy.segment_table": json.dumps(meta, default=str)})
    onnx.checker.check_model(model)
    return model


__all__ = ["INPUTS", "OUTPUT", "OPSET", "segment_table_model", "table_cube"]
