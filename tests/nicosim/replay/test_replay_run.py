"""The replay's run and resume, end to end on tiny models: what a run writes (logs, faces,
videos, page, summary, file modes), the same results with any number of workers, after a kill
and on resume, resumes that refuse a contradiction, two replays on one folder or one cache,
the robot's face, a person's ratings, clips from a data folder; and the per-process perception
(quick)."""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import av
import numpy as np
import pytest
import torch
from sklearn.metrics import cohen_kappa_score

from affect.perception.audio import AudioConfig
from affect.perception.checkpoint import save_checkpoint
from affect.perception.face_crops import FaceConfig
from affect.perception.mccnn import MCCNN, MCCNNConfig
from nicosim.cli import main
from tests.support import (
    TINY_MODEL_OPTIONS,
    kill_after,
    tiny_args,
    tiny_models_config,
    write_story,
)

VOLATILE = ("seconds", "face_latency_s")

# One participant's shorter stories (3 training dialogues, 2 evaluation ones), for `single`.
SHORT_TRAIN = [
    ("happiness", "I won!"),
    ("anger", "They cut my tree!"),
    ("sadness", "My dog is ill."),
]
SHORT_EVAL = [("sadness", "I miss her."), ("happiness", "Holiday!")]


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory, tiny_models: Path) -> dict[str, Any]:
    """Tiny models in a shared cache, two short stories and the common arguments of the tiny
    replay (two participants, ``tests.support.tiny_args``)."""
    root = tmp_path_factory.mktemp("replay")
    shutil.copytree(tiny_models, root / "cache")
    return {"root": root, "args": tiny_args(root, root / "cache")}


@pytest.fixture(scope="module")
def uninterrupted(setup: dict[str, Any]) -> Path:
    out = setup["root"] / "full"
    assert main(["replay", "--out", str(out), "--workers", "2", *setup["args"]]) == 0
    return out


@pytest.fixture(scope="module")
def single(tmp_path_factory: pytest.TempPathFactory, tiny_models: Path) -> dict[str, Any]:
    """One participant on the shorter stories, one worker, no video (what a new user hit,
    issue 12)."""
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
        str(write_story(root / "train.toml", "Train", SHORT_TRAIN)),
        "--evaluation-story",
        str(write_story(root / "eval.toml", "Eval", SHORT_EVAL)),
        *TINY_MODEL_OPTIONS,
        "--updates-per-dialogue",
        "5",
        "--annotators",
        "3",
        "--no-video",
        "--quiet",
    ]
    return {"root": root, "args": args, "cache": root / "cache"}


@pytest.fixture(scope="module")
def full(single: dict[str, Any]) -> Path:
    """`single`'s finished replay, written under umask 027."""
    out = single["root"] / "full"
    old = os.umask(0o027)
    try:
        assert main(["replay", "--out", str(out), *single["args"]]) == 0
    finally:
        os.umask(old)
    return out


def _command(out: Path, *args: str) -> list[str]:
    """``nicosim replay --out OUT ARGS`` as a separate Python process."""
    return [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(out), *args]


def _rows(out: Path, pid: str) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / pid / "log.jsonl").read_text().splitlines()]


def _stable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


def _results(out: Path) -> list[dict[str, Any]]:
    """P1's rows without timings and the clips' paths (they name the cache folder)."""
    return [{k: v for k, v in r.items() if k != "clip"} for r in _stable(_rows(out, "P1"))]


def _tree(out: Path) -> dict[str, tuple[int, int]]:
    return {str(p): (p.stat().st_mtime_ns, p.stat().st_size) for p in out.rglob("*")}


# --- What a run writes: logs, faces, videos, the page, summary.json, file modes


def _kappa(a: list[bool], b: list[bool]) -> float | None:
    """scikit-learn's Cohen's kappa; None where it is undefined (one answer from both)."""
    if not a or len(set(a) | set(b)) == 1:
        return None
    return float(cohen_kappa_score(a, b))


def _near(value: float) -> Any:
    """Equal as ``summary.json`` stores figures: to 6 decimals (``stored_figures``)."""
    return pytest.approx(value, abs=1e-6)


def _check_summary_from_logs(summary: dict[str, Any], logs: dict[str, list[dict]]) -> None:
    """``summary.json``'s appropriateness and kappa, recomputed from the ``log.jsonl`` files."""
    pooled_p: list[bool] = []
    pooled_v: list[bool] = []
    per: dict[str, tuple[float, float]] = {}
    for pid, rows in logs.items():
        ev = [r for r in rows if r["phase"] == "evaluation"]
        said = [bool(r["participant_rating"]) for r in ev]
        # The mean annotator says yes when at least half the annotators do (ties are a yes).
        votes = [2 * sum(r["annotator_ratings"]) >= len(r["annotator_ratings"]) for r in ev]
        for r in ev:
            assert r["annotator_mean"] == pytest.approx(np.mean(r["annotator_ratings"]))
        got = summary["participants"][pid]
        appropriateness = sum(said) / len(ev)
        baseline = np.mean([bool(r["baseline"]["participant_rating"]) for r in ev])
        assert got["appropriateness"] == _near(appropriateness)
        assert got["baseline_appropriateness"] == _near(baseline)
        assert got["annotator_appropriateness"] == _near(
            np.mean([np.mean(r["annotator_ratings"]) for r in ev])
        )
        assert got["kappa"] == _near(_kappa(said, votes))
        per[pid] = (appropriateness, float(baseline))
        pooled_p += said
        pooled_v += votes
    overall = summary["overall"]
    assert overall["appropriateness"] == _near(np.mean([a for a, _ in per.values()]))
    assert overall["improvement"] == _near(
        np.mean([a for a, _ in per.values()]) - np.mean([b for _, b in per.values()])
    )
    assert overall["kappa"] == _near(_kappa(pooled_p, pooled_v))


@pytest.mark.slow
def test_replay_writes_what_a_researcher_needs(uninterrupted: Path) -> None:
    out = uninterrupted
    for pid in ("P1", "P2"):
        rows = _rows(out, pid)
        assert [r["phase"] for r in rows] == ["training"] * 4 + ["evaluation"] * 2
        for r in rows:
            assert r["status"] == "ok", r["error"]
            assert r["windows"] >= 8 and len(r["perceived"]) == r["windows"]
            assert len(r["mood"]) == 5 and abs(sum(r["mood"]) - 1) < 1e-6
            assert len(r["code"]) == 16 and all(-1 <= c <= 1 for c in r["code"])
            assert len(r["annotator_ratings"]) == 4
            assert (out / pid / r["face"]).is_file()
            stages = r["seconds"]
            assert r["face_latency_s"] == stages["affect"] + stages["actor"] + stages["render"]
        assert all(r["reward"] is not None for r in rows[:4])
        assert all(r["baseline"]["shown"] for r in rows[4:])
        with av.open(str(out / pid / "story.mp4")) as video:
            assert video.streams.video[0].frames > 25 * 6 * 5
            assert video.streams.audio[0].codec_context.name == "aac"  # the voices
        assert (out / pid / "mood.png").stat().st_size > 1000
    summary = json.loads((out / "summary.json").read_text())
    _check_summary_from_logs(summary["evaluation"], {p: _rows(out, p) for p in ("P1", "P2")})
    assert summary["timing"]["dialogues"] == 12
    assert summary["timing"]["realtime_factor"] > 0
    page = (out / "index.md").read_text()
    assert "appropriateness.png" in page and "moods.png" in page
    # index.html: readable on its own from the file system, every link to a file that exists.
    html = (out / "index.html").read_text()
    links = set(re.findall(r'(?:href|src)="([^"#]+)"', html))
    assert {"appropriateness.png", "moods.png", "P1/story.mp4", "P2/mood.png"} <= links
    faces = {f"{pid}/{r['face']}" for pid in ("P1", "P2") for r in _rows(out, pid)}
    faces |= {f"{pid}/{r['baseline']['face']}" for pid in ("P1", "P2") for r in _rows(out, pid)[4:]}
    assert faces <= links  # every face, training and evaluation, both actors
    assert all((out / link).is_file() for link in links)
    assert "//" not in "".join(links)  # nothing from outside
    assert '<video controls preload="metadata" src="P1/story.mp4">' in html
    assert "participants" in summary["run"] and "real_annotators" not in summary
    # What was run, by option and value; what "appropriate" means, under the preset faces.
    assert summary["run"]["--participants"] == 2 and "<td>--participants</td><td>2</td>" in html
    assert 'What "appropriate" means' in html and "presets/anger.png" in links
    assert "2 participants told NICO" in html


@pytest.mark.slow
def test_every_output_file_gets_the_umasks_mode(full: Path) -> None:
    files = [p for p in full.rglob("*") if p.is_file() and p.name != ".nicosim-replay.lock"]
    names = {p.name for p in files}
    assert {"index.md", "summary.json", "log.jsonl", "agent.pt", "moods.png"} <= names
    assert {"intrinsic.npz", "buffer.npz", "settings.json"} <= names
    modes = {p.name: oct(stat.S_IMODE(p.stat().st_mode)) for p in files}
    assert set(modes.values()) == {"0o640"}, modes


@pytest.mark.slow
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


@pytest.mark.slow
def test_a_skipped_clip_is_named_on_the_page_and_the_console(
    single: dict[str, Any], full: Path
) -> None:
    cache = single["root"] / "cache3"
    shutil.copytree(single["cache"], cache)
    (clip,) = cache.glob("participants-*/P1/training-02-*.mp4")
    clip.write_bytes(b"\x00broken" * 50)
    out = single["root"] / "skipped"
    run = subprocess.run(
        _command(out, *single["args"], "--cache", str(cache)),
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


# --- The same results: any number of workers, a rebuilt cache, after a kill, on resume


def _model_files(cache: Path) -> dict[str, bytes]:
    """The trained models in a cache (MCCNN, Perception GWR, pre-trained actor), by name."""
    files = [*cache.glob("perception-*/mccnn.pt"), *cache.glob("perception-*/perception_gwr-*.npz")]
    files += cache.glob("expression-*/agent.pt")
    return {str(p.relative_to(cache)): p.read_bytes() for p in files}


@pytest.mark.slow
def test_same_seed_same_result_with_any_number_of_workers_and_a_rebuilt_cache(
    setup: dict[str, Any], uninterrupted: Path
) -> None:
    out, rebuilt = setup["root"] / "serial", setup["root"] / "rebuilt-cache"
    args = list(setup["args"])
    args[args.index("--cache") + 1] = str(rebuilt)  # an empty cache: everything is built
    assert main(["replay", "--out", str(out), "--workers", "1", "--no-video", *args]) == 0
    # Every model is built again in the empty cache, byte for byte the first build's.
    first_cache = setup["root"] / "cache"
    first = _model_files(first_cache)
    assert len(first) == 3 and _model_files(rebuilt) == first
    for pid in ("P1", "P2"):
        # The participants' clips are cached beside the models, in the other cache.
        rows = json.dumps(_stable(_rows(out, pid))).replace(str(rebuilt), str(first_cache))
        assert json.loads(rows) == _stable(_rows(uninterrupted, pid))


@pytest.mark.slow
def test_killed_replay_resumes_to_the_same_results(
    setup: dict[str, Any], uninterrupted: Path
) -> None:
    out = setup["root"] / "killed"
    cmd = _command(out, "--workers", "1", "--no-video", *setup["args"])
    done = kill_after(cmd, out / "P1" / "state" / "progress.json", 2)
    assert 2 <= done < 6
    assert (
        main(
            [
                "replay",
                "--out",
                str(out),
                "--resume",
                "--workers",
                "1",
                "--no-video",
                *setup["args"],
            ]
        )
        == 0
    )
    for pid in ("P1", "P2"):
        assert _stable(_rows(out, pid)) == _stable(_rows(uninterrupted, pid))
    assert len(list((out / "P1" / "state").glob("step-*"))) == 1


@pytest.mark.slow
def test_resume_with_only_out_continues_with_the_saved_settings(
    single: dict[str, Any], full: Path
) -> None:
    out = single["root"] / "resumed"
    shutil.copytree(full, out)
    progress = out / "P1" / "state" / "progress.json"
    doc = json.loads(progress.read_text())
    assert doc["done"] == 5
    (out / "index.md").unlink()
    # `nicosim replay --out OUT --resume` alone: the saved stories, models, cache and learner.
    assert main(["replay", "--out", str(out), "--resume", "--quiet"]) == 0
    assert _results(out) == _results(full) and (out / "index.md").is_file()


@pytest.mark.slow
def test_a_replay_decodes_its_clips_on_one_thread(
    setup: dict[str, Any], uninterrupted: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A replay's process has one core (a study runs one per core): FFmpeg's frame threads
    would compete with the other workers for theirs (two workers then ran a tenth slower)."""
    from affect import media
    from affect.perception import clip as clip_module

    seen: list[int] = []
    real = clip_module.iter_frames

    def spy(*args: Any, **kw: Any) -> Any:
        seen.append(media._DECODER_THREADS.get())
        yield from real(*args, **kw)

    monkeypatch.setattr(clip_module, "iter_frames", spy)
    a = list(setup["args"])
    a[a.index("--participants") + 1] = "1"
    out = setup["root"] / "one-thread"
    assert main(["replay", "--out", str(out), "--workers", "1", *a]) == 0
    assert seen and set(seen) == {1}
    assert media._DECODER_THREADS.get() == 0  # only inside the replay
    assert _stable(_rows(out, "P1")) == _stable(_rows(uninterrupted, "P1"))


# --- One folder, one cache: what a second replay or a resume may not do


@pytest.mark.slow
def test_a_replay_in_the_folder_is_not_overwritten_silently(
    setup: dict[str, Any], uninterrupted: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = (uninterrupted / "P1" / "log.jsonl").read_text()
    assert main(["replay", "--out", str(uninterrupted), *setup["args"]]) == 2
    assert "pass --resume to continue it, or --overwrite" in capsys.readouterr().err
    assert (uninterrupted / "P1" / "log.jsonl").read_text() == before


@pytest.mark.slow
def test_a_contradicting_option_on_resume_is_refused_by_name(
    single: dict[str, Any], full: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before, log = _tree(full), (full / "P1" / "log.jsonl").read_text()
    assert main(["replay", "--out", str(full), "--resume", "--actors", "3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--actors 3 contradicts" in err and "saved with --actors 2" in err
    assert "--overwrite" not in err and len(err.splitlines()) == 1
    assert (full / "P1" / "log.jsonl").read_text() == log
    # The same values as saved, given again, are no contradiction.
    assert main(["replay", "--out", str(full), "--resume", *single["args"]]) == 0
    assert _tree(full).keys() == before.keys()


@pytest.mark.slow
def test_a_second_replay_into_a_folder_in_use_is_refused(single: dict[str, Any]) -> None:
    out = single["root"] / "busy"
    # A person rating at the terminal who has not answered yet: the replay holds the folder.
    first = subprocess.Popen(
        _command(out, *single["args"], "--reward", "human"),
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
                _command(out, *single["args"], *extra),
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
    assert len(_rows(out, "P1")) == 5 and (out / "index.md").is_file()


@pytest.mark.slow
def test_a_second_replay_waits_for_the_first_ones_model_build(
    single: dict[str, Any], full: Path
) -> None:
    """Two replays on one cache: the second waits for the first's build, then uses it; a
    build killed half-way (a folder without complete.json) is built again, never used."""
    cache = single["root"] / "cache2"
    shutil.copytree(single["cache"], cache)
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
                f"    shutil.copytree({str(single['cache'] / expression.name)!r}, "
                f"{str(expression)!r})\n"
            ),
        ],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
    args = [*single["args"], "--cache", str(cache)]
    replay = subprocess.Popen(
        _command(single["root"] / "w", *args),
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
    assert _results(single["root"] / "w") == _results(full)
    # A killed build: the checkpoint is there, the completion marker is not.
    (expression / "complete.json").unlink()
    (expression / "reward_curve.png").unlink()
    (expression / "agent.pt").write_bytes(b"half")
    run = subprocess.run(
        _command(single["root"] / "k", *args),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert "building the expression model" in run.stderr
    assert (expression / "complete.json").is_file()
    assert _results(single["root"] / "k") == _results(full)


# --- The robot's face and a person's ratings


def _printed_mouths(text: str) -> list[str]:
    """The mouths ``nicosim face --emulate`` printed, each face's 8 rows as one string."""
    lines, mouths = text.splitlines(), []
    for i, line in enumerate(lines):
        if line.endswith("the face now shows:"):
            mouths.append("\n".join(x.strip() for x in lines[i + 10 : i + 18]))
    return mouths


@pytest.mark.slow
def test_robot_face_shows_the_faces_and_its_loss_loses_nothing(
    setup: dict[str, Any],
    uninterrupted: Path,
    capsys: pytest.CaptureFixture[str],
    caplog: pytest.LogCaptureFixture,
) -> None:
    """``--robot-face`` on the firmware emulator (another process): the robot shows the
    dialogues' faces; it is unplugged mid-replay (the emulator stops); the replay logs it,
    goes on in simulation, and its results are those of a replay without a robot."""
    from nicosim.wavelet import rasterize

    emulator = subprocess.Popen(
        [sys.executable, "-m", "nicosim.cli", "face", "--emulate"],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        env=os.environ | {"PYTHONUNBUFFERED": "1"},
    )
    assert emulator.stdout is not None
    port = emulator.stdout.readline().split()[4]
    printed: list[str] = []
    # The only reader of the emulator's output, to its end (a second one, communicate(),
    # could take the last faces it printed).
    reader = threading.Thread(target=lambda: printed.extend(emulator.stdout), daemon=True)
    reader.start()
    out = setup["root"] / "robot"
    progress = out / "P1" / "state" / "progress.json"

    def unplug() -> None:  # after two of P1's dialogues, shown, the robot goes away
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline:
            # The emulator is paced like the firmware: on a busy machine it shows a face
            # some time after the replay saved its dialogue; wait for the start's and two.
            shown = sum(x.endswith("the face now shows:\n") for x in list(printed))
            if shown >= 3 and progress.is_file() and json.loads(progress.read_text())["done"] >= 2:
                break
            time.sleep(0.05)
        emulator.send_signal(signal.SIGINT)

    threading.Thread(target=unplug, daemon=True).start()
    argv = ["replay", "--out", str(out), "--no-video", "--robot-face", port, *setup["args"]]
    with caplog.at_level("WARNING", logger="nicosim.replay.mirror"):
        assert main(argv) == 0
    emulator.wait(timeout=30)
    reader.join(timeout=30)
    assert f"NICO's face on {port} shows the replay's faces" in capsys.readouterr().err
    [lost] = [r.getMessage() for r in caplog.records]  # logged once
    assert lost.startswith("P1, ") and port in lost
    assert "the robot's face is lost" in lost and "goes on in simulation alone" in lost
    for pid in ("P1", "P2"):
        assert _stable(_rows(out, pid)) == _stable(_rows(uninterrupted, pid))
    text = "".join(printed)
    mouths = _printed_mouths(text)
    rows = _rows(out, "P1")

    def mouth(code: list[float]) -> str:
        m = rasterize(np.array(code, dtype=np.float32)).mouth
        return "\n".join("".join("#" if v else "." for v in row) for row in m)

    shown = [m for m in mouths if m in (mouth(rows[0]["code"]), mouth(rows[1]["code"]))]
    assert shown[:2] == [mouth(rows[0]["code"]), mouth(rows[1]["code"])], text
    assert "robot_face" in rows[0]["seconds"]
    assert not any("robot_face" in r["seconds"] for r in _rows(out, "P2"))


@pytest.mark.slow
def test_human_ratings_from_stdin_are_learnt_and_never_lost(setup: dict[str, Any]) -> None:
    out = setup["root"] / "human"
    cmd = _command(out, "--reward", "human", "--no-video", *setup["args"], "--participants", "1")
    # Two answers (one of them after a bad one), then the input ends: the session stops.
    first = subprocess.run(cmd, input="y\nwhat\nn\n", capture_output=True, text=True, timeout=600)
    assert first.returncode == 3, first.stderr  # unfinished: input ended before the last rating
    assert "please answer yes, no or skip" in first.stdout
    intro = first.stdout.index("y (yes) = appropriate")
    assert intro < first.stdout.index("Was NICO's expression appropriate?")
    # 4 training faces and 2 evaluation dialogues of two faces each.
    assert "(8 of 8 faces left, this one included)" in first.stdout
    assert "(7 of 8 faces left" in first.stdout
    assert "NICO's face: " in first.stdout and "faces/" in first.stdout
    assert "every rating given is kept" in first.stdout
    journal = json.loads((out / "P1" / "ratings.json").read_text())
    assert [v["answer"] for v in journal.values()] == ["yes", "no"]
    # Resume: the two given ratings are not asked again; two more answers finish the training
    # story, and one more rates the first face of the first evaluation dialogue (each
    # evaluation dialogue: NICO's face and the pre-trained actor's, blind, in a keyed order);
    # then the input ends between the two faces of that dialogue.
    asked = "Was NICO's expression appropriate?"
    second = subprocess.run(
        [*cmd, "--resume"], input="s\ny\ny\n", capture_output=True, text=True, timeout=600
    )
    assert second.returncode == 3, second.stderr  # unfinished again
    assert second.stdout.count(asked) == 4  # the fourth one met the end of the input
    assert "evaluation story, dialogue 1, face 2 of 2" in second.stdout
    journal = json.loads((out / "P1" / "ratings.json").read_text())
    assert [v["answer"] for v in journal.values()] == ["yes", "no", "skip", "yes", "yes"]
    face1 = next(k for k in journal if k.startswith("4"))
    # Resume again: the face rated before the input ended is not asked again and its answer
    # is kept; four answers finish the evaluation story.
    third = subprocess.run(
        [*cmd, "--resume"], input="n\nn\ny\n", capture_output=True, text=True, timeout=600
    )
    assert third.returncode == 0, third.stderr
    assert third.stdout.count(asked) == 3 and "pretrained" not in third.stdout
    assert "dialogue 1, face 1 of 2" not in third.stdout
    assert "dialogue 1, face 2 of 2" in third.stdout and "dialogue 2, face 1 of 2" in third.stdout
    assert json.loads((out / "P1" / "ratings.json").read_text())[face1]["answer"] == "yes"
    rows = _rows(out, "P1")
    assert [r["participant_answer"] for r in rows[:4]] == ["yes", "no", "skip", "yes"]
    assert [r["reward"] for r in rows[:4]] == [1.0, 0.0, None, 1.0]
    journal = json.loads((out / "P1" / "ratings.json").read_text())
    assert sorted(journal) == ["0", "1", "2", "3", "4", "4-baseline", "5", "5-baseline"]
    for r, given in zip(rows[4:], (("yes", "no"), ("no", "yes")), strict=True):
        step = r["step"] + 1
        first_face = (out / "P1" / "blind" / f"{step:02d}-face1.png").read_bytes()
        nico_first = first_face == (out / "P1" / r["face"]).read_bytes()
        assert first_face == (out / "P1" / r["baseline"]["face"]).read_bytes() or nico_first
        nico, base = given if nico_first else given[::-1]
        assert (r["participant_answer"], r["baseline"]["participant_answer"]) == (nico, base)
        assert r["participant_rating"] == (nico == "yes")
    state = out / "P1" / "state"
    buffer = next(state.glob("step-*")) / "buffer.npz"
    from affect.expression.replay_buffer import ReplayBuffer

    assert len(ReplayBuffer.load(buffer)) == 3  # the skipped rating is not stored


# --- Clips from a data folder; the empathy chain on its own


@pytest.mark.slow
def test_missing_and_corrupt_clips_are_reported_and_the_story_goes_on(
    setup: dict[str, Any], uninterrupted: Path
) -> None:
    from affect.data import read_dataset
    from affect.media import read_audio, read_frames, write_mp4, write_wav
    from nicosim.cache.models import ensure_models
    from nicosim.participants.profile import default_participants
    from nicosim.participants.recordings import DatasetRecordings
    from nicosim.replay.config import ReplayConfig
    from nicosim.replay.plan import plan_replay
    from nicosim.replay.run import run_participants

    # A RAVDESS-layout folder for actor 01 (clips taken from the perception's synthetic
    # training set): an audio-visual happiness clip; sadness as a video-only take with its
    # audio-only twin, as RAVDESS also ships them; a corrupt anger clip; no surprise at all.
    data = setup["root"] / "ravdess" / "Actor_01"
    data.mkdir(parents=True)
    a = setup["args"]
    source = next(Path(a[a.index("--cache") + 1]).glob("perception-*/synthetic/Actor_01"))
    shutil.copy(source / "01-01-03-01-01-01-01.mp4", data / "01-01-03-01-01-01-01.mp4")
    sad = source / "01-01-04-01-01-01-01.mp4"
    frames, fps = read_frames(sad)
    write_mp4(data / "02-01-04-01-01-01-01.mp4", frames, fps, None, preset="ultrafast")
    write_wav(data / "03-01-04-01-01-01-01.wav", read_audio(sad, 48000), 48000)
    (data / "01-01-05-01-01-01-01.mp4").write_bytes(b"\x00not a video" * 100)
    index = read_dataset("ravdess", data.parent)
    stories = {
        k: a[a.index(f"--{k.replace('_', '-')}") + 1]
        for k in ("training_story", "evaluation_story")
    }
    # The synthetic models, with this data set's one actor as the participant (a real replay
    # on --data would hold them out of a perception trained on the others).
    plan = dataclasses.replace(
        plan_replay(ReplayConfig(participants=1, video=False, **stories)),
        users=tuple(default_participants(1, actors=["01"])),
    )
    models = ensure_models(Path(a[a.index("--cache") + 1]), tiny_models_config())
    assert all(v == 0.0 for v in models.seconds.values())  # the fixture's models, cached
    out = setup["root"] / "data_run"
    rows = run_participants(out, plan, models, DatasetRecordings(index), progress=False)["P1"]
    by = {r["expressed"]: r for r in rows}
    assert by["anger"]["status"] == "skipped"
    assert "01-01-05-01-01-01-01.mp4" in by["anger"]["error"]
    assert by["happiness"]["status"] == "ok" and by["happiness"]["audio"] is None
    assert by["sadness"]["status"] == "ok"  # heard through its separate audio file
    assert Path(by["sadness"]["audio"]).name == "03-01-04-01-01-01-01.wav"
    assert [r["step"] for r in rows] == list(range(6))  # the story went on to the end
    skipped = [r for r in rows if r["status"] == "skipped"]
    for r in skipped:  # the face stays as it was
        previous = rows[r["step"] - 1]["code"] if r["step"] else None
        assert previous is None or r["code"] == previous


@pytest.mark.slow
def test_data_folder_actors_are_the_participants(
    setup: dict[str, Any], uninterrupted: Path
) -> None:
    """``--data``: the perception is trained on that folder's other actors, and the held-out
    last actor tells the stories."""
    from affect.data.synthetic import SyntheticConfig, generate

    a = setup["args"]
    cache = Path(a[a.index("--cache") + 1])
    data = setup["root"] / "three_actors"  # a RAVDESS-layout folder
    generate(data, SyntheticConfig(n_actors=3, statements=1, seed=5), workers=2)
    out = setup["root"] / "data_cli"
    argv = ["replay", "--out", str(out), "--data", str(data), "--no-video", "--workers", "1"]
    assert main([*argv, *a, "--participants", "1"]) == 0
    rows = _rows(out, "P1")
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    assert all(Path(r["clip"]).parent.name == "Actor_03" for r in rows)  # the last actor
    own = [p for p in cache.glob("perception-*/metrics.json") if "three_actors" in p.read_text()]
    assert len(own) == 1  # its own perception, beside the default
    metrics = json.loads(own[0].read_text())
    assert metrics["excluded_actors"] == ["03"] and metrics["files_left_out"]["excluded actor"] == 9
    assert sorted(metrics["train_actors"] + metrics["val_actors"]) == ["01", "02"]


@pytest.mark.slow
def test_data_folder_with_too_few_actors_is_refused(setup: dict[str, Any], capsys) -> None:
    """Participants are held out of the perception: 2 actors cannot give 1 participant."""
    cache = setup["root"] / "unused_cache"
    for n, participants, says in (
        (2, "1", "leaving 1 to train and validate the perception, which needs 2: too few"),
        (
            4,
            "6",
            "of its 4 actors, 4 would be participants (held out of the perception's "
            "training), leaving 0 to train and validate the perception, which needs 2: use "
            "--participants 2 or fewer",
        ),
    ):
        data = setup["root"] / f"{n}_actors"
        for actor in range(1, n + 1):
            folder = data / f"Actor_{actor:02d}"
            folder.mkdir(parents=True)
            (folder / f"01-01-03-01-01-01-{actor:02d}.mp4").write_bytes(b"")  # names suffice
        argv = ["replay", "--out", str(setup["root"] / "refused"), "--data", str(data)]
        assert main([*argv, "--participants", participants, "--cache", str(cache)]) == 2
        assert says in capsys.readouterr().err
    assert not cache.exists() and not (setup["root"] / "refused").exists()


@pytest.mark.slow
def test_empathy_chain_answers_a_clip_without_the_simulator(
    setup: dict[str, Any], uninterrupted: Path
) -> None:
    from affect.empathy import EmpathyChain
    from affect.expression.ddpg import DDPG
    from affect.intrinsic import PerceptionMemory
    from affect.perception.encoder import Perception
    from nicosim.cache.models import ensure_models

    a = setup["args"]
    models = ensure_models(Path(a[a.index("--cache") + 1]), tiny_models_config())
    chain = EmpathyChain(
        Perception.load(models.perception),
        PerceptionMemory.load(models.perception_gwr),
        DDPG.load(models.agent),
    )
    clip = _rows(uninterrupted, "P1")[0]["clip"]
    response = chain.respond(chain.new_user(seed=3), clip)
    assert response.encoding.features.shape[1] == 300
    assert response.state.mood.sum() == pytest.approx(1.0)
    assert response.code.shape == (16,) and np.all(np.abs(response.code) <= 1)
    # The same three steps by hand, for a user with the same seed: the same face.
    user = chain.new_user(seed=3)
    state = chain.feel(user, chain.perceive(clip))
    np.testing.assert_array_equal(chain.express(state.mood), response.code)


# --- The per-process perception (quick)


def _checkpoint(path: Path, seed: int) -> None:
    torch.manual_seed(seed)
    save_checkpoint(path, MCCNN(MCCNNConfig()), FaceConfig(detector="none"), AudioConfig())


def test_perception_is_loaded_once_and_again_when_its_checkpoint_changes(tmp_path: Path) -> None:
    from nicosim.cache.perception import loaded_perception as _perception

    path = tmp_path / "mccnn.pt"
    _checkpoint(path, 0)
    first = _perception(path)
    assert _perception(path) is first  # the next run of this process reuses it
    faces, mels = torch.rand(2, 3, 64, 64), torch.randn(2, 64, 65)
    before = first.checkpoint.model.encode(faces, mels)[0]

    _checkpoint(path, 1)  # a rebuilt model under the same path (written atomically)
    second = _perception(path)
    assert second is not first
    assert not torch.equal(second.checkpoint.model.encode(faces, mels)[0], before)

    # Same bytes, touched: loaded again rather than trusted.
    os.utime(path, ns=(path.stat().st_atime_ns, path.stat().st_mtime_ns + 1))
    assert _perception(path) is not second

    other: list[Any] = []
    t = threading.Thread(target=lambda: other.append(_perception(path)))
    t.start()
    t.join()
    assert other[0] is not _perception(path)  # each thread has its own
