"""The package's structure: no module imports a module that imports it back.

The import graph is read from the source with :mod:`ast`, so it holds every
``import`` statement wherever it stands: at module level, inside functions
(lazy imports) and inside ``try`` blocks.  Only imports under
``if TYPE_CHECKING:`` are left out, as they never run.  Imports built from
strings at run time (``importlib.import_module``) cannot be seen.
"""

from __future__ import annotations

import ast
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
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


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
            base = base[:len(base) - (node.level - 1)]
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
            return chain[chain.index(nxt):]
        seen.add(nxt)
        node = nxt


def test_the_package_has_no_import_cycles():
    graph = import_graph()
    assert len(graph) > 30 and f"{PACKAGE}.bench.common" in graph
    found = cycles(graph)
    assert not found, "import cycles: " + "; ".join(" -> ".join(_path_in(graph, c)) for c in found)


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
    src = _package(tmp_path, {
        "__init__.py": "",
        "a.py": "from .b import f\n",
        "sub/__init__.py": "from .c import g  # a package importing its own module\n",
        "sub/c.py": "def g():\n    from ..a import f\n    return f\n",
        "b.py": "def f():\n    from .sub import c\n    return c\n",
        "d.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import f\n",
        "e.py": "import pkg.d\nfrom . import d\n",
    })
    graph = import_graph(src, "pkg")
    assert graph["pkg.a"] == {"pkg.b"} and graph["pkg.b"] == {"pkg.sub.c"}
    assert graph["pkg.sub.c"] == {"pkg.a"} and graph["pkg.sub"] == {"pkg.sub.c"}
    assert graph["pkg.d"] == set() and graph["pkg.e"] == {"pkg.d"}
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c"]]
    assert _path_in(graph, ["pkg.a", "pkg.b", "pkg.sub.c"]) == [
        "pkg.a", "pkg.b", "pkg.sub.c", "pkg.a"]
    # without the lazy import in c the graph is acyclic
    (src / "pkg" / "sub" / "c.py").write_text("def g():\n    return 1\n")
    assert cycles(import_graph(src, "pkg")) == []
