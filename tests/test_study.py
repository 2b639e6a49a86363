"""``nicosim study`` on Dask with tiny models: the same numbers as ``nicosim replay`` run by
run; a rerun does nothing; a scheduler and two workers started separately (on 127.0.0.1), one
of them SIGKILLed mid-study, give the very same results."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from nicosim.cli import main
from nicosim.study.config import StudyError, load_study
from nicosim.study.population import PopulationConfig, draw_participants
from nicosim.study.stats import bootstrap_ci, paired_test

TRAIN = [
    ("happiness", "I won the garden prize!"),
    ("anger", "They cut down my tree!"),
    ("sadness", "My old dog is very ill."),
    ("anger", "Nobody listens to us!"),
]
EVAL = [("sadness", "I miss my grandmother."), ("happiness", "We are going on holiday!")]
VOLATILE = ("seconds", "face_latency_s")
TINY = [
    "--actors", "2", "--statements", "1", "--epochs-vision", "1", "--epochs-audio", "1",
    "--epochs-joint", "1", "--gwr-epochs", "3", "--expression-episodes", "40",
    "--updates-per-dialogue", "10", "--annotators", "4", "--quiet",
]  # fmt: skip
CONDITIONS = ("full", "mimicry")
SEEDS = (0, 1)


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
    stats = json.loads((study / "summary.json").read_text())["statistics"]
    return {c: {k: v for k, v in e.items()} for c, e in stats["conditions"].items()}


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("study")
    common = [
        "--cache", str(root / "cache"),
        "--training-story", str(_story(root / "train.toml", "Train", TRAIN)),
        "--evaluation-story", str(_story(root / "eval.toml", "Eval", EVAL)),
        *TINY,
    ]  # fmt: skip
    design = [
        "--conditions", ",".join(CONDITIONS), "--participants", "2",
        "--seeds", ",".join(map(str, SEEDS)), "--population", "paper",
    ]  # fmt: skip
    return {"root": root, "common": common, "design": design}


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
def test_study_equals_replays_and_reruns_nothing(env: dict[str, Any]) -> None:
    study = env["root"] / "local"
    assert (
        main(["study", "--out", str(study), "--workers", "2", *env["design"], *env["common"]]) == 0
    )
    got = _results(study)
    assert len(got) == len(CONDITIONS) * len(SEEDS) * 2
    # The same runs, one replay at a time (two of the four, to keep the test short): the very
    # same rows.
    for c, s in ((CONDITIONS[0], SEEDS[1]), (CONDITIONS[1], SEEDS[0])):
        out = env["root"] / f"replay-{c}-{s}"
        argv = ["replay", "--out", str(out), "--condition", c, "--seed", str(s),
                "--model-seed", "0", "--participants", "2", "--workers", "1", "--no-video",
                *env["common"]]  # fmt: skip
        assert main(argv) == 0
        for pid in ("P1", "P2"):
            assert got[f"{c}/seed-{s}/{pid}"] == _rows(out / pid / "log.jsonl"), (c, s, pid)
    # mimicry shows presets of what it perceived; full's faces differ from them.
    assert got["mimicry/seed-0/P1"] != got["full/seed-0/P1"]
    summary = json.loads((study / "summary.json").read_text())
    vs = summary["statistics"]["conditions"]["mimicry"]["appropriateness"]["vs_full"]
    assert vs["participants"] == 2 and 0.0 <= vs["wilcoxon_p"] <= 1.0
    assert (study / "index.html").read_text().count("<img") >= 5
    # Shared perception: one entry per distinct recording, not per run.
    entries = list((study / "perception").glob("*/*.npz"))
    assert 0 < len(entries) < len(got) * (len(TRAIN) + len(EVAL))
    env["local"] = got
    env["local_numbers"] = _numbers(study)
    # A rerun does no work twice.
    logs = {p: p.stat().st_mtime_ns for p in study.glob("runs/*/*/*/log.jsonl")}
    assert main(["study", "--out", str(study), *env["design"], *env["common"]]) == 0
    assert {p: p.stat().st_mtime_ns for p in logs} == logs
    assert json.loads((study / "summary.json").read_text())["ran_now"] == 0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_separate_scheduler_and_a_killed_worker(env: dict[str, Any]) -> None:
    if "local" not in env:
        pytest.skip("needs test_study_equals_replays_and_reruns_nothing's results")
    bindir = Path(sys.executable).parent
    port = _free_port()
    envv = os.environ | {"PYTHONPATH": str(Path(__file__).parents[1])}
    log = env["root"] / "scheduler.log"
    scheduler = [str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                 "--dashboard-address", "127.0.0.1:0"]  # fmt: skip
    procs = [subprocess.Popen(scheduler, env=envv, stdout=subprocess.DEVNULL, stderr=log.open("w"))]
    address = f"tcp://127.0.0.1:{port}"
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(bindir / "dask"), "worker", address, "--host", "127.0.0.1",
                 "--nthreads", "1", "--no-dashboard"],
                env=envv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))  # fmt: skip
        study = env["root"] / "cluster"
        cmd = [sys.executable, "-m", "nicosim.cli", "study", "--out", str(study),
               "--scheduler", address, *env["design"], *env["common"]]  # fmt: skip
        run = subprocess.Popen(cmd, env=envv, stderr=subprocess.PIPE, text=True)
        # Once a run has saved a dialogue, SIGKILL the worker process that is running it.
        from distributed import Client

        with Client(address, timeout="30s") as client:
            deadline = time.monotonic() + 240
            while time.monotonic() < deadline:
                if any(study.glob("runs/*/*/*/state/progress.json")):
                    break
                time.sleep(0.2)
            pids = client.run(os.getpid)
            processing = client.processing()
            busy = [w for w, tasks in processing.items() if tasks]
            victim = pids[busy[0] if busy else next(iter(pids))]
        os.kill(victim, signal.SIGKILL)
        _, err = run.communicate(timeout=400)
        assert run.returncode == 0, err[-2000:]
        assert _results(study) == env["local"]  # bit-identical, the timings aside
        assert _numbers(study) == env["local_numbers"]
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
    assert re.search(rf"Scheduler at:\s+tcp://127\.0\.0\.1:{port}", log.read_text())
