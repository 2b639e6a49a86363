"""Exclusive OS locks: one replay per output folder, one build per cached model.

A lock is ``fcntl.flock`` on a lock file, so the kernel releases it when its process ends,
killed or not: there is no stale marker to clean up. The lock file holds the holder's pid,
for the message of whoever finds it taken. Lock files are never deleted (deleting one while
another process waits on it would let two processes hold "the" lock).
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Final

from nicosim.errors import NicosimError

__all__ = ["LOCK_FILE", "FolderInUse", "build_lock", "hold_folder"]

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
        InvalidInput: ``out`` is a file or cannot be created.
    """
    from affect.errors import InvalidInput, UnwritablePath
    from affect.io import make_folder

    key = out.resolve()
    if key in _HELD:
        yield
        return
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"--out {out} is a file, not a folder")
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
            if created and [p.name for p in out.iterdir()] == [LOCK_FILE]:
                (out / LOCK_FILE).unlink()  # a run that wrote nothing leaves no folder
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
