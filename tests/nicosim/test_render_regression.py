"""Regression tests on the rendered face against the references in renders/.

LED matrices must match exactly; images within a pixel RMS (software rasterisers differ a
little). On failure, expected | actual | difference images are written to test-artifacts/.
Regenerate the references with `nicosim golden --update` after an intended change.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from nicosim import golden, paths
from nicosim.render import write_png
from tests.support import ARTIFACTS

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def comparisons() -> dict[str, golden.Comparison]:
    return {c.name: c for c in golden.compare(paths.renders_dir())}


@pytest.mark.parametrize("name", golden.reference_names())
def test_render_matches_reference(comparisons: dict[str, golden.Comparison], name: str) -> None:
    result = comparisons[name]
    if not result.ok:
        ARTIFACTS.mkdir(exist_ok=True)
        out = write_png(ARTIFACTS / f"{name}_expected_actual_diff.png", result.side_by_side())
        pytest.fail(
            f"{name}: leds {'equal' if result.leds_equal else 'DIFFER'}, pixel RMS "
            f"{result.rms:.3f} > {golden.RMS_TOLERANCE}; see {out}"
        )


def test_references_cover_the_gallery() -> None:
    # five presets, one mixed expression, and what the left eye sees of the room
    assert len(golden.reference_names()) == 7
    for name in golden.reference_names():
        assert (paths.renders_dir() / f"{name}.png").is_file()
        assert (paths.renders_dir() / f"{name}_leds.txt").is_file()


def test_the_comparison_detects_a_wrong_face(comparisons: dict[str, golden.Comparison]) -> None:
    """The tolerance is tight enough that another expression fails it."""
    happy, sad = comparisons["happiness"], comparisons["sadness"]
    assert golden.rms(happy.actual, sad.expected) > 2 * golden.RMS_TOLERANCE
    # One LED more or less is caught by the exact LED comparison, not by the RMS.
    assert golden.rms(happy.actual, happy.expected) <= golden.RMS_TOLERANCE


def test_the_eye_sees_the_room(comparisons: dict[str, golden.Comparison]) -> None:
    """An eye view is a sensible picture: the lab (floor, walls, table, person), not a void."""
    eye = comparisons["left_eye_room"].actual
    assert eye.std() > 20  # structure, not one flat colour
    assert (eye.max(axis=2) < 20).mean() < 0.05  # hardly any black
    top, bottom = eye[: eye.shape[0] // 4], eye[-eye.shape[0] // 4 :]
    assert abs(float(top.mean()) - float(bottom.mean())) > 10  # ceiling and wall vs floor


def test_side_by_side_image(comparisons: dict[str, golden.Comparison]) -> None:
    c = comparisons["anger"]
    img = c.side_by_side()
    assert img.shape == (c.actual.shape[0], 3 * c.actual.shape[1], 3)
    assert np.all(img[:, 2 * c.actual.shape[1] :] == 0), "identical images give a black diff"


def test_a_changed_led_is_caught(tmp_path: Path) -> None:
    golden.write_references(tmp_path)
    txt = tmp_path / "neutral_leds.txt"
    lines = txt.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if "#" in line)
    lines[i] = lines[i].replace("#", ".", 1)
    txt.write_text("\n".join(lines) + "\n")
    results = {c.name: c for c in golden.compare(tmp_path)}
    assert not results["neutral"].ok and not results["neutral"].leds_equal
    assert all(r.ok for n, r in results.items() if n != "neutral")
