"""The panels of the story video: layout, the mood bars, the caption and the grey panel.

Everything draws into a view of one canvas with OpenCV's Hershey fonts (ASCII only: text in
other scripts is spelled by :func:`ascii_text`), scaled with the frame height, so that a
640x360 and a 1280x720 video look alike.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS
from nicosim.errors import InvalidInput
from nicosim.replay.log import DialogueRow
from nicosim.replay.output.figures import emotion_rgb

__all__ = [
    "Image",
    "Layout",
    "ascii_text",
    "draw_caption",
    "draw_mood",
    "fit_size",
    "grey_panel",
]

Image = npt.NDArray[np.uint8]

_FONT = 0  # cv2.FONT_HERSHEY_SIMPLEX
_WHITE, _DIM, _BG = (240, 240, 240), (170, 170, 170), (28, 28, 34)


@dataclass(frozen=True)
class Layout:
    """Panel rectangles (x, y, w, h) of a ``width`` x ``height`` frame."""

    width: int
    height: int
    panels: dict[str, tuple[int, int, int, int]]
    scale: float

    @classmethod
    def of(cls, width: int, height: int) -> Layout:
        """Clip and face side by side on top (2/3 of the height), mood and caption below."""
        if width % 2 or height % 2 or width < 320 or height < 180:
            raise InvalidInput(
                f"video size must be even and at least 320x180, got {width}x{height}"
            )
        top = 2 * round(height / 3)
        half = 2 * (width // 4)
        bars = 2 * round(width * 0.2)
        panels = {"clip": (0, 0, half, top), "face": (half, 0, width - half, top)}
        panels["mood"] = (0, top, bars, height - top)
        panels["caption"] = (bars, top, width - bars, height - top)
        return cls(width, height, panels, height / 360)

    def view(self, canvas: Image, name: str) -> Image:
        """The panel ``name`` as a view into ``canvas`` (writes go straight to the frame)."""
        x, y, w, h = self.panels[name]
        return canvas[y : y + h, x : x + w]


def fit_size(w: int, h: int, pw: int, ph: int) -> tuple[int, int]:
    """Even size of a ``w`` x ``h`` image scaled to fit a ``pw`` x ``ph`` panel, aspect kept."""
    s = min(pw / max(1, w), ph / max(1, h))
    return max(2, 2 * int(w * s / 2)), max(2, 2 * int(h * s / 2))


_SPELLED: Final = str.maketrans(
    {
        "ß": "ss",
        "æ": "ae",
        "Æ": "AE",
        "œ": "oe",
        "Œ": "OE",
        "ø": "o",
        "Ø": "O",
        "ł": "l",
        "Ł": "L",
        "đ": "d",
        "Đ": "D",
        "þ": "th",
        "Þ": "Th",
        "ı": "i",
        "‘": "'",
        "’": "'",
        "‚": "'",
        "“": '"',
        "”": '"',
        "„": '"',
        "«": '"',
        "»": '"',
        "–": "-",
        "—": "-",
        "…": "...",
        "\u00a0": " ",
    }
)
"""Letters and marks that no Unicode decomposition takes to ASCII, as ASCII spells them."""


def ascii_text(text: object) -> str:
    """``text`` in its closest ASCII spelling, for the video's Hershey fonts (ASCII only):
    accents dropped ("Grüße" -> "Grusse"), other letters kept as ``?``."""
    spelled = unicodedata.normalize("NFKD", str(text).translate(_SPELLED))
    bare = "".join(c for c in spelled if not unicodedata.combining(c))
    return bare.encode("ascii", "replace").decode("ascii")


def _text(img: Image, text: str, x: int, y: int, s: float, colour: tuple[int, ...]) -> None:
    import cv2

    cv2.putText(img, ascii_text(text), (x, y), _FONT, s, colour, 1, cv2.LINE_AA)


def _wrap(text: str, width_px: int, s: float, lines: int) -> list[str]:
    """Greedy word wrap to ``lines`` lines of at most ``width_px``; "..." marks a cut."""
    import cv2

    def fits(t: str) -> bool:
        return cv2.getTextSize(t, _FONT, s, 1)[0][0] <= width_px

    out: list[str] = []
    words = ascii_text(text).split()
    while words and len(out) < lines:
        line = words.pop(0)
        while words and fits(f"{line} {words[0]}"):
            line = f"{line} {words.pop(0)}"
        out.append(line)
    if words and out:
        while out[-1] and not fits(out[-1] + "..."):
            out[-1] = out[-1][:-1]
        out[-1] += "..."
    return out


def draw_mood(panel: Image, mood: Sequence[float] | None, scale: float) -> None:
    """Horizontal bars of the mood fractions, one labelled row per emotion."""
    import cv2

    h, w = panel.shape[:2]
    panel[:] = _BG
    s = 0.4 * scale
    _text(panel, "robot mood", int(6 * scale), int(14 * scale), s, _WHITE)
    row_h = (h - 20 * scale) / len(EMOTIONS)
    x0, x1 = int(72 * scale), w - int(36 * scale)
    for i, emotion in enumerate(EMOTIONS):
        y = int(20 * scale + i * row_h)
        value = 0.0 if mood is None else float(np.clip(mood[i], 0.0, 1.0))
        _text(panel, emotion, int(6 * scale), y + int(row_h * 0.7), 0.36 * scale, _DIM)
        cv2.rectangle(panel, (x0, y + 3), (x1, y + int(row_h) - 3), (60, 60, 66), -1)
        end = x0 + round(value * (x1 - x0))
        if end > x0:
            cv2.rectangle(panel, (x0, y + 3), (end, y + int(row_h) - 3), emotion_rgb(emotion), -1)
        label = "-" if mood is None else f"{value:.0%}"
        _text(panel, label, x1 + 3, y + int(row_h * 0.7), 0.34 * scale, _WHITE)


def draw_caption(
    panel: Image, row: DialogueRow, total: int, *, responded: bool, scale: float
) -> None:
    """Who, which dialogue and its text, portrayed vs expressed, then the response."""
    panel[:] = _BG
    s, dy = 0.4 * scale, int(18 * scale)
    x, y = int(8 * scale), int(16 * scale)
    lines: list[tuple[str, tuple[int, ...]]] = [
        (f"{row['participant']}  {row['phase']} {int(row['index']) + 1}/{total}", _WHITE)
    ]
    for line in _wrap(f'"{row["text"]}"', panel.shape[1] - 2 * x, s, 2):
        lines.append((line, _DIM))
    lines.append((f"portrayed: {row['portrayed']}   expressed: {row['expressed']}", _WHITE))
    if not responded:
        lines.append(("NICO is listening...", _DIM))
    else:
        pr, votes = row.get("participant_rating"), row.get("annotator_ratings")
        rating = "-" if pr is None else ("yes" if pr else "no")
        annot = "-" if votes is None else f"{sum(bool(v) for v in votes)}/{len(votes)}"
        lines.append((f"NICO: {row['shown']}  appropriate? participant {rating}", _WHITE))
        tail = f"annotators {annot}"
        base = row.get("baseline")
        if base:
            b = "yes" if base.get("participant_rating") else "no"
            tail += f"   pre-trained: {base.get('shown')} ({b})"
        lines.append((tail, _WHITE))
    for i, (text, colour) in enumerate(lines):
        _text(panel, text, x, y + i * dy, s, colour)


def grey_panel(panel: Image, reason: str, scale: float) -> None:
    """A grey panel with ``reason`` wrapped on it (a dialogue whose clip is unusable)."""
    panel[:] = 96
    s = 0.42 * scale
    for i, line in enumerate(_wrap(reason, panel.shape[1] - 16, s, 5)):
        _text(panel, line, 8, int(panel.shape[0] / 3) + i * int(20 * scale), s, _WHITE)
