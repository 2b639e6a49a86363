"""SIGTERM, SIGINT or SIGHUP to the main process alone of a replay, a study or a tuning (issue
25): its workers stop and exit before its folder's lock is released, none of its processes
outlives it, nothing is written into the folder after the lock is released, and the run then
resumes to its end.

Each command runs in a session of its own (``start_new_session``), so that the signal reaches
its main process only, as ``kill PID`` does; its processes are found by a marker in their
environment, which every process it starts inherits.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import psutil
import pytest

from nicosim.cli import main
from tests.support import ROOT, TINY_MODEL_OPTIONS, tiny_args

pytestmark = pytest.mark.slow

MARK = "NICOSIM_TEST_INTERRUPT"
SIGNALS = [signal.SIGTERM, signal.SIGINT, signal.SIGHUP]


def _marked(mark: str) -> list[psutil.Process]:
    """The live processes whose environment carries ``mark``."""
    found = []
    for proc in psutil.process_iter():
        with contextlib.suppress(psutil.Error):
            if proc.status() != psutil.STATUS_ZOMBIE and proc.environ().get(MARK) == mark:
                found.append(proc)
    return found


def _tree(out: Path) -> dict[str, tuple[int, int]]:
    tree = {}
    for p in out.rglob("*"):
        with contextlib.suppress(FileNotFoundError):
            st = p.stat()
            tree[str(p.relative_to(out))] = (st.st_mtime_ns, st.st_size)
    return tree


def _wait_for_lock(lock: Path, timeout: float) -> None:
    """Return once ``lock`` can be taken (its holder released it)."""
    fd = os.open(lock, os.O_RDWR)
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return
            except BlockingIOError:
                assert time.monotonic() < deadline, f"{lock} still held {timeout} s after"
                time.sleep(0.02)
    finally:
        os.close(fd)  # releases it at once


@dataclass
class Stopped:
    code: int
    """The main process's exit code."""
    with_the_lock: list[str]
    """Its processes other than the main alive when the lock was released."""
    after: list[str]
    """Its processes alive a few seconds after the main exited."""
    late: list[str]
    """Files of the folder written (or removed) after the lock was released."""
    stderr: str


def _interrupt(
    cmd: list[str], out: Path, lock: str, started: Callable[[], bool], sig: int, tmp: Path
) -> Stopped:
    """Run ``cmd``; once ``started()``, send ``sig`` to its main process alone."""
    mark = uuid.uuid4().hex
    env = os.environ | {MARK: mark, "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1"}
    err = tmp / f"stderr-{mark}"
    with err.open("w") as fh:
        proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=fh, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while not started():
            assert proc.poll() is None, err.read_text()
            assert time.monotonic() < deadline, "the command never got going"
            time.sleep(0.05)
        proc.send_signal(sig)
        _wait_for_lock(out / lock, timeout=120)
        released = _tree(out)
        # multiprocessing's resource tracker writes nothing and ends when the main does.
        with_the_lock = [
            " ".join(p.cmdline()[-2:])
            for p in _marked(mark)
            if p.pid != proc.pid and "resource_tracker" not in " ".join(p.cmdline())
        ]
        code = proc.wait(timeout=60)
        deadline = time.monotonic() + 5  # the resource tracker ends once its pipe closes
        while _marked(mark) and time.monotonic() < deadline:
            time.sleep(0.1)
        after = [" ".join(p.cmdline()[-2:]) for p in _marked(mark)]
        time.sleep(2)  # anything still writing would show now
        now = _tree(out)
        late = sorted(k for k in released.keys() | now.keys() if released.get(k) != now.get(k))
        return Stopped(code, with_the_lock, after, late, err.read_text())
    finally:
        for p in _marked(mark):  # only this test's own processes
            with contextlib.suppress(psutil.Error):
                p.kill()
        with contextlib.suppress(ProcessLookupError):
            proc.kill()
        proc.wait()


def _done(progress: list[Path], at_least: int = 1) -> bool:
    for p in progress:
        with contextlib.suppress(OSError, ValueError, KeyError):
            if json.loads(p.read_text())["done"] >= at_least:
                return True
    return False


def _check(stopped: Stopped, sig: int) -> None:
    assert stopped.code == 128 + sig, stopped.stderr
    assert stopped.with_the_lock == [], "workers outlived the folder's lock"
    assert stopped.after == [], "processes outlived the main one"
    assert stopped.late == [], "files written after the lock was released"
    assert "Traceback" not in stopped.stderr, stopped.stderr


@pytest.fixture(scope="module")
def cache(tiny_replay: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny models with the participants' recordings already rendered (as after a first
    replay), so that a dialogue takes a second or so."""
    root = tmp_path_factory.mktemp("interrupt")
    shutil.copytree(tiny_replay.parent / "cache", root / "cache")
    return root / "cache"


@pytest.mark.parametrize("sig", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_a_signal_to_a_replays_main_process_ends_its_workers_first(
    tmp_path: Path, cache: Path, sig: int
) -> None:
    out = tmp_path / "out"
    args = [*tiny_args(tmp_path, cache), "--no-video", "--workers", "2"]
    cmd = [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(out), *args]
    progress = [out / pid / "state" / "progress.json" for pid in ("P1", "P2")]
    stopped = _interrupt(cmd, out, ".nicosim-replay.lock", lambda: _done(progress), sig, tmp_path)
    _check(stopped, sig)
    assert "--resume` continues from there" in stopped.stderr
    done = [json.loads(p.read_text())["done"] for p in progress if p.is_file()]
    assert min(done, default=0) < 6, "it finished before the signal: nothing was tested"
    assert main(["replay", "--out", str(out), "--resume", "--quiet", "--workers", "1"]) == 0
    assert [json.loads(p.read_text())["done"] for p in progress] == [6, 6]


def _study_args(root: Path, cache: Path) -> list[str]:
    """``nicosim study`` options: the tiny models and stories, two participants, one run each."""
    a = tiny_args(root, cache)
    train, evaluation = (a[a.index(o) + 1] for o in ("--training-story", "--evaluation-story"))
    return [
        "--cache",
        str(cache),
        "--training-story",
        train,
        "--evaluation-story",
        evaluation,
        "--conditions",
        "full",
        "--participants",
        "2",
        "--seeds",
        "0",
        *TINY_MODEL_OPTIONS,
        "--updates-per-dialogue",
        "10",
        "--annotators",
        "4",
        "--quiet",
        "--workers",
        "2",
    ]


def test_a_signal_to_a_studys_main_process_ends_its_cluster_first(
    tmp_path: Path, cache: Path
) -> None:
    sig = signal.SIGTERM  # the same handling as the replay's, tested with all three
    out = tmp_path / "study"
    args = _study_args(tmp_path, cache)
    cmd = [sys.executable, "-m", "nicosim.cli", "study", "--out", str(out), *args]

    def started() -> bool:
        return _done(list(out.glob("runs/*/seed-*/P*/state/progress.json")))

    stopped = _interrupt(cmd, out, ".nicosim-replay.lock", started, sig, tmp_path)
    _check(stopped, sig)
    progress = list(out.glob("runs/*/seed-*/P*/state/progress.json"))
    done = [json.loads(p.read_text())["done"] for p in progress]
    assert min(done, default=0) < 6, "it finished before the signal: nothing was tested"
    assert main(["study", "--out", str(out), *args[:-1], "1"]) == 0  # rerun: it goes on
    progress = list(out.glob("runs/*/seed-*/P*/state/progress.json"))
    assert sorted(json.loads(p.read_text())["done"] for p in progress) == [6, 6]


def test_a_signal_to_a_tunings_main_process_ends_its_cluster_first(tmp_path: Path) -> None:
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend
    from optuna.trial import TrialState

    out = tmp_path / "tune"
    cmd = [
        sys.executable,
        "-m",
        "nicosim.cli",
        "tune",
        "expression",
        "--out",
        str(out),
        "--episodes",
        "2000",
        "--trials",
        "2",
        "--workers",
        "2",
        "--quiet",
    ]
    journal = out / "tune.journal"

    def started() -> bool:  # both trials given to the cluster's workers
        if journal.is_file() and journal.read_text().count('"op_code":4') >= 2:
            time.sleep(3)  # and running there
            return True
        return False

    stopped = _interrupt(cmd, out, ".nicosim-tune.lock", started, signal.SIGTERM, tmp_path)
    _check(stopped, signal.SIGTERM)
    # Both trials left running in the journal: a rerun records them failed and runs their
    # configurations again (tests/nicosim/tune/test_tune.py).
    storage = JournalStorage(JournalFileBackend(str(journal)))
    trials = optuna.load_study(study_name="expression", storage=storage).trials
    assert [t.state for t in trials] == [TrialState.RUNNING, TrialState.RUNNING]
