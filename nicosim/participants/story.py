"""Stories that participants tell NICO: a sequence of dialogues, read from a small TOML file.

The paper's participants narrated a 21-dialogue story to train the robot and a 10-dialogue story
to evaluate it (section III-B); each dialogue portrays one emotional context and lasts 5-6 s.

File format (``format = 1``; UTF-8 TOML, read with the standard library's ``tomllib``)::

    format = 1
    title = "The lost kite"            # shown in videos and the summary
    [[dialogue]]
    text = "Guess what, I finally finished building my kite!"   # any language, 1-200 characters
    emotion = "happiness"              # anger, happiness, sadness, surprise or neutral
    duration = 5.5                     # seconds, 5.0 to 6.0

Titles and texts may be in any language (printable Unicode: no tabs, newlines or control
characters). The story video draws a line ASCII can spell in its own font ("Grüße" reads
"Grusse") and any other line as written, in a font that has its script
(:mod:`nicosim.replay.output.drawing` says which scripts are drawn); the pages, logs and
summaries keep them as written. No file name is made from a story's title or text.

Every field is checked before anything runs; an error names the file, the dialogue (1-based)
and the field, and says what was expected. The project's own stories are
``assets/stories/training.toml`` and ``assets/stories/evaluation.toml`` (:func:`builtin_story`).
"""

from __future__ import annotations

import difflib
import os
import tomllib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from affect.emotions import EMOTIONS
from nicosim.errors import InvalidInput
from nicosim.paths import assets_dir

__all__ = [
    "BUILTIN_STORIES",
    "FORMAT",
    "MAX_DURATION_S",
    "MIN_DURATION_S",
    "Dialogue",
    "Story",
    "StoryError",
    "builtin_story",
    "load_story",
]

FORMAT: Final = 1
MIN_DURATION_S: Final = 5.0
MAX_DURATION_S: Final = 6.0
MAX_TEXT: Final = 200
BUILTIN_STORIES: Final = ("training", "evaluation", "outlier", "outlier-mirror")
"""Names of the stories shipped in ``assets/stories/``."""
_TOP_FIELDS: Final = ("format", "title", "dialogue")
_FIELDS: Final = ("text", "emotion", "duration")
"""A story's fields, and each dialogue's."""


class StoryError(InvalidInput):
    """A story file that cannot be used; the message names the file, dialogue and field."""


@dataclass(frozen=True)
class Dialogue:
    """One interaction: what the participant says, the emotion it portrays, how long it lasts."""

    text: str
    """The line the participant narrates (printable Unicode)."""
    emotion: str
    """The emotion the story asks the participant to portray (one of the five)."""
    duration_s: float
    """Length of the participant's clip, 5-6 s."""


@dataclass(frozen=True)
class Story:
    """A titled sequence of dialogues."""

    title: str
    """Shown in videos and the summary."""
    dialogues: tuple[Dialogue, ...]
    """In the order they are told."""
    source: str = ""
    """Where it was read from."""

    def __len__(self) -> int:
        return len(self.dialogues)

    @property
    def seconds(self) -> float:
        """Total duration of the dialogues."""
        return sum(d.duration_s for d in self.dialogues)

    def emotion_counts(self) -> dict[str, int]:
        """How many dialogues portray each emotion, in EMOTIONS order."""
        return {e: sum(d.emotion == e for d in self.dialogues) for e in EMOTIONS}


def _text(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise StoryError(f"{where}, text must be a non-empty string, got {value!r}")
    if not value.isprintable():
        raise StoryError(
            f"{where}, text must be printable: no tabs, newlines or control characters, "
            f"got {value!r}"
        )
    if len(value) > MAX_TEXT:
        raise StoryError(f"{where}, text has {len(value)} characters, at most {MAX_TEXT}")
    return value.strip()


def _one_of(names: Sequence[str]) -> str:
    """``a, b or c``: a list of names as a sentence says it."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"


def _near(name: object, names: Sequence[str]) -> str:
    """`` (did you mean NAME?)`` for the one of ``names`` nearest ``name``, or nothing."""
    near = difflib.get_close_matches(name, names, n=1) if isinstance(name, str) else []
    return f" (did you mean {near[0]}?)" if near else ""


def _unknown(keys: Iterable[str], known: Sequence[str]) -> str:
    """``a, b (did you mean c?)``: the unknown ``keys``, with the known one nearest each."""
    return ", ".join(f"{k}{_near(k, known)}" for k in sorted(keys))


def _emotion(value: Any, where: str) -> str:
    name = value.strip().lower() if isinstance(value, str) else value
    if name not in EMOTIONS:
        raise StoryError(
            f"{where}, emotion {value!r} is unknown{_near(name, EMOTIONS)}; expected one of "
            f"{_one_of(EMOTIONS)}"
        )
    return str(name)


def _duration(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise StoryError(f"{where}, duration must be a number of seconds, got {value!r}")
    d = float(value)
    if not MIN_DURATION_S <= d <= MAX_DURATION_S:
        raise StoryError(
            f"{where}, duration {value!r} s is outside {MIN_DURATION_S}-{MAX_DURATION_S} s "
            "(each dialogue presents 5-6 s of audio-visual information, as in the paper)"
        )
    return d


def parse_story(data: dict[str, Any], source: str) -> Story:
    """Check a decoded story document and build the :class:`Story`.

    Raises:
        StoryError: a missing or bad field, naming ``source``, the dialogue and the field.
    """
    if data.get("format") != FORMAT:
        raise StoryError(f"{source}: format must be {FORMAT}, got {data.get('format')!r}")
    unknown = set(data) - set(_TOP_FIELDS)
    if unknown:
        raise StoryError(f"{source}: unknown top-level field(s) {_unknown(unknown, _TOP_FIELDS)}")
    title = data.get("title")
    if not isinstance(title, str) or not title.strip() or not title.isprintable():
        raise StoryError(
            f"{source}: title must be a non-empty string of printable characters (no tabs, "
            f"newlines or control characters), got {title!r}"
        )
    items = data.get("dialogue")
    if not isinstance(items, list) or not items:
        raise StoryError(f"{source}: no [[dialogue]] entries; a story needs at least one")
    dialogues = []
    for k, item in enumerate(items, start=1):
        where = f"{source}: dialogue {k}"
        if not isinstance(item, dict):
            raise StoryError(f"{where}: expected a table with text, emotion and duration")
        # An unknown field first: ``duraton`` is a mistyped duration, not a missing one.
        extra = set(item) - set(_FIELDS)
        if extra:
            raise StoryError(f"{where}: unknown field(s) {_unknown(extra, _FIELDS)}")
        missing = [f for f in _FIELDS if f not in item]
        if missing:
            raise StoryError(f"{where}: missing field(s) {', '.join(missing)}")
        dialogues.append(
            Dialogue(
                _text(item["text"], where),
                _emotion(item["emotion"], where),
                _duration(item["duration"], where),
            )
        )
    return Story(title.strip(), tuple(dialogues), source)


def load_story(path: str | os.PathLike[str]) -> Story:
    """Read and check a story file (see the module docstring for the format).

    Raises:
        StoryError: missing or unreadable file, invalid TOML, or a bad field.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StoryError(f"{p}: no such story file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise StoryError(f"{p}: cannot read the story ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise StoryError(f"{p}: not valid TOML ({exc})") from None
    return parse_story(data, str(p))


def builtin_story(name: str) -> Story:
    """One of the project's stories: ``training`` (21 dialogues), ``evaluation`` (10), or the
    outlier stories ``outlier`` and ``outlier-mirror`` (10 each, :mod:`affect.intrinsic`)."""
    if name not in BUILTIN_STORIES:
        raise StoryError(
            f"unknown built-in story {name!r}{_near(name, BUILTIN_STORIES)}; expected one of "
            f"{_one_of(BUILTIN_STORIES)}"
        )
    return load_story(assets_dir() / "stories" / f"{name}.toml")
