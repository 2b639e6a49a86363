"""``nicosim study`` on Dask with tiny models (2 + 1 dialogues, built once for the module): the
same numbers as ``nicosim replay`` run by run; a rerun does nothing; a scheduler and two workers
started separately (on 127.0.0.1), one of them SIGKILLed mid-run, give the very same results."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from nicosim.cli import main
from nicosim.participants.population import PopulationConfig, draw_participants
from nicosim.study.config import StudyError, load_study
from nicosim.study.stats import bootstrap_ci, face_statistics, paired_test, power
from tests.support import ROOT

TRAIN = [("happiness", "I won the garden prize!"), ("anger", "They cut down my tree!")]
EVAL = [("sadness", "I miss my grandmother.")]
VOLATILE = ("seconds", "face_latency_s")
CONDITIONS = ("full", "mimicry")
SEEDS = (0, 1)
PIDS = ("P1", "P2")
# The study file's [models] and the replay's options: the same tiny models.
MODELS = {
    "actors": 2,
    "statements": 1,
    "epochs_vision": 1,
    "epochs_audio": 1,
    "epochs_joint": 1,
    "gwr_epochs": 3,
    "expression_episodes": 40,
}
RUNS = {"annotators": 3, "updates_per_dialogue": 10}


def _story(path: Path, title: str, items: list[tuple[str, str]]) -> Path:
    text = f'format = 1\ntitle = "{title}"\n'
    for emotion, line in items:
        text += f'\n[[dialogue]]\ntext = "{line}"\nemotion = "{emotion}"\nduration = 5.0\n'
    path.write_text(text)
    return path


def _rows(log: Path) -> list[dict[str, Any]]:
    out = []
    for line in log.read_text().splitlines():
        row = json.loads(line)
        out.append({k: v for k, v in row.items() if k not in VOLATILE})
    return out


def _results(study: Path) -> dict[str, list[dict[str, Any]]]:
    """Every run's rows, by ``condition/seed-s/pid``."""
    return {
        str(p.parent.relative_to(study / "runs")): _rows(p)
        for p in sorted((study / "runs").glob("*/seed-*/P*/log.jsonl"))
    }


def _numbers(study: Path) -> Any:
    return json.loads((study / "summary.json").read_text())["statistics"]["conditions"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """A study file (the documented TOML) and its tiny models, built once into one cache."""
    from nicosim.cache.models import ensure_models

    root = tmp_path_factory.mktemp("study")
    _story(root / "train.toml", "Train", TRAIN)
    _story(root / "eval.toml", "Eval", EVAL)
    models = "".join(f"{k} = {v}\n" for k, v in MODELS.items())
    runs = "".join(f"{k} = {v}\n" for k, v in RUNS.items())
    (root / "study.toml").write_text(
        f"format = 1\nconditions = {json.dumps(list(CONDITIONS))}\nparticipants = {len(PIDS)}\n"
        f'seeds = {list(SEEDS)}\n{runs}training_story = "train.toml"\n'
        f'evaluation_story = "eval.toml"\n\n[population]\nkind = "paper"\n\n[models]\n{models}'
    )
    study = load_study(root / "study.toml")
    ensure_models(root / "cache", study.models)
    common = ["--config", str(root / "study.toml"), "--cache", str(root / "cache"), "--quiet"]
    return {"root": root, "common": common}


def test_population_draws_are_documented_and_stable() -> None:
    cfg = PopulationConfig(seed=3)
    five, three = draw_participants(cfg, 5, 0), draw_participants(cfg, 3, 1)
    assert [u.profile for u in five[:3]] == [u.profile for u in three]  # adding keeps the others
    assert [u.actor for u in five] == ["17", "18", "19", "20", "21"]  # never in training (1..16)
    assert all(0.3 <= u.profile.fidelity <= 1.0 for u in five)
    many = draw_participants(cfg, 99, 0)
    fid = sum(u.profile.fidelity for u in many) / 99
    assert 0.7 < fid < 0.9  # Beta(6, 1.5): mean 0.8
    assert 10 < sum(u.profile.intensity == 2 for u in many) < 50


def test_bad_study_file_names_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "s.toml"
    bad.write_text('conditions = ["full", "telepathy"]\n')
    with pytest.raises(StudyError, match=r"s\.toml: conditions = 'telepathy'"):
        load_study(bad)
    bad.write_text("[population]\nfidelity = 2\n")
    with pytest.raises(StudyError, match=r"\[population\] fidelity: unknown key"):
        load_study(bad)
    assert main(["study", "--out", str(tmp_path / "o"), "--config", str(bad)]) == 2


def test_statistics() -> None:
    lo, hi = bootstrap_ci([0.2, 0.4, 0.6, 0.8])
    assert 0.2 <= lo < 0.5 < hi <= 0.8
    assert paired_test([0.0, 0.0]) == 1.0
    assert paired_test([-0.5, -0.4, -0.6, -0.3, -0.5, -0.45, -0.2, -0.55]) < 0.01


@pytest.mark.slow
def test_study_equals_replays_and_reruns_nothing(tiny: dict[str, Any]) -> None:
    root = tiny["root"]
    study = root / "local"
    assert main(["study", "--out", str(study), "--workers", "2", *tiny["common"]]) == 0
    got = _results(study)
    assert sorted(got) == [f"{c}/seed-{s}/{p}" for c in CONDITIONS for s in SEEDS for p in PIDS]
    # Two of the (condition, seed) pairs (both conditions, both seeds) again with ``nicosim
    # replay``, one run at a time: the very same rows.
    models = [a for k, v in MODELS.items() for a in (f"--{k.replace('_', '-')}", str(v))]
    runs = [a for k, v in RUNS.items() for a in (f"--{k.replace('_', '-')}", str(v))]
    for c, s in zip(CONDITIONS, reversed(SEEDS), strict=True):
        out = root / f"replay-{c}-{s}"
        argv = [
            "replay",
            "--out",
            str(out),
            "--condition",
            c,
            "--seed",
            str(s),
            "--model-seed",
            "0",
            "--participants",
            str(len(PIDS)),
            "--workers",
            "1",
            "--no-video",
            "--quiet",
            "--cache",
            str(root / "cache"),
            "--training-story",
            str(root / "train.toml"),
            "--evaluation-story",
            str(root / "eval.toml"),
            *models,
            *runs,
        ]
        assert main(argv) == 0
        for pid in PIDS:
            assert got[f"{c}/seed-{s}/{pid}"] == _rows(out / pid / "log.jsonl"), (c, s, pid)
    # mimicry shows presets of what it perceived; full's faces differ from them.
    assert got["mimicry/seed-0/P1"] != got["full/seed-0/P1"]
    summary = json.loads((study / "summary.json").read_text())
    vs = summary["statistics"]["conditions"]["mimicry"]["appropriateness"]["vs_full"]
    assert vs["participants"] == len(PIDS) and 0.0 <= vs["wilcoxon_p"] <= 1.0
    assert (study / "index.html").read_text().count("<img") >= 5
    # Shared perception: one entry per distinct recording, fewer than the runs' dialogues.
    entries = list((study / "perception").glob("*/*.npz"))
    assert 0 < len(entries) < len(got) * (len(TRAIN) + len(EVAL))
    tiny["local"] = got
    tiny["local_numbers"] = _numbers(study)
    # A rerun does no work twice.
    logs = {p: p.stat().st_mtime_ns for p in study.glob("runs/*/*/*/log.jsonl")}
    assert main(["study", "--out", str(study), *tiny["common"]]) == 0
    assert {p: p.stat().st_mtime_ns for p in logs} == logs
    assert json.loads((study / "summary.json").read_text())["ran_now"] == 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _kill_a_worker_mid_run(address: str, study: Path, stop: threading.Event) -> str | None:
    """SIGKILL the worker process running a replay that has saved some but not all of its
    dialogues; return that task's key (None if ``stop`` came first)."""
    from distributed import Client

    from nicosim.replay.state import ParticipantState

    with Client(address, timeout="30s") as client:
        while not stop.is_set():
            for worker, keys in client.processing().items():
                for key in keys:
                    folder = study / "runs" / str(key).removeprefix("run-")
                    if ParticipantState.of(folder, "").done() == 1:  # mid-run: 1 of 3 saved
                        os.kill(client.run(os.getpid, workers=[worker])[worker], signal.SIGKILL)
                        return str(key)
            time.sleep(0.05)
    return None


@pytest.fixture
def dask_cluster(tiny: dict[str, Any]) -> Iterator[str]:
    """``dask scheduler --host 127.0.0.1`` and two ``dask worker`` processes, started apart."""
    if "local" not in tiny:
        pytest.skip("needs test_study_equals_replays_and_reruns_nothing's results")
    bindir = Path(sys.executable).parent
    port = _free_port()
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    log = tiny["root"] / "scheduler.log"
    scheduler = [
        str(bindir / "dask"),
        "scheduler",
        "--host",
        "127.0.0.1",
        "--port",
        str(port),
        "--dashboard-address",
        "127.0.0.1:0",
    ]
    procs = [subprocess.Popen(scheduler, env=env, stdout=subprocess.DEVNULL, stderr=log.open("w"))]
    address = f"tcp://127.0.0.1:{port}"
    try:
        for _ in range(2):
            procs.append(
                subprocess.Popen(
                    [
                        str(bindir / "dask"),
                        "worker",
                        address,
                        "--host",
                        "127.0.0.1",
                        "--nthreads",
                        "1",
                        "--no-dashboard",
                    ],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )
        yield address
    finally:
        with contextlib.suppress(OSError, TimeoutError):
            from distributed import Client

            with Client(address, timeout="10s") as client:
                client.shutdown()  # the scheduler closes its workers, then itself
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.slow
def test_separate_scheduler_and_a_killed_worker(tiny: dict[str, Any], dask_cluster: str) -> None:
    from distributed import Client

    study = tiny["root"] / "cluster"
    stop, killed = threading.Event(), []
    killer = threading.Thread(
        target=lambda: killed.append(_kill_a_worker_mid_run(dask_cluster, study, stop))
    )
    killer.start()
    try:
        assert (
            main(["study", "--out", str(study), "--scheduler", dask_cluster, *tiny["common"]]) == 0
        )
    finally:
        stop.set()
        killer.join()
    key = killed[0]
    assert key is not None, "no run was seen mid-way to kill its worker"
    # The scheduler gave the killed worker's task to a worker again, and it completed.
    with Client(dask_cluster, timeout="30s") as client:
        story = [e for e in client.story(key) if e[0] == "scheduler"]
    moves = [e[2:4] for e in story]
    lost = moves.index(("processing", "released"))
    assert str(story[lost][5]).startswith("handle-worker-cleanup"), story  # the worker died
    assert ("processing", "memory") in moves[lost:], story  # and the task ran again to its end
    assert _results(study) == tiny["local"]  # bit-identical, the timings aside
    assert _numbers(study) == tiny["local_numbers"]
    log = (tiny["root"] / "scheduler.log").read_text()
    assert re.search(rf"Scheduler at:\s+{re.escape(dask_cluster)}", log)  # bound to loopback


def test_face_statistics_say_what_the_faces_read_as_per_portrayed_emotion() -> None:
    def row(portrayed: str, shown: str, ok: bool, phase: str = "evaluation") -> dict[str, Any]:
        return {"phase": phase, "portrayed": portrayed, "shown": shown, "participant_rating": ok}

    rows: dict[tuple[str, int, str], list[dict[str, Any]]] = {
        ("full", 0, "P1"): [
            row("happiness", "neutral", False),
            row("happiness", "happiness", True),
        ],
        ("full", 1, "P1"): [row("anger", "neutral", True), row("anger", "anger", True, "training")],
        ("mimicry", 0, "P1"): [row("happiness", "happiness", True)],
    }
    got = face_statistics(rows, "full")  # type: ignore[arg-type]
    assert got == {
        "anger": {"dialogues": 1, "appropriateness": 1.0, "read_as": {"neutral": 1.0}},
        "happiness": {
            "dialogues": 2,
            "appropriateness": 0.5,
            "read_as": {"happiness": 0.5, "neutral": 0.5},
        },
    }


def test_power_says_how_many_participants_an_interval_needs() -> None:
    d = [0.1, -0.1] * 10  # sd 0.1026 (ddof 1)
    got = power(d, half_width=0.03)
    assert got["sd"] == pytest.approx(0.10259783520851541)
    # (1.96 * 0.1026 / 0.03)^2 = 44.9: 45 participants for +-0.03.
    assert got["participants_for_half_width"] == {"0.03": 45}
    assert power([0.2])["sd"] is None  # one difference has no spread


def test_the_study_page_counts_in_english_and_says_what_was_run_and_what_appropriate_means(
    tmp_path: Path,
) -> None:
    """Issue 25: "1 participants", "1 seeds"; the empathy table only in the replays'
    summary.json; no "What was run" on the study's page."""
    from nicosim.study.config import STUDY_REPLAY, StudyConfig
    from nicosim.study.execute import StudyResult
    from nicosim.study.report import write_study_report
    from tests.support import log_story as _log

    study = StudyConfig(
        conditions=("full",), seeds=(3,), replay=dataclasses.replace(STUDY_REPLAY, participants=1)
    )
    users = {u.pid: u for u in draw_participants(PopulationConfig(), 1, 0)}
    rows = {("full", 3, pid): _log(pid) for pid in users}
    result = StudyResult(rows, users, 1, {"runs": 1.0}, None)  # type: ignore[arg-type]
    text = write_study_report(tmp_path, study, result).read_text()
    words = " ".join(text.split())
    assert "1 condition × 1 participant × 1 seed = 1 replay" in words
    assert 'What "appropriate" means' in text and (tmp_path / "presets" / "anger.png").is_file()
    assert "<td>seeds</td><td>3</td>" in text and "<td>--participants</td><td>1</td>" in text
    assert "<td>--no-video</td><td>yes</td>" in text  # a study's runs make no videos
    assert "<td>--seed</td>" not in text  # each run's own
    links = re.findall(r'(?:href|src)="([^"#]+)"', text)
    assert links and all((tmp_path / link).is_file() for link in links)
    assert "faces.png" in links  # appropriateness per portrayed emotion
