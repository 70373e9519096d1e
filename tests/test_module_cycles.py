"""No two modules of the project import each other, directly or round a longer circle.

The graph has one node per module under ``src/`` and one edge per ``import`` statement
that names a module of the project, at any depth: function-level imports count, because an
import moved into a function still makes the two modules depend on each other. Two kinds
of import are left out, each for a reason:

* imports under ``if TYPE_CHECKING:``: they never run, they only name types for
  annotations (every module has ``from __future__ import annotations``);
* the lazy export tables of the packages' ``__init__.py`` (``_EXPORTS``): a package does
  not import its modules, it names where each public name is loaded from on first use. A
  ``from package import Name`` is an edge to the module that defines ``Name``.

``BACK_EDGES`` lists the few deliberate edges against the direction of the graph, with why.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PROJECT = ("stlrobust", "mudrive", "fixdrive_core")

# (importing module, imported module) -> why the edge stays
BACK_EDGES = {
    ("stlrobust.ast", "stlrobust.printer"): "str(node) is the printer's canonical text; the printer needs every node class",
    ("mudrive.ast", "mudrive.printer"): "str(program) is the printer's canonical text; the printer needs every node class",
    ("stlrobust.lawshape", "stlrobust.prefix"): (
        "every-prefix evaluation (prefix.py) hands law-shaped conjunctions to lawshape.py, which "
        "evaluates the other conjuncts with prefix.py's general evaluator"
    ),
}


def module_files(root: Path) -> dict[str, Path]:
    """Module name -> file, for every ``.py`` file under ``root``."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """The nodes inside the body of an ``if TYPE_CHECKING:`` (its ``else`` runs)."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(inner) for stmt in node.body for inner in ast.walk(stmt))
    return skip


def _lazy_exports(tree: ast.AST) -> dict[str, str]:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            if any(getattr(t, "id", "") == "_EXPORTS" for t in targets) and isinstance(node.value, ast.Dict):
                return {k.value: v.value for k, v in zip(node.value.keys, node.value.values) if isinstance(k, ast.Constant) and isinstance(v, ast.Constant)}
    return {}


def import_graph(root: Path = SRC) -> dict[str, dict[str, int]]:
    """Module -> {imported module of the project: line of the first such import}."""
    files = module_files(root)
    trees = {name: ast.parse(path.read_text(encoding="utf-8"), filename=str(path)) for name, path in files.items()}
    exports = {name: _lazy_exports(tree) for name, tree in trees.items() if files[name].name == "__init__.py"}

    def resolve(name: str) -> str | None:
        while name and name not in files:
            name = name.rpartition(".")[0]
        return name or None

    graph: dict[str, dict[str, int]] = {}
    for name, tree in trees.items():
        package = name if files[name].name == "__init__.py" else name.rpartition(".")[0]
        skip = _type_checking_nodes(tree)
        edges: dict[str, int] = {}

        def add(target: str | None, line: int) -> None:
            if target and target != name and target.split(".")[0] in PROJECT:
                edges.setdefault(target, line)

        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                for alias in node.names:
                    add(resolve(alias.name), node.lineno)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = package.split(".")
                    base = ".".join(parts[: len(parts) - node.level + 1] + ([node.module] if node.module else []))
                else:
                    base = node.module or ""
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    if sub in files:
                        add(sub, node.lineno)
                    elif alias.name in exports.get(base, {}):
                        add(resolve(exports[base][alias.name]), node.lineno)
                    else:
                        add(resolve(base), node.lineno)
        graph[name] = edges
    return graph


def cycles(graph: dict[str, dict[str, int]], allowed: dict[tuple[str, str], str] | None = None) -> list[list[str]]:
    """One circle of imports (``[a, b, ..., a]``) per strongly connected group of modules."""
    allowed = allowed or {}
    succ = {m: sorted(t for t in ts if (m, t) not in allowed and t in graph) for m, ts in graph.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    groups: list[set[str]] = []

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in succ[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.add(w)
                if w == v:
                    break
            if len(group) > 1:
                groups.append(group)

    for v in sorted(succ):
        if v not in index:
            visit(v)
    out = []
    for group in groups:
        start = min(group)
        # the shortest way round from ``start`` back to itself, inside the group
        paths = {start: [start]}
        frontier = [start]
        found = None
        while frontier and found is None:
            nxt = []
            for v in frontier:
                for w in succ[v]:
                    if w == start:
                        found = paths[v] + [start]
                        break
                    if w in group and w not in paths:
                        paths[w] = paths[v] + [w]
                        nxt.append(w)
                if found:
                    break
            frontier = nxt
        out.append(found)
    return sorted(out)


def describe(circle: list[str], graph: dict[str, dict[str, int]], root: Path = SRC) -> str:
    files = module_files(root)
    steps = [f"{files[a].relative_to(root).as_posix()}:{graph[a][b]} imports {b}" for a, b in zip(circle, circle[1:])]
    return " -> ".join(circle) + " (" + "; ".join(steps) + ")"


def test_no_two_modules_import_each_other() -> None:
    graph = import_graph()
    found = [describe(c, graph) for c in cycles(graph, BACK_EDGES)]
    assert found == [], "import circles:\n" + "\n".join(found)


def test_every_listed_back_edge_still_exists() -> None:
    graph = import_graph()
    assert [edge for edge in BACK_EDGES if edge[1] not in graph.get(edge[0], {})] == []


def test_the_cycle_check_sees_function_level_and_package_imports(tmp_path: Path) -> None:
    pkg = tmp_path / "fixdrive_core"
    (pkg / "sim").mkdir(parents=True)
    (pkg / "__init__.py").write_text("_EXPORTS = {'Thing': 'fixdrive_core.c'}\n", encoding="utf-8")
    (pkg / "a.py").write_text("from __future__ import annotations\nfrom . import b\n", encoding="utf-8")
    (pkg / "b.py").write_text("def f():\n    from fixdrive_core import Thing\n", encoding="utf-8")
    (pkg / "c.py").write_text("import fixdrive_core.a\n", encoding="utf-8")
    (pkg / "sim" / "__init__.py").write_text("", encoding="utf-8")
    (pkg / "sim" / "x.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .y import Y\n", encoding="utf-8"
    )
    (pkg / "sim" / "y.py").write_text("from ..sim import x\n", encoding="utf-8")
    graph = import_graph(tmp_path)
    assert graph["fixdrive_core.b"] == {"fixdrive_core.c": 2}  # through the lazy export table
    assert graph["fixdrive_core.sim.x"] == {}  # a TYPE_CHECKING import never runs
    assert graph["fixdrive_core.sim.y"] == {"fixdrive_core.sim.x": 1}
    found = cycles(graph)
    assert found == [["fixdrive_core.a", "fixdrive_core.b", "fixdrive_core.c", "fixdrive_core.a"]]
    assert describe(found[0], graph, tmp_path) == (
        "fixdrive_core.a -> fixdrive_core.b -> fixdrive_core.c -> fixdrive_core.a "
        "(fixdrive_core/a.py:2 imports fixdrive_core.b; fixdrive_core/b.py:2 imports fixdrive_core.c; "
        "fixdrive_core/c.py:1 imports fixdrive_core.a)"
    )
    assert cycles(graph, {("fixdrive_core.c", "fixdrive_core.a"): "test"}) == []
