"""ReplayConfig: validation in one place, settings.json its serialisation, resume refusing a
contradiction by name; the dialogue records and the conditions' strategies."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from affect.io import SaveFileError
from nicosim.cache.models import ModelsConfig
from nicosim.errors import InvalidInput, InvalidSetting
from nicosim.eyes.config import SensingConfig
from nicosim.replay.conditions import BEHAVIOURS, CONDITIONS, FaceInput, RandomFace
from nicosim.replay.config import (
    FLAGS,
    OPTIONS,
    Learner,
    ReplayConfig,
    flag,
    read_settings,
    write_settings,
)
from nicosim.replay.record import (
    Baseline,
    DialogueRecord,
    Face,
    Felt,
    Perceived,
    Ratings,
    SkippedDialogue,
    Take,
)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"participants": 0}, "--participants must be >= 1, got 0"),
        ({"participants": 100}, "--participants must be <= 99, got 100"),
        ({"annotators": 1001}, "--annotators must be <= 1000, got 1001"),
        ({"learner": Learner(batch_size=0)}, "--batch-size must be >= 1, got 0"),
        ({"learner": Learner(updates_per_dialogue=-1)}, "--updates-per-dialogue must be >= 0"),
        ({"models": ModelsConfig(seed=-1)}, "--model-seed must be >= 0, got -1"),
        ({"models": ModelsConfig(epochs_joint=0)}, "--epochs-joint must be >= 1, got 0"),
        ({"models": ModelsConfig(actors=1)}, "--actors must be >= 2, got 1"),
        ({"models": ModelsConfig(held_out=("01",))}, "follow from --data, --dataset"),
        ({"reward": "web", "participants": 2}, "--reward web: one participant rates"),
        ({"live": True}, "--live: one person .* leave --reward out .* not --reward scripted"),
        ({"live": True, "reward": "web", "participants": 1}, "--live: no story video"),
        ({"condition": "telepathy"}, "--condition = 'telepathy': expected one of full"),
        ({"reward": "dice"}, "--reward 'dice': expected one of scripted"),
        ({"sensing": SensingConfig(distance_m=2.0)}, "--participant-distance does nothing"),
        ({"learner": Learner(rehearsal=False, rated_fraction=0.2)}, "--rated-fraction does"),
    ],
)
def test_a_config_no_replay_can_run_is_refused_by_setting(
    changes: dict[str, object], message: str
) -> None:
    """The library names the settings by field (a Python caller's names); the command line
    shows each as its option."""
    with pytest.raises(InvalidSetting) as caught:
        ReplayConfig(**changes)  # type: ignore[arg-type]
    assert re.search(message, caught.value.named(flag)), caught.value.named(flag)
    assert caught.value.settings and all(f in FLAGS or "." in f for f in caught.value.settings)
    assert "--" not in str(caught.value)  # the fields, not the flags
    assert str(caught.value) == caught.value.named(lambda field: field)


def test_the_config_is_its_json_and_paths_are_absolute(tmp_path: Path) -> None:
    story = tmp_path / "s.toml"
    config = ReplayConfig(
        participants=2,
        condition="mimicry",
        training_story=str(story),
        learner=Learner(10, 8),
        models=ModelsConfig(actors=2, epochs_vision=1),
        video=False,
    )
    doc = json.loads(json.dumps(config.to_json()))
    assert doc["learner"]["batch_size"] == 8 and doc["models"]["held_out"] == []
    assert ReplayConfig.from_json(doc) == config
    assert Path(config.training_story or "").is_absolute()
    write_settings(tmp_path, config)
    assert read_settings(tmp_path) == config
    with pytest.raises(InvalidInput, match=r"config: models\.colour: unknown key"):
        ReplayConfig.from_json(doc | {"models": doc["models"] | {"colour": 1}})


def test_settings_of_an_earlier_version_are_refused_by_name(tmp_path: Path) -> None:
    (tmp_path / "settings.json").write_text(
        json.dumps({"format": "nicosim.replay.settings", "version": 1, "options": {}})
    )
    with pytest.raises(SaveFileError, match="settings version 1 of an earlier nicosim"):
        read_settings(tmp_path)
    assert read_settings(tmp_path / "none") is None


def test_options_map_onto_fields_and_a_resume_refuses_a_contradiction_by_name() -> None:
    assert {o.name for o in OPTIONS} >= {"updates_per_dialogue", "no_video", "model_seed"}
    given = {"seed": 3, "actors": 2, "no_video": True, "updates_per_dialogue": 11, "quiet": None}
    config = ReplayConfig.from_options({k: v for k, v in given.items() if k != "quiet"})
    assert config.models.seed == 3  # a new replay's model seed is its seed
    assert (config.models.actors, config.video, config.learner.updates_per_dialogue) == (
        2,
        False,
        11,
    )
    # A resume: the saved config, the same values given again are no contradiction.
    assert ReplayConfig.from_options({"actors": 2, "seed": 3}, config, "out") == config
    assert ReplayConfig.from_options({}, config, "out") == config
    with pytest.raises(InvalidSetting) as info:
        ReplayConfig.from_options({"updates_per_dialogue": 12}, config, "out")
    assert info.value.settings == ("learner.updates_per_dialogue",)
    assert info.value.named(flag) == (
        "--updates-per-dialogue 12 contradicts the replay in out, saved with "
        "--updates-per-dialogue 11: leave --updates-per-dialogue out to continue it as it was "
        "started, or give another --out folder for new settings"
    )
    with pytest.raises(InvalidSetting, match=r"^live \(given\) contradicts .* live \(not given"):
        ReplayConfig.from_options({"live": True}, config, "out")
    # The cache does not change the results: another one is no contradiction.
    moved = ReplayConfig.from_options({"cache": Path("/elsewhere")}, config, "out")
    assert moved.cache == "/elsewhere"
    # --live implies the web reward, one participant and no video, unless given otherwise.
    live = ReplayConfig.from_options({"live": True})
    assert (live.reward, live.participants, live.video) == ("web", 1, False)
    with pytest.raises(InvalidSetting) as info:
        ReplayConfig.from_options({"live": True, "participants": 2})
    assert re.search(r"leave --participants out .* not --participants 2", info.value.named(flag))


def test_the_summary_describes_every_setting_by_option() -> None:
    """By its option, field and value; never by its help (issue 25: the help cut at its first
    " (" read "--vision (the perception's vision channel: paper)" on the page)."""
    config = ReplayConfig(models=ModelsConfig(vision="paper"))
    described = {option: (field, value) for option, field, value in config.described()}
    assert described["--no-video"] == ("video", False)
    assert described["--actors"] == ("models.actors", 16)
    assert described["--vision"] == ("models.vision", "paper")
    assert len(described) == len(OPTIONS)


def _take(phase: str = "training") -> Take:
    return Take("P1", phase, 0, 3, "hi", "happiness", "surprise", "c.mp4", None, 5.0)  # type: ignore[arg-type]


def test_a_row_is_its_stages_in_the_logs_key_order() -> None:
    felt = Felt((0.2,) * 5, (0.1, 0.2, 0.3, 0.2, 0.2), 1)
    face = Face((0.5,) * 16, "faces/04-training-01.png")
    ratings = Ratings("happiness", 0.8, True, "scripted", (True, False), 0.5)
    seconds = {"perception": 1.0, "affect": 0.25, "actor": 0.25, "render": 0.5}
    row = DialogueRecord(
        _take(), Perceived(2, ("anger", "neutral")), felt, face, ratings, None, seconds
    ).to_json()
    head = [
        "participant",
        "phase",
        "index",
        "step",
        "text",
        "portrayed",
        "expressed",
        "clip",
        "audio",
        "duration_s",
        "status",
        "error",
    ]
    assert list(row)[:12] == head
    assert list(row)[-7:] == [
        "shown",
        "reward",
        "participant_rating",
        "participant_answer",
        "annotator_ratings",
        "annotator_mean",
        "baseline",
    ]
    assert row["face_latency_s"] == 1.0 and row["perceived"] == ["anger", "neutral"]
    base = Baseline(Face((0.0,) * 16, "faces/x-pretrained.png"), "neutral", False, "scripted", 0.0)
    ev = DialogueRecord(
        _take("evaluation"), Perceived(1, ("anger",)), felt, face, ratings, base, seconds
    ).to_json()
    assert list(ev).index("baseline") < list(ev).index("shown")  # as the first logs had it
    assert ev["baseline"] == {
        "code": [0.0] * 16,
        "face": "faces/x-pretrained.png",
        "shown": "neutral",
        "participant_rating": False,
        "participant_answer": "scripted",
        "annotator_mean": 0.0,
    }


def test_a_skipped_dialogue_is_a_record_too() -> None:
    row = SkippedDialogue(
        _take(), "c.mp4: no face", Felt((0.0,) * 5, (0.0,) * 5, 0), Face((0.0,) * 16, ""), "neutral"
    ).to_json()
    assert row["status"] == "skipped" and row["error"] == "c.mp4: no face"
    assert row["windows"] == 0 and row["reward"] is None and row["baseline"] is None
    assert "participant_answer" not in row  # as the logs of skipped dialogues always were
    assert len(row) == 12 + 15


def test_every_condition_is_a_strategy_and_random_faces_are_keyed() -> None:
    assert set(BEHAVIOURS) == set(CONDITIONS)
    assert not BEHAVIOURS["mimicry"].feels and BEHAVIOURS["no-memory"].modulation == "none"
    assert BEHAVIOURS["literal"].modulation == "literal"
    assert BEHAVIOURS["full"].intrinsic() is None  # the model's own: the history reading
    assert [c for c in CONDITIONS if BEHAVIOURS[c].learns] == ["full", "no-memory", "literal"]
    x = FaceInput(None, None, None, False, "P1", 0, 4)  # type: ignore[arg-type]
    a, b = RandomFace().face(x), RandomFace().face(x)
    assert np.array_equal(a, b) and a.shape == (16,) and np.abs(a).max() <= 1.0
