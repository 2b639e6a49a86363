"""How a replay, a study or a tuning stops on SIGTERM, SIGINT or SIGHUP, its workers included.

The work runs in worker processes (a replay's participants, a study's or a tuning's Dask
tasks) while the main process holds the folder's lock. A signal to the main process alone
(``kill PID``, a closed terminal, a service manager) must not leave workers writing into a
folder whose lock is gone, nor a main process waiting a minute for them. So:

* The main process runs the work inside :func:`signals_interrupt`: SIGTERM and SIGHUP raise
  :class:`Interrupted`, a :class:`KeyboardInterrupt` like SIGINT's, and the signals that
  follow are noted without raising again, so that the clean-up the first one starts (the
  workers asked to stop, waited for at most :data:`GRACE_S`, killed if they have not, and only
  then the lock released) is not cut short. A signal whose handler is not the default one
  (SIGHUP ignored under ``nohup``, an application's own) is left as it is.
* A replay's worker process first runs :func:`worker_started`: the kernel kills it when its
  parent ends (``PR_SET_PDEATHSIG`` on Linux; elsewhere :func:`at_boundary` sees the parent
  gone), and SIGINT, SIGTERM and SIGHUP (a terminal's Ctrl-C reaches the whole process group)
  or the main process's stop event make it stop at the next dialogue boundary, where its
  saved state is complete: :func:`at_boundary` ends the process there (the main process is
  waiting for it), or raises :class:`Stopped` for a signal the main process did not get. A
  study's Dask tasks check a Dask event at the same boundary (:mod:`nicosim.study.execute`),
  and Dask ends its worker processes when their parent does.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any, Final, Protocol

from nicosim.errors import NicosimError

__all__ = [
    "GRACE_S",
    "SIGNALS",
    "Interrupted",
    "Stopped",
    "at_boundary",
    "signals_interrupt",
    "worker_started",
]

SIGNALS: Final = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
"""The signals that stop the work at the next dialogue boundary."""

GRACE_S: Final = 15.0
"""How long the main process waits for its workers to reach a dialogue boundary before it kills
them (their saved state is then the last completed dialogue's): a dialogue takes seconds, the
story video written after the last one longer."""

_PR_SET_PDEATHSIG: Final = 1  # <linux/prctl.h>


class Interrupted(KeyboardInterrupt):
    """A signal stopped the work; every completed dialogue is saved (``--resume`` goes on)."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(int(signum))
        self.signum = int(signum)

    def __str__(self) -> str:
        return signal.Signals(self.signum).name


class Stopped(NicosimError):
    """A worker stopped at a dialogue boundary, as its main process or a signal asked."""


class _Event(Protocol):
    def is_set(self) -> bool: ...


@contextlib.contextmanager
def signals_interrupt() -> Iterator[None]:
    """While the block runs (in the main thread; elsewhere it changes nothing), SIGINT,
    SIGTERM and SIGHUP raise :class:`Interrupted` once; later ones are noted, not raised."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got: list[int] = []

    def interrupt(signum: int, frame: Any) -> None:
        got.append(signum)
        if len(got) == 1:  # the later ones would cut short the clean-up this one starts
            raise Interrupted(signum)

    before = {}
    for sig in SIGNALS:
        if signal.getsignal(sig) in (signal.SIG_DFL, signal.default_int_handler):
            before[sig] = signal.signal(sig, interrupt)
    try:
        yield
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


_asked: list[int] = []
"""Signals this worker process received (it stops at the next boundary)."""
_worker: dict[str, Any] = {}
"""This worker's parent pid and its main process's stop event (empty outside a worker)."""


def worker_started(stop: _Event | None, parent: int) -> None:
    """In a new worker process of main process ``parent``, before any work: die with it, and
    take SIGINT, SIGTERM, SIGHUP or ``stop`` as "stop at the next dialogue boundary"."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # it ended before the kernel was told
        os._exit(1)
    _worker.update(parent=parent, stop=stop)
    for sig in SIGNALS:
        signal.signal(sig, lambda signum, frame: _asked.append(signum))


def at_boundary() -> None:
    """Between two dialogues (the last one saved): end a worker whose main process is gone or
    asked it to stop, and raise :class:`Stopped` if a signal asked it (a no-op outside a
    worker).

    Raises:
        Stopped: a signal to this worker asked it to stop.
    """
    if not _worker:
        return
    if os.getppid() != _worker["parent"]:  # orphaned where no kernel signal says so
        os._exit(1)
    stop = _worker["stop"]
    if stop is not None and stop.is_set():  # the main process waits for this one to end
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)  # at once: everything is saved, and nothing is left to report
    if _asked:  # the main process does not know yet: it is told, and stops the others
        raise Stopped(f"stopped at a dialogue boundary by {signal.Signals(_asked[0]).name}")
