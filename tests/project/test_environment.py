"""Each environment variable is read in one place, the library writes none, and
``docs/environment.md`` lists every variable the code reads, with the file that reads it."""

from __future__ import annotations

import re
from collections import defaultdict
from pathlib import Path

from tests.support import ROOT

LIBRARY = ("affect", "nicosim")
DOC = ROOT / "docs" / "environment.md"

_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
# A read names its variable literally: os.environ.get("X"), os.getenv("X"), os.environ["X"]
# (not assigned), "X" in os.environ.
PY_READ = re.compile(
    rf"""os\.environ\.get\(\s*["']({_NAME})["']"""
    rf"""|os\.getenv\(\s*["']({_NAME})["']"""
    rf"""|os\.environ\[\s*["']({_NAME})["']\s*\](?!\s*=[^=])"""
    rf"""|["']({_NAME})["']\s+(?:not\s+)?in\s+os\.environ"""
)
# What else a line may do with the environment: copy it for a child process.
PY_COPY = re.compile(r"os\.environ\s*\||\{\*\*os\.environ|dict\(os\.environ\)")
PY_WRITE = re.compile(
    r"os\.environ\[[^\]]+\]\s*=(?!=)|os\.environ\.(?:setdefault|update|pop|clear)\("
    r"|del os\.environ|os\.(?:putenv|unsetenv)\("
)
RESTORES = {"nicosim/__init__.py"}
"""Puts back what gymnasium's import sets (a write that leaves the environment as it was)."""

SH_READ = re.compile(r"\$\{?#?([A-Z_][A-Z0-9_]*)")
SH_LOCAL = re.compile(r"^\s*([A-Z_][A-Z0-9_]*)=", re.MULTILINE)  # a script's own (no export)
SH_OWN = {"BASH_SOURCE"}


def _python_files() -> list[Path]:
    files = [p for top in LIBRARY for p in sorted((ROOT / top).rglob("*.py"))]
    return files + sorted((ROOT / "scripts").glob("*.py"))


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def python_reads() -> dict[str, list[str]]:
    """Variable -> the places (``file:line``) the Python code reads it."""
    reads: dict[str, list[str]] = defaultdict(list)
    for path in _python_files():
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for match in PY_READ.finditer(line):
                reads[next(g for g in match.groups() if g)].append(f"{_rel(path)}:{number}")
    return dict(reads)


def shell_reads() -> dict[str, set[str]]:
    """Variable -> the scripts that read it."""
    reads: dict[str, set[str]] = defaultdict(set)
    for path in sorted((ROOT / "scripts").glob("*.sh")):
        text = path.read_text(encoding="utf-8")
        local = set(SH_LOCAL.findall(text)) | SH_OWN
        for name in SH_READ.findall(text):
            if name not in local:
                reads[name].add(_rel(path))
    return dict(reads)


def test_every_use_of_the_environment_is_a_literal_read_or_a_copy() -> None:
    """So that the reads found here are all there are."""
    odd = []
    for path in _python_files():
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if ("os.environ" in line or "getenv" in line) and not (
                PY_READ.search(line) or PY_COPY.search(line) or _rel(path) in RESTORES
            ):
                odd.append(f"{_rel(path)}:{number}: {line.strip()}")
    assert odd == []


def test_each_variable_is_read_in_one_place() -> None:
    reads = python_reads()
    assert {"NICOSIM_CACHE", "NICOSIM_WEIGHTS", "XDG_CACHE_HOME", "MUJOCO_GL"} <= reads.keys()
    assert {name: places for name, places in reads.items() if len(places) != 1} == {}


def test_the_library_writes_no_variable() -> None:
    writes = [
        f"{_rel(path)}:{number}"
        for top in LIBRARY
        for path in sorted((ROOT / top).rglob("*.py"))
        if _rel(path) not in RESTORES
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if PY_WRITE.search(line)
    ]
    assert writes == []


def test_the_docs_list_every_variable_and_where_it_is_read() -> None:
    doc = DOC.read_text(encoding="utf-8")
    listed = set(re.findall(r"`([A-Z_][A-Z0-9_]*)`", doc))
    missing = (python_reads().keys() | shell_reads().keys()) - listed
    assert missing == set(), f"not in {_rel(DOC)}: {sorted(missing)}"
    rows = [line for line in doc.splitlines() if line.startswith("| `")]
    for name, places in python_reads().items():
        where = places[0].split(":")[0]
        row = next((r for r in rows if r.startswith(f"| `{name}`")), "")
        assert f"`{where}`" in row, f"{_rel(DOC)}: {name}'s row does not name {where}"


def test_the_checks_find_reads_writes_and_a_scripts_own_names() -> None:
    line = 'a = os.environ.get("A"); b = os.environ["B"]; os.environ["C"] = "1"; "D" in os.environ'
    assert [next(g for g in m.groups() if g) for m in PY_READ.finditer(line)] == ["A", "B", "D"]
    assert PY_WRITE.search('os.environ["C"] = "1"') and not PY_WRITE.search('os.environ["C"]')
    script = 'LIST=(a b)\nexport X="${X:-1}"\nfor v in "${LIST[@]}"; do echo "$HOME"; done\n'
    local = set(SH_LOCAL.findall(script))
    assert [n for n in SH_READ.findall(script) if n not in local] == ["X", "HOME"]
