"""Exclusive OS locks: one replay per output folder, one build per cached model; and what
made a folder (:func:`claim_folder`), so one command never writes into another's folder.

A lock is ``fcntl.flock`` on a lock file, so the kernel releases it when its process ends,
killed or not: there is no stale marker to clean up. The lock file holds the holder's pid,
for the message of whoever finds it taken. Lock files are never deleted (deleting one while
another process waits on it would let two processes hold "the" lock).

A command's output folder says what made it: ``.nicosim-folder`` (:data:`KIND_FILE`), a small
JSON document ``{"kind": "replay", "format": 1}`` written atomically when the command first
makes the folder. Any other command refuses the folder in one line
(:class:`~nicosim.errors.InvalidInput`), before changing anything in it. A folder made before
the marker existed is recognised by its files (:data:`SIGNS`).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Final

from nicosim.errors import InvalidInput, NicosimError

__all__ = [
    "KINDS",
    "KIND_FILE",
    "LOCK_FILE",
    "SIGNS",
    "FolderInUse",
    "build_lock",
    "check_folder_kind",
    "claim_folder",
    "folder_kind",
    "hold_folder",
]

KIND_FILE: Final = ".nicosim-folder"
"""In a command's output folder: what made it (``{"kind": ..., "format": 1}``)."""

KIND_FORMAT: Final = 1
"""The format of :data:`KIND_FILE`."""

KINDS: Final = {
    "replay": ("a replay", "nicosim replay"),
    "study": ("a study", "nicosim study"),
    "gallery": ("a face gallery", "nicosim demo"),
    "tuning": ("a tuning", "nicosim tune"),
}
"""Each kind of folder: how a message names it, and the command that makes it."""

SIGNS: Final = (
    ("study", ("study.json",)),
    ("replay", ("settings.json",)),
    ("gallery", ("gallery.png", "faces/happiness_leds.txt")),
    ("tuning", ("tune.journal", ".nicosim-tune.lock")),
)
"""How a folder made before :data:`KIND_FILE` existed is recognised: the first kind one of
whose files it holds (the names are those of ``nicosim.study.execute``, ``nicosim.replay.log``,
``nicosim.demo`` and ``nicosim.tune.run``, which this low layer does not import)."""

LOCK_FILE: Final = ".nicosim-replay.lock"
"""In a replay's (or a study's) output folder, held for its whole life."""

_HELD: dict[Path, int] = {}
"""Folders this process holds (a nested :func:`hold_folder` of the same folder is a no-op)."""


class FolderInUse(NicosimError):
    """Another process holds the lock of a replay's output folder."""


def _holder(fd: int) -> str:
    with contextlib.suppress(OSError, ValueError):
        pid = int(os.pread(fd, 32, 0).decode().strip() or "x")
        return f"process {pid}"
    return "another process"


def _take(fd: int) -> None:
    """Record this process as the holder (the lock is already taken)."""
    os.ftruncate(fd, 0)
    os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)


@contextlib.contextmanager
def hold_folder(out: Path) -> Iterator[None]:
    """Hold ``out``'s lock (creating the folder) until the block ends.

    Raises:
        FolderInUse: another process holds it; nothing in ``out`` was changed.
        InvalidInput: ``out`` is a file or cannot be created, or holds the output of a command
            other than a replay or a study (:func:`folder_kind`): nothing was changed.
    """
    from affect.errors import UnwritablePath
    from affect.io import make_folder

    key = out.resolve()
    if key in _HELD:
        yield
        return
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"--out {out} is a file, not a folder")
    _refuse_other(out, ("replay", "study"))  # before the lock file is made: nothing changed
    created = not out.exists()
    make_folder(out, "--out")  # one line naming the folder and why it cannot be made
    try:
        fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise UnwritablePath(f"cannot write into {out}: {exc.strerror}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise FolderInUse(
                f"{out} is in use by {_holder(fd)}, a replay or study still running: wait "
                "for it to end, or choose another --out folder"
            ) from None
        _take(fd)
        _HELD[key] = fd
        try:
            yield
        except BaseException:
            left = {p.name for p in out.iterdir()}
            if created and left <= {LOCK_FILE, KIND_FILE}:
                (out / KIND_FILE).unlink(missing_ok=True)  # a run that wrote nothing
                (out / LOCK_FILE).unlink()  # leaves no folder
                out.rmdir()
            raise
        finally:
            del _HELD[key]
    finally:
        os.close(fd)  # releases the lock


@contextlib.contextmanager
def build_lock(lock: Path, what: str) -> Iterator[None]:
    """Hold the build lock ``lock``, waiting (and saying so) while another process builds.

    Args:
        lock: the lock file (created beside the model it guards).
        what: the model, for the message, e.g. ``"the perception model into /cache/x"``.
    """
    lock.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(
                f"nicosim replay: waiting for {_holder(fd)}, which is building {what}; "
                "this replay then uses it",
                file=sys.stderr,
                flush=True,
            )
            fcntl.flock(fd, fcntl.LOCK_EX)
        _take(fd)
        yield
    finally:
        os.close(fd)


def folder_kind(out: Path) -> str | None:
    """What made the folder ``out``: its :data:`KIND_FILE`'s kind, else the kind its files
    show (:data:`SIGNS`); None for a missing or empty folder, or one no command made.

    Raises:
        InvalidInput: its :data:`KIND_FILE` is unreadable or names no known kind.
    """
    if not out.is_dir():
        return None
    marker = out / KIND_FILE
    if marker.is_file():
        try:
            kind = json.loads(marker.read_text()).get("kind")
        except (OSError, ValueError, AttributeError):
            kind = None
        if not isinstance(kind, str) or kind not in KINDS:
            raise InvalidInput(
                f'{marker}: not a nicosim folder marker (expected {{"kind": '
                f"{' | '.join(map(json.dumps, KINDS))}}}): remove it if {out} is yours"
            )
        return str(kind)
    return next((k for k, files in SIGNS if any((out / f).exists() for f in files)), None)


def check_folder_kind(out: Path, kind: str) -> None:
    """Refuse ``out`` when another command made it; change nothing.

    Args:
        out: the output folder (it need not exist).
        kind: the kind the caller makes (a key of :data:`KINDS`).

    Raises:
        InvalidInput: ``out`` holds another kind's output, in one line naming the folder,
            what made it and what to do.
    """
    _refuse_other(out, (kind,))


def _refuse_other(out: Path, kinds: tuple[str, ...]) -> None:
    """Raise :class:`InvalidInput` when ``out`` holds a kind's output not among ``kinds``."""
    made = folder_kind(out)
    if made is None or made in kinds:
        return
    what, by = KINDS[made]
    if len(kinds) == 1:
        mine, command = KINDS[kinds[0]]
        why = f"not {mine}: `{command}` does not write into it"
    else:
        why = "which no replay or study writes into"
    raise InvalidInput(
        f"--out {out} holds {what} (made by `{by}`), {why}; choose another --out folder"
    )


def claim_folder(out: Path, kind: str) -> Path:
    """Make ``out`` (if needed) a folder of ``kind``: refuse another kind's folder, and write
    :data:`KIND_FILE` (atomically) where it is missing.

    Returns:
        ``out``.

    Raises:
        InvalidInput: ``out`` holds another kind's output (nothing was changed), or is a file.
        UnwritablePath: ``out`` cannot be created or written.
    """
    from affect.io import make_folder, write_json

    if kind not in KINDS:
        raise ValueError(f"unknown folder kind {kind!r}")
    check_folder_kind(out, kind)
    make_folder(out, "--out")
    if not (out / KIND_FILE).is_file():
        write_json(out / KIND_FILE, {"kind": kind, "format": KIND_FORMAT})
    return out
