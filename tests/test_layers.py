"""Architecture rules checked on the sources (ast): no package reads the engine's private state,
and no layer imports from a layer above it (ARCHITECTURE.md, "Where things live")."""
import ast
import pathlib

import pytest

import dembpm

PKG = pathlib.Path(dembpm.__file__).resolve().parent
ROOT = PKG.parent.parent
#: layer of each subpackage: a module may import only from its own layer or lower ones
LAYERS = {"layout": 0, "errors": 0, "provenance": 0, "_validate": 0, "_jit": 0, "_signals": 0, "physics": 1, "engine": 2, "io": 2, "data": 2,
          "granules": 3, "scenarios": 4, "calibration": 5, "reproduction": 6, "cli": 7}


def sources(*roots):
    for root in roots:
        for p in sorted(root.rglob("*.py")):
            yield p


def engine_fields() -> set:
    """The underscored attribute names of the engine's Simulation (its class and bases, and an
    instance)."""
    import numpy as np

    from dembpm.engine import Material, MaterialTable, Particles, Simulation
    sim = Simulation(Particles(np.zeros((1, 3)), [1e-3], [0]), MaterialTable((Material("m", 1e3, 1e7, 0.3),)),
                     dt=1e-7)
    names = {a for cls in Simulation.__mro__ if cls is not object for a in vars(cls) if a.startswith("_")}
    names |= {a for a in vars(sim) if a.startswith("_")}
    return {a for a in names if not a.startswith("__")}


FIELDS = engine_fields()


def private_engine_reads(path) -> list:
    """(line, attribute) of every ``obj._field`` (obj not ``self``) naming an engine field."""
    tree = ast.parse(pathlib.Path(path).read_text(encoding="utf-8"))
    return [(node.lineno, node.attr) for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and node.attr in FIELDS
            and not (isinstance(node.value, ast.Name) and node.value.id == "self")]


def outside_engine():
    for p in sources(PKG, ROOT / "benchmarks", ROOT / "examples", ROOT / "tests"):
        if (PKG / "engine") in p.parents or (ROOT / "tests" / "engine") in p.parents:
            continue
        yield p


def test_no_private_engine_state_read_outside_the_engine():
    bad = {str(p.relative_to(ROOT)): h for p in outside_engine() if (h := private_engine_reads(p))}
    assert not bad, f"underscored engine fields read outside dembpm/engine (and tests/engine): {bad}"


def test_the_checker_sees_a_private_read(tmp_path):
    """The rule above can fail: a file reading ``sim._x``, ``obj._ptab`` and ``obj._bundles`` (a
    method of Simulation's base Buffers) is reported."""
    f = tmp_path / "probe.py"
    f.write_text("def f(sim, obj):\n    return len(sim._x) + obj._ptab.shape[0] + len(obj._bundles())\n")
    assert sorted(a for _, a in private_engine_reads(f)) == ["_bundles", "_ptab", "_x"]


def layer_of(module: str):
    parts = module.split(".")
    if parts[0] != "dembpm" or len(parts) < 2:
        return None
    return LAYERS.get(parts[1])


def imports_of(path: pathlib.Path):
    mod = ".".join(path.relative_to(PKG.parent).with_suffix("").parts)
    pkg = mod.rsplit(".", 1)[0] if path.name != "__init__.py" else mod.rsplit(".", 1)[0]
    if path.name == "__init__.py":
        pkg = mod[:-len(".__init__")]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [target] if node.module else [f"{target}.{a.name}" for a in node.names]
            for t in names:
                yield node.lineno, t
        elif isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name


@pytest.mark.parametrize("path", [p for p in sources(PKG) if p.name != "__main__.py"],
                         ids=lambda p: str(p.relative_to(PKG)))
def test_no_upward_imports(path):
    own = layer_of(".".join(path.relative_to(PKG.parent).with_suffix("").parts))
    if own is None:
        return
    up = [(line, t) for line, t in imports_of(path) if (lt := layer_of(t)) is not None and lt > own]
    assert not up, f"{path.relative_to(PKG)} imports from a higher layer: {up}"


def module_name(path: pathlib.Path, root: pathlib.Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph(root: pathlib.Path) -> dict:
    """Module -> the package's modules it imports anywhere in its source (imports inside
    functions included: they hide a loop, they do not remove it)."""
    mods = {module_name(p, root): p for p in root.rglob("*.py")}
    graph = {}
    for mod, p in mods.items():
        pkg = mod if p.name == "__init__.py" else mod.rsplit(".", 1)[0]
        out = set()
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                base = pkg.split(".")[:len(pkg.split(".")) - (node.level - 1)] if node.level else []
                target = ".".join(base + ([node.module] if node.module else []))
                for a in node.names:
                    t = f"{target}.{a.name}"
                    out.add(t if t in mods else target)
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
        graph[mod] = sorted(t for t in out if t in mods and t != mod)
    return graph


def import_loops(graph: dict) -> list:
    """The strongly connected groups of more than one module (Tarjan)."""
    index, low, stack, on, loops = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                loops.append(sorted(group))

    for v in graph:
        if v not in index:
            visit(v)
    return loops


def test_no_import_loops():
    """No two modules of the package import each other, directly or round a loop (what both
    sides need lives in a module both import)."""
    assert import_loops(import_graph(PKG)) == []


def test_the_loop_finder_sees_a_loop_hidden_in_a_function(tmp_path):
    pkg = tmp_path / "probe"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import g\n\ndef f():\n    return g()\n")
    (pkg / "b.py").write_text("def g():\n    from .a import f\n    return f\n")
    (pkg / "c.py").write_text("from . import a\n")
    assert import_loops(import_graph(pkg)) == [["probe.a", "probe.b"]]
