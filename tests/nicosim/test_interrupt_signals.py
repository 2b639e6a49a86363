"""``nicosim.interrupt`` on its own: the main process's signals become one
:class:`~nicosim.interrupt.Interrupted`, and a worker process dies with its parent (issue 25;
the end-to-end checks on a replay, a study and a tuning are in tests/nicosim/test_interrupt.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import psutil
import pytest

from nicosim.interrupt import Interrupted, at_boundary, signals_interrupt
from tests.support import ROOT


def _wait_for_signal() -> None:
    time.sleep(5)
    pytest.fail("no signal arrived")


@pytest.fixture
def default_handlers() -> Iterator[None]:
    """SIGTERM and SIGHUP at their defaults (as in a new process), restored after."""
    before = {s: signal.signal(s, signal.SIG_DFL) for s in (signal.SIGTERM, signal.SIGHUP)}
    yield
    for s, h in before.items():
        signal.signal(s, h)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_signal_raises_interrupted_once_and_later_ones_wait_for_the_clean_up(
    default_handlers: None, sig: int
) -> None:
    cleaned = False
    with pytest.raises(Interrupted) as info, signals_interrupt():
        try:
            os.kill(os.getpid(), sig)
            _wait_for_signal()
        except Interrupted:
            os.kill(os.getpid(), signal.SIGTERM)  # while cleaning up: noted, not raised
            time.sleep(0.2)
            cleaned = True
            raise
    assert info.value.signum == sig and isinstance(info.value, KeyboardInterrupt) and cleaned
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL  # restored after the block
    assert signal.getsignal(signal.SIGINT) == signal.default_int_handler


def test_a_signal_someone_else_handles_is_left_alone(default_handlers: None) -> None:
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    with signals_interrupt():
        os.kill(os.getpid(), signal.SIGHUP)
        time.sleep(0.2)  # ignored, still
    assert signal.getsignal(signal.SIGHUP) == signal.SIG_IGN


def test_at_boundary_outside_a_worker_does_nothing() -> None:
    at_boundary()


_PARENT = """
import os, sys, time
from concurrent.futures import ProcessPoolExecutor
import multiprocessing
from nicosim.interrupt import worker_started
from tests.support import ROOT

if __name__ == "__main__":
    ctx = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(1, mp_context=ctx, initializer=worker_started,
                               initargs=(None, os.getpid()))
    pool.submit(time.sleep, 0).result()  # the worker is up, past worker_started
    pool.submit(time.sleep, 120)
    print(*pool._processes, flush=True)
    time.sleep(120)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_worker_dies_with_its_parent(tmp_path: Path) -> None:
    script = tmp_path / "parent.py"
    script.write_text(_PARENT)
    env = os.environ | {"PYTHONPATH": str(ROOT)}
    parent = subprocess.Popen(
        [sys.executable, str(script)],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    worker = None
    try:
        assert parent.stdout is not None
        worker = psutil.Process(int(parent.stdout.readline()))
        assert worker.ppid() == parent.pid
        parent.kill()  # no clean-up of its own: only the kernel can end the worker now
        parent.wait()
        worker.wait(timeout=10)  # raises psutil.TimeoutExpired if the worker outlives it
    finally:
        parent.kill()
        parent.wait()
        if worker is not None and worker.is_running():
            worker.kill()
