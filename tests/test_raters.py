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
from affect.expression.rewards import RatingStopped
from nicosim.replay.raters import AnnotatorPanel, HumanParticipant, ScriptedParticipant
from nicosim.replay.story import Dialogue
from nicosim.replay.users import ExpressivityProfile, SyntheticUser, default_participants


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


def test_oracle_table_from_json_and_its_errors(tmp_path: Path) -> None:
    path = tmp_path / "t.json"
    table = {e: {e: 1.0} for e in EMOTIONS}  # a mimicry table, for the sake of the test
    path.write_text(json.dumps({"table": table, "threshold": 0.7}))
    oracle = AppropriatenessOracle.from_json(path)
    assert oracle.appropriate("anger", "anger") and oracle.threshold == 0.7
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
    panel = AnnotatorPanel(10, seed=0)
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
    assert participant.rate("anger", preset("sadness")).appropriate


def test_human_participant_reads_answers_and_stops_at_end_of_input() -> None:
    answers = iter(["maybe", "Y", "n", " s "])
    out = io.StringIO()
    human = HumanParticipant(lambda prompt: next(answers), out)
    context = {"mood": np.eye(5)[1], "text": "Hi", "face": "f.png", "header": "P1"}
    r1 = human.rate("happiness", preset("happiness"), **context)
    r2 = human.rate("happiness", preset("anger"), **context)
    r3 = human.rate("happiness", preset("anger"), **context)
    assert (r1.appropriate, r1.reward, r2.reward, r3.reward) == (True, 1.0, 0.0, None)
    assert "please answer yes, no or skip" in out.getvalue() and "f.png" in out.getvalue()

    def eof(prompt: str) -> str:
        raise EOFError

    with pytest.raises(RatingStopped):
        HumanParticipant(eof, out).rate("happiness", preset("anger"), **context)
