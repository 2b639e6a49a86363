"""The panels of the story video: layout, the mood bars, the caption and the grey panel.

Everything draws into a view of one canvas, scaled with the frame height, so that a 640x360
and a 1280x720 video look alike. Text is drawn with OpenCV's Hershey fonts where ASCII can
spell it (accents dropped, :func:`ascii_text`: "Grüße" reads "Grusse"); a line in a script
ASCII cannot spell (Japanese, Chinese, Arabic, Hebrew, Greek, Cyrillic) is drawn with PIL in
the first of :data:`UNICODE_FONTS` that has its letters (:func:`unicode_font`), Arabic shaped
and right to left where PIL has raqm (:data:`SHAPED`). A letter no such font has stays ``?``.
"""

from __future__ import annotations

import functools
import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS
from nicosim.errors import InvalidInput
from nicosim.replay.log import DialogueRow
from nicosim.replay.output.figures import emotion_rgb

__all__ = [
    "SHAPED",
    "UNICODE_FONTS",
    "Image",
    "Layout",
    "ascii_text",
    "draw_caption",
    "draw_mood",
    "drawn_text",
    "fit_size",
    "grey_panel",
    "unicode_font",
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


def _matplotlib_font() -> str:
    import matplotlib

    return str(Path(matplotlib.__file__).parent / "mpl-data" / "fonts" / "ttf" / "DejaVuSans.ttf")


UNICODE_FONTS: Final = (
    _matplotlib_font(),
    "/usr/share/fonts/truetype/droid/DroidSansFallbackFull.ttf",
    "/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc",
    "/usr/share/fonts/truetype/wqy/wqy-zenhei.ttc",
)
"""The fonts for text ASCII cannot spell, the first that has every letter of a line wins:
DejaVu Sans, which matplotlib ships (Latin, Greek, Cyrillic, Arabic, Hebrew), then Droid Sans
Fallback (Chinese and Japanese; ``fonts-droid-fallback``, installed by ``scripts/setup.sh``)
and the larger CJK fonts a machine may have (``fonts-noto-cjk``, ``fonts-wqy-zenhei``)."""


def _shaping() -> bool:
    from PIL import features

    return bool(features.check("raqm"))


SHAPED: Final = _shaping()
"""Whether PIL lays text out with raqm (HarfBuzz, FriBiDi): Arabic letters joined and right to
left. Without it, Arabic is drawn letter by letter in their isolated forms, left to right."""

_PX_PER_SCALE: Final = 30.0
"""A PIL font's size in pixels per Hershey scale: the same height of capitals (22 px at 1)."""


def _needs_unicode(text: str) -> bool:
    """Whether ASCII cannot spell ``text`` (:func:`ascii_text` would show a ``?``)."""
    return any(c != "?" and "?" in ascii_text(c) for c in text if not c.isascii())


@functools.cache
def _letters(path: str) -> frozenset[int]:
    """The code points the font at ``path`` has (none when it is not there)."""
    from fontTools.ttLib import TTFont

    if not Path(path).is_file():
        return frozenset()
    try:
        with TTFont(path, fontNumber=0, lazy=True) as font:
            return frozenset(font.getBestCmap() or {})
    except Exception:  # an unreadable font file: as if it were not there
        return frozenset()


def unicode_font(text: str) -> str | None:
    """The first of :data:`UNICODE_FONTS` with every letter of ``text``, or None."""
    wanted = {ord(c) for c in text if not c.isspace()}
    return next((p for p in UNICODE_FONTS if wanted <= _letters(p)), None)


@functools.cache
def _pil_font(path: str, px: int) -> Any:
    from PIL import ImageFont

    engine = ImageFont.Layout.RAQM if SHAPED else ImageFont.Layout.BASIC
    return ImageFont.truetype(path, px, layout_engine=engine)


def _runs(text: str) -> list[tuple[str, str]]:
    """``text`` as (font, piece) runs: one run where one font has it all; else each letter in
    the first font that has it (a letter none has: ``?``)."""
    whole = unicode_font(text)
    if whole is not None:
        return [(whole, text)]
    runs: list[tuple[str, str]] = []
    for c in text:
        font = unicode_font(c)
        if font is None:
            font, c = UNICODE_FONTS[0], "?"
        if runs and runs[-1][0] == font:
            runs[-1] = (font, runs[-1][1] + c)
        else:
            runs.append((font, c))
    return runs


def _px(s: float) -> int:
    return max(6, round(_PX_PER_SCALE * s))


def _unicode_width(text: str, s: float) -> float:
    return sum(_pil_font(f, _px(s)).getlength(t) for f, t in _runs(text))


@functools.lru_cache(maxsize=256)
def _unicode_mask(text: str, px: int) -> tuple[npt.NDArray[np.uint8], int]:
    """``text`` drawn white on black (its coverage, 0..255) and its baseline's row."""
    from PIL import Image as PILImage
    from PIL import ImageDraw

    runs = [(_pil_font(f, px), t) for f, t in _runs(text)]
    ascent = max(f.getmetrics()[0] for f, _ in runs)
    descent = max(f.getmetrics()[1] for f, _ in runs)
    width = max(1, int(np.ceil(sum(f.getlength(t) for f, t in runs))) + 2)
    mask = PILImage.new("L", (width, ascent + descent + 2), 0)
    draw = ImageDraw.Draw(mask)
    x = 0.0
    for font, piece in runs:
        draw.text((x, ascent), piece, fill=255, font=font, anchor="ls")
        x += font.getlength(piece)
    return np.asarray(mask, dtype=np.uint8), ascent


def drawn_text(text: str) -> str:
    """What a caption line shows of ``text``: itself where a font has its letters (or ASCII
    spells it), else its letters that no font has as ``?``."""
    if not _needs_unicode(text):
        return ascii_text(text)
    return "".join(t for _, t in _runs(text))


def _text(img: Image, text: str, x: int, y: int, s: float, colour: tuple[int, ...]) -> None:
    """``text`` with its baseline's left end at (x, y)."""
    import cv2

    if not _needs_unicode(text):
        cv2.putText(img, ascii_text(text), (x, y), _FONT, s, colour, 1, cv2.LINE_AA)
        return
    mask, baseline = _unicode_mask(text, _px(s))
    top = y - baseline
    h, w = img.shape[:2]
    y0, x0 = max(0, top), max(0, x)
    y1, x1 = min(h, top + mask.shape[0]), min(w, x + mask.shape[1])
    if y1 <= y0 or x1 <= x0:
        return
    alpha = mask[y0 - top : y1 - top, x0 - x : x1 - x, None].astype(np.float32) / 255.0
    region = img[y0:y1, x0:x1].astype(np.float32)
    ink = np.asarray(colour[: img.shape[2]], dtype=np.float32)
    img[y0:y1, x0:x1] = np.rint(region * (1.0 - alpha) + ink * alpha).astype(np.uint8)


def _tokens(text: str) -> list[tuple[str, bool]]:
    """``text`` as (piece, a space before it) for wrapping: its words, a CJK word letter by
    letter (those scripts break between any two letters)."""
    out: list[tuple[str, bool]] = []
    for word in text.split():
        space = True
        piece = ""
        for c in word:
            if unicodedata.east_asian_width(c) in ("W", "F"):
                if piece:
                    out.append((piece, space))
                    space = False
                out.append((c, space))
                space, piece = False, ""
            else:
                piece += c
        if piece:
            out.append((piece, space))
    return out


def _wrap_unicode(text: str, width_px: int, s: float, lines: int) -> list[str]:
    """:func:`_wrap` for a line drawn with :data:`UNICODE_FONTS`."""

    def fits(t: str) -> bool:
        return _unicode_width(t, s) <= width_px

    out: list[str] = []
    tokens = _tokens(text)
    while tokens and len(out) < lines:
        line = tokens.pop(0)[0]
        while tokens:
            piece, space = tokens[0]
            joined = f"{line} {piece}" if space else line + piece
            if not fits(joined):
                break
            line = joined
            tokens.pop(0)
        out.append(line)
    if tokens and out:
        while out[-1] and not fits(out[-1] + "..."):
            out[-1] = out[-1][:-1]
        out[-1] += "..."
    return out


def _wrap(text: str, width_px: int, s: float, lines: int) -> list[str]:
    """Greedy word wrap to ``lines`` lines of at most ``width_px``; "..." marks a cut."""
    import cv2

    if _needs_unicode(text):
        return _wrap_unicode(text, width_px, s, lines)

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
