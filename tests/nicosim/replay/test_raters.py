"""The appropriateness oracle, the participants' expressivity and the simulated annotators."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest

from affect.emotions import EMOTIONS
from affect.expression.appropriateness import AppropriatenessOracle, read_face
from affect.expression.layout import preset
from affect.expression.rewards import RatingStopped, SymmetryReward
from nicosim.participants.profile import ExpressivityProfile, SyntheticUser, default_participants
from nicosim.participants.story import Dialogue
from nicosim.replay.raters import (
    Annotators,
    HumanParticipant,
    RatingRequest,
    ScriptedParticipant,
)
from nicosim.replay.record import Take


def _request(intended: str, code: np.ndarray, image: str = "f.png") -> RatingRequest:
    """A training dialogue's rating request for face ``code`` after one portraying ``intended``."""
    take = Take("P1", "training", 0, 0, "Hi", intended, intended, "clip.mp4", None, 3.0)
    mood = tuple(float(v) for v in np.eye(5)[1])
    return RatingRequest(take, mood, tuple(float(v) for v in code), Path(image), "P1")


@pytest.mark.parametrize("emotion", EMOTIONS)
def test_each_preset_reads_as_its_emotion(emotion: str) -> None:
    reading = read_face(preset(emotion))
    assert reading.shown == emotion
    assert reading.shares.sum() == pytest.approx(1.0)
    assert reading.shares[EMOTIONS.index(emotion)] > 0.85


def test_oracle_is_empathic_not_mimicking() -> None:
    oracle = AppropriatenessOracle()
    assert not oracle.appropriate("anger", "anger")  # answering anger with anger escalates
    assert oracle.appropriate("anger", "sadness") and oracle.appropriate("anger", "neutral")
    assert oracle.appropriate("sadness", "sadness") and not oracle.appropriate(
        "sadness", "happiness"
    )
    ok, score, shown = oracle.judge("anger", preset("sadness"))
    assert ok and shown == "sadness" and score > 0.9
    ok, score, shown = oracle.judge("anger", preset("anger"))
    assert not ok and shown == "anger" and score < 0.1
    # The graded score rises as the face moves from the anger preset toward the sadness one.
    scores = [
        oracle.judge("anger", (1 - t) * preset("anger") + t * preset("sadness"))[1]
        for t in np.linspace(0, 1, 6)
    ]
    assert scores[-1] > scores[0] and max(scores) == scores[-1]


def _reference_reading(code: np.ndarray, temperature: float) -> tuple[np.ndarray, np.ndarray]:
    """The module docstring's reading: symmetry scores against each pure face, their softmax."""
    scores = np.array([SymmetryReward()(np.eye(5)[e], code) for e in range(5)])
    z = np.exp((scores - scores.max()) / temperature)
    return scores, z / z.sum()


@pytest.mark.parametrize("temperature", [0.1, 0.4, 1e-3])
def test_face_reading_and_judgement_match_a_reference(temperature: float) -> None:
    oracle = AppropriatenessOracle(temperature=temperature)
    rng = np.random.default_rng(0)
    blends = [(1 - t) * preset("anger") + t * preset("sadness") for t in np.linspace(0, 1, 5)]
    for code in [*blends, *rng.uniform(-1, 1, (5, 16)).astype(np.float32)]:
        scores, shares = _reference_reading(code, temperature)
        reading = read_face(code, temperature)
        assert reading.scores.dtype == np.float32
        np.testing.assert_allclose(reading.scores, scores, rtol=1e-5)
        # A sharp reading (low temperature) is still finite: nearly all on the best emotion.
        np.testing.assert_allclose(reading.shares, shares, rtol=1e-4, atol=1e-12)
        for portrayed in EMOTIONS:
            ok, score, shown = oracle.judge(portrayed, code)
            row = oracle.matrix[EMOTIONS.index(portrayed)]
            assert shown == EMOTIONS[int(np.argmax(scores))]
            assert score == pytest.approx(float(row @ shares), rel=1e-4)
            assert ok == (row[EMOTIONS.index(shown)] >= 0.5)


def test_oracle_thresholds_and_bad_configurations() -> None:
    oracle = AppropriatenessOracle()
    # Entries equal to the threshold count: 0.5 is appropriate at the default threshold.
    assert oracle.appropriate("surprise", "happiness") and oracle.appropriate(
        "neutral", "happiness"
    )
    assert not oracle.appropriate("neutral", "surprise")  # 0.25
    assert AppropriatenessOracle(threshold=1.0).appropriate("anger", "sadness")  # 1 >= 1
    assert not AppropriatenessOracle(threshold=1.0).appropriate("anger", "neutral")
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match=rf"^threshold = {bad}: expected \(0, 1\]$"):
            AppropriatenessOracle(threshold=bad)
    with pytest.raises(ValueError, match=r"^temperature = 0\.0: expected > 0$"):
        AppropriatenessOracle(temperature=0.0)
    where = "appropriateness table"
    for table, message in (
        ([1.0], f"{where}: expected an object of rows keyed by emotion"),
        ({"rage": {}}, f"{where}: unknown portrayed emotion 'rage'"),
        ({"anger": 1.0}, f"{where}: row 'anger' must map robot expressions to numbers"),
        ({"anger": {"sadness": "1"}}, f"{where}: [anger][sadness] = '1': expected a number"),
        ({"anger": {"sadness": True}}, f"{where}: [anger][sadness] = True: expected a number"),
        ({"anger": {"sadness": -0.1}}, f"{where}: [anger][sadness] = -0.1: expected 0..1"),
    ):
        with pytest.raises(ValueError) as exc:
            AppropriatenessOracle(table)  # type: ignore[arg-type]
        assert str(exc.value) == message
    zero: dict[str, dict[str, float]] = {e: {e: 1.0} for e in EMOTIONS}
    zero["happiness"]["anger"] = 0  # 0 is an appropriateness too
    assert AppropriatenessOracle(zero).matrix[1, 0] == 0.0


def test_oracle_table_from_json_and_its_errors(tmp_path: Path) -> None:
    path = tmp_path / "t.json"
    table = {e: {e: 1.0} for e in EMOTIONS}  # a mimicry table, for the sake of the test
    path.write_text(json.dumps({"table": table, "threshold": 0.7}))
    oracle = AppropriatenessOracle.from_json(path)
    assert oracle.appropriate("anger", "anger") and oracle.threshold == 0.7
    assert oracle.temperature == 0.1  # the default
    # A saved configuration reads back as the same oracle; a bare table takes the defaults.
    saved = AppropriatenessOracle(threshold=0.6, temperature=0.3)
    path.write_text(json.dumps(saved.to_json()))
    assert AppropriatenessOracle.from_json(path) == saved
    path.write_text(json.dumps({"table": table}))
    assert AppropriatenessOracle.from_json(path).to_json() == {
        "table": table,
        "threshold": 0.5,
        "temperature": 0.1,
    }
    path.write_text(json.dumps({"table": table, "size": 1, "colour": 2}))
    with pytest.raises(ValueError, match=r"^\S*t\.json: unknown field\(s\) colour, size$"):
        AppropriatenessOracle.from_json(path)
    path.write_text(json.dumps({"table": {"anger": {"rage": 1.0}}}))
    with pytest.raises(ValueError) as exc:
        AppropriatenessOracle.from_json(path)
    assert str(exc.value) == (
        f"{path}: appropriateness table: row 'anger': unknown expression 'rage'"
    )
    path.write_text(json.dumps({"anger": {"rage": 1.0}}))
    with pytest.raises(ValueError, match=r"t.json: .*row 'anger': unknown expression 'rage'"):
        AppropriatenessOracle.from_json(path)
    path.write_text(json.dumps({"anger": {"sadness": 2}}))
    with pytest.raises(ValueError, match=r"\[anger\]\[sadness\] = 2: expected 0..1"):
        AppropriatenessOracle.from_json(path)
    path.write_text(json.dumps({"anger": {"sadness": 1.0}}))
    with pytest.raises(ValueError, match="no appropriate expression for 'happiness'"):
        AppropriatenessOracle.from_json(path)
    path.write_text("{")
    with pytest.raises(ValueError, match="cannot read the appropriateness table"):
        AppropriatenessOracle.from_json(path)


def test_expressivity_is_deterministic_and_follows_the_profile() -> None:
    d = Dialogue("I am so happy!", "happiness", 5.5)
    faithful = SyntheticUser("P1", "17", ExpressivityProfile(1.0))
    assert all(faithful.expressed("training", i, d) == "happiness" for i in range(50))
    leaky = SyntheticUser("P3", "19", ExpressivityProfile(0.5, {"happiness": "surprise"}))
    shown = [leaky.expressed("training", i, d) for i in range(200)]
    assert set(shown) == {"happiness", "surprise"}
    assert 0.35 < shown.count("surprise") / 200 < 0.65
    assert shown == [leaky.expressed("training", i, d) for i in range(200)]
    other = SyntheticUser("P3", "19", leaky.profile, seed=1)
    assert shown != [other.expressed("training", i, d) for i in range(200)]
    users = default_participants(6)
    assert [u.pid for u in users] == [f"P{k}" for k in range(1, 7)]
    assert len({u.actor for u in users}) == 6 and min(int(u.actor) for u in users) > 16
    with pytest.raises(ValueError, match="fidelity"):
        ExpressivityProfile(1.5)


def test_annotators_judge_what_was_expressed_with_their_own_noise() -> None:
    oracle = AppropriatenessOracle()
    panel = Annotators(10, seed=0)
    votes = [panel.rate(oracle, "anger", "sadness", "P1", "evaluation", i) for i in range(40)]
    assert all(len(v) == 10 for v in votes)
    mean = float(np.mean(votes))
    assert 0.7 < mean < 1.0  # mostly appropriate, not unanimously (noise)
    assert (
        np.mean([panel.rate(oracle, "anger", "anger", "P1", "evaluation", i) for i in range(40)])
        < 0.3
    )
    assert votes == [
        panel.rate(oracle, "anger", "sadness", "P1", "evaluation", i) for i in range(40)
    ]
    # The participant judges by intent: a sad face after a happy-looking clip that meant anger.
    participant = ScriptedParticipant(oracle)
    assert participant.rate(_request("anger", preset("sadness"))).appropriate


def test_human_participant_reads_answers_and_stops_at_end_of_input() -> None:
    answers = iter(["maybe", "Y", "n", " s "])
    out = io.StringIO()
    human = HumanParticipant(lambda prompt: next(answers), out)
    r1 = human.rate(_request("happiness", preset("happiness")))
    r2 = human.rate(_request("happiness", preset("anger")))
    r3 = human.rate(_request("happiness", preset("anger")))
    assert (r1.appropriate, r1.reward, r2.reward, r3.reward) == (True, 1.0, 0.0, None)
    assert "please answer yes, no or skip" in out.getvalue() and "f.png" in out.getvalue()

    def eof(prompt: str) -> str:
        raise EOFError

    with pytest.raises(RatingStopped):
        HumanParticipant(eof, out).rate(_request("happiness", preset("anger")))


@pytest.mark.parametrize(("a", "b"), [("anger", "sadness"), ("happiness", "surprise")])
@pytest.mark.parametrize("weight", [0.3, 0.5, 0.7])
def test_a_face_from_a_mixed_mood_is_judged_by_the_one_emotion_it_reads_as(
    a: str, b: str, weight: float
) -> None:
    """docs/affect.md: a face made from a mixed mood is read as the one pure emotion it best
    resembles; the participant calls it appropriate when the table's entry of the dialogue's
    portrayed emotion and that shown emotion reaches the threshold, and their graded reward is
    the table's row weighted by the face's shares; the annotators judge the shown emotion
    against what they saw expressed. Neither sees the mood itself."""
    from nicosim.training.expression_outputs import GALLERY_MOODS

    assert f"{a}+{b}" in GALLERY_MOODS  # the gallery shows such faces
    oracle = AppropriatenessOracle()
    code = (weight * preset(a) + (1 - weight) * preset(b)).astype(np.float32)
    reading = read_face(code)
    assert reading.shares.sum() == pytest.approx(1.0)
    for portrayed in EMOTIONS:
        ok, score, shown = oracle.judge(portrayed, code)
        row = oracle.matrix[EMOTIONS.index(portrayed)]
        assert shown == reading.shown
        assert ok == (row[EMOTIONS.index(shown)] >= oracle.threshold)
        assert score == pytest.approx(float(row @ reading.shares))
    # A perfect annotator agrees with the table on the shown emotion for what they saw.
    panel = Annotators(3, accuracy=(1.0, 1.0), lapse=0.0, seed=0)
    votes = panel.rate(oracle, a, reading.shown, "P1", "evaluation", 0)
    assert votes == [oracle.appropriate(a, reading.shown)] * 3


def test_an_anger_and_sadness_blend_reads_as_neutral() -> None:
    """The even blend of the anger and sadness presets reads as neutral (their brows cancel):
    appropriate for an angry or a sad dialogue by the table, but not the sadness the mood
    holds half of."""
    reading = read_face((0.5 * preset("anger") + 0.5 * preset("sadness")).astype(np.float32))
    assert reading.shown == "neutral"
