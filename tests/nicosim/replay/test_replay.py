"""End to end: a short replay on the synthetic default with tiny models; resume after a kill."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import av
import numpy as np
import pytest
from sklearn.metrics import cohen_kappa_score

from nicosim.cli import main
from tests.support import kill_after, tiny_models_config

pytestmark = pytest.mark.slow

TRAIN = [
    ("happiness", "I won the garden prize!"),
    ("anger", "They cut down my tree!"),
    ("sadness", "My old dog is very ill."),
    ("anger", "Nobody listens to us!"),
]
EVAL = [("sadness", "I miss my grandmother."), ("happiness", "We are going on holiday!")]
VOLATILE = ("seconds", "face_latency_s")


def _story(path: Path, title: str, items: list[tuple[str, str]]) -> Path:
    text = f'format = 1\ntitle = "{title}"\n'
    for emotion, line in items:
        text += f'\n[[dialogue]]\ntext = "{line}"\nemotion = "{emotion}"\nduration = 5.0\n'
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def setup(tmp_path_factory: pytest.TempPathFactory, tiny_models: Path) -> dict[str, Any]:
    """Tiny models in a shared cache, two short stories and the common arguments."""
    root = tmp_path_factory.mktemp("replay")
    shutil.copytree(tiny_models, root / "cache")
    args = [
        "--cache",
        str(root / "cache"),
        "--training-story",
        str(_story(root / "train.toml", "Train", TRAIN)),
        "--evaluation-story",
        str(_story(root / "eval.toml", "Eval", EVAL)),
        "--participants",
        "2",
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
        "--updates-per-dialogue",
        "10",
        "--annotators",
        "4",
        "--quiet",
    ]
    return {"root": root, "args": args}


def _command(out: Path, *args: str) -> list[str]:
    """``nicosim replay --out OUT ARGS`` as a separate Python process."""
    return [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(out), *args]


def _rows(out: Path, pid: str) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (out / pid / "log.jsonl").read_text().splitlines()]


def _stable(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


@pytest.fixture(scope="module")
def uninterrupted(setup: dict[str, Any]) -> Path:
    out = setup["root"] / "full"
    assert main(["replay", "--out", str(out), "--workers", "2", *setup["args"]]) == 0
    return out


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
    import re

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


def _model_files(cache: Path) -> dict[str, bytes]:
    """The trained models in a cache (MCCNN, Perception GWR, pre-trained actor), by name."""
    files = [*cache.glob("perception-*/mccnn.pt"), *cache.glob("perception-*/perception_gwr-*.npz")]
    files += cache.glob("expression-*/agent.pt")
    return {str(p.relative_to(cache)): p.read_bytes() for p in files}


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


def test_a_replay_in_the_folder_is_not_overwritten_silently(
    setup: dict[str, Any], uninterrupted: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = (uninterrupted / "P1" / "log.jsonl").read_text()
    assert main(["replay", "--out", str(uninterrupted), *setup["args"]]) == 2
    assert "pass --resume to continue it, or --overwrite" in capsys.readouterr().err
    assert (uninterrupted / "P1" / "log.jsonl").read_text() == before


def test_a_resume_with_other_settings_is_refused(
    setup: dict[str, Any], uninterrupted: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil

    out = setup["root"] / "other_settings"
    shutil.copytree(uninterrupted, out)
    before = (out / "P1" / "log.jsonl").read_text()
    argv = ["replay", "--out", str(out), "--resume", "--workers", "1", *setup["args"]]
    assert main([*argv, "--updates-per-dialogue", "11"]) == 2
    err = capsys.readouterr().err
    assert "--updates-per-dialogue 11 contradicts" in err and "saved with" in err
    assert (out / "P1" / "log.jsonl").read_text() == before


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


def _printed_mouths(text: str) -> list[str]:
    """The mouths ``nicosim face --emulate`` printed, each face's 8 rows as one string."""
    lines, mouths = text.splitlines(), []
    for i, line in enumerate(lines):
        if line.endswith("the face now shows:"):
            mouths.append("\n".join(x.strip() for x in lines[i + 10 : i + 18]))
    return mouths


def test_robot_face_shows_the_faces_and_its_loss_loses_nothing(
    setup: dict[str, Any],
    uninterrupted: Path,
    capsys: pytest.CaptureFixture[str],
    caplog: pytest.LogCaptureFixture,
) -> None:
    """``--robot-face`` on the firmware emulator (another process): the robot shows the
    dialogues' faces; it is unplugged mid-replay (the emulator stops); the replay logs it,
    goes on in simulation, and its results are those of a replay without a robot."""
    import threading

    import numpy as np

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


def test_human_ratings_from_stdin_are_learnt_and_never_lost(setup: dict[str, Any]) -> None:
    out = setup["root"] / "human"
    cmd = _command(out, "--reward", "human", "--no-video", *setup["args"], "--participants", "1")
    # Two answers (one of them after a bad one), then the input ends: the session stops.
    first = subprocess.run(cmd, input="y\nwhat\nn\n", capture_output=True, text=True, timeout=600)
    assert first.returncode == 3, first.stderr  # unfinished: input ended before the last rating
    assert "please answer yes, no or skip" in first.stdout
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


def test_missing_and_corrupt_clips_are_reported_and_the_story_goes_on(
    setup: dict[str, Any], uninterrupted: Path
) -> None:
    import shutil

    from affect.data import read_dataset
    from affect.media import read_audio, read_frames, write_mp4, write_wav
    from nicosim.cache.models import ensure_models
    from nicosim.participants.clips import DatasetRecordings
    from nicosim.participants.profile import default_participants
    from nicosim.replay.config import ReplayConfig
    from nicosim.replay.plan import plan_replay
    from nicosim.replay.run import Running, run_participants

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
    how = Running(progress=False)
    rows = run_participants(out, plan, models, DatasetRecordings(index), how)["P1"]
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


def test_empathy_chain_answers_a_clip_without_the_simulator(
    setup: dict[str, Any], uninterrupted: Path
) -> None:
    import numpy as np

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
