"""What outlives a replay's or a study's main process after SIGTERM, SIGINT or SIGHUP; one JSON
line.

For each command (a tiny replay of two participants in two worker processes; a tiny study of
two runs on a 2-worker local cluster) and each signal, the command is started in a session of
its own, so that the signal reaches its main process alone (as ``kill PID`` does), and sent the
signal once a first dialogue is saved. Its processes are found by a marker in their
environment, which every process it starts inherits.

Keys, per ``"<command> <signal>"``:
    alive_5s: its processes alive 5 s after the signal (the main one included).
    written_after_lock: files of its folder written or removed after its lock was released
        (compared 3 s after the main process ended).
    lock_s, exit_s: seconds from the signal to the lock's release and to the main process's
        end; exit_code: the main process's.

The models are the test suite's tiny ones, built into ``--cache`` on first use (about a
minute); a first replay renders the participants' recordings there too, so later dialogues
take about a second.

Usage: ``MUJOCO_GL=egl .venv/bin/python benchmarks/bench_interrupt.py [--cache DIR]``.
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import psutil

from nicosim.cache.models import ModelsConfig, ensure_models

MODELS = {
    "actors": 2,
    "statements": 1,
    "epochs_vision": 1,
    "epochs_audio": 1,
    "epochs_joint": 1,
    "gwr_epochs": 3,
    "expression_episodes": 40,
}
TRAIN = [
    ("happiness", "I won!"),
    ("anger", "They cut my tree!"),
    ("sadness", "My dog is ill."),
    ("anger", "Nobody listens!"),
]
EVAL = [("sadness", "I miss her."), ("happiness", "Holiday!")]


def _story(path: Path, items: list[tuple[str, str]]) -> str:
    text = f'format = 1\ntitle = "{path.stem}"\n'
    for emotion, line in items:
        text += f'\n[[dialogue]]\ntext = "{line}"\nemotion = "{emotion}"\nduration = 5.0\n'
    path.write_text(text)
    return str(path)


def _marked(mark: str) -> list[int]:
    found = []
    for proc in psutil.process_iter():
        with contextlib.suppress(psutil.Error):
            if proc.status() != psutil.STATUS_ZOMBIE and proc.environ().get("BENCH_MARK") == mark:
                found.append(proc.pid)
    return found


def _tree(out: Path) -> dict[str, int]:
    tree = {}
    for p in out.rglob("*"):
        with contextlib.suppress(FileNotFoundError):
            tree[str(p)] = p.stat().st_mtime_ns
    return tree


def _started(out: Path, pattern: str) -> bool:
    for p in out.glob(pattern):
        with contextlib.suppress(OSError, ValueError, KeyError):
            if json.loads(p.read_text())["done"] >= 1:
                return True
    return False


def measure(cmd: list[str], out: Path, pattern: str, sig: signal.Signals) -> dict[str, float]:
    """Run ``cmd``; once a dialogue is saved, send ``sig`` to its main process alone."""
    mark = uuid.uuid4().hex
    proc = subprocess.Popen(
        cmd,
        env=os.environ | {"BENCH_MARK": mark},
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        while not _started(out, pattern):
            if proc.poll() is not None:
                raise SystemExit(f"{' '.join(cmd)} ended before its first dialogue")
            time.sleep(0.05)
        proc.send_signal(sig)
        t0 = time.monotonic()
        fd = os.open(out / ".nicosim-replay.lock", os.O_RDWR)
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                time.sleep(0.02)
        lock_s = time.monotonic() - t0
        os.close(fd)
        released = _tree(out)
        exit_s = None
        while time.monotonic() - t0 < 5:
            if exit_s is None and proc.poll() is not None:
                exit_s = time.monotonic() - t0
            time.sleep(0.02)
        alive = len(_marked(mark))
        code = proc.wait(timeout=60)
        exit_s = exit_s if exit_s is not None else time.monotonic() - t0
        time.sleep(3)
        now = _tree(out)
        late = sum(released.get(k) != now.get(k) for k in released.keys() | now.keys())
        return {
            "alive_5s": alive,
            "written_after_lock": late,
            "lock_s": round(lock_s, 1),
            "exit_s": round(exit_s, 1),
            "exit_code": code,
        }
    finally:
        for pid in _marked(mark):  # only this run's own processes
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        proc.wait()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    default = Path(tempfile.gettempdir()) / "nicosim-bench-interrupt"
    parser.add_argument("--cache", type=Path, default=default, help="models cache (tiny models)")
    args = parser.parse_args()
    ensure_models(args.cache, ModelsConfig(**MODELS), progress=False)
    models = [f"--{k.replace('_', '-')}={v}" for k, v in MODELS.items()]
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        common = [
            "--cache",
            str(args.cache),
            "--training-story",
            _story(root / "t.toml", TRAIN),
            "--evaluation-story",
            _story(root / "e.toml", EVAL),
            *models,
            "--updates-per-dialogue",
            "10",
            "--annotators",
            "4",
            "--quiet",
            "--workers",
            "2",
        ]
        nicosim = [sys.executable, "-m", "nicosim.cli"]
        # A first replay renders the recordings into the cache (its figures are not reported).
        first = root / "first"
        subprocess.run(
            [*nicosim, "replay", "--out", str(first), *common, "--participants", "2", "--no-video"],
            check=True,
            capture_output=True,
        )
        figures = {}
        for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
            out = root / f"replay-{sig.name}"
            cmd = [
                *nicosim,
                "replay",
                "--out",
                str(out),
                *common,
                "--participants",
                "2",
                "--no-video",
            ]
            figures[f"replay {sig.name}"] = measure(cmd, out, "P*/state/progress.json", sig)
            out = root / f"study-{sig.name}"
            cmd = [
                *nicosim,
                "study",
                "--out",
                str(out),
                *common,
                "--participants",
                "2",
                "--conditions",
                "full",
                "--seeds",
                "0",
            ]
            pattern = "runs/*/seed-*/P*/state/progress.json"
            figures[f"study {sig.name}"] = measure(cmd, out, pattern, sig)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
