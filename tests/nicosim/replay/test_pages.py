"""The replay's two pages say the same (issue 33, item 10): ``index.md`` has what
``index.html`` has (the training dialogues, what NICO saw, the face gallery), both label a
participant's measures alike, and "What was run" shows values as they were written."""

from __future__ import annotations

import html
import json
import re
from pathlib import Path
from typing import Any

import pytest

from nicosim.folders import KIND_FILE
from nicosim.replay.log import EYES_MP4, LOG_JSONL, VIDEO_MP4
from nicosim.replay.output.page import MEASURES, text_of, write_html_page
from nicosim.replay.output.report import _what_was_run, write_summary_page
from nicosim.replay.output.summary import evaluation_summary
from tests.support import log_story


def _rows() -> dict[str, list[dict[str, Any]]]:
    rows = {"P1": log_story("P1"), "P2": log_story("P2")}
    rows["P1"][0]["text"] = "Training line one"
    rows["P1"][3]["text"] = "Evaluation line one"
    return rows


def _pages(out: Path, extra: dict[str, Any] | None = None) -> tuple[str, str]:
    rows = _rows()
    summary = evaluation_summary(rows)
    extra = extra if extra is not None else {"--seed": 7}
    md = write_summary_page(out, rows, summary, extra).read_text()
    page = write_html_page(out, rows, summary, _what_was_run(extra)).read_text()
    return md, html.unescape(page)


def _links(md: str, page: str) -> tuple[list[str], list[str]]:
    return re.findall(r"\]\(([^)]+)\)", md), re.findall(r'(?:href|src)="([^"#]+)"', page)


def _gallery(out: Path, marked: bool) -> Path:
    """What ``nicosim demo --out OUT/faces`` leaves (with its marker, or from before)."""
    faces = out / "faces"
    (faces / "faces").mkdir(parents=True)
    for name in ("gallery.png", "faces.mp4", "index.md", "faces/happiness_leds.txt"):
        (faces / name).write_bytes(b"x")
    if marked:
        (faces / KIND_FILE).write_text(json.dumps({"kind": "gallery", "format": 1}))
    return faces


@pytest.mark.parametrize("marked", [True, False])
def test_both_pages_link_the_face_gallery_when_there_is_one(tmp_path: Path, marked: bool) -> None:
    md, page = _pages(tmp_path)
    assert "gallery" not in md.lower() and "gallery" not in page.lower()
    _gallery(tmp_path, marked)
    md, page = _pages(tmp_path)
    md_links, page_links = _links(md, page)
    for rel in ("faces/gallery.png", "faces/faces.mp4", "faces/index.md"):
        assert rel in md_links and rel in page_links
    assert 'href="#gallery"' in page and "## NICO's face gallery" in md
    assert all((tmp_path / t).is_file() for t in md_links + page_links)


def test_a_folder_called_faces_that_is_no_gallery_is_not_linked(tmp_path: Path) -> None:
    (tmp_path / "faces").mkdir()
    (tmp_path / "faces" / "holiday.png").write_bytes(b"x")
    md, page = _pages(tmp_path)
    assert "gallery" not in md.lower() and "gallery" not in page.lower()


def test_index_md_has_what_index_html_has(tmp_path: Path) -> None:
    for pid in ("P1", "P2"):
        (tmp_path / pid / "faces").mkdir(parents=True)
        for name in (VIDEO_MP4, LOG_JSONL):
            (tmp_path / pid / name).write_bytes(b"")
    (tmp_path / "P1" / EYES_MP4).write_bytes(b"")  # only P1 was seen through the eye
    md, page = _pages(tmp_path)
    assert "Training line one" in md and "Training line one" in page  # the training story
    assert "Evaluation line one" in md
    md_links, page_links = _links(md, page)
    assert "P1/eyes.mp4" in md_links and "P1/eyes.mp4" in page_links
    assert "P2/eyes.mp4" not in md_links and "P2/eyes.mp4" not in page_links
    assert set(md_links) == set(page_links)  # the same files, linked from both pages
    # The same labels: every measure by its words, never by its key.
    for key, label in MEASURES.items():
        assert label in md and label in page, key
        assert f"| {key} |" not in md and f">{key}<" not in page
    assert "baseline_annotator_appropriateness" not in md + page
    header = "| # | phase | text | portrayed | expressed | NICO's face | participant |"
    assert header in md and "<th>NICO's face</th>" in page


@pytest.mark.parametrize(
    ("value", "shown"),
    [
        ((1920, 1080), "1920x1080"),
        (1000, "1000"),
        (1024.0, "1024"),
        (1023.456, "1023.5"),
        (0.001, "0.001"),
        (0.0003, "0.0003"),
        (1e-05, "1e-05"),
        (0.8333333333, "0.833"),
        (12.34567, "12.3"),
        (12.25, "12.25"),
        (0.5, "0.5"),
        (-0.25, "-0.25"),
        (float("nan"), "nan"),
        (None, "-"),
        (True, "yes"),
        ([0, 1], "0, 1"),
    ],
)
def test_values_are_shown_as_written(value: Any, shown: str) -> None:
    assert text_of(value) == shown


def test_what_was_run_shows_sizes_and_numbers_as_written(tmp_path: Path) -> None:
    extra = {
        "--eye-resolution": (1920, 1080),
        "--expression-episodes": 1000,
        "seconds": {"replay": 1023.4, "models": 0.5},
    }
    md, page = _pages(tmp_path, extra)
    assert "| --eye-resolution | 1920x1080 |" in md
    assert "<td>--eye-resolution</td><td>1920x1080</td>" in page
    assert "| --expression-episodes | 1000 |" in md
    assert "replay 1023.4" in md and "replay 1023.4" in page
    assert "e+03" not in md + page and "(1920, 1080)" not in md + page
