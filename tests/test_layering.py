"""python/tirering is layered one way: no import cycle among its modules.

Every import of every module is read with ``ast`` (module-level, function-level and
``if TYPE_CHECKING:`` imports alike) and resolved to the module it names: ``from . import
x`` to the submodule ``x`` where there is one, ``from .a import name`` to ``a``. Importing
``tirering.a.b`` from outside ``tirering.a`` also runs the package ``tirering.a``, so
that package is an edge too; the top package ``tirering`` (the public facade that
re-exports everything) is not.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "tirering"
ROOT = "tirering"


def _modules() -> dict[str, Path]:
    mods = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        mods[".".join(parts)] = path
    return mods


MODULES = _modules()


def _package_of(name: str) -> str:
    return name if MODULES[name].name == "__init__.py" else name.rsplit(".", 1)[0]


def _targets(name: str, node: ast.AST) -> list[str]:
    """The tirering modules an import statement names."""
    found: list[str] = []
    if isinstance(node, ast.Import):
        found += [a.name for a in node.names]
    elif isinstance(node, ast.ImportFrom):
        if node.level:
            base = _package_of(name).split(".")
            base = base[: len(base) - node.level + 1]
            parent = ".".join(base + ([node.module] if node.module else []))
        else:
            parent = node.module or ""
        for alias in node.names:
            sub = f"{parent}.{alias.name}"
            found.append(sub if sub in MODULES else parent)
    out = []
    for target in found:
        while target and target not in MODULES:  # `import tirering.a.b as c`, a name
            target = target.rpartition(".")[0]
        if not target.startswith(ROOT):
            continue
        out.append(target)
        pkg = target.rpartition(".")[0]  # the packages an import runs on the way down,
        while pkg and pkg != ROOT and not name.startswith(pkg + "."):  # unless inside one
            out.append(pkg)
            pkg = pkg.rpartition(".")[0]
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the tirering modules it imports (itself excluded)."""
    graph: dict[str, set[str]] = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        edges: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                edges.update(_targets(name, node))
        edges.discard(name)
        edges.discard(ROOT)
        graph[name] = edges
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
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
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_graph_reader_sees_every_kind_of_import():
    """The reader finds module-level, function-level and relative imports (checked on
    modules known to use each), so an empty cycle list means something."""
    g = import_graph()
    assert "tirering.montecarlo.dataset" in g["tirering.montecarlo.stats"]
    assert "tirering.casefile" in g["tirering.cli"]
    assert "tirering.plot" in g["tirering.montecarlo.stats"]  # a function-level import
    assert "tirering.montecarlo" in g["tirering.cli"]  # `from . import montecarlo`


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle():
    found = cycles(import_graph())
    assert not found, "import cycles among: " + "; ".join(", ".join(c) for c in found)


def test_plot_draws_what_it_is_given():
    """tirering.plot runs no solve: it imports no solver module, only the contact
    result type (the callers solve, e.g. benches/fit_examples.py for fit_curves)."""
    solvers = {"tirering.rolling", "tirering._tirering", "tirering.fit", "tirering._fit"}
    solvers |= {"tirering.identify", "tirering.modal", "tirering.montecarlo"}
    assert not import_graph()["tirering.plot"] & solvers
    tree = ast.parse((PACKAGE / "plot.py").read_text(encoding="utf-8"))
    names = {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module == "contact"
        for alias in node.names
    }
    assert names == {"ContactResult"}
