"""The Ricker-wavelet rasteriser: geometry of the learned presets, exactness, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from affect.expression.layout import PRESETS, preset, wavelet_slice
from nicosim import paths
from nicosim.wavelet import LedFace, rasterize, rasterize_batch, ricker

# -- helpers that read shapes off a matrix ---------------------------------------------------


def lit_rows(m: np.ndarray, col: int) -> np.ndarray:
    return np.flatnonzero(m[:, col])


def mean_row(m: np.ndarray, cols: range | list[int]) -> float:
    rows = np.concatenate([lit_rows(m, c) for c in cols])
    assert rows.size, f"no LED lit in columns {list(cols)}"
    return float(rows.mean())


def centre_vs_edges(m: np.ndarray) -> tuple[float, float]:
    """Mean lit row at the central columns and at the two outermost lit columns."""
    cols = np.flatnonzero(m.any(axis=0))
    n = m.shape[1]
    centre = [n // 2 - 1, n // 2]
    edges = [int(cols[0]), int(cols[-1])]
    return mean_row(m, centre), mean_row(m, edges)


# -- shapes of the learned NICO presets (docs/design.md) ------------------------------------------


def test_happiness_is_a_smile_low_in_the_mouth() -> None:
    mouth = rasterize(preset("happiness")).mouth
    centre, edges = centre_vs_edges(mouth)
    assert centre > edges + 2, "a smile: lit rows at the centre lie below those at the edges"
    assert np.flatnonzero(mouth.any(axis=1)).min() >= 4, "the smile is in the lower half"


def test_sadness_is_a_frown_low_in_the_mouth() -> None:
    mouth = rasterize(preset("sadness")).mouth
    centre, edges = centre_vs_edges(mouth)
    assert centre < edges - 2, "a frown: lit rows at the centre lie above those at the edges"
    assert mean_row(mouth, range(16)) > 3.5, "the frown sits low in the matrix"


@pytest.mark.parametrize("emotion", ["anger", "surprise"])
def test_anger_and_surprise_open_the_mouth(emotion: str) -> None:
    mouth = rasterize(preset(emotion)).mouth
    for col in (6, 7, 8, 9):
        rows = lit_rows(mouth, col)
        assert rows.size >= 2 and np.diff(rows).max() >= 4, f"column {col}: two lips apart"
    assert mouth[0].any() and mouth[-1].any(), "the oval spans the matrix"


def test_neutral_mouth_is_a_flat_line_below_the_middle() -> None:
    mouth = rasterize(preset("neutral")).mouth
    rows = [lit_rows(mouth, c) for c in range(16) if mouth[:, c].any()]
    assert len(rows) >= 14
    assert all(r.max() - r.min() <= 1 for r in rows), "at most two rows thick, no curve"
    assert 4 <= mean_row(mouth, range(16)) <= 6.5, "a little below the middle"


@pytest.mark.parametrize("emotion", ["happiness", "sadness", "surprise"])
def test_arched_brows_in_the_upper_half(emotion: str) -> None:
    face = rasterize(preset(emotion))
    for brow in (face.left_brow, face.right_brow):
        centre, edges = centre_vs_edges(brow)
        assert centre < edges - 1.5, "an arch: the centre is higher than the ends"
        assert centre < 3.5, "in the upper half"


def test_anger_brows_dip_in_the_lower_half() -> None:
    face = rasterize(preset("anger"))
    for brow in (face.left_brow, face.right_brow):
        centre, edges = centre_vs_edges(brow)
        assert centre > edges + 1.5, "a dip (U): the centre is lower than the ends"
        assert centre >= 4, "in the lower half"


def test_neutral_brows_are_flat_near_the_middle() -> None:
    face = rasterize(preset("neutral"))
    for brow in (face.left_brow, face.right_brow):
        assert brow.any(axis=0).all(), "a line across the whole brow"
        assert np.flatnonzero(brow.any(axis=1)).tolist() in ([3], [4]), "one row near the middle"


def test_golden_matrices_of_the_presets() -> None:
    """Exact LED matrices of every preset, as stored beside the reference renders."""
    for name, code in PRESETS.items():
        expected = (paths.renders_dir() / f"{name}_leds.txt").read_text()
        assert rasterize(code).to_text() + "\n" == expected, name


# -- geometry and exactness ------------------------------------------------------------------


def test_ricker_curve() -> None:
    assert ricker(0.0) == pytest.approx(1.0)
    t = np.linspace(-3, 3, 601)
    r = ricker(t)
    assert np.allclose(r, r[::-1]), "symmetric"
    t_min = np.sqrt(1.5) / (np.pi * 0.2)
    assert abs(t[np.argmin(r)]) == pytest.approx(t_min, abs=0.01)


def test_equal_brow_parameters_give_a_mirror_symmetric_face() -> None:
    code = preset("anger")
    code[wavelet_slice("right_brow")] = code[wavelet_slice("left_brow")]
    face = rasterize(code)
    assert np.array_equal(face.right_brow, face.left_brow[:, ::-1])


def test_offsets_move_the_stroke() -> None:
    base = preset("neutral")
    up = base.copy()
    up[wavelet_slice("upper_lip")][1] = 0.5  # yOffset
    up[wavelet_slice("lower_lip")][1] = 0.5
    assert mean_row(rasterize(up).mouth, range(16)) < mean_row(rasterize(base).mouth, range(16)) - 2


def test_zero_x_stretch_is_a_vertical_stroke() -> None:
    code = preset("neutral")
    code[wavelet_slice("left_brow")] = [1.0, 0.0, 0.0, 0.0]
    brow = rasterize(code).left_brow
    assert np.flatnonzero(brow.any(axis=0)).tolist() == [4], "one column, at x = 0"


def _reference_rasterize(
    params: np.ndarray, shape: tuple[int, int], t_max: float, thick: float
) -> np.ndarray:
    """The same rule written plainly: per column, dense samples of the curve over the exact
    t-interval that the column's x-interval spans, then the band test row by row."""
    rows, cols = shape
    ys, yo, xs, xo = (float(v) for v in params)
    out = np.zeros(shape, dtype=bool)
    edges = np.linspace(-1.1, 1.1, cols + 1)
    row_h = 2.2 / rows
    for c in range(cols):
        if xs == 0.0:
            if not edges[c] <= xo < edges[c + 1]:
                continue
            t_lo, t_hi = -t_max, t_max
        else:
            a, b = sorted(((edges[c] - xo) / xs, (edges[c + 1] - xo) / xs))
            t_lo, t_hi = max(a, -t_max), min(b, t_max)
            if t_hi <= t_lo:
                continue
        y = ys * ricker(np.linspace(t_lo, t_hi, 4001)) + yo
        v_lo = (1.1 - y.max()) / row_h - thick / 2
        v_hi = (1.1 - y.min()) / row_h + thick / 2
        hits = [r for r in range(rows) if v_lo <= r + 0.5 <= v_hi]
        if not hits:
            mid = int(np.floor((v_lo + v_hi) / 2))
            hits = [mid] if 0 <= mid < rows else []
        for r in hits:
            out[r, c] = True
    return out


def test_analytic_rasteriser_matches_dense_sampling() -> None:
    rng = np.random.default_rng(3)
    codes = rng.uniform(-1, 1, size=(150, 16)).astype(np.float32)  # the code is float32
    codes[:10, 2] = 0.0  # some vertical brows (xStretch = 0)
    for code in codes:
        face = rasterize(code)
        brow = _reference_rasterize(code[wavelet_slice("left_brow")], (8, 8), 2.0, 0.6)
        upper = _reference_rasterize(code[wavelet_slice("upper_lip")], (8, 16), 1.0, 1.2)
        lower = _reference_rasterize(code[wavelet_slice("lower_lip")], (8, 16), 1.0, 1.2)
        np.testing.assert_array_equal(face.left_brow, brow)
        np.testing.assert_array_equal(face.mouth, upper | lower)


def test_batch_equals_single_codes() -> None:
    """The vectorised batch path and the compiled one-code path agree exactly."""
    rng = np.random.default_rng(0)
    codes = rng.uniform(-1, 1, size=(2000, 16)).astype(np.float32)
    codes[:100, 2] = 0.0  # vertical brows
    codes[100:200, 10] = 0.0  # vertical lips
    codes[200:300] = np.round(codes[200:300], 1)  # edges and centres hit exactly
    left, right, mouth = rasterize_batch(codes)
    for i, code in enumerate(codes):
        assert rasterize(code) == LedFace(left[i], right[i], mouth[i])


def test_led_face_shapes_and_dtype() -> None:
    face = rasterize(preset("happiness"))
    assert face.left_brow.shape == face.right_brow.shape == (8, 8)
    assert face.mouth.shape == (8, 16)
    assert all(m.dtype == np.bool_ for m in face.arrays())


# -- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("code", "message"),
    [
        (np.zeros(15), "must have 16 numbers"),
        (np.r_[np.zeros(15), np.nan], "non-finite values at lower_lip.x_offset"),
        (np.r_[1.5, np.zeros(15)], "left_brow.y_stretch = 1.5 is outside"),
        (np.r_[np.zeros(15), -np.inf], "non-finite"),
    ],
)
def test_bad_codes_are_clear_errors(code: np.ndarray, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        rasterize(code)


def test_clip_is_explicit() -> None:
    code = np.r_[3.0, np.zeros(15)]
    assert rasterize(code, clip=True) == rasterize(np.r_[1.0, np.zeros(15)])
    with pytest.raises(ValueError, match=r"expression code #1"):
        rasterize_batch(np.stack([np.zeros(16), code]))
