"""The one way the servers hand out files: only a folder's own files, by a checked path.

A requested path is refused (:class:`Refused`, 400) when it is absolute, names ``..`` or ``.``,
holds a backslash, a NUL or an encoded separator (``%2F``, ``%5C``, ``%00`` in the raw request),
or a hidden name; it is not found (404) when it does not resolve, after every symlink, to a
regular file inside the folder, or its kind is not one of the served suffixes. The check is
made on the resolved path, so a symlink out of the folder is never followed.
"""

from __future__ import annotations

import re
from collections.abc import Collection
from pathlib import Path
from typing import Final

__all__ = ["SERVED_SUFFIXES", "Refused", "media_type", "safe_file"]

SERVED_SUFFIXES: Final = {
    ".html": "text/html; charset=utf-8",
    ".md": "text/markdown; charset=utf-8",
    ".png": "image/png",
    ".mp4": "video/mp4",
    ".json": "application/json",
    ".jsonl": "application/x-ndjson",
    ".csv": "text/csv; charset=utf-8",
}
"""What may be served, and as what."""
_ENCODED = re.compile(rb"%(2f|5c|00|2e)", re.IGNORECASE)


class Refused(Exception):
    """A request for a file that is not served; ``status`` is the HTTP status to answer."""

    def __init__(self, status: int, reason: str) -> None:
        super().__init__(reason)
        self.status = status


def media_type(path: Path) -> str:
    """The Content-Type of a served file."""
    return SERVED_SUFFIXES[path.suffix.lower()]


def safe_file(
    root: Path,
    relative: str,
    raw_path: bytes = b"",
    suffixes: Collection[str] = tuple(SERVED_SUFFIXES),
) -> Path:
    """The file ``relative`` names inside ``root``, or :class:`Refused`.

    Args:
        root: the folder served.
        relative: the decoded path below it (as the router matched it).
        raw_path: the request's raw path, where encoded separators are looked for.
        suffixes: the kinds of file served.

    Raises:
        Refused: 400 for a malformed path, 404 for anything that is not one of the folder's
            own served files.
    """
    if _ENCODED.search(raw_path):
        raise Refused(400, "encoded separators and dots are not accepted in paths")
    if not relative or relative.startswith("/") or "\\" in relative or "\x00" in relative:
        raise Refused(400, "expected a relative path")
    parts = relative.split("/")
    if any(p in ("", ".", "..") or p.startswith(".") for p in parts):
        raise Refused(400, "expected a path without '.', '..', hidden or empty parts")
    base = root.resolve()
    try:
        target = (base / relative).resolve(strict=True)
    except (OSError, RuntimeError):
        raise Refused(404, "not found") from None
    if not target.is_relative_to(base) or not target.is_file():
        raise Refused(404, "not found")
    if target.suffix.lower() not in suffixes:
        raise Refused(404, "not found")
    return target
