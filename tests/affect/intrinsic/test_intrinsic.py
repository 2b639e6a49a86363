"""affect.intrinsic: the modulation rule, its effect on the mood, per-user state and bad input.

The features are procedural stand-ins for the MCCNN's 300-d dense layer: non-negative (ReLU)
vectors around a shared base, one direction per emotion and a small offset per actor, with
noise as large as the emotion signal, so that emotions overlap in raw distance but a GWR still
separates them, as the real features do.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from affect.emotions import VALENCE, Emotion
from affect.gwr import GWRConfig
from affect.intrinsic import (
    MOOD_RETENTION,
    AffectiveMemory,
    IntrinsicConfig,
    IntrinsicEmotions,
    Mood,
    PerceptionConfig,
    PerceptionMemory,
    dominant_valence,
    emotion_labels,
    modulate,
    recall,
)
from affect.io import SaveFileError, load_npz, save_npz

DIM = 300
ANGER, HAPPY, SAD = int(Emotion.ANGER), int(Emotion.HAPPINESS), int(Emotion.SADNESS)


class Features:
    """Window features of five emotions acted by eight actors."""

    def __init__(self, seed: int = 0) -> None:
        rng = np.random.default_rng(seed)
        self.base = rng.standard_normal(DIM)
        self.emotion = rng.standard_normal((5, DIM))
        self.actor = rng.standard_normal((8, DIM))

    def windows(self, emotions: list[int], actor: int, rng: np.random.Generator) -> np.ndarray:
        mean = self.base + 0.7 * self.emotion[emotions] + 0.3 * self.actor[actor]
        return np.maximum(mean + rng.standard_normal((len(emotions), DIM)), 0.0)


@pytest.fixture(scope="module")
def features() -> Features:
    return Features()


@pytest.fixture(scope="module")
def perception(features: Features) -> PerceptionMemory:
    rng = np.random.default_rng(1)
    emotions = [e for e in range(5) for _ in range(80)]
    x = np.concatenate([features.windows(emotions[k::8], k, rng) for k in range(8)])
    y = np.concatenate([emotions[k::8] for k in range(8)])
    return PerceptionMemory(DIM, PerceptionConfig(epochs=10), seed=0).fit(x, y)


# ------------------------------------------------------------------------- modulation rule


def test_dominant_valence_rule() -> None:
    assert dominant_valence([0.1, 0.6, 0.1, 0.1, 0.1], 0.1) == 1
    assert dominant_valence([0.3, 0.2, 0.3, 0.1, 0.1], 0.1) == -1
    assert dominant_valence([0.2, 0.35, 0.1, 0.2, 0.15], 0.1) == 0  # lead 0.05 < margin
    assert dominant_valence([0.0, 0.0, 0.0, 0.5, 0.5], 0.0) == 0  # surprise, neutral: neither
    assert dominant_valence(np.zeros(5), 0.1) == 0  # an empty memory
    with pytest.raises(ValueError, match=r"fractions sum to 2"):
        dominant_valence([1.0, 1.0, 0.0, 0.0, 0.0], 0.1)
    with pytest.raises(ValueError, match=r"expected 5 non-negative fractions"):
        dominant_valence([0.5, 0.5], 0.1)


def test_modulate_copies_only_the_dominant_valence() -> None:
    x = np.arange(10.0).reshape(5, 2)
    labels = [ANGER, HAPPY, SAD, int(Emotion.SURPRISE), int(Emotion.NEUTRAL)]
    mx, ml = modulate(x, labels, 1, copies=3)
    np.testing.assert_array_equal(ml, [ANGER, HAPPY, HAPPY, HAPPY, SAD, 3, 4])
    np.testing.assert_array_equal(mx[1:4], [x[1]] * 3)
    _, ml = modulate(x, labels, -1, copies=2)
    np.testing.assert_array_equal(ml, [ANGER, ANGER, HAPPY, SAD, SAD, 3, 4])
    _, ml = modulate(x, labels, 0, copies=3)
    np.testing.assert_array_equal(ml, labels)  # no dominant valence: no copies
    _, ml = modulate(x, labels, 1, copies=1)
    np.testing.assert_array_equal(ml, labels)
    with pytest.raises(ValueError, match=r"valence = 2: expected -1, 0 or 1"):
        modulate(x, labels, 2, copies=3)


def test_modulate_appends_the_recalled_history_of_the_dominant_valence() -> None:
    x = np.arange(6.0).reshape(3, 2)
    labels = [SAD, HAPPY, SAD]
    history = (np.array([[9.0, 9.0], [8.0, 8.0]]), np.array([HAPPY, HAPPY]))
    mx, ml = modulate(x, labels, 1, copies=2, recalled=history)
    np.testing.assert_array_equal(ml, [SAD, HAPPY, HAPPY, SAD, HAPPY, HAPPY, HAPPY, HAPPY])
    np.testing.assert_array_equal(mx[-4:], [[9, 9], [9, 9], [8, 8], [8, 8]])
    _, ml = modulate(x, labels, 0, copies=2, recalled=history)  # no valence: nothing recalled
    np.testing.assert_array_equal(ml, labels)
    with pytest.raises(ValueError, match=r"recalled prototypes \(2, 3\)"):
        modulate(x, labels, 1, copies=2, recalled=(np.zeros((2, 3)), [HAPPY, HAPPY]))


def test_recall_returns_the_perception_prototypes_the_memory_holds(
    features: Features, perception: PerceptionMemory
) -> None:
    memory = AffectiveMemory(DIM, seed=0)
    rng = np.random.default_rng(7)
    for dialogue in ([HAPPY] * 12, [HAPPY] * 12, [SAD] * 12):
        x, lab = perception.winners(features.windows(dialogue, 1, rng)).flat()
        memory.update(x, lab)
    happy, labels = recall(memory.gwr, perception, 1, limit=50)
    assert len(happy) > 0 and (labels == HAPPY).all()
    # Each recalled prototype is a node of the perception, of the valence asked for.
    nodes = [int(np.flatnonzero((perception.gwr.weights == p).all(axis=1))[0]) for p in happy]
    assert len(set(nodes)) == len(nodes)  # each at most once
    assert (perception.gwr.node_labels()[nodes] == HAPPY).all()
    assert len(recall(memory.gwr, perception, 1, limit=2)[0]) == min(2, len(happy))
    sad, labels = recall(memory.gwr, perception, -1, limit=50)
    assert len(sad) > 0 and (VALENCE[labels] == -1).all()
    assert len(recall(memory.gwr, perception, 0, limit=50)[0]) == 0


def test_emotion_labels_accept_names_and_indices() -> None:
    np.testing.assert_array_equal(emotion_labels(["Anger", "happiness", 4]), [0, 1, 4])
    with pytest.raises(ValueError, match=r"labels\[1\]: unknown emotion 'joy'"):
        emotion_labels(["anger", "joy"])
    with pytest.raises(ValueError, match=r"labels\[2\] = 7: expected an emotion index 0..4"):
        emotion_labels([0, 1, 7])
    with pytest.raises(ValueError, match=r"expected emotion names or integer indices"):
        emotion_labels([0.5, 1.0])


# ----------------------------------------------------------------- modulation's effect


HAPPY_DIALOGUE = [HAPPY] * 12
MIXED_DIALOGUE = [HAPPY] * 6 + [SAD] * 6
OUTLIER_DIALOGUE = [HAPPY] * 5 + [ANGER] + [HAPPY] * 6
USERS = range(6)
OUTLIER_AT = 5
"""The outlier stories (assets/stories/outlier*.toml): five dialogues of one valence, one of
the other at index 5, then four of the first again."""


def _tell(
    features: Features,
    perception: PerceptionMemory,
    story: list[int],
    modulation: str,
    user: int,
) -> np.ndarray:
    """The moods of one user telling ``story`` (one emotion per 12-window dialogue)."""
    me = IntrinsicEmotions(perception, IntrinsicConfig(modulation=modulation), seed=user)  # type: ignore[arg-type]
    rng = np.random.default_rng(100 + user)
    return np.array([me.interact(features.windows([e] * 12, user, rng)).mood for e in story])


@pytest.fixture(scope="module")
def outliers(features: Features, perception: PerceptionMemory) -> dict[str, np.ndarray]:
    """Per story, modulation and user, the moods of the outlier story and its mirror."""
    stories = {
        "outlier": [HAPPY] * 5 + [SAD] + [HAPPY] * 4,
        "mirror": [SAD] * 5 + [HAPPY] + [SAD] * 4,
    }
    return {
        f"{name}-{mod}": np.array([_tell(features, perception, story, mod, u) for u in USERS])
        for name, story in stories.items()
        for mod in ("history", "none")
    }


@pytest.mark.slow
@pytest.mark.parametrize(("story", "outlier"), [("outlier", SAD), ("mirror", HAPPY)])
def test_the_memory_lowers_an_outlier_dialogue(
    outliers: dict[str, np.ndarray], story: str, outlier: int
) -> None:
    """With the memory (a positive user's sad dialogue, or its mirror), the mood holds less of
    the outlier's emotion at the outlier than without it, and returns sooner: less of it in the
    dialogues after (summed, over the users), and gone no later: in both it is gone when its
    nodes have won in none of the last ``MOOD_RETENTION`` dialogues."""
    full, plain = outliers[f"{story}-history"], outliers[f"{story}-none"]
    at_full, at_plain = full[:, OUTLIER_AT, outlier], plain[:, OUTLIER_AT, outlier]
    assert (at_plain > 0.2).all(), at_plain  # without the memory, the outlier shows
    assert (at_full < at_plain).all(), (at_full, at_plain)
    # The memory still remembers the user's own valence after the outlier (its experience, not
    # its node fractions, which one outlier dialogue evens out), so it keeps enforcing it.
    after = slice(OUTLIER_AT + 1, None)
    linger_full, linger_plain = full[:, after, outlier].sum(1), plain[:, after, outlier].sum(1)
    assert linger_full.mean() < linger_plain.mean(), (linger_full, linger_plain)

    def returns(moods: np.ndarray) -> np.ndarray:
        """Dialogues after the outlier until its emotion holds under 0.1 of the mood."""
        after = moods[:, OUTLIER_AT:, outlier] < 0.1
        return np.where(after.any(axis=1), after.argmax(axis=1), after.shape[1])

    assert (returns(full) <= returns(plain)).all(), (returns(full), returns(plain))
    assert (returns(plain) <= MOOD_RETENTION).all(), returns(plain)


@pytest.mark.slow
def test_the_previous_dialogue_keeps_a_share_that_decays(
    features: Features, perception: PerceptionMemory
) -> None:
    """After a switch from happiness to sadness the happy share decays over the following
    dialogues (without the memory, which would recall it while happiness still dominates it):
    it only falls, and a happy node that no sad dialogue refreshes is gone ``MOOD_RETENTION``
    dialogues after the last happy one, so the share has at least halved by the end."""
    story = [HAPPY] * 3 + [SAD] * 5
    for user in USERS:
        moods = _tell(features, perception, story, "none", user)
        happy = moods[3:, HAPPY]
        assert happy[0] > 0.1, happy  # a new dialogue shifts the mood, it does not replace it
        assert (np.diff(happy) <= 1e-9).all(), happy  # it only decays
        assert happy[-1] <= happy[0] / 2, happy
        assert moods[3].max() <= 0.9  # the switch makes a mixed mood


def test_the_memory_counts_how_often_the_user_showed_an_emotion(
    features: Features, perception: PerceptionMemory
) -> None:
    """After five happy dialogues and one sad one the memory's experience is five sixths happy,
    and it still dominates; the node fractions (the memory affect vector) give the one sad
    dialogue more than its sixth, since it grew its own region of nodes."""
    for user in USERS:
        me = IntrinsicEmotions(perception, IntrinsicConfig(), seed=user)
        rng = np.random.default_rng(100 + user)
        for e in [HAPPY] * 5 + [SAD]:
            me.interact(features.windows([e] * 12, user, rng))
        experience, nodes = me.memory.experience(), me.memory.affect_vector()
        assert experience[HAPPY] == pytest.approx(5 / 6, abs=0.05), experience
        assert nodes[SAD] > experience[SAD] + 0.1, (nodes, experience)
        assert dominant_valence(experience, IntrinsicConfig().dominance_margin) == 1
        nxt = features.windows([HAPPY] * 12, user, rng)
        assert me.mood_input(nxt)[2] == 1  # so the next dialogue is still enforced


# ---------------------------------------------------------------- one user, step by step


def test_interaction_returns_both_affect_vectors(
    features: Features, perception: PerceptionMemory
) -> None:
    me = IntrinsicEmotions(perception, seed=4)
    np.testing.assert_array_equal(me.memory.affect_vector(), np.zeros(5))  # empty: all zero
    np.testing.assert_array_equal(me.mood.affect_vector(), np.zeros(5))
    rng = np.random.default_rng(5)
    state = me.interact(features.windows([SAD] * 10 + [ANGER] * 2, 1, rng))
    for vector in (state.memory, state.mood):
        assert vector.shape == (5,) and (vector >= 0).all()
        assert vector.sum() == pytest.approx(1.0)
    assert state.memory[SAD] > 0.5 and state.mood[SAD] > 0.5
    assert state.valence == 0 and me.interactions == 1  # an empty memory modulates nothing
    state = me.interact(features.windows([SAD] * 12, 1, rng))
    assert state.valence == -1  # the memory of a sad first dialogue is negative
    assert me.memory.gwr.num_nodes >= 2 and me.mood.gwr.num_nodes >= 2


def test_interrupted_session_resumes_exactly(
    features: Features, perception: PerceptionMemory, tmp_path: Path
) -> None:
    dialogues = [HAPPY_DIALOGUE, MIXED_DIALOGUE, OUTLIER_DIALOGUE]
    windows = [features.windows(d, 2, np.random.default_rng(k)) for k, d in enumerate(dialogues)]
    straight = IntrinsicEmotions(perception, seed=9)
    expected = [straight.interact(w) for w in windows]
    first = IntrinsicEmotions(perception, seed=9)
    first.interact(windows[0])
    first.interact(windows[1])
    first.save(tmp_path / "user.npz")
    resumed = IntrinsicEmotions.load(tmp_path / "user.npz", perception)
    assert resumed.interactions == 2 and resumed.config == straight.config
    last = resumed.interact(windows[2])
    np.testing.assert_array_equal(last.memory, expected[2].memory)
    np.testing.assert_array_equal(last.mood, expected[2].mood)
    for a, b in ((resumed.memory.gwr, straight.memory.gwr), (resumed.mood.gwr, straight.mood.gwr)):
        np.testing.assert_array_equal(a.weights, b.weights)
        np.testing.assert_array_equal(a.edges()[1], b.edges()[1])


def test_user_file_errors(features: Features, perception: PerceptionMemory, tmp_path: Path) -> None:
    me = IntrinsicEmotions(perception, seed=1)
    me.interact(features.windows(HAPPY_DIALOGUE, 0, np.random.default_rng(0)))
    path = tmp_path / "user.npz"
    me.save(path)
    other = PerceptionMemory(DIM, PerceptionConfig(epochs=1), seed=3)
    other.fit(
        features.windows([0, 1, 2, 3, 4] * 4, 0, np.random.default_rng(1)), [0, 1, 2, 3, 4] * 4
    )
    with pytest.raises(SaveFileError, match=r"saved with another perception network"):
        IntrinsicEmotions.load(path, other)
    arrays = load_npz(path, IntrinsicEmotions.FORMAT, IntrinsicEmotions.VERSION)
    bad = {**arrays, "mood.weights": arrays["mood.weights"][:1]}
    save_npz(tmp_path / "bad.npz", IntrinsicEmotions.FORMAT, IntrinsicEmotions.VERSION, bad)
    with pytest.raises(SaveFileError, match=r"bad\.npz \(mood\): not a valid nicosim\.gwr"):
        IntrinsicEmotions.load(tmp_path / "bad.npz", perception)
    bad = {**arrays, "config": np.array('{"copies": 0}')}
    save_npz(tmp_path / "cfg.npz", IntrinsicEmotions.FORMAT, IntrinsicEmotions.VERSION, bad)
    with pytest.raises(SaveFileError, match=r"cfg\.npz: not a valid nicosim\.intrinsic file"):
        IntrinsicEmotions.load(tmp_path / "cfg.npz", perception)
    path.write_bytes(path.read_bytes()[:500])
    with pytest.raises(SaveFileError, match=r"user\.npz: corrupt, or not a nicosim\.intrinsic"):
        IntrinsicEmotions.load(path, perception)


def test_bad_interaction_input(features: Features, perception: PerceptionMemory) -> None:
    me = IntrinsicEmotions(perception, seed=0)
    windows = features.windows(HAPPY_DIALOGUE, 0, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"expected features of shape \(windows >= 1, 300\)"):
        me.interact(windows[:0])
    with pytest.raises(ValueError, match=r"expected shape \(m, 300\)"):
        me.interact(windows[:, :299])
    windows[3, 7] = np.nan
    with pytest.raises(ValueError, match=r"NaN or infinite values, the first at row 3, column 7"):
        me.interact(windows)
    assert me.interactions == 0 and me.memory.gwr.num_nodes == 0  # nothing half-done


def test_perception_memory(
    features: Features, perception: PerceptionMemory, tmp_path: Path
) -> None:
    windows = features.windows([ANGER, HAPPY, SAD], 3, np.random.default_rng(3))
    winners = perception.winners(windows)
    assert winners.prototypes.shape == (3, 2, DIM) and winners.labels.shape == (3, 2)
    np.testing.assert_array_equal(winners.labels[:, 0], [ANGER, HAPPY, SAD])
    x, labels = winners.flat()
    assert x.shape == (6, DIM) and labels.tolist() == winners.labels.ravel().tolist()
    perception.save(tmp_path / "perception.npz")
    back = PerceptionMemory.load(tmp_path / "perception.npz", PerceptionConfig(epochs=10))
    assert back.fingerprint() == perception.fingerprint()
    np.testing.assert_array_equal(back.winners(windows).nodes, winners.nodes)
    with pytest.raises(ValueError, match=r"fit it before asking for 2 winners"):
        PerceptionMemory(DIM).winners(windows)
    with pytest.raises(ValueError, match=r"perception labels\[1\]: unknown emotion 'calm'"):
        PerceptionMemory(DIM).fit(windows, ["anger", "calm", "sadness"])


def test_bad_configs() -> None:
    ten = GWRConfig(num_labels=10)
    with pytest.raises(ValueError, match=r"num_labels = 10: expected 5"):
        AffectiveMemory(DIM, ten)
    with pytest.raises(ValueError, match=r"Mood copies = 0"):
        Mood(DIM, copies=0)
    with pytest.raises(ValueError, match=r"IntrinsicConfig.modulation = 'copy': expected one"):
        IntrinsicConfig(modulation="copy")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"IntrinsicConfig.dominance_margin = 2"):
        IntrinsicConfig(dominance_margin=2)
    with pytest.raises(ValueError, match=r"IntrinsicConfig.dominance = 'votes': expected one"):
        IntrinsicConfig(dominance="votes")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"PerceptionConfig.winners = 0"):
        PerceptionConfig(winners=0)
    with pytest.raises(ValueError, match=r"memory labels\[0\] = 5"):
        AffectiveMemory(DIM).update(np.zeros((2, DIM)), [5, 0])


def test_a_state_saved_before_the_evolving_mood_is_refused_by_name(
    features: Features, perception: PerceptionMemory, tmp_path: Path
) -> None:
    """Version 1 (the mood aged per presentation, no modulation reading) and version 2 (the
    memory dominated by its node fractions, no ``dominance``) are not resumed."""
    me = IntrinsicEmotions(perception, seed=1)
    me.interact(features.windows(HAPPY_DIALOGUE, 0, np.random.default_rng(0)))
    me.save(tmp_path / "user.npz")
    arrays = load_npz(tmp_path / "user.npz", IntrinsicEmotions.FORMAT, IntrinsicEmotions.VERSION)
    for old in (1, 2):
        save_npz(tmp_path / "old.npz", IntrinsicEmotions.FORMAT, old, arrays)
        with pytest.raises(SaveFileError, match=rf"old\.npz: nicosim\.intrinsic version {old}, "):
            IntrinsicEmotions.load(tmp_path / "old.npz", perception)


def test_mood_input_is_what_the_next_interaction_trains_the_mood_on(
    features: Features, perception: PerceptionMemory
) -> None:
    me = IntrinsicEmotions(perception, seed=2)
    rng = np.random.default_rng(3)
    for _ in range(2):
        me.interact(features.windows(HAPPY_DIALOGUE, 1, rng))
    dialogue = features.windows(HAPPY_DIALOGUE, 1, rng)
    x, labels, valence = me.mood_input(dialogue)
    assert me.interactions == 2  # nothing changed
    winners = perception.winners(dialogue)
    n = winners.labels.size
    history = len(x) - me.config.copies * n  # every happy winner is copied
    assert valence == 1 and 0 < history <= me.config.copies * len(np.unique(winners.nodes))
    np.testing.assert_array_equal(x[: me.config.copies], np.repeat(winners.flat()[0][:1], 3, 0))
    assert (VALENCE[labels] == 1).all()
    assert me.interact(dialogue).valence == valence
