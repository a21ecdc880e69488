"""The package's layering, checked on the source tree with ``ast``.

Every import counts, including those inside functions. Three rules:

(a) no module imports a private name (a leading underscore, module or attribute) from another
    sub-package of evenergy (``evenergy._util`` excepted; within one sub-package is fine);
(b) no import goes upward in the layer order below;
(c) no import cycle between modules.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

# Layer of each first-level part of ``evenergy`` (low to high). Parts on one level must not import
# each other in a cycle. ``__main__`` (``python -m evenergy``) sits on top.
LAYERS = {
    "errors": 0,
    "units": 0,
    "article": 0,
    "bounds": 0,
    "_util": 0,
    "vehicle": 1,
    "physics": 2,
    "cycles": 3,
    "engine": 4,
    "dataset": 5,
    "learn": 5,
    "realworld": 6,
    "predict": 7,
    "report": 8,
    "serve": 9,
    "web": 9,
    "distributed": 10,
    "cli": 11,
    "__main__": 12,
    "version": 0,
    # the package ``__init__``: the public face, re-exporting the entry points lazily; nothing inside
    # the package imports it
    "": 13,
}
PRIVATE_EXEMPT = {"_util"}


@dataclass(frozen=True)
class Import:
    source: str  # importing module, dotted
    target: str  # imported module, dotted (the deepest module the statement names)
    name: str | None  # the attribute taken from ``target`` (``from target import name``), if not a module
    line: int


def _is_private(part: str) -> bool:
    return part.startswith("_") and not (part.startswith("__") and part.endswith("__"))


def module_names(root: Path, package: str) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` file of ``package`` under ``root``."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve_from(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports_of(module: str, path: Path, modules: dict[str, Path], package: str) -> list[Import]:
    """All imports of ``package`` modules in one file, and attribute uses ``alias._private`` of an
    imported module (reported as ``from target import _private``).
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    found: list[Import] = []
    bound: dict[str, str] = {}  # local name -> module it names

    def inside(name: str) -> bool:
        return name == package or name.startswith(package + ".")

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if not inside(alias.name):
                    continue
                found.append(Import(module, alias.name, None, node.lineno))
                if alias.asname:
                    bound[alias.asname] = alias.name
                else:  # ``import evenergy.a.b`` binds ``evenergy``
                    bound[alias.name.split(".")[0]] = alias.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve_from(module, is_package, node)
            if not inside(target):
                continue
            for alias in node.names:
                full = f"{target}.{alias.name}"
                if full in modules:
                    found.append(Import(module, full, None, node.lineno))
                    bound[alias.asname or alias.name] = full
                else:
                    found.append(Import(module, target, alias.name, node.lineno))
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Attribute) and _is_private(node.attr)):
            continue
        parts, value = [], node.value
        while isinstance(value, ast.Attribute):
            parts.append(value.attr)
            value = value.value
        if not (isinstance(value, ast.Name) and value.id in bound):
            continue
        target = ".".join([bound[value.id], *reversed(parts)])
        if target in modules:  # ``alias._private`` or ``evenergy.a.b._private``
            found.append(Import(module, target, node.attr, node.lineno))
    return found


def _part(module: str, package: str) -> str:
    rest = module[len(package) + 1 :] if module != package else ""
    return rest.split(".")[0]


def check(root: Path, package: str = "evenergy", layers: dict[str, int] = LAYERS) -> list[str]:
    """Every violation of the three rules in ``root/package``, as readable lines."""
    modules = module_names(root, package)
    problems: list[str] = []
    graph: dict[str, set[str]] = {m: set() for m in modules}
    part_edges: set[tuple[str, str]] = set()
    for module, path in modules.items():
        where = f"{path.relative_to(root)}"
        src_part = _part(module, package)
        for imp in imports_of(module, path, modules, package):
            dst_part = _part(imp.target, package)
            shown = imp.target + (f".{imp.name}" if imp.name else "")
            line = f"{where}:{imp.line}"
            # (a) private names from another sub-package
            if dst_part != src_part and dst_part not in PRIVATE_EXEMPT:
                rest = imp.target.split(".")[1:] + ([imp.name] if imp.name else [])
                if any(_is_private(p) for p in rest):
                    problems.append(f"{line}: private name {shown} imported from another sub-package")
            # (b) upward imports
            if dst_part != src_part:
                if src_part not in layers or dst_part not in layers:
                    problems.append(f"{line}: {shown}: part without a layer ({src_part!r}, {dst_part!r})")
                elif layers[dst_part] > layers[src_part]:
                    problems.append(f"{line}: upward import of {shown} ({src_part or package} imports {dst_part})")
                elif layers[dst_part] == layers[src_part]:
                    part_edges.add((src_part, dst_part))
            if imp.target in modules and imp.target != module:
                graph[module].add(imp.target)
    for a, b in sorted(part_edges):
        if (b, a) in part_edges and a < b:
            problems.append(f"{package}.{a} and {package}.{b} (one layer) import each other")
    for cycle in find_cycles(graph):
        problems.append("import cycle: " + " -> ".join(cycle + [cycle[0]]))
    return problems


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []
    counter = [0]

    def connect(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                components.append(comp)

    for v in sorted(graph):
        if v not in index:
            connect(v)
    cycles = []
    for comp in components:
        members = set(comp)
        start = min(comp)
        # shortest path back to ``start`` inside the component (breadth first)
        prev = {start: None}
        queue = [start]
        cycle = None
        while queue and cycle is None:
            nxt = []
            for v in queue:
                for w in sorted(graph[v] & members):
                    if w == start:
                        path = [v]
                        while prev[path[-1]] is not None:
                            path.append(prev[path[-1]])
                        cycle = path[::-1]
                        break
                    if w not in prev:
                        prev[w] = v
                        nxt.append(w)
                if cycle:
                    break
            queue = nxt
        cycles.append(cycle or sorted(comp))
    return cycles


# --------------------------------------------------------------------------------------------------
# the checker itself, on small synthetic trees


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = tmp_path / "evenergy" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    for d in [p for p in (tmp_path / "evenergy").rglob("*") if p.is_dir()] + [tmp_path / "evenergy"]:
        (d / "__init__.py").touch()
    return tmp_path


def test_checker_accepts_a_clean_tree(tmp_path):
    root = _tree(
        tmp_path,
        {
            "vehicle/spec.py": "from evenergy._util.io import _atomic\nfrom evenergy import errors\n",
            "engine/sim.py": "from evenergy.vehicle.spec import load\nfrom evenergy.engine import _k\n",
            "engine/_k.py": "X = 1\n",
            "cli/app.py": "def f():\n    from evenergy.engine.sim import run\n",
            "errors.py": "",
            "_util/io.py": "def _atomic(): pass\n",
        },
    )
    assert check(root) == []


def test_checker_finds_private_names(tmp_path):
    root = _tree(
        tmp_path,
        {
            "vehicle/spec.py": "def _preset_path(): pass\n",
            "cli/app.py": (
                "def f():\n    from evenergy.vehicle.spec import _preset_path\n"
                "from evenergy.engine import _k\n"
                "from evenergy.vehicle import spec as s\ns._hidden()\n"
                "import evenergy.vehicle.spec\nevenergy.vehicle.spec._deep()\n"
            ),
            "engine/_k.py": "",
        },
    )
    problems = check(root)
    assert len(problems) == 4, problems
    assert all("private name" in p for p in problems)
    assert any("evenergy.vehicle.spec._deep" in p for p in problems)
    assert any("evenergy.vehicle.spec._preset_path" in p for p in problems)
    assert any("evenergy.engine._k" in p for p in problems)
    assert any("evenergy.vehicle.spec._hidden" in p for p in problems)


def test_checker_finds_upward_imports_and_cycles(tmp_path):
    root = _tree(
        tmp_path,
        {
            "cycles/synthetic.py": "def f():\n    from evenergy.engine.sim import Trace\n",
            "engine/sim.py": "from evenergy.cycles.synthetic import Cycle\n",
            "dataset/a.py": "from evenergy.learn import b\n",
            "learn/b.py": "import evenergy.dataset.a\n",
            "predict/x.py": "from evenergy.predict import y\n",
            "predict/y.py": "from evenergy.predict.x import z\n",
        },
    )
    problems = check(root)
    assert any("upward import of evenergy.engine.sim.Trace" in p for p in problems), problems
    assert any("dataset and evenergy.learn" in p for p in problems), problems
    cycles = [p for p in problems if p.startswith("import cycle")]
    assert len(cycles) == 3, cycles
    assert any("evenergy.predict.x -> evenergy.predict.y -> evenergy.predict.x" in p for p in cycles)


def test_checker_flags_a_part_without_a_layer(tmp_path):
    root = _tree(tmp_path, {"newpart/m.py": "from evenergy.cli import app\n", "cli/app.py": ""})
    assert any("without a layer" in p for p in check(root))


# --------------------------------------------------------------------------------------------------
# the real tree


def test_source_tree_follows_the_layers():
    problems = check(SRC)
    assert not problems, "\n" + "\n".join(problems)


def test_every_public_module_declares_all():
    """Every public module says what it exports (``__all__``), and every name it lists exists."""
    import importlib

    missing, unknown = [], []
    for name, path in module_names(SRC, "evenergy").items():
        parts = name.split(".")
        if any(_is_private(p) for p in parts) or parts[-1] == "__main__" or name == "evenergy":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        declared = any(
            isinstance(n, (ast.Assign, ast.AnnAssign))
            and any(
                getattr(t, "id", None) == "__all__" for t in (n.targets if isinstance(n, ast.Assign) else [n.target])
            )
            for n in tree.body
        )
        if not declared:
            missing.append(name)
            continue
        mod = importlib.import_module(name)
        unknown += [f"{name}.{x}" for x in mod.__all__ if not hasattr(mod, x)]
    assert not missing, f"modules without __all__: {missing}"
    assert not unknown, f"names in __all__ that the module does not define: {unknown}"
