"""Every public name of the package has a docstring.

Read from the source with :mod:`ast`, so no module is imported.  A name is public when
it does not start with ``_`` and stands in a public module (one whose name, and whose
packages' names, do not start with ``_``; a package's ``__init__`` is the package
itself).  The names checked are module-level functions and classes, and the methods of
public classes (nested public classes too).  Overloads, property setters and deleters,
and dunder methods are left out: the implementation, the getter and the class carry
the documentation.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "dplusplus"


def _module_name(path: Path, src: Path) -> str | None:
    """The dotted name of the module at ``path``, or None when the module is private."""
    parts = list(path.relative_to(src).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    if any(part.startswith("_") for part in parts):
        return None
    return ".".join(parts)


def _decorator_names(node: ast.FunctionDef | ast.AsyncFunctionDef) -> list[str]:
    """The decorators' names as written, ``overload`` or ``x.setter``, calls unwrapped."""
    names = []
    for dec in node.decorator_list:
        target = dec.func if isinstance(dec, ast.Call) else dec
        names.append(ast.unparse(target))
    return names


def _skipped_function(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """Whether a function is left out: an overload, a setter or deleter, or a dunder."""
    if node.name.startswith("__") and node.name.endswith("__"):
        return True
    for name in _decorator_names(node):
        if name in {"overload", "typing.overload", "typing_extensions.overload"}:
            return True
        if name.endswith((".setter", ".deleter")):
            return True
    return False


def _undocumented(body: list[ast.stmt], prefix: str) -> list[str]:
    """The qualified names under ``body`` (a module's or a public class's) that are
    public and have no docstring."""
    out = []
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if node.name.startswith("_") or _skipped_function(node):
                continue
            if ast.get_docstring(node) is None:
                out.append(prefix + node.name)
        elif isinstance(node, ast.ClassDef):
            if node.name.startswith("_"):
                continue
            if ast.get_docstring(node) is None:
                out.append(prefix + node.name)
            out.extend(_undocumented(node.body, f"{prefix}{node.name}."))
        elif isinstance(node, ast.If):
            # Definitions chosen by a condition (a version check, TYPE_CHECKING) are
            # still the module's names.
            out.extend(_undocumented(node.body + node.orelse, prefix))
    return out


def undocumented_names(src: Path, package: str) -> list[str]:
    """Every public name of ``package`` under ``src`` without a docstring, as
    ``"module:qualified.name"``, in file order."""
    out = []
    for path in sorted((src / package).rglob("*.py")):
        module = _module_name(path, src)
        if module is None:
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
        out.extend(f"{module}:{name}" for name in _undocumented(tree.body, ""))
    return out


def test_public_names_have_docstrings():
    missing = undocumented_names(SRC, PACKAGE)
    assert not missing, f"{len(missing)} public names without a docstring:\n" + "\n".join(missing)


def test_checker_finds_what_it_should(tmp_path):
    # The checker on a small package of its own: what it reports and what it leaves out.
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("def top():\n    pass\n", encoding="utf-8")
    (pkg / "_private.py").write_text("def hidden():\n    pass\n", encoding="utf-8")
    (pkg / "sub" / "mod.py").write_text(
        "from typing import overload\n"
        "def documented():\n    '''Says what.'''\n"
        "def bare():\n    pass\n"
        "def _helper():\n    pass\n"
        "@overload\ndef over(x: int) -> int: ...\n"
        "def over(x):\n    '''Both forms.'''\n"
        "class Thing:\n"
        "    '''A thing.'''\n"
        "    def __init__(self):\n        pass\n"
        "    def method(self):\n        pass\n"
        "    @property\n    def value(self):\n        '''The value.'''\n"
        "    @value.setter\n    def value(self, v):\n        pass\n"
        "    class Inner:\n        pass\n"
        "class _Hidden:\n    def method(self):\n        pass\n",
        encoding="utf-8",
    )
    assert undocumented_names(tmp_path, "pkg") == [
        "pkg:top",
        "pkg.sub.mod:bare",
        "pkg.sub.mod:Thing.method",
        "pkg.sub.mod:Thing.Inner",
    ]
