"""The Ricker-wavelet rasteriser: NICO's own drawing (against PIL), the presets, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from affect.expression.layout import PRESETS, preset, wavelet_slice
from nicosim import paths
from nicosim.wavelet import LedFace, draw_wavelets, rasterize, rasterize_batch, ricker
from tests import support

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


# -- NICO's own drawing -----------------------------------------------------------------------


def _random_codes(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    codes = rng.uniform(-1, 1, size=(n, 16)).astype(np.float32)  # the code is float32
    codes[: n // 20, 2] = 0.0  # flat brows (xStretch = 0)
    codes[n // 20 : n // 10, 10] = 0.0  # flat lips
    codes[n // 10 : n // 5] = np.round(codes[n // 10 : n // 5], 1)  # points on pixel edges
    return codes


def _matches_nico(codes: np.ndarray) -> None:
    left, right, mouth = rasterize_batch(codes)
    for i, code in enumerate(codes):
        view = support.face_view(code)
        for name, got in (("left_brow", left[i]), ("right_brow", right[i]), ("mouth", mouth[i])):
            assert np.array_equal(got, view[name]), f"code #{i} {code.tolist()}: {name} differs"


# NICO face software's trained presets at full precision (left, right, upper lip, lower lip).
NICO_PRESETS = {
    "anger": (
        (-0.99951923, -0.00889372, 0.99983245, -0.14990053),
        (-0.99873191, 0.08545645, 0.99995756, -0.04182587),
        (0.99945402, -0.07992669, 0.99940026, 0.01424949),
        (-0.99829715, -0.11406033, 0.9997558, 0.04432757),
    ),
    "happiness": (
        (0.99983221, -0.07629592, 1.0, -0.04946393),
        (0.99992925, -0.03617397, 0.99996203, -0.01813084),
        (-0.96794784, -0.01458586, -0.9989453, 0.00975196),
        (-0.95078206, -0.03179681, 1.0, 0.01479599),
    ),
    "neutral": (
        (0.03521928, 0.0601279, 0.99998277, -0.05035896),
        (0.01149672, 0.0500899, 0.99979389, -0.07785152),
        (-0.026799461, -0.50599956, 0.99360126, -0.01208178),
        (-0.025511968, -0.50718502, 0.99981982, -0.07333233),
    ),
    "sadness": (
        (0.99999094, -0.03609413, 1.0, -0.05323452),
        (0.99998903, -0.06230563, 0.99999368, -0.01770263),
        (0.99979699, -0.902700145, 1.0, -0.002130153),
        (0.99975657, -0.902467377, 1.0, -0.00777484),
    ),
}


def test_presets_light_the_leds_nico_lights() -> None:
    """The five presets, against NICO's drawing done with PIL itself."""
    _matches_nico(np.stack(list(PRESETS.values())))


def test_nicos_full_precision_presets() -> None:
    """NICO's own numbers (float32, as the head holds a code) draw as NICO draws them."""
    codes = np.array([np.concatenate(w) for w in NICO_PRESETS.values()], dtype=np.float32)
    _matches_nico(codes)


def test_random_codes_light_the_leds_nico_lights() -> None:
    _matches_nico(_random_codes(1000, seed=3))


def test_draw_wavelets_is_pils_line() -> None:
    """One wavelet per image, widths 8 and 16, against PIL's ImageDraw.line directly."""
    from PIL import Image

    rng = np.random.default_rng(5)
    params = rng.uniform(-1, 1, size=(300, 4))
    params[:30, 2] = 0.0
    for width in (8, 16):
        drawn = draw_wavelets(params, width)
        for p, got in zip(params, drawn, strict=True):
            image = Image.new("L", (width, 8))
            support.draw_wavelet(image, *(float(v) for v in p))
            np.testing.assert_array_equal(got, np.asarray(image) > 0)


def test_steep_wavelets_beyond_the_code_range_are_pils_line_too() -> None:
    """Stretches and offsets beyond [-1, 1] make segments of up to 11 rows between adjacent
    columns (the codes' own range stays within 2), half of each drawn in either column."""
    from PIL import Image

    rng = np.random.default_rng(11)
    n = 400
    params = np.column_stack(
        [rng.uniform(-6, 6, n), rng.uniform(-1, 1, n), rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)]
    )
    for width in (8, 16):
        for p, got in zip(params, draw_wavelets(params, width), strict=True):
            image = Image.new("L", (width, 8))
            support.draw_wavelet(image, *(float(v) for v in p))
            np.testing.assert_array_equal(got, np.asarray(image) > 0, err_msg=str(p.tolist()))


def test_wavelets_are_drawn_in_float64_as_nicos_python_does() -> None:
    """A float32 yOffset just below 0.25: in float64 (y + 1) / 2 * 8 is 4.99999994, row 4; in
    float32 arithmetic 1 + y would round to 1.25, row 5."""
    yo = np.nextafter(np.float32(0.25), np.float32(0.0))
    flat = np.array([[0.0, yo, 0.0, 0.0]], dtype=np.float32)  # a flat line at yOffset
    assert np.flatnonzero(draw_wavelets(flat, 8)[0].any(axis=1)).tolist() == [4]
    assert ricker(np.array([0.3], np.float32)).dtype == np.float64


def test_draw_wavelets_shapes_and_bounds() -> None:
    one = draw_wavelets([0.5, 0.0, 1.0, 0.0], 8)
    assert one.shape == (8, 8)
    assert draw_wavelets(np.zeros((2, 3, 4)), 16, 5).shape == (2, 3, 5, 16)
    assert draw_wavelets(np.zeros((1, 4)), 2, 1).shape == (1, 1, 2)  # the smallest image
    for params, width, height in (
        (np.zeros((2, 3)), 8, 8),
        (np.zeros(4), 1, 8),
        (np.zeros(4), 8, 0),
    ):
        with pytest.raises(ValueError, match=r"shape \(\.\.\., 4\) and width >= 2"):
            draw_wavelets(params, width, height)


def test_ricker_curve() -> None:
    assert ricker(0.0) == pytest.approx(1.0)
    t = np.linspace(-3, 3, 601)
    r = ricker(t)
    assert np.allclose(r, r[::-1]), "symmetric"
    t_min = np.sqrt(1.5) / (np.pi * 0.2)
    assert abs(t[np.argmin(r)]) == pytest.approx(t_min, abs=0.01)


def test_strokes_span_the_panel() -> None:
    """One sample per column: every column of every wavelet's image has a lit pixel when the
    curve stays inside the panel (here: small stretches around the middle)."""
    code = np.full(16, 0.0, dtype=np.float32)
    for w in ("left_brow", "right_brow", "upper_lip", "lower_lip"):
        code[wavelet_slice(w)] = [0.3, 0.1, 1.0, 0.0]
    face = rasterize(code)
    for m in face.arrays():
        assert m.any(axis=0).all()


def test_equal_brow_parameters_give_a_mirror_symmetric_face() -> None:
    """For equal numbers the right brow is the left one mirrored, where the curve stays inside
    the panel; PIL truncates towards zero, so a point just outside the drawn image's top edge
    lands on its top row while one just outside the bottom edge is dropped (anger's brows)."""
    code = preset("happiness")
    code[wavelet_slice("right_brow")] = code[wavelet_slice("left_brow")]
    face = rasterize(code)
    assert np.array_equal(face.right_brow, face.left_brow[:, ::-1])
    code = preset("anger")
    code[wavelet_slice("right_brow")] = code[wavelet_slice("left_brow")]
    face = rasterize(code)
    assert not np.array_equal(face.right_brow, face.left_brow[:, ::-1])


def test_offsets_move_the_stroke() -> None:
    base = preset("neutral")
    up = base.copy()
    up[wavelet_slice("upper_lip")][1] = 0.5  # yOffset
    up[wavelet_slice("lower_lip")][1] = 0.5
    assert mean_row(rasterize(up).mouth, range(16)) < mean_row(rasterize(base).mouth, range(16)) - 2


def test_zero_x_stretch_is_a_flat_line() -> None:
    """xStretch = 0 samples the curve at one t (= xOffset): a straight line across the panel."""
    code = preset("neutral")
    code[wavelet_slice("left_brow")] = [0.5, 0.0, 0.0, 0.0]  # y = r(0) / 2: drawn row 6 of 8
    brow = rasterize(code).left_brow
    assert np.flatnonzero(brow.any(axis=1)).tolist() == [1], "row 1, seen half turned"
    assert brow[1].all()


def test_batch_equals_single_codes() -> None:
    """The batch path and the one-code path agree exactly."""
    codes = _random_codes(2000, seed=0)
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
    # The batch clips too when asked: as the one-code path, -3 as -1 and 3 as 1.
    codes = _random_codes(20, seed=4) * 3.0
    got = rasterize_batch(codes, clip=True)
    want = rasterize_batch(np.clip(codes, -1.0, 1.0))
    assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
    for i, code in enumerate(codes):
        assert rasterize(code, clip=True) == LedFace(got[0][i], got[1][i], got[2][i])


def test_batch_errors_name_the_first_bad_code() -> None:
    ok = _random_codes(4, seed=1).astype(np.float64)
    ok[0, 5] = 1.0  # on the bound: valid
    ok[1, 6] = 1.0 + 1e-6  # on the tolerance's bound: valid, drawn as 1
    assert rasterize_batch(ok)[2].shape == (4, 8, 16)
    only_nan = ok.copy()
    only_nan[2, 3] = np.nan  # NaN is never "> 1": the finite check alone must catch it
    with pytest.raises(ValueError, match=r"expression code #2.*non-finite values at left_brow"):
        rasterize_batch(only_nan)
    outside = ok.astype(np.float64)
    outside[2, 7] = 1.5
    outside[3, 0] = 1.5
    with pytest.raises(ValueError, match=r"expression code #2.*right_brow\.x_offset = 1\.5"):
        rasterize_batch(outside)
    nan = ok.astype(np.float64)
    nan[3, 9] = np.nan
    nan[2, 1] = np.inf
    with pytest.raises(ValueError, match=r"expression code #2.*non-finite values at left_brow"):
        rasterize_batch(nan)
    for shape in ((16,), (3, 15), (2, 16, 1)):
        with pytest.raises(ValueError, match=r"must have shape \(N, 16\), got"):
            rasterize_batch(np.zeros(shape))


def test_the_batch_draws_the_float32_numbers_the_head_shows() -> None:
    """A float64 yOffset a hair below 0.25 is 0.25 as float32 (the head's code): row 5 of the
    drawn mouth, not row 4, in the batch as in the one-code path."""
    code = preset("neutral").astype(np.float64)
    code[wavelet_slice("upper_lip")] = [0.0, 0.25 - 1e-9, 0.0, 0.0]
    code[wavelet_slice("lower_lip")] = [0.0, 0.25 - 1e-9, 0.0, 0.0]
    single = rasterize(code)
    _, _, mouth = rasterize_batch(code[None])
    assert np.array_equal(mouth[0], single.mouth)
    assert np.flatnonzero(single.mouth.any(axis=1)).tolist() == [8 - 1 - 5]  # half turned


def test_equal_faces_hash_equal() -> None:
    faces = [rasterize(preset(e)) for e in ("anger", "happiness", "anger")]
    assert hash(faces[0]) == hash(faces[2]) and faces[0] == faces[2]
    assert hash(faces[0]) != hash(faces[1]) and faces[0] != faces[1]
    assert len(set(faces)) == 2
