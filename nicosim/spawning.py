"""Whether a script may start worker processes: the ``if __name__ == "__main__":`` guard.

Worker processes are spawned (a replay's participants, :mod:`nicosim.replay.pool`; a study's
local Dask cluster, :mod:`nicosim.cluster`), and a spawned process first imports the parent's
main script again (as ``__mp_main__``) to find what was defined there. A script that calls
:func:`~nicosim.replay.run_replay` or :func:`~nicosim.study.execute.run_study` outside that
guard would call it again in every worker, which failed deep in a pool (a ``BrokenProcessPool``
around a worker's ``FolderInUse``, or Dask's "Nanny failed to start"). :func:`check_guarded`
refuses such a call in the parent, before any worker starts, with one sentence; a worker that
re-runs an unguarded script all the same (one the check cannot read) is refused by
:func:`refuse_in_reimported_main` at the call.
"""

from __future__ import annotations

import ast
import multiprocessing
import sys
from pathlib import Path
from types import FrameType, ModuleType

from nicosim.errors import InvalidInput

__all__ = ["check_guarded", "refuse_in_reimported_main", "unguarded_message"]


def unguarded_message(call: str) -> str:
    """The one sentence that says what to do."""
    return (
        f'put the {call}(...) call of your script under `if __name__ == "__main__":` '
        "(its worker processes import the script again, and would call it again)"
    )


def refuse_in_reimported_main(call: str) -> None:
    """Refuse ``call`` in a spawned process that is importing its parent's main script.

    Raises:
        InvalidInput: this is such a process (the script's call is not guarded).
    """
    # multiprocessing marks a spawned process as inheriting until the main script is imported.
    inheriting = getattr(multiprocessing.current_process(), "_inheriting", False)
    if multiprocessing.parent_process() is not None and inheriting:
        raise InvalidInput(unguarded_message(call))


def check_guarded(call: str) -> None:
    """Refuse ``call`` (about to spawn workers) from a main script's unguarded top level.

    The call is unguarded when the main script's top-level statement running it (the call
    itself, or a ``main()`` that leads to it) is not an ``if __name__ == "__main__":``. A
    call from anything else (a test, an interactive session, a function called later, a
    script that cannot be read) is let through.

    Raises:
        InvalidInput: the call is unguarded (before any worker process starts).
    """
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or not path or getattr(sys, "ps1", None) is not None:
        return  # interactive, or no script: spawned workers import nothing of it
    frame = _module_frame(main)
    if frame is None:
        return
    try:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError):
        return
    line = frame.f_lineno
    for stmt in tree.body:
        if stmt.lineno <= line <= (stmt.end_lineno or stmt.lineno):
            if not _is_main_guard(stmt):
                raise InvalidInput(unguarded_message(call))
            return


def _module_frame(main: ModuleType) -> FrameType | None:
    """The main script's top-level frame on the current call stack, if it is there."""
    frame: FrameType | None = sys._getframe(1)
    while frame is not None:
        if frame.f_code.co_name == "<module>" and frame.f_globals is vars(main):
            return frame
        frame = frame.f_back
    return None


def _is_main_guard(stmt: ast.stmt) -> bool:
    """``if __name__ == "__main__":`` (either way round)."""
    if not isinstance(stmt, ast.If) or not isinstance(stmt.test, ast.Compare):
        return False
    test = stmt.test
    if len(test.ops) != 1 or not isinstance(test.ops[0], ast.Eq):
        return False
    sides = [test.left, test.comparators[0]]
    names = [s for s in sides if isinstance(s, ast.Name) and s.id == "__name__"]
    texts = [s for s in sides if isinstance(s, ast.Constant) and s.value == "__main__"]
    return len(names) == 1 and len(texts) == 1
