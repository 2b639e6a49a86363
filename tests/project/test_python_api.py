"""docs/python-api.md's examples run as written, on the tiny models and stories: each
``ReplayConfig(`` of a block gets the tiny settings first (the example's own keywords follow
and win nothing: they name other fields), one participant instead of two, and the blocks run
in order in one folder."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest

from nicosim.paths import repo_root
from tests.support import EVAL, ROOT, TRAIN, tiny_models_config, write_story

DOC = (repo_root() or ROOT) / "docs" / "python-api.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def test_the_page_shows_a_replay_a_resume_a_study_and_a_face_policy() -> None:
    text = "\n".join(_blocks())
    for call in ("run_replay(", "resume=True", "run_study(", "face=SmileWhenHappy()"):
        assert call in text


@pytest.mark.slow
def test_the_python_examples_run(
    tmp_path: Path, tiny_models: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from nicosim.replay.config import Learner

    shutil.copytree(tiny_models, tmp_path / "cache")
    monkeypatch.chdir(tmp_path)
    tiny = {
        "models": tiny_models_config(),
        "learner": Learner(updates_per_dialogue=5),
        "annotators": 3,
        "training_story": str(write_story(tmp_path / "train.toml", "Train", TRAIN)),
        "evaluation_story": str(write_story(tmp_path / "eval.toml", "Eval", EVAL)),
        "cache": str(tmp_path / "cache"),
    }
    scope: dict[str, object] = {"TINY": tiny}
    for block in _blocks():
        # One participant where the page shows two: the same code paths at half the cost.
        code = block.replace("ReplayConfig(", "ReplayConfig(**TINY, ")
        code = code.replace("participants=2", "participants=1")
        exec(compile(code, str(DOC), "exec"), scope)
    first = tmp_path / "runs" / "first"
    assert (first / "index.html").is_file() and (first / "settings.json").is_file()
    assert sorted(p.name for p in (tmp_path / "runs" / "study" / "runs").iterdir()) == [
        "full",
        "random",
    ]
    smile = (tmp_path / "runs" / "smile" / "P1" / "log.jsonl").read_text().splitlines()
    assert len(smile) == len(TRAIN) + len(EVAL)
    from affect.expression.layout import preset

    faces = {tuple(json.loads(r)["code"]) for r in smile}
    assert faces <= {tuple(preset(e).tolist()) for e in ("happiness", "neutral")}
