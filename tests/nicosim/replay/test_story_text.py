"""Story text in any script reaches the story video (issue 33, item 10): Japanese and Arabic
were drawn as ``??????????!``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nicosim.replay.output import drawing
from nicosim.replay.output.drawing import (
    SHAPED,
    UNICODE_FONTS,
    Layout,
    ascii_text,
    draw_caption,
    drawn_text,
    unicode_font,
)
from tests.support import log_row

JAPANESE = "庭のコンテストで優勝しました！"
CHINESE = "我赢了花园比赛，太高兴了！"
ARABIC = "فزت بجائزة الحديقة!"
HEBREW = "זכיתי בפרס הגינה!"
RUSSIAN = "Я выиграл приз за сад!"


def _caption(text: str, width: int = 640, height: int = 360) -> np.ndarray:
    layout = Layout.of(width, height)
    canvas = np.zeros((height, width, 3), np.uint8)
    row = log_row("P1", 0, "training", text=text)
    draw_caption(layout.view(canvas, "caption"), row, 3, responded=True, scale=layout.scale)
    return canvas


def test_the_fonts_of_these_scripts_are_installed() -> None:
    """DejaVu Sans comes with matplotlib; Droid Sans Fallback with scripts/setup.sh."""
    assert Path(UNICODE_FONTS[0]).is_file()
    assert unicode_font(JAPANESE) is not None, "no CJK font: run scripts/setup.sh"
    assert unicode_font(ARABIC) == UNICODE_FONTS[0]


@pytest.mark.parametrize("text", [JAPANESE, CHINESE, ARABIC, HEBREW, RUSSIAN])
def test_every_letter_of_these_scripts_is_drawn(text: str) -> None:
    assert "?" in ascii_text(text)  # what the Hershey font made of it
    assert drawn_text(text) == text  # every letter, none as "?"
    drawn, spelled = _caption(text), _caption(ascii_text(text))
    assert drawn.any() and not np.array_equal(drawn, spelled)


def test_a_line_ascii_spells_is_drawn_as_before() -> None:
    """Latin text keeps its Hershey drawing, accents dropped: the videos stay as they were."""
    import cv2

    text = "Grüße from the garden"
    img, ref = np.zeros((40, 300, 3), np.uint8), np.zeros((40, 300, 3), np.uint8)
    drawing._text(img, text, 4, 24, 0.4, (240, 240, 240))
    cv2.putText(ref, "Grusse from the garden", (4, 24), 0, 0.4, (240, 240, 240), 1, cv2.LINE_AA)
    assert np.array_equal(img, ref)


def test_a_letter_no_font_has_stays_a_question_mark() -> None:
    assert drawn_text("abc \U000f0000 def") == "abc ? def"  # a private-use letter


def test_long_cjk_text_wraps_between_letters_and_is_cut_with_dots() -> None:
    lines = drawing._wrap(JAPANESE * 6, 300, 0.4, 2)
    assert len(lines) == 2 and lines[1].endswith("...")
    assert all(drawing._unicode_width(line, 0.4) <= 300 for line in lines)
    assert "".join(lines).startswith(JAPANESE)


def test_arabic_is_shaped_right_to_left_where_pil_can() -> None:
    """With raqm (PIL's layout by HarfBuzz and FriBiDi) the letters join; this machine has it."""
    from PIL import features

    assert features.check("raqm") == SHAPED
    if not SHAPED:
        pytest.skip("PIL without raqm here: Arabic is drawn unjoined (docs/replay.md)")
    from PIL import Image, ImageDraw, ImageFont

    def drawn(layout: ImageFont.Layout, text: str) -> np.ndarray:
        font = ImageFont.truetype(UNICODE_FONTS[0], 24, layout_engine=layout)
        img = Image.new("L", (300, 40), 0)
        ImageDraw.Draw(img).text((4, 30), text, fill=255, font=font, anchor="ls")
        return np.asarray(img)

    word = "مرحبا"
    assert drawing._unicode_mask(word, 24)[0].any()
    # Joined forms: not the isolated letters of the basic layout.
    assert not np.array_equal(
        drawn(ImageFont.Layout.RAQM, word), drawn(ImageFont.Layout.BASIC, word)
    )
    # Right to left: alef (a thin stroke) then dal (wider), neither joining the next, read
    # from the right: dal is the left one of the two.
    pair = drawn(ImageFont.Layout.RAQM, "\u0627\u062f").any(axis=0)
    edges = np.flatnonzero(np.diff(np.r_[0, pair.astype(int), 0]))
    widths = edges[1::2] - edges[::2]
    assert len(widths) == 2 and widths[0] > widths[1], widths
