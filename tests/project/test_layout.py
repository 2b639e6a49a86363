"""The layers of the house, read from the source with ast (nothing is imported).

* nothing under ``affect/`` imports mujoco, dm_control or nicosim;
* the library never imports the command line (``nicosim.commands``, ``nicosim.cli``);
* no import cycles among the project's modules, counting every import: module-level ones,
  ``TYPE_CHECKING`` blocks and imports inside functions (a deferred import still ties the two
  modules together; deferring it only hides the circle).
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.support import ROOT

PACKAGES = ("affect", "nicosim")


def _module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _sources(root: Path = ROOT, packages: tuple[str, ...] = PACKAGES) -> dict[str, Path]:
    return {
        _module_name(p, root): p for pkg in packages for p in sorted((root / pkg).rglob("*.py"))
    }


def _imported(node: ast.Import | ast.ImportFrom, module: str, is_package: bool) -> list[str]:
    """The dotted names an import statement brings in (``from a import b`` gives a and a.b)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if node.level:  # relative: resolve against this module's package
        base = module.split(".") if is_package else module.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        prefix = ".".join([*base, node.module] if node.module else base)
    else:
        prefix = node.module or ""
    return [prefix, *(f"{prefix}.{alias.name}" for alias in node.names)]


def _imports(path: Path, module: str) -> set[str]:
    """Every module ``path`` imports, wherever the import stands (functions included)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.update(_imported(node, module, is_package))
    return found


def _all_imports() -> dict[str, set[str]]:
    return {m: _imports(p, m) for m, p in _sources().items()}


def _is_under(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def test_affect_never_imports_the_simulator_or_nicosim() -> None:
    banned = ("mujoco", "dm_control", "nicosim")
    bad = sorted(
        f"{module} imports {name}"
        for module, names in _all_imports().items()
        if _is_under(module, "affect")
        for name in names
        if any(_is_under(name, b) for b in banned)
    )
    assert not bad, "affect/ must stay below nicosim and the simulator:\n" + "\n".join(bad)


def test_the_library_never_imports_the_command_line() -> None:
    cli = ("nicosim.commands", "nicosim.cli")
    bad = sorted(
        f"{module} imports {name}"
        for module, names in _all_imports().items()
        if not any(_is_under(module, c) for c in cli)
        for name in names
        if any(_is_under(name, c) for c in cli)
    )
    assert not bad, "the library imports the CLI (the CLI is the top layer):\n" + "\n".join(bad)


def _graph(sources: dict[str, Path]) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {}
    for module, path in sources.items():
        graph[module] = {n for n in _imports(path, module) if n in sources and n != module}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _cycles(graph) == [["a", "b", "c"]]


def test_an_import_inside_a_function_closes_a_cycle(tmp_path: Path) -> None:
    """The circle the web layer had (``study.live`` <-> ``study.participant``): one side
    imported at the top, the other inside a function."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "live.py").write_text("from pkg.participant import Desk\n")
    (pkg / "participant.py").write_text(
        "class Desk: ...\n\n\ndef serve():\n    from pkg.live import LiveDesk\n"
    )
    (pkg / "other.py").write_text("def f():\n    import pkg.live\n")
    graph = _graph(_sources(tmp_path, ("pkg",)))
    assert _cycles(graph) == [["pkg.live", "pkg.participant"]]


def test_no_import_cycles() -> None:
    cycles = _cycles(_graph(_sources()))
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)
