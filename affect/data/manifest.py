"""Your own clips as a data set: a CSV manifest that lists them.

A UTF-8 CSV file whose first row names the columns, in any order:

* ``clip``: the video file with sound (or without, if ``audio`` is given), relative to the
  manifest's folder or absolute;
* ``emotion``: what the clip shows, one of anger, happiness, sadness, surprise and neutral (any
  case);
* ``actor``: who acts it, any id (training and validation are split by actor, and a replay's
  participants are the last actors in sorted order);
* ``audio`` (optional column, and optional per row): a separate audio file of the same take,
  used instead of the clip's own sound track.

For example::

    clip,emotion,actor,audio
    me/happy_1.mp4,happiness,me,
    me/angry_1.mp4,anger,me,me/angry_1.wav
    /data/anna/sad.mp4,Sadness,anna,

Every row is checked before anything runs; an error names the manifest, the line (the header
is line 1) and the field, and says what was expected. Blank lines are skipped.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path
from typing import Final

from affect.data.base import ClipItem, DatasetIndex
from affect.emotions import EMOTIONS, parse_emotion

__all__ = ["COLUMNS", "REQUIRED", "ManifestError", "actor_lines", "read_manifest"]

REQUIRED: Final = ("clip", "emotion", "actor")
"""The columns every manifest has."""
COLUMNS: Final = (*REQUIRED, "audio")
"""Every column a manifest may have."""


class ManifestError(ValueError):
    """A manifest that cannot be used; the message names the file, the line and the field."""


def _file(value: str, folder: Path, where: str) -> Path:
    path = Path(value).expanduser()
    path = path if path.is_absolute() else folder / path
    if not path.is_file():
        raise ManifestError(f"{where}: no such file {path}")
    return path


def _numbered(p: Path) -> list[tuple[int, list[str]]]:
    """The manifest's rows that are not blank, with their line numbers (the header's is 1)."""
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such manifest (a CSV file of clip,emotion,actor)")
    try:
        text = p.read_text(encoding="utf-8-sig")  # a spreadsheet's byte-order mark is fine
    except (OSError, UnicodeDecodeError) as exc:
        raise ManifestError(f"{p}: cannot read the manifest as UTF-8 text ({exc})") from None
    try:
        lines = list(csv.reader(text.splitlines()))
    except csv.Error as exc:
        raise ManifestError(f"{p}: not a CSV file ({exc})") from None
    return [(n, row) for n, row in enumerate(lines, start=1) if any(c.strip() for c in row)]


def actor_lines(path: str | os.PathLike[str], actor: str) -> list[int]:
    """The lines of a (readable) manifest that list ``actor``'s clips, for a message that
    says where they are."""
    numbered = _numbered(Path(path))
    if not numbered:
        return []
    header = [c.strip().lower() for c in numbered[0][1]]
    if "actor" not in header:
        return []
    col = header.index("actor")
    return [n for n, row in numbered[1:] if len(row) > col and row[col].strip() == actor]


def read_manifest(path: str | os.PathLike[str]) -> DatasetIndex:
    """Index the clips a manifest lists (see the module docstring for the format).

    Raises:
        FileNotFoundError: no such manifest.
        ManifestError: unreadable, no header or rows, a missing or unknown column, or a bad
            field (naming the file, the line and the field).
    """
    p = Path(path)
    numbered = _numbered(p)
    if not numbered:
        raise ManifestError(f"{p}: empty; expected a header row {','.join(COLUMNS)}")
    head_line, head = numbered[0]
    header = [c.strip().lower() for c in head]
    unknown = [c for c in header if c not in COLUMNS]
    if unknown:
        raise ManifestError(
            f"{p}: line {head_line}: unknown column {unknown[0]!r}; the columns are "
            f"{', '.join(REQUIRED)} and optionally audio"
        )
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise ManifestError(
            f"{p}: line {head_line}: no column {missing[0]!r} in the header "
            f"({','.join(head)}); expected {','.join(REQUIRED)} (and optionally audio)"
        )
    if len(set(header)) != len(header):
        twice = next(c for c in header if header.count(c) > 1)
        raise ManifestError(f"{p}: line {head_line}: column {twice!r} is there twice")
    folder = p.parent
    index = DatasetIndex("manifest", p)
    seen: dict[Path, int] = {}
    for n, row in numbered[1:]:
        if len(row) != len(header):
            raise ManifestError(
                f"{p}: line {n}: {len(row)} fields, expected {len(header)} "
                f"({','.join(header)}); a field with a comma needs quotes"
            )
        fields = {c: v.strip() for c, v in zip(header, row, strict=True)}
        for column in REQUIRED:
            if not fields[column]:
                raise ManifestError(f"{p}: line {n}, {column}: empty")
        clip = _file(fields["clip"], folder, f"{p}: line {n}, clip")
        if clip in seen:
            raise ManifestError(f"{p}: line {n}, clip: {clip} is listed on line {seen[clip]} too")
        seen[clip] = n
        try:
            emotion = parse_emotion(fields["emotion"])
        except ValueError:
            raise ManifestError(
                f"{p}: line {n}, emotion: {fields['emotion']!r} is not one of {', '.join(EMOTIONS)}"
            ) from None
        audio = fields.get("audio") or None
        sound = _file(audio, folder, f"{p}: line {n}, audio") if audio else None
        index.items.append(ClipItem(clip, sound, emotion, fields["actor"]))
    if not index.items:
        raise ManifestError(f"{p}: a header and no clips; list one clip per line under it")
    index.items.sort(key=lambda i: str(i.video))
    return index
