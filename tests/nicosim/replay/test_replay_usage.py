"""What a new user hit (issue 12), end to end on tiny models: two replays in one folder, two on
one cache, file modes, summary.json's types, the saved settings and --resume, skipped clips."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from nicosim.cli import main

pytestmark = pytest.mark.slow

TRAIN = [("happiness", "I won!"), ("anger", "They cut my tree!"), ("sadness", "My dog is ill.")]
EVAL = [("sadness", "I miss her."), ("happiness", "Holiday!")]
VOLATILE = ("seconds", "face_latency_s", "clip")  # clip: the cache folder's path
MODELS = [
    "--actors",
    "2",
    "--statements",
    "1",
    "--epochs-vision",
    "1",
    "--epochs-audio",
    "1",
    "--epochs-joint",
    "1",
    "--gwr-epochs",
    "3",
    "--expression-episodes",
    "40",
]


def _story(path: Path, title: str, items: list[tuple[str, str]]) -> Path:
    text = f'format = 1\ntitle = "{title}"\n'
    for emotion, line in items:
        text += f'\n[[dialogue]]\ntext = "{line}"\nemotion = "{emotion}"\nduration = 5.0\n'
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory, tiny_models: Path) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("usage")
    shutil.copytree(tiny_models, root / "cache")
    args = [
        "--cache",
        str(root / "cache"),
        "--participants",
        "1",
        "--workers",
        "1",
        "--training-story",
        str(_story(root / "train.toml", "Train", TRAIN)),
        "--evaluation-story",
        str(_story(root / "eval.toml", "Eval", EVAL)),
        *MODELS,
        "--updates-per-dialogue",
        "5",
        "--annotators",
        "3",
        "--no-video",
        "--quiet",
    ]
    return {"root": root, "args": args, "cache": root / "cache"}


@pytest.fixture(scope="module")
def full(setup: dict[str, Any]) -> Path:
    """A finished replay, written under umask 027."""
    out = setup["root"] / "full"
    old = os.umask(0o027)
    try:
        assert main(["replay", "--out", str(out), *setup["args"]]) == 0
    finally:
        os.umask(old)
    return out


def _rows(out: Path) -> list[dict[str, Any]]:
    rows = [json.loads(line) for line in (out / "P1" / "log.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def _tree(out: Path) -> dict[str, tuple[int, int]]:
    return {str(p): (p.stat().st_mtime_ns, p.stat().st_size) for p in out.rglob("*")}


def test_every_output_file_gets_the_umasks_mode(full: Path) -> None:
    files = [p for p in full.rglob("*") if p.is_file() and p.name != ".nicosim-replay.lock"]
    names = {p.name for p in files}
    assert {"index.md", "summary.json", "log.jsonl", "agent.pt", "moods.png"} <= names
    assert {"intrinsic.npz", "buffer.npz", "settings.json"} <= names
    modes = {p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in files}
    assert set(modes.values()) == {"0o640"}, modes


def test_summary_json_is_all_json_with_every_setting(full: Path) -> None:
    summary = json.loads((full / "summary.json").read_text())

    def strings(v: Any) -> list[str]:
        if isinstance(v, dict):
            return [s for x in v.values() for s in strings(x)]
        if isinstance(v, list):
            return [s for x in v for s in strings(x)]
        return [v] if isinstance(v, str) else []

    assert not [s for s in strings(summary) if s.startswith(("{", "["))]  # no Python reprs
    assert all(isinstance(v, float) for v in summary["models"]["seconds"].values())
    assert isinstance(summary["models"]["metrics"]["val_accuracy_fused"], float)
    # The default perception's vision channel and its reading of the one real face offline.
    models = summary["models"]["metrics"]
    assert models["vision"] == "fer2013" and 0.0 <= models["real_face_happiness"] <= 1.0
    assert "real face happiness" in (full / "index.html").read_text()
    assert all(isinstance(v, float) for v in summary["seconds"].values())
    s = summary["settings"]
    assert (s["--actors"], s["--expression-episodes"], s["--epochs-joint"]) == (2, 40, 1)
    assert s["--annotators"] == 3 and s["--no-video"] is True and s["--seed"] == 0
    assert s["--vision"] == "fer2013"
    assert summary["nicosim"]["version"]
    assert summary["nicosim"]["git_commit"] is None or len(summary["nicosim"]["git_commit"]) >= 40
    page = (full / "index.md").read_text()
    assert "| --expression-episodes | 40 |" in page  # named by option, never by its help
    assert "| --actors | 2 |" in page and "| --sensing | direct |" in page
    assert "online learning.updates_per_dialogue" not in page  # no dotted keys
    assert "updates per dialogue 5" in page


def test_resume_with_only_out_continues_with_the_saved_settings(
    setup: dict[str, Any], full: Path
) -> None:
    out = setup["root"] / "resumed"
    shutil.copytree(full, out)
    progress = out / "P1" / "state" / "progress.json"
    doc = json.loads(progress.read_text())
    assert doc["done"] == 5
    (out / "index.md").unlink()
    # `nicosim replay --out OUT --resume` alone: the saved stories, models, cache and learner.
    assert main(["replay", "--out", str(out), "--resume", "--quiet"]) == 0
    assert _rows(out) == _rows(full) and (out / "index.md").is_file()


def test_a_contradicting_option_on_resume_is_refused_by_name(
    setup: dict[str, Any], full: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = _tree(full)
    assert main(["replay", "--out", str(full), "--resume", "--actors", "3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--actors 3 contradicts" in err and "saved with --actors 2" in err
    assert "--overwrite" not in err and len(err.splitlines()) == 1
    # The same values as saved, given again, are no contradiction.
    assert main(["replay", "--out", str(full), "--resume", *setup["args"]]) == 0
    assert _tree(full).keys() == before.keys()


def test_a_second_replay_into_a_folder_in_use_is_refused(setup: dict[str, Any]) -> None:
    out = setup["root"] / "busy"
    # A person rating at the terminal who has not answered yet: the replay holds the folder.
    first = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "nicosim.cli",
            "replay",
            "--out",
            str(out),
            *setup["args"],
            "--reward",
            "human",
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lock = out / ".nicosim-replay.lock"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (lock.is_file() and lock.read_text().strip()):
        time.sleep(0.05)
    try:
        for extra in ([], ["--resume"], ["--overwrite"]):
            second = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "nicosim.cli",
                    "replay",
                    "--out",
                    str(out),
                    *setup["args"],
                    *extra,
                ],
                capture_output=True,
                text=True,
                timeout=120,
            )
            assert second.returncode == 2, second.stderr
            assert f"in use by process {first.pid}" in second.stderr
            assert "Traceback" not in second.stderr and len(second.stderr.splitlines()) == 1
    finally:
        _, err = first.communicate(input="y\n" * 7, timeout=300)
    assert first.returncode == 0, err
    assert len(_rows(out)) == 5 and (out / "index.md").is_file()


def test_a_second_replay_waits_for_the_first_ones_model_build(
    setup: dict[str, Any], full: Path
) -> None:
    """Two replays on one cache: the second waits for the first's build, then uses it; a
    build killed half-way (a folder without complete.json) is built again, never used."""
    cache = setup["root"] / "cache2"
    shutil.copytree(setup["cache"], cache)
    (expression,) = cache.glob("expression-*")
    shutil.rmtree(expression)
    lock = cache / f".{expression.name}.lock"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            (
                "import sys, shutil\n"
                "from pathlib import Path\n"
                "from nicosim.folders import build_lock\n"
                f"with build_lock(Path({str(lock)!r}), 'x'):\n"
                "    print('held', flush=True)\n"
                "    sys.stdin.readline()  # until the replay says it waits\n"
                f"    shutil.copytree({str(setup['cache'] / expression.name)!r}, "
                f"{str(expression)!r})\n"
            ),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    args = [*setup["args"], "--cache", str(cache)]
    replay = subprocess.Popen(
        [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(setup["root"] / "w"), *args],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
    )
    assert replay.stderr is not None and holder.stdin is not None
    first = replay.stderr.readline()
    assert f"waiting for process {holder.pid}, which is building the expression" in first
    holder.stdin.write("go\n")
    holder.stdin.close()
    holder.wait()
    rest = replay.stderr.read()
    assert replay.wait(timeout=300) == 0, rest
    assert "built by another replay" in rest and "building the" not in rest
    assert _rows(setup["root"] / "w") == _rows(full)
    # A killed build: the checkpoint is there, the completion marker is not.
    (expression / "complete.json").unlink()
    (expression / "reward_curve.png").unlink()
    (expression / "agent.pt").write_bytes(b"half")
    run = subprocess.run(
        [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(setup["root"] / "k"), *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert "building the expression model" in run.stderr
    assert (expression / "complete.json").is_file()
    assert _rows(setup["root"] / "k") == _rows(full)


def test_a_skipped_clip_is_named_on_the_page_and_the_console(
    setup: dict[str, Any], full: Path
) -> None:
    cache = setup["root"] / "cache3"
    shutil.copytree(setup["cache"], cache)
    (clip,) = cache.glob("participants-*/P1/training-02-*.mp4")
    clip.write_bytes(b"\x00broken" * 50)
    out = setup["root"] / "skipped"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "nicosim.cli",
            "replay",
            "--out",
            str(out),
            *setup["args"],
            "--cache",
            str(cache),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert "skipped 1 dialogue(s)" in run.stderr and str(out / "index.html") in run.stderr
    page = (out / "index.md").read_text()
    assert "## Skipped dialogues" in page
    (line,) = [ln for ln in page.splitlines() if clip.name in ln and ln.startswith("| P1 |")]
    assert "| training | 2 |" in line


def test_human_rating_ended_early_exits_3_after_saving(setup: dict[str, Any], full: Path) -> None:
    out = setup["root"] / "human"
    cmd = [
        sys.executable,
        "-m",
        "nicosim.cli",
        "replay",
        "--out",
        str(out),
        *setup["args"],
        "--reward",
        "human",
    ]
    first = subprocess.run(cmd, input="y\n", capture_output=True, text=True, timeout=300)
    assert first.returncode == 3, first.stderr
    intro = first.stdout.index("y (yes) = appropriate")
    assert intro < first.stdout.index("Was NICO's expression appropriate?")
    assert "(7 of 7 faces left, this one included)" in first.stdout
    assert "(6 of 7 faces left" in first.stdout
    journal = json.loads((out / "P1" / "ratings.json").read_text())
    assert [v["answer"] for v in journal.values()] == ["yes"]
    second = subprocess.run(
        [*cmd, "--resume"], input="y\n" * 6, capture_output=True, text=True, timeout=300
    )
    assert second.returncode == 0, second.stderr
