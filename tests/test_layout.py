"""The layers of the house, read from the source with ast (nothing is imported).

* nothing under ``affect/`` imports mujoco, dm_control or nicosim;
* the library never imports the command line (``nicosim.commands``, ``nicosim.cli``);
* no import cycles among the project's modules (module-level imports, ``TYPE_CHECKING``
  blocks included; imports inside functions are deliberate deferrals and are not counted).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("affect", "nicosim")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _sources() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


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


def _imports(path: Path, module: str, *, top_level_only: bool) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    found: set[str] = set()
    nodes = _top_level(tree.body) if top_level_only else ast.walk(tree)
    for node in nodes:
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.update(_imported(node, module, is_package))
    return found


def _top_level(body: list[ast.stmt]) -> list[ast.stmt]:
    """Statements run at import: the module body and its if/try/with blocks, not functions."""
    out: list[ast.stmt] = []
    for stmt in body:
        out.append(stmt)
        if isinstance(stmt, ast.If | ast.With):
            out += _top_level(stmt.body) + _top_level(getattr(stmt, "orelse", []))
        elif isinstance(stmt, ast.Try):
            out += _top_level(stmt.body) + _top_level(stmt.orelse) + _top_level(stmt.finalbody)
            for handler in stmt.handlers:
                out += _top_level(handler.body)
    return out


def _all_imports() -> dict[str, set[str]]:
    return {m: _imports(p, m, top_level_only=False) for m, p in _sources().items()}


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


def _graph() -> dict[str, set[str]]:
    sources = _sources()
    graph: dict[str, set[str]] = {}
    for module, path in sources.items():
        names = _imports(path, module, top_level_only=True)
        graph[module] = {n for n in names if n in sources and n != module}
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


def test_no_import_cycles() -> None:
    cycles = _cycles(_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)
