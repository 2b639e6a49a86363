"""Safe, atomic persistence shared by every saved component (GWR, MCCNN, DDPG, buffers).

Files are written to a temporary sibling and renamed into place, so a crash at any moment
leaves either the old file or the new one, never half of one. Loading never unpickles:
``.npz`` archives are read with ``allow_pickle=False`` and torch checkpoints with
``weights_only=True`` (:func:`load_torch`, which names a file that is no torch file with what
was expected). Every saved file carries a ``format`` name and a ``version``. The folders they
go into are made by :func:`make_folder`, whose refusal names the folder and why.

Format names have one style, ``nicosim.<what>`` in snake case (``nicosim.gwr``,
``nicosim.ddpg``, ...): under ``__format__``/``__version__`` in an ``.npz`` archive, under
``format``/``version`` in a torch checkpoint or a JSON document. Files written before the names
were unified carry the older spellings of :data:`LEGACY_FORMATS`; :func:`same_format` accepts
them, so they still load.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import threading
import zipfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import IO, Any, Final

import numpy as np
import numpy.typing as npt

from affect.errors import InvalidInput, UnwritablePath

__all__ = [
    "LEGACY_FORMATS",
    "SaveFileError",
    "atomic_write",
    "load_npz",
    "load_torch",
    "make_folder",
    "read_json",
    "same_format",
    "save_npz",
    "write_json",
]


class SaveFileError(InvalidInput):
    """A saved file is missing, truncated, corrupt, of another format or of another version."""


def _umask() -> int:
    """The process's umask, read without changing it where the kernel says (Linux 4.7+)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)  # elsewhere: set and restore (a short race with other threads)
    os.umask(mask)
    return mask


LEGACY_FORMATS: Final[dict[str, str]] = {
    "affect.expression.ddpg": "nicosim.ddpg",
    "affect.expression.replay_buffer": "nicosim.replay_buffer",
    "affect.moods": "nicosim.moods",
    "nicosim-mccnn": "nicosim.mccnn",
    "nicosim-clip-inputs": "nicosim.clip_inputs",
    "nicosim-clip-encoding": "nicosim.clip_encoding",
    "nicosim-synthetic-actors": "nicosim.synthetic_actors",
    "nicosim.train_expression.progress": "nicosim.expression_progress",
    "nicosim.replay.progress": "nicosim.replay_progress",
}
"""Format names as files written before version 0.2 spell them -> today's name."""


# numpy parses each array's header with ``ast``; CPython 3.11's parser is not safe to run from
# several threads at once ("SystemError: AST constructor recursion depth mismatch", seen in
# the front-end's two reader threads), so archives are read one at a time.
_NPY_HEADER_LOCK = threading.Lock()


def same_format(found: object, expected: str) -> bool:
    """Whether a file's format tag ``found`` names the format ``expected`` (old names too)."""
    return isinstance(found, str) and LEGACY_FORMATS.get(found, found) == expected


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``path``; on success fsync it and rename it over ``path``.

    The file gets the permissions a plain ``open`` would give it (0666 less the umask, so
    colleagues and a web server can read results), not the temporary file's private 0600.
    On any exception the temporary file is removed and ``path`` is left untouched.

    Raises:
        UnwritablePath: the folder does not exist or is not writable, or ``path`` is a folder
            (the message names the path).
    """
    target = Path(path)
    folder = target.parent
    if not folder.is_dir():
        raise UnwritablePath(f"cannot write {target}: folder {folder} does not exist")
    if target.is_dir():
        raise UnwritablePath(f"cannot write {target}: it is a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise UnwritablePath(f"cannot write {target}: folder {folder} is not writable") from exc
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        encoding = None if "b" in mode else "utf-8"  # text (a story) in any language
        with os.fdopen(fd, mode, encoding=encoding) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        Path(tmp).replace(target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            Path(tmp).unlink()
        raise


def make_folder(path: str | os.PathLike[str], what: str = "folder") -> Path:
    """Create the folder ``path`` (and its parents) unless it exists; return it.

    Args:
        path: the folder.
        what: how the message names it (an option, ``"--out"``, or ``"folder"``).

    Raises:
        UnwritablePath: it is a file, or the file system refuses it (read-only, no
            permission, a parent that is a file or cannot hold folders, like ``/proc``); the
            message names the path and why, nothing is created.
    """
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise UnwritablePath(f"{what} {folder} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        inside = next((p for p in folder.absolute().parents if p.is_dir()), None)
        raise UnwritablePath(
            f"cannot create {what} {folder}: {exc.strerror or exc} (in {inside})"
        ) from None
    return folder


def load_torch(path: str | os.PathLike[str], what: str, expected: str) -> Any:
    """Read a torch file (``weights_only``: nothing but tensors and plain types is unpickled).

    Args:
        path: the file.
        what: what it should be, for the message (``"DDPG checkpoint"``).
        expected: which file that is, for the message (``"the agent.pt that nicosim train
            expression writes"``).

    Raises:
        SaveFileError: missing, or not a torch file at all; the message names the file and
            what was expected (torch's own exception for a stranger's bytes, an
            ``IndexError: pop from empty list`` of its unpickler, say, is chained, not shown).
    """
    import torch

    p = Path(path)
    if not p.is_file():
        raise SaveFileError(f"{p}: no such {what}; expected {expected}")
    size = p.stat().st_size
    try:
        return torch.load(p, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for bad bytes; all mean "not ours"
        kind = "a damaged torch archive" if zipfile.is_zipfile(p) else "not a torch file"
        raise SaveFileError(
            f"{p}: not a readable {what} ({kind}, {size} byte{'s' * (size != 1)}); "
            f"expected {expected}"
        ) from exc


def save_npz(
    path: str | os.PathLike[str], fmt: str, version: int, arrays: Mapping[str, npt.ArrayLike]
) -> None:
    """Atomically write ``arrays`` to an uncompressed ``.npz`` tagged with format and version."""
    payload: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in payload.items():
        if v.dtype == object:
            raise TypeError(f"array {k!r} has dtype object, which cannot be saved without pickle")
    payload["__format__"] = np.array(fmt)
    payload["__version__"] = np.array(version, dtype=np.int64)
    with atomic_write(path) as fh:
        np.savez(fh, **payload)


def load_npz(path: str | os.PathLike[str], fmt: str, version: int) -> dict[str, np.ndarray]:
    """Load an archive written by :func:`save_npz`, checking its format and version.

    Raises:
        SaveFileError: missing, truncated or corrupt file, another format, another version.
    """
    p = Path(path)
    if not p.is_file():
        raise SaveFileError(f"{p}: no such file")
    try:
        with _NPY_HEADER_LOCK, np.load(p, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        # numpy's own text for object arrays advises allow_pickle=True, an unsafe cure for a
        # file that is simply not one of ours.
        why = "it holds pickled objects" if "pickle" in str(exc) else type(exc).__name__
        raise SaveFileError(
            f"{p}: corrupt, or not a {fmt} file ({why}); nicosim never unpickles"
        ) from None
    got_fmt = str(data.pop("__format__", ""))
    if not same_format(got_fmt, fmt):
        raise SaveFileError(f"{p}: expected a {fmt} file, found format {got_fmt or 'none'!r}")
    got_version = int(data.pop("__version__", -1))
    if got_version != version:
        raise SaveFileError(f"{p}: {fmt} version {got_version}, this code reads version {version}")
    return data


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Atomically write ``obj`` as indented JSON."""
    with atomic_write(path, "w") as fh:
        json.dump(obj, fh, indent=2, sort_keys=False)
        fh.write("\n")


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON file; a missing or corrupt file raises :class:`SaveFileError` naming it."""
    p = Path(path)
    try:
        return json.loads(p.read_text())
    except FileNotFoundError as exc:
        raise SaveFileError(f"{p}: no such file") from exc
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SaveFileError(f"{p}: not valid JSON ({exc})") from exc
