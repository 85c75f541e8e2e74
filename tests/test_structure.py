"""The package's structure: no module imports a module that imports it back, and the
packages import only downward, in the order of :data:`LAYERS`.

The import graph is read from the source with :mod:`ast`, so it holds every
``import`` statement wherever it stands: at module level, inside functions
(lazy imports) and inside ``try`` blocks.  Only imports under
``if TYPE_CHECKING:`` are left out, as they never run.  Imports built from
strings at run time (``importlib.import_module``) cannot be seen.
"""

from __future__ import annotations

import ast
from itertools import pairwise
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "dplusplus"


def module_files(src: Path, package: str) -> dict[str, Path]:
    """``{dotted module name: file}`` for every module of ``package`` under ``src``."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _import_nodes(tree: ast.AST):
    """Every Import / ImportFrom node, except those under ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        stack.extend(ast.iter_child_nodes(node))


def imported_modules(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package's modules that module ``name`` (its file ``path``) imports.

    ``from X import y`` imports the module ``X.y`` when there is one, else ``X``
    itself.  A package's ``__init__`` that runs because one of its submodules is
    imported is not counted: it is not an import the importing module wrote.
    """
    is_package = path.name == "__init__.py"
    out = set()
    for node in _import_nodes(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in modules)
            continue
        if node.level:
            base = name.split(".") if is_package else name.split(".")[:-1]
            base = base[: len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        for alias in node.names:
            sub = f"{target}.{alias.name}"
            if sub in modules:
                out.add(sub)
            elif target in modules:
                out.add(target)
    out.discard(name)  # a module naming itself (e.g. a package's own __init__) is no cycle
    return out


def import_graph(src: Path = SRC, package: str = PACKAGE) -> dict[str, set[str]]:
    modules = module_files(src, package)
    return {name: imported_modules(name, path, modules) for name, path in modules.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        # iterative depth-first search: (node, iterator over its successors)
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, succ = work[-1]
            for nxt in succ:
                if nxt not in index:
                    index[nxt] = low[nxt] = counter
                    counter += 1
                    stack.append(nxt)
                    on_stack.add(nxt)
                    work.append((nxt, iter(sorted(graph.get(nxt, ())))))
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = []
                    while True:
                        m = stack.pop()
                        on_stack.discard(m)
                        comp.append(m)
                        if m == node:
                            break
                    if len(comp) > 1:
                        found.append(sorted(comp))
    return found


def _path_in(graph: dict[str, set[str]], comp: list[str]) -> list[str]:
    """One import chain around a component, for the failure message."""
    start, members = comp[0], set(comp)
    chain, seen, node = [start], {start}, start
    while True:
        nxt = next(m for m in sorted(graph[node]) if m in members)
        chain.append(nxt)
        if nxt in seen:
            return chain[chain.index(nxt) :]
        seen.add(nxt)
        node = nxt


def test_the_package_has_no_import_cycles():
    graph = import_graph()
    assert len(graph) > 30 and f"{PACKAGE}.bench.common" in graph
    found = cycles(graph)
    assert not found, "import cycles: " + "; ".join(" -> ".join(_path_in(graph, c)) for c in found)


#: The package's layers, lowest first: a package imports only packages of its own layer
#: or a lower one.  ``__init__`` is ``dplusplus/__init__.py`` itself (the version, the
#: lazily loaded public names); the others are the top-level subpackages and modules.
LAYERS: list[tuple[str, ...]] = [
    ("errors", "extras", "interrupts", "_numba_cache", "outputs"),
    ("__init__",),
    ("world",),  # the map, its moves, moving objects, motion models
    ("link",),  # the robot link: framing, messages, arq, faults, transport
    ("sensing",),
    ("planners",),  # with the warm-up of planners' and sensors' kernels
    ("navigation",),  # the one loop: navigator, Body protocol, result, frames, controls
    ("visualisation",),
    ("simulation",),  # the grid world's body, the Simulator, navigate(), scenarios
    ("robot",),  # the robot's side of the link: firmware, grid body
    ("physics",),  # the MuJoCo body behind the firmware's Body interface
    ("ros",),
    ("system",),  # host, robot-sim, simavr harness, embodied runs, experiments
    ("monitor",),
    ("bench",),
    ("demo",),
    ("report",),
    ("cli",),
]


def package_of(module: str, package: str = PACKAGE) -> str:
    """The top-level part of ``package`` that ``module`` belongs to (``__init__`` for the package)."""
    parts = module.split(".")
    assert parts[0] == package, module
    return parts[1] if len(parts) > 1 else "__init__"


def package_graph(graph: dict[str, set[str]], package: str = PACKAGE) -> dict[str, dict[str, set[str]]]:
    """``{package: {imported package: {"module -> module", ...}}}``, imports within a package left out.

    Every top-level part of ``package`` (including one that imports nothing) is a key.
    """
    out: dict[str, dict[str, set[str]]] = {package_of(m, package): {} for m in graph}
    for module, imported in graph.items():
        a = package_of(module, package)
        for other in imported:
            b = package_of(other, package)
            if a != b:
                out[a].setdefault(b, set()).add(f"{module} -> {other}")
    return out


def package_cycles(graph: dict[str, set[str]], package: str = PACKAGE) -> list[str]:
    """Each set of packages that import each other round: its members, then one chain around
    it with the module imports behind each step."""
    pkgs = package_graph(graph, package)
    simple = {a: set(bs) for a, bs in pkgs.items()}
    out = []
    for comp in cycles(simple):
        chain = _path_in(simple, comp)
        steps = ", ".join(min(pkgs[a][b]) for a, b in pairwise(chain))
        out.append(f"{{{', '.join(comp)}}}: " + " -> ".join(chain) + f" ({steps})")
    return out


def layer_violations(
    graph: dict[str, set[str]], layers: list[tuple[str, ...]], package: str = PACKAGE
) -> list[str]:
    """Every import of a package from a higher layer, as ``module (layer) imports module (layer)``."""
    level = {name: i for i, layer in enumerate(layers) for name in layer}
    out = []
    for module in sorted(graph):
        a = package_of(module, package)
        for other in sorted(graph[module]):
            b = package_of(other, package)
            if level[b] > level[a]:
                out.append(f"{module} (layer {a}) imports {other} (layer {b}, higher)")
    return out


def test_the_package_graph_has_no_cycle():
    found = package_cycles(import_graph())
    assert not found, "package import cycles: " + "; ".join(found)


def test_the_layers_name_every_package_once():
    named = [name for layer in LAYERS for name in layer]
    assert len(named) == len(set(named)), "a package in two layers"
    assert set(named) == set(package_graph(import_graph())), (
        "LAYERS must name exactly the top-level packages and modules: missing "
        f"{sorted(set(package_graph(import_graph())) - set(named))}, "
        f"gone {sorted(set(named) - set(package_graph(import_graph())))}"
    )


def test_packages_import_only_downward():
    found = layer_violations(import_graph(), LAYERS)
    assert not found, "imports against the layer order:\n" + "\n".join(found)


def test_the_bench_suites_share_common_and_import_no_suite_back():
    graph = import_graph()
    bench = f"{PACKAGE}.bench"
    assert graph[f"{bench}.common"] & {m for m in graph if m.startswith(bench)} == set()
    for suite in ("known", "growth", "cycle", "unknown", "mark_old"):
        assert f"{bench}.core" not in graph[f"{bench}.{suite}"], suite


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        p = tmp_path / "pkg" / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(text)
    return tmp_path


def test_a_lazy_import_cycle_is_found(tmp_path):
    src = _package(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "from .b import f\n",
            "sub/__init__.py": "from .c import g  # a package importing its own module\n",
            "sub/c.py": "def g():\n    from ..a import f\n    return f\n",
            "b.py": "def f():\n    from .sub import c\n    return c\n",
            "d.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import f\n",
            "e.py": "import pkg.d\nfrom . import d\n",
        },
    )
    graph = import_graph(src, "pkg")
    assert graph["pkg.a"] == {"pkg.b"} and graph["pkg.b"] == {"pkg.sub.c"}
    assert graph["pkg.sub.c"] == {"pkg.a"} and graph["pkg.sub"] == {"pkg.sub.c"}
    assert graph["pkg.d"] == set() and graph["pkg.e"] == {"pkg.d"}
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c"]]
    assert _path_in(graph, ["pkg.a", "pkg.b", "pkg.sub.c"]) == ["pkg.a", "pkg.b", "pkg.sub.c", "pkg.a"]
    # without the lazy import in c the graph is acyclic
    (src / "pkg" / "sub" / "c.py").write_text("def g():\n    return 1\n")
    assert cycles(import_graph(src, "pkg")) == []


def test_a_package_cycle_and_an_upward_import_are_named(tmp_path):
    src = _package(
        tmp_path,
        {
            "__init__.py": "from . import low\n",
            "low.py": "",
            "a/__init__.py": "",
            "a/x.py": "from ..b.y import f\n",
            "b/__init__.py": "",
            "b/y.py": "def f():\n    from ..a import x\n    return x\n",
            "c.py": "from .a import x\n",
        },
    )
    graph = import_graph(src, "pkg")
    assert cycles(graph) == [["pkg.a.x", "pkg.b.y"]]
    assert package_graph(graph, "pkg") == {
        "__init__": {"low": {"pkg -> pkg.low"}},
        "low": {},
        "a": {"b": {"pkg.a.x -> pkg.b.y"}},
        "b": {"a": {"pkg.b.y -> pkg.a.x"}},
        "c": {"a": {"pkg.c -> pkg.a.x"}},
    }
    assert package_cycles(graph, "pkg") == ["{a, b}: a -> b -> a (pkg.a.x -> pkg.b.y, pkg.b.y -> pkg.a.x)"]
    layers = [("low",), ("__init__",), ("a", "b"), ("c",)]
    assert layer_violations(graph, layers, "pkg") == []
    assert layer_violations(graph, [("low",), ("__init__",), ("a",), ("c",), ("b",)], "pkg") == [
        "pkg.a.x (layer a) imports pkg.b.y (layer b, higher)"
    ]
    # without b's lazy import of a the package graph is acyclic
    (src / "pkg" / "b" / "y.py").write_text("def f():\n    return 1\n")
    assert package_cycles(import_graph(src, "pkg"), "pkg") == []
