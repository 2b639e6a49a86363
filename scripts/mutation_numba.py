"""Mutation testing of numba-compiled functions, which mutmut leaves alone (it skips decorated
functions). Run by ``scripts/mutation.sh kernels-jit``; not part of CI.

Every ``@numba.njit`` function of the file is mutated, one change at a time, with the usual
operators: arithmetic (``+ -``, ``* /``), augmented assignments (``+= -=``), comparisons
(``< <=``, ``> >=``, ``== !=``), ``and``/``or``, ``not x`` -> ``x``, numbers (``n`` -> ``n + 1``).
Each mutant is written over the file in a scratch copy of the tree and the given tests run
against it with ``-x`` and ``NUMBA_DISABLE_JIT=1``: compiling every mutant would take minutes
each, and with the JIT off the same code runs as plain Python (the tests pass on it unchanged).
A mutant is killed when the tests fail or exceed the timeout.

Usage: ``python scripts/mutation_numba.py COPY FILE [pytest args...]`` with COPY a scratch copy
of the repository (it is changed) and FILE relative to it. Prints one JSON line (counts and
score) and each survivor as ``line: original -> mutant``.
"""

from __future__ import annotations

import ast
import copy
import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

_BIN = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult}
_CMP = {
    ast.Lt: ast.LtE,
    ast.LtE: ast.Lt,
    ast.Gt: ast.GtE,
    ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq,
    ast.NotEq: ast.Eq,
}
TIMEOUT_S = 300


def _jitted(fn: ast.FunctionDef) -> bool:
    for d in fn.decorator_list:
        target = d.func if isinstance(d, ast.Call) else d
        if isinstance(target, ast.Attribute) and target.attr in ("njit", "jit"):
            return True
    return False


def _sites(tree: ast.Module) -> Iterator[tuple[ast.AST, str]]:
    """(node, kind) of every mutable node inside the compiled functions (decorators excluded)."""
    for fn in tree.body:
        if not (isinstance(fn, ast.FunctionDef) and _jitted(fn)):
            continue
        for stmt in fn.body:
            for node in ast.walk(stmt):
                if isinstance(node, ast.BinOp) and type(node.op) in _BIN:
                    yield node, "binop"
                elif isinstance(node, ast.AugAssign) and type(node.op) in _BIN:
                    yield node, "augassign"
                elif isinstance(node, ast.Compare):
                    for i, op in enumerate(node.ops):
                        if type(op) in _CMP:
                            yield node, f"compare{i}"
                elif isinstance(node, ast.BoolOp):
                    yield node, "boolop"
                elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
                    yield node, "not"
                elif (
                    isinstance(node, ast.Constant)
                    and isinstance(node.value, int | float)
                    and not isinstance(node.value, bool)
                ):
                    yield node, "number"


def _mutate(node: ast.AST, kind: str) -> ast.AST:
    """A mutated copy of ``node``."""
    new = copy.deepcopy(node)
    if kind in ("binop", "augassign"):
        new.op = _BIN[type(node.op)]()  # type: ignore[attr-defined]
    elif kind.startswith("compare"):
        i = int(kind[len("compare") :])
        new.ops[i] = _CMP[type(node.ops[i])]()  # type: ignore[attr-defined]
    elif kind == "boolop":
        new.op = ast.Or() if isinstance(node.op, ast.And) else ast.And()  # type: ignore[attr-defined]
    elif kind == "not":
        return copy.deepcopy(node.operand)  # type: ignore[attr-defined]
    elif kind == "number":
        new.value = node.value + 1  # type: ignore[attr-defined]
    return new


class _Replace(ast.NodeTransformer):
    def __init__(self, target: ast.AST, replacement: ast.AST) -> None:
        self.target, self.replacement = target, replacement

    def visit(self, node: ast.AST) -> ast.AST:
        if node is self.target:
            return self.replacement
        return super().visit(node)


def _run(copy_root: Path, tests: list[str]) -> int:
    env = os.environ | {"NUMBA_DISABLE_JIT": "1", "PYTHONPATH": str(copy_root)}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    try:
        return subprocess.run(
            cmd, cwd=copy_root, env=env, capture_output=True, timeout=TIMEOUT_S
        ).returncode
    except subprocess.TimeoutExpired:
        return -1


def main() -> int:
    copy_root, rel, *tests = sys.argv[1:]
    root = Path(copy_root).resolve()
    target = root / rel
    source = target.read_text()
    tree = ast.parse(source)
    sites = list(_sites(tree))
    if _run(root, tests) != 0:
        print(f"mutation_numba: the tests fail on the unmutated {rel}", file=sys.stderr)
        return 2
    killed, survivors, t0 = 0, [], time.monotonic()
    try:
        for i, (node, kind) in enumerate(sites):
            mutant = _mutate(node, kind)
            # A fresh copy of the tree per mutant; its site is found again by position.
            tree_copy = copy.deepcopy(tree)
            site = list(_sites(tree_copy))[i][0]
            mutated = ast.unparse(_Replace(site, _mutate(site, kind)).visit(tree_copy))
            target.write_text(mutated)
            rc = _run(root, tests)
            if rc != 0:
                killed += 1
            else:
                survivors.append(
                    f"line {node.lineno}: {ast.unparse(node)}  ->  {ast.unparse(mutant)}"
                )
            print(
                f"\r{i + 1}/{len(sites)} killed {killed} ({time.monotonic() - t0:.0f} s)",
                end="",
                file=sys.stderr,
            )
    finally:
        target.write_text(source)
    print(file=sys.stderr)
    score = round(killed / len(sites), 3) if sites else None
    out = {"module": rel + " (numba-compiled functions)", "mutants": len(sites), "killed": killed}
    print(json.dumps(out | {"survived": len(survivors), "score": score}))
    for s in survivors:
        print(f"  survived: {s}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
