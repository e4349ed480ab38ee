"""No import circle between modules: in each Rust crate (its top-level modules, a directory module
with its submodules counting as one) and in the Python package (every module, imports inside
functions included; ``if TYPE_CHECKING:`` imports, which never run, excluded).

The graphs are read from the source: Rust ``crate::a::…`` paths (``use`` or inline, ``super::``
resolved, ``#[cfg(test)]`` code and comments left out) and Python relative imports
(``from .x import y``: a dependency on ``x``, or on ``x.y`` if that is a module). The cycle search is
checked on a hand-made graph first, so that a broken search cannot pass the real ones."""

from __future__ import annotations

import ast
import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent
CRATES = sorted(p for p in (ROOT / "crates").iterdir() if (p / "src").is_dir())
PACKAGE = ROOT / "python" / "indiquad"


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one node (Tarjan), each sorted."""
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
    return sorted(found)


def rust_graph(crate: pathlib.Path) -> dict[str, set[str]]:
    """Top-level module → the top-level modules it names (``crate::m``, ``super::m``)."""
    src = crate / "src"
    graph: dict[str, set[str]] = {}
    for f in src.rglob("*.rs"):
        parts = f.relative_to(src).with_suffix("").parts
        top = parts[0]
        if top in ("lib", "main"):
            continue
        text = re.sub(r"//[^\n]*", "", f.read_text()).split("#[cfg(test)]")[0]
        names = set(re.findall(r"\bcrate::([a-z_0-9]+)", text))
        for group in re.findall(r"\buse crate::\{([^;]*)\};", text, re.S):
            names |= set(re.findall(r"(?:^|[{,])\s*([a-z_0-9]+)\b", group))
        if len(parts) == 2:  # super:: in a file directly under a directory module is crate::
            names |= set(re.findall(r"\bsuper::([a-z_0-9]+)", text))
        modules = {p.stem if p.is_file() else p.name for p in src.iterdir()} - {"lib", "main"}
        graph.setdefault(top, set()).update(n for n in names if n in modules and n != top)
    return graph


def _type_checking_lines(tree: ast.AST) -> set[int]:
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for child in node.body:
                lines.update(range(child.lineno, (child.end_lineno or child.lineno) + 1))
    return lines


def python_graph(package: pathlib.Path) -> dict[str, set[str]]:
    """Module (dotted, relative to the package; the package itself is ``""``) → modules it imports."""
    modules = {".".join(f.relative_to(package).with_suffix("").parts).removesuffix("__init__").rstrip(".")
               for f in [*package.rglob("*.py"), *package.rglob("*.pyi")]}  # .pyi: the native _core
    graph: dict[str, set[str]] = {}
    for f in package.rglob("*.py"):
        name = ".".join(f.relative_to(package).with_suffix("").parts).removesuffix("__init__").rstrip(".")
        is_pkg = f.name == "__init__.py"
        here = name.split(".") if name else []
        tree = ast.parse(f.read_text())
        skip = _type_checking_lines(tree)
        deps: set[str] = set()
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom) or node.lineno in skip:
                continue
            if node.level == 0:
                if node.module and (node.module == "indiquad" or node.module.startswith("indiquad.")):
                    base: list[str] = []
                    target = node.module.split(".")[1:]
                else:
                    continue
            else:
                pkg = here if is_pkg else here[:-1]
                base = pkg[: len(pkg) - (node.level - 1)]
                target = node.module.split(".") if node.module else []
            mod = ".".join(base + target)
            for alias in node.names:
                sub = ".".join(base + target + [alias.name])
                # A submodule imported by name (`from . import _core`) is a dependency on it
                # alone (its package is initialised first whatever imports it); any other name
                # is read from `mod` itself.
                deps.add(sub if sub in modules else mod)
        graph[name] = {d for d in deps if d in modules and d != name}
    return graph


def test_cycle_search_finds_a_known_circle() -> None:
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": {"f"}, "f": {"e"}, "g": set()}
    assert cycles(g) == [["a", "b", "c"], ["e", "f"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_the_graph_readers_see_real_edges() -> None:
    # Edges that must exist (so an empty graph cannot pass the tests below).
    sim = rust_graph(ROOT / "crates" / "indi-sim")
    assert {"options", "suite"} <= sim["sim"] and "options" in sim["suite"]
    core = rust_graph(ROOT / "crates" / "indi-core")
    assert "gains" in core["design"]
    py = python_graph(PACKAGE)
    assert {"_model", "controller", "errors"} <= py["simulation"]
    assert "plots" in py["simulation"]  # the lazy import inside Flight.plot
    assert "simulation" not in py["plots"]  # only under TYPE_CHECKING


@pytest.mark.parametrize("crate", CRATES, ids=lambda p: p.name)
def test_no_module_circle_in_rust_crate(crate: pathlib.Path) -> None:
    assert cycles(rust_graph(crate)) == []


def test_no_import_circle_in_the_python_package() -> None:
    assert cycles(python_graph(PACKAGE)) == []
