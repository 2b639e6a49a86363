"""The symmetry reward, its table, optimal codes, mood sources and the reward-source protocol."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from affect.emotions import EMOTIONS
from affect.expression.layout import PRESETS, WAVELETS, wavelet_slice
from affect.expression.mood_vectors import (
    describe_mood,
    load_moods,
    one_hot,
    plausible_moods,
    save_moods,
    softmax_noise_moods,
    training_moods,
    validate_mood,
)
from affect.expression.rewards import (
    EXPRESSION_TABLE,
    CallbackReward,
    RatingStopped,
    RewardConfig,
    RewardSource,
    RewardSourceError,
    ScriptedReward,
    SymmetryReward,
    optimal_code,
    target_table,
)
from affect.io import SaveFileError, save_npz

REWARD = SymmetryReward()


def _moods(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([plausible_moods(n // 2, rng), softmax_noise_moods(n - n // 2, rng)])


def test_target_table_is_the_expression_table() -> None:
    table = target_table()
    assert table.shape == (5, 16) and table.dtype == np.float32
    for e, emotion in enumerate(EMOTIONS):
        for w in WAVELETS:
            ys, yo, xs = EXPRESSION_TABLE[emotion][w]
            np.testing.assert_array_equal(table[e, wavelet_slice(w)], np.float32([ys, yo, xs, 0]))
    np.testing.assert_array_equal(optimal_code(one_hot(2)), table[2])
    assert optimal_code(one_hot(2)).dtype == np.float32


def test_table_is_anchored_on_the_presets() -> None:
    for emotion in EMOTIONS:
        code = PRESETS[emotion]
        for w in WAVELETS:
            ys, yo, xs, xo = code[wavelet_slice(w)]
            t_ys, t_yo, t_xs = EXPRESSION_TABLE[emotion][w]
            assert abs(ys - t_ys) <= 0.051, (emotion, w)
            assert abs(abs(xs) - t_xs) <= 0.051, (emotion, w)
            assert abs(yo - t_yo) <= 0.12, (emotion, w)
            assert abs(xo) <= 0.15, (emotion, w)


def test_each_preset_is_best_for_its_own_emotion() -> None:
    for e, emotion in enumerate(EMOTIONS):
        scores = {k: REWARD(one_hot(e), PRESETS[k]) for k in EMOTIONS}
        assert max(scores, key=scores.__getitem__) == emotion
        assert scores[emotion] >= 0.9
        # A face of another emotion shares at most three of four wavelets.
        assert max(v for k, v in scores.items() if k != emotion) <= 0.76


def _reference_reward(mood: np.ndarray, code: np.ndarray, config: RewardConfig) -> float:
    """The module docstring's reward written out wavelet by wavelet, from the table itself."""
    scores = []
    for w in WAVELETS:
        ys, yo, xs, xo = (float(v) for v in code[wavelet_slice(w)])
        target = np.zeros(3)
        for e, emotion in enumerate(EMOTIONS):
            target += mood[e] * np.asarray(EXPRESSION_TABLE[emotion][w])
        st, ot = config.stretch_tolerance, config.offset_tolerance
        d2 = ((ys - target[0]) / st) ** 2 + ((yo - target[1]) / ot) ** 2
        d2 += ((abs(xs) - target[2]) / st) ** 2 + (xo / ot) ** 2
        scores.append(1.0 / (1.0 + d2))
    return sum(scores) / len(scores)  # the mean of the four wavelets, not the worst or best


@pytest.mark.parametrize("config", [RewardConfig(), RewardConfig(0.3, 0.8)])
def test_reward_matches_a_reference_written_from_the_docstring(config: RewardConfig) -> None:
    reward = SymmetryReward(config)
    moods = _moods(40, seed=4)
    codes = np.random.default_rng(5).uniform(-1, 1, (len(moods), 16)).astype(np.float32)
    expected = [_reference_reward(m, c, config) for m, c in zip(moods, codes, strict=True)]
    got = reward.batch(moods, codes)
    assert got.dtype == np.float32 and reward.wavelet_scores(moods, codes).dtype == np.float32
    np.testing.assert_allclose(got, expected, rtol=1e-5)
    np.testing.assert_allclose(
        [reward(m, c) for m, c in zip(moods, codes, strict=True)], expected, rtol=1e-5
    )
    for m, c in zip(moods[:5], codes[:5], strict=True):
        per = reward.per_wavelet(m, c)
        assert list(per) == list(WAVELETS)
        assert np.mean(list(per.values())) == pytest.approx(reward(m, c), rel=1e-6)


def test_reward_discriminates_random_codes() -> None:
    moods = _moods(2000)
    rng = np.random.default_rng(1)
    random_reward = REWARD.batch(moods, rng.uniform(-1, 1, (len(moods), 16)))
    best = REWARD.batch(moods, np.stack([optimal_code(m) for m in moods]))
    assert np.all((random_reward >= 0) & (random_reward <= 1))
    np.testing.assert_allclose(best, 1.0, atol=1e-6)
    # The docstring's figure, from both sides (the worst wavelet would give 0.09, the best 0.28).
    assert 0.15 < random_reward.mean() < 0.18
    assert 0.3 < np.quantile(random_reward, 0.99) < 0.5


def test_optimal_code_is_a_local_maximum_and_blends_mixed_moods() -> None:
    rng = np.random.default_rng(2)
    for mood in _moods(20, seed=3):
        best = optimal_code(mood)
        for _ in range(5):
            other = np.clip(best + rng.normal(0, 0.05, 16), -1, 1)
            assert REWARD(mood, other) < REWARD(mood, best)
    happy, neutral = one_hot(1), one_hot(4)
    mixed = optimal_code(0.5 * happy + 0.5 * neutral)
    lip = wavelet_slice("upper_lip").start
    # A milder smile than happiness's, and its own face, not either pure one.
    assert optimal_code(happy)[lip] < mixed[lip] < optimal_code(neutral)[lip]
    assert REWARD(0.5 * happy + 0.5 * neutral, optimal_code(happy)) < 0.9


def test_x_stretch_sign_is_free_and_x_offset_is_penalised() -> None:
    code = optimal_code(one_hot(1))
    flipped = code.copy()
    flipped[wavelet_slice("upper_lip").start + 2] *= -1
    assert REWARD(one_hot(1), flipped) == pytest.approx(1.0)
    shifted = code.copy()
    shifted[wavelet_slice("left_brow").start + 3] = RewardConfig().offset_tolerance
    per = REWARD.per_wavelet(one_hot(1), shifted)
    assert per["left_brow"] == pytest.approx(0.5, abs=1e-6)
    assert all(per[w] == pytest.approx(1.0) for w in WAVELETS if w != "left_brow")
    # One wavelet at 1/2 and three at 1: the reward is their mean.
    assert REWARD(one_hot(1), shifted) == pytest.approx(0.875, abs=1e-6)


def test_mood_validation_messages() -> None:
    with pytest.raises(ValueError, match="5 fractions"):
        validate_mood([0.5, 0.5])
    with pytest.raises(ValueError, match="non-finite"):
        validate_mood([np.nan, 0, 0, 0, 1])
    with pytest.raises(ValueError, match="negative"):
        validate_mood([-0.1, 0.3, 0.3, 0.3, 0.2])
    with pytest.raises(ValueError, match="sum to 1"):
        validate_mood([0.5, 0.5, 0.5, 0, 0])
    with pytest.raises(ValueError, match="outside"):
        REWARD(one_hot(0), np.full(16, 1.5))
    # The batch form checks the codes itself: shape, NaN, range (1 is inside, 1.5 is not).
    moods = np.stack([one_hot(0), one_hot(1)])
    with pytest.raises(ValueError, match=r"^codes must have shape \(2, 16\), got \(2, 15\)$"):
        REWARD.batch(moods, np.zeros((2, 15)))
    for bad in (np.nan, 1.5, -1.5):
        codes = np.zeros((2, 16))
        codes[1, 3] = bad
        with pytest.raises(ValueError, match=r"^codes must be finite and within \[-1, 1\]$"):
            REWARD.batch(moods, codes)
    assert REWARD.batch(moods, np.ones((2, 16))).shape == (2,)
    assert describe_mood([0.1, 0.7, 0, 0, 0.2]) == "happiness 0.70, neutral 0.20, anger 0.10"
    with pytest.raises(ValueError, match="positive"):
        RewardConfig(stretch_tolerance=0.0)


def test_mood_sources(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    plaus = plausible_moods(600, rng)
    np.testing.assert_allclose(plaus.sum(axis=1), 1.0, atol=1e-5)
    assert (plaus >= 0).all()
    dominant = plaus.argmax(axis=1)
    assert set(np.unique(dominant)) == set(range(5))
    assert (plaus.max(axis=1) == 1.0).sum() > 10  # some pure moods
    np.testing.assert_array_equal(
        training_moods(np.random.default_rng(5)), training_moods(np.random.default_rng(5))
    )
    path = tmp_path / "moods.npz"
    save_moods(path, plaus[:50])
    np.testing.assert_allclose(load_moods(path), plaus[:50], atol=1e-6)
    mixed = training_moods(np.random.default_rng(1), path=path)
    assert mixed.shape == (1500, 5)
    bad = tmp_path / "bad.npz"
    save_npz(bad, "affect.moods", 1, {"moods": np.full((3, 5), 0.5)})
    with pytest.raises(SaveFileError, match=r"bad\.npz.*row 0 does not sum to 1"):
        load_moods(bad)
    with pytest.raises(SaveFileError, match="no such file"):
        load_moods(tmp_path / "missing.npz")


def test_reward_sources() -> None:
    mood, code = one_hot(2), optimal_code(one_hot(2))
    assert isinstance(ScriptedReward(), RewardSource)
    assert ScriptedReward().rate(mood, code) == pytest.approx(1.0)
    assert CallbackReward(lambda m, c: 0.25).rate(mood, code) == 0.25
    assert CallbackReward(lambda m, c: None).rate(mood, code) is None
    # The bounds are rewards too (a person's "no" is 0, "yes" 1), and the callback is given
    # the mood and the code.
    assert CallbackReward(lambda m, c: 0.0).rate(mood, code) == 0.0
    assert CallbackReward(lambda m, c: 1).rate(mood, code) == 1.0
    other = optimal_code(one_hot(0))
    scripted = CallbackReward(SymmetryReward())
    assert scripted.rate(mood, code) == pytest.approx(1.0)
    assert scripted.rate(one_hot(0), code) == pytest.approx(REWARD(one_hot(0), code))
    assert scripted.rate(mood, other) == pytest.approx(REWARD(mood, other))

    def broken(m: np.ndarray, c: np.ndarray) -> float:
        raise KeyError("sensor unplugged")

    with pytest.raises(RewardSourceError, match="'teacher' failed: KeyError"):
        CallbackReward(broken, name="teacher").rate(mood, code)
    assert CallbackReward(lambda m, c: 0.5).name == "callback"
    with pytest.raises(
        RewardSourceError,
        match=r"^reward source 'callback' returned 2\.0; rewards must be in \[0, 1\]",
    ):
        CallbackReward(lambda m, c: 2.0).rate(mood, code)
    with pytest.raises(RewardSourceError, match="expected a number"):
        CallbackReward(lambda m, c: "good").rate(mood, code)  # type: ignore[arg-type,return-value]

    def stop(m: np.ndarray, c: np.ndarray) -> float:
        raise RatingStopped

    with pytest.raises(RatingStopped):
        CallbackReward(stop).rate(mood, code)
