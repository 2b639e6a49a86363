"""A custom face policy (``run_replay(..., face=)``) leaves its trace: its name and its own
description in ``OUT/face-policy.json``, ``summary.json`` and both pages, whose labels say it
produced the faces (not an online-trained actor); a resume with another policy, or none, is
refused naming the policies, not blaming the stories or the cache."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from affect.expression.layout import preset
from affect.io import SaveFileError
from nicosim.replay import FaceInput, ReplayConfig, resumed_config, run_replay
from nicosim.replay.config import Learner
from nicosim.replay.output.page import faces_labels
from nicosim.replay.run import FACE_POLICY_JSON, face_record
from tests.support import EVAL, TRAIN, tiny_models_config, write_story


@dataclass(frozen=True)
class Neutral:
    """A policy with a description of its own."""

    name: str = "always-neutral"
    description: str = "NICO keeps a neutral face,\n   whatever it feels"

    def face(self, x: FaceInput) -> np.ndarray:
        return preset("neutral")


@dataclass(frozen=True)
class Happy:
    """A policy without a description attribute."""

    name: str = "always-happy"

    def face(self, x: FaceInput) -> np.ndarray:
        return preset("happiness")


def test_a_policy_is_recorded_by_name_and_its_own_description() -> None:
    assert face_record(None) is None
    assert face_record(Happy()) == {"name": "always-happy"}  # a docstring is not a description
    assert face_record(Neutral()) == {
        "name": "always-neutral",
        "description": "NICO keeps a neutral face, whatever it feels",
    }


def test_the_labels_say_what_produced_the_faces() -> None:
    default = faces_labels(None)
    assert default.faces == "online-trained actor"
    assert default.change == "Change after online training"
    custom = faces_labels(face_record(Neutral()))
    assert custom.faces == "face policy always-neutral"
    assert "online" not in custom.change and "always-neutral" in custom.change
    assert "NICO keeps a neutral face" in custom.intro


@pytest.mark.slow
def test_a_custom_policy_is_shown_and_a_resume_names_it(tmp_path: Path, tiny_models: Path) -> None:
    shutil.copytree(tiny_models, tmp_path / "cache")
    config = ReplayConfig(
        participants=1,
        condition="pretrained",
        video=False,
        annotators=3,
        models=tiny_models_config(),
        learner=Learner(updates_per_dialogue=5),
        training_story=str(write_story(tmp_path / "train.toml", "Train", TRAIN)),
        evaluation_story=str(write_story(tmp_path / "eval.toml", "Eval", EVAL)),
        cache=str(tmp_path / "cache"),
    )
    out = tmp_path / "out"
    run_replay(out, config, face=Neutral(), progress=False)
    recorded = {
        "name": "always-neutral",
        "description": "NICO keeps a neutral face, whatever it feels",
    }
    assert json.loads((out / FACE_POLICY_JSON).read_text()) == recorded
    summary = json.loads((out / "summary.json").read_text())
    assert summary["face_policy"] == recorded
    for page in ("index.md", "index.html"):
        text = (out / page).read_text()
        assert "face policy always-neutral" in text, page
        assert "NICO keeps a neutral face, whatever it feels" in text, page
        assert "online-trained" not in text and "Change after online training" not in text, page
        assert "learned online" not in text, page

    # A resume with the condition's faces, or another policy, names what differs.
    with pytest.raises(SaveFileError) as none:
        run_replay(out, resumed_config(out), resume=True, progress=False)
    assert "the face policy 'always-neutral'" in str(none.value)
    assert "the condition's own faces" in str(none.value)
    assert "story" not in str(none.value) and "cache" not in str(none.value)
    with pytest.raises(SaveFileError) as other:
        run_replay(out, resumed_config(out), resume=True, face=Happy(), progress=False)
    assert "'always-neutral'" in str(other.value) and "'always-happy'" in str(other.value)
    # The same policy resumes (a finished replay: its summary written again).
    run_replay(out, resumed_config(out), resume=True, face=Neutral(), progress=False)
    assert json.loads((out / "summary.json").read_text())["face_policy"] == recorded
