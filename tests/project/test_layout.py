"""The layers of the house and the names of its rooms, read from the source with ast (nothing is
imported).

* nothing under ``affect/`` imports mujoco, dm_control or nicosim;
* the library never imports the command line (``nicosim.commands``, ``nicosim.cli``);
* nicosim's packages stand in the layers of :data:`LAYERS` and never import upwards, directly
  or through the modules of no layer;
* no import cycles among the project's modules, counting every import: module-level ones,
  ``TYPE_CHECKING`` blocks and imports inside functions (a deferred import still ties the two
  modules together; deferring it only hides the circle);
* one name, one meaning (issue 30): no module is named ``panels``, ``empathy`` is the affect
  chain's alone, and no two modules' names differ only by a plural.
"""

from __future__ import annotations

import ast
from collections import deque
from collections.abc import Callable
from pathlib import Path

from tests.support import ROOT

PACKAGES = ("affect", "nicosim")

LAYERS: tuple[tuple[str, ...], ...] = (
    ("nicosim.participants", "nicosim.cache", "nicosim.folders"),
    ("nicosim.replay",),
    ("nicosim.study", "nicosim.tune", "nicosim.web"),
    ("nicosim.commands", "nicosim.cli"),
)
"""nicosim's layers, bottom first: a package imports from its own layer and those below. The
rest of nicosim (the head, the eyes, the robot, rendering, training) is common ground that any
layer may use, but a climb through it counts (a ``cache -> training -> replay`` chain would be
one); ``affect`` is below all of it."""

KNOWN_CLIMBS: frozenset[tuple[str, str]] = frozenset()
"""Imports that still climb a layer, by (importer, imported) module: each to be removed."""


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


def _layer(module: str, layers: tuple[tuple[str, ...], ...] = LAYERS) -> int | None:
    """The index of ``module``'s layer, or None for a module of no layer."""
    for i, layer in enumerate(layers):
        if any(_is_under(module, package) for package in layer):
            return i
    return None


def _climbs(
    graph: dict[str, set[str]],
    layer_of: Callable[[str], int | None],
    allowed: frozenset[tuple[str, str]] = frozenset(),
) -> list[str]:
    """Every way a module of a layer reaches one of a higher layer: by a direct import, or
    through modules of no layer; each as ``a -> ... -> b``. An ``allowed`` (importer, imported)
    import is not followed."""
    found = []
    for start in sorted(graph):
        own = layer_of(start)
        if own is None:
            continue
        came_from: dict[str, str] = {}
        queue = deque([start])
        while queue:
            v = queue.popleft()
            for w in sorted(graph[v]):
                if w == start or w in came_from or (v, w) in allowed:
                    continue
                came_from[w] = v
                above = layer_of(w)
                if above is None:
                    queue.append(w)  # common ground: follow it
                elif above > own:
                    path = [w]
                    while path[-1] != start:
                        path.append(came_from[path[-1]])
                    found.append(" -> ".join(reversed(path)))
    return found


def test_the_layer_check_sees_a_climb_through_common_ground() -> None:
    layers = (("low",), ("high",))
    graph = {
        "low.a": {"shared.x"},
        "shared.x": {"high.b"},  # low.a climbs through the common ground
        "low.c": {"high.b"},  # a direct climb, allowed below
        "high.b": {"low.c", "shared.x"},  # downhill
    }
    found = _climbs(graph, lambda m: _layer(m, layers), frozenset({("low.c", "high.b")}))
    assert found == ["low.a -> shared.x -> high.b"]


def test_packages_never_import_from_a_higher_layer() -> None:
    """Counting every import (functions and ``TYPE_CHECKING`` blocks included): the
    participants, the caches and the folder lock under the replay; the replay under the
    population study, the tuner and the browser; the command line over all of them."""
    sources = _sources()
    missing = [p for layer in LAYERS for p in layer if p not in sources]
    assert not missing, f"LAYERS names packages that are not there: {missing}"
    graph = _graph(sources)
    climbs = _climbs(graph, _layer, KNOWN_CLIMBS)
    assert not climbs, "imports that climb a layer (see LAYERS):\n" + "\n".join(climbs)
    stale = sorted(f"{a} -> {b}" for a, b in KNOWN_CLIMBS if b not in graph.get(a, set()))
    assert not stale, f"no longer imported, take them out of KNOWN_CLIMBS: {stale}"


def _stems(sources: dict[str, Path]) -> dict[str, list[str]]:
    """The modules by their last name (a package by its folder's)."""
    stems: dict[str, list[str]] = {}
    for module in sorted(sources):
        stems.setdefault(module.rsplit(".", 1)[-1], []).append(module)
    return stems


def _plural_pairs(stems: dict[str, list[str]]) -> set[tuple[str, str]]:
    """The (singular, plural) names that are both modules' (``user``/``users``,
    ``study``/``studies``, ``process``/``processes``)."""
    pairs = set()
    for stem in stems:
        plurals = {stem + "s", stem + "es"} | ({stem[:-1] + "ies"} if stem.endswith("y") else set())
        pairs |= {(stem, p) for p in plurals if p in stems}
    return pairs


KNOWN_PLURALS: frozenset[tuple[str, str]] = frozenset()
"""Names that differ only by a plural, allowed (none: issue 30, item 3 renamed the last)."""


def test_the_plural_check_sees_a_plural() -> None:
    names = ["recording", "recordings", "user", "users", "study", "studies", "run"]
    pairs = _plural_pairs({name: [name] for name in names})
    assert pairs == {("recording", "recordings"), ("user", "users"), ("study", "studies")}


def test_one_name_one_meaning() -> None:
    """No ``panels`` (four meanings once: the firmware's routing, the video's layout, the LED
    panels, an annotator's), ``empathy`` only for the affect chain (``affect.empathy``), and no
    two names that differ only by a plural (``recording``/``recordings`` were two modules)."""
    stems = _stems(_sources())
    assert not [m for s in ("panel", "panels") for m in stems.get(s, [])]
    assert all(_is_under(m, "affect") for m in stems.get("empathy", [])), stems["empathy"]
    plurals = _plural_pairs(stems)
    new = sorted(f"{stems[a]} / {stems[b]}" for a, b in plurals - KNOWN_PLURALS)
    assert not new, "names that differ only by a plural:\n" + "\n".join(new)
    stale = sorted(KNOWN_PLURALS - plurals)
    assert not stale, f"renamed, take them out of KNOWN_PLURALS: {stale}"
