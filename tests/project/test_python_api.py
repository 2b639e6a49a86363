"""docs/python-api.md's examples run as written, each pasted into a script of its own and run
with ``python file.py`` in a fresh process (cwd a temporary folder), on the tiny models and
stories: each ``ReplayConfig(`` of a block gets the tiny settings first (a preamble loads them;
the example's own keywords follow and win nothing: they name other fields), the study's runs
one participant instead of two, and the blocks run in order in one folder. A script whose
call would start worker processes without the ``if __name__ == "__main__":`` guard fails with
one sentence, before any worker starts."""

from __future__ import annotations

import json
import pickle
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nicosim.paths import repo_root
from nicosim.spawning import unguarded_message
from tests.support import EVAL, ROOT, TRAIN, tiny_models_config, write_story

DOC = (repo_root() or ROOT) / "docs" / "python-api.md"


def _blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def _tiny(root: Path) -> Path:
    """The tiny settings, pickled for the scripts' preamble; the cache a copy of the models."""
    from nicosim.replay.config import Learner

    tiny = {
        "models": tiny_models_config(),
        "learner": Learner(updates_per_dialogue=5),
        "annotators": 3,
        "training_story": str(write_story(root / "train.toml", "Train", TRAIN)),
        "evaluation_story": str(write_story(root / "eval.toml", "Eval", EVAL)),
        "cache": str(root / "cache"),
    }
    path = root / "tiny.pickle"
    path.write_bytes(pickle.dumps(tiny))
    return path


def _script(root: Path, name: str, block: str, tiny: Path) -> Path:
    """``block`` as a script, after a preamble that loads ``TINY``."""
    code = block.replace("ReplayConfig(", "ReplayConfig(**TINY, ")
    preamble = (
        f"import pickle as _pickle\n\nTINY = _pickle.loads(open({str(tiny)!r}, 'rb').read())\n\n"
    )
    path = root / name
    path.write_text(preamble + code)
    return path


def _python(script: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``python script`` in ``cwd`` (a fresh process)."""
    return subprocess.run(
        [sys.executable, str(script)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_the_page_shows_a_replay_a_resume_a_study_and_a_face_policy() -> None:
    text = "\n".join(_blocks())
    for call in ("run_replay(", "resume=True", "run_study(", "face=SmileWhenHappy()"):
        assert call in text
    assert 'if __name__ == "__main__":' in _blocks()[0]  # its workers import the script


@pytest.mark.slow
def test_the_python_examples_run_as_scripts(tmp_path: Path, tiny_models: Path) -> None:
    shutil.copytree(tiny_models, tmp_path / "cache")
    tiny = _tiny(tmp_path)
    for i, block in enumerate(_blocks()):
        if "run_study(" in block:  # one participant per run: the same code paths, cheaper
            block = block.replace("participants=2", "participants=1")
        script = _script(tmp_path, f"example_{i}.py", block, tiny)
        done = _python(script, tmp_path)
        assert done.returncode == 0, f"{DOC.name}'s block {i + 1}:\n{done.stderr[-3000:]}"
    first = tmp_path / "runs" / "first"
    assert (first / "index.html").is_file() and (first / "settings.json").is_file()
    assert {p.name for p in first.glob("P*")} == {"P1", "P2"}  # in two worker processes
    assert sorted(p.name for p in (tmp_path / "runs" / "study" / "runs").iterdir()) == [
        "full",
        "random",
    ]
    smile = (tmp_path / "runs" / "smile" / "P1" / "log.jsonl").read_text().splitlines()
    assert len(smile) == len(TRAIN) + len(EVAL)
    from affect.expression.layout import preset

    faces = {tuple(json.loads(r)["code"]) for r in smile}
    assert faces <= {tuple(preset(e).tolist()) for e in ("happiness", "neutral")}


_UNGUARDED = {
    "run_replay": """\
from pathlib import Path

from nicosim.replay import ReplayConfig, run_replay

run_replay(Path("runs/bare"), ReplayConfig(participants=2, video=False), workers=2)
""",
    "run_study": """\
from pathlib import Path

from nicosim.replay import ReplayConfig
from nicosim.study.config import StudyConfig
from nicosim.study.execute import run_study


def main() -> None:
    study = StudyConfig(conditions=("full",), seeds=(0,), replay=ReplayConfig(participants=2))
    run_study(Path("runs/bare"), study, workers=2, progress=False)


main()
""",
}


@pytest.mark.parametrize("call", sorted(_UNGUARDED))
def test_an_unguarded_script_that_would_spawn_workers_is_refused_in_one_sentence(
    tmp_path: Path, call: str
) -> None:
    tiny = _tiny(tmp_path)  # no models: it is refused before any is built
    done = _python(_script(tmp_path, "bare.py", _UNGUARDED[call], tiny), tmp_path)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines()[-1].endswith(f"InvalidInput: {unguarded_message(call)}")
    for pool in ("BrokenProcessPool", "multiprocessing", "concurrent", "distributed", "Nanny"):
        assert pool not in done.stderr
    assert not (tmp_path / "runs").exists()  # refused before its folder was made
    assert not (tmp_path / "cache").exists()


def test_a_guarded_call_and_one_from_a_function_are_let_through(tmp_path: Path) -> None:
    script = tmp_path / "guarded.py"
    script.write_text(
        "from nicosim.spawning import check_guarded\n\n\n"
        "def later() -> None:\n    check_guarded('run_replay')\n\n\n"
        "if __name__ == '__main__':\n    later()\n    print('ok')\n"
    )
    done = _python(script, tmp_path)
    assert (done.returncode, done.stdout) == (0, "ok\n"), done.stderr
