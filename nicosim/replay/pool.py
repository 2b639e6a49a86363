"""Running a replay's jobs: one after another in this process, or side by side in workers.

:func:`run_here` runs the jobs in the caller's process, with the caller's
:class:`~nicosim.replay.jobs.JobContext` (a person's rater or input, NICO's physical face, a
live participant's encodings: objects that stay in this process and need not be picklable).
:func:`run_in_workers` runs them in spawned worker processes (participants are independent, so
the results are the same): each worker counts its dialogues on a queue the main process reads
into the progress bar, and stops at a dialogue boundary when the main process asks it to
(:mod:`nicosim.interrupt`), or is killed after :data:`~nicosim.interrupt.GRACE_S`.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import time
from collections.abc import Sequence
from concurrent.futures import FIRST_EXCEPTION, Future, ProcessPoolExecutor, wait
from dataclasses import replace
from multiprocessing.process import BaseProcess
from typing import Any, Protocol

from nicosim.interrupt import GRACE_S, Interrupted, Stopped, worker_started
from nicosim.replay.jobs import Job, JobContext, run_job
from nicosim.replay.log import DialogueRow

__all__ = ["Bar", "run_here", "run_in_workers"]


class Bar(Protocol):
    """A progress bar (tqdm's)."""

    def update(self, n: float | None = 1) -> bool | None:
        """Count ``n`` more."""
        ...


class _BarSink:
    """The in-process progress sink: one step of the bar per completed dialogue."""

    def __init__(self, bar: Bar) -> None:
        self.bar = bar

    def put(self, row: DialogueRow) -> None:
        self.bar.update(1)


def run_here(
    jobs: Sequence[Job], bar: Bar, context: JobContext | None = None
) -> dict[str, list[DialogueRow]]:
    """Run the jobs one after another in this process, with ``context`` (its progress counted
    on ``bar``); return their rows by participant id."""
    context = replace(context or JobContext(), progress=_BarSink(bar))
    return {job.user.pid: run_job(job, context) for job in jobs}


def run_in_workers(jobs: Sequence[Job], workers: int, bar: Bar) -> dict[str, list[DialogueRow]]:
    """Run the jobs in ``workers`` spawned processes, counting their dialogues on ``bar``;
    return their rows by participant id.

    On any exception here (an interruption, a worker's error) the workers are asked to stop
    at their next dialogue boundary, waited for at most :data:`~nicosim.interrupt.GRACE_S`,
    killed if they have not stopped, and only then is the exception raised (so the caller's
    folder lock outlives them); they also die with this process (:mod:`nicosim.interrupt`).
    """
    ctx = multiprocessing.get_context("spawn")  # no inherited GL or torch thread state
    done, started, stop = ctx.SimpleQueue(), ctx.SimpleQueue(), ctx.Event()
    pool = ProcessPoolExecutor(
        workers,
        mp_context=ctx,
        initializer=_worker_started,
        initargs=(done, started, stop, os.getpid()),
    )
    try:
        futures = {pool.submit(_run_in_worker, job): job.user.pid for job in jobs}
        pending: set[Future[list[DialogueRow]]] = set(futures)
        while pending:
            _, pending = wait(pending, timeout=0.1, return_when=FIRST_EXCEPTION)
            while not done.empty():  # one per completed dialogue
                done.get()
                bar.update(1)
        # A worker's error (e.g. a state of another run) surfaces here.
        results = {pid: f.result() for f, pid in futures.items()}
    except BaseException as exc:
        stop.set()
        _stop_workers(pool, done, started)
        if isinstance(exc, Stopped):  # a worker that was sent a signal itself
            raise Interrupted(signal.SIGTERM) from None
        raise
    pool.shutdown()
    return results


def _stop_workers(pool: ProcessPoolExecutor, done: Any, started: Any) -> None:
    """End the pool's workers (asked to stop already): at their boundary, else killed.

    ``shutdown()`` alone would wait for every submitted job to run to its end; the workers are
    the children of this process whose pids they put on ``started`` when they began. One still
    starting then has run no job yet: it stops at its first boundary, and the last shutdown
    waits for it.
    """
    pool.shutdown(wait=False, cancel_futures=True)
    pids: set[int] = set()
    deadline = time.monotonic() + GRACE_S
    while (alive := _workers(started, pids)) and time.monotonic() < deadline:
        while not done.empty():  # a worker blocked on a full pipe would never exit
            done.get()
        time.sleep(0.05)
    for p in alive:
        if p.is_alive():
            p.kill()  # its saved state is its last completed dialogue's
        p.join()
    pool.shutdown(wait=True)


def _workers(started: Any, pids: set[int]) -> list[BaseProcess]:
    """The workers still alive, their pids read from ``started`` into ``pids``."""
    while not started.empty():
        pids.add(started.get())
    return [p for p in multiprocessing.active_children() if p.pid in pids]


class _Counter:
    """A worker's progress sink: one item per completed dialogue on the main's queue."""

    def __init__(self, queue: Any) -> None:
        self.queue = queue

    def put(self, row: DialogueRow) -> None:
        self.queue.put(1)


_context: list[JobContext] = []
"""A worker process's context, set once by :func:`_worker_started` (empty elsewhere)."""


def _worker_started(done: Any, started: Any, stop: Any, parent: int) -> None:
    """A worker process's first call: how it stops, its progress sink, and its pid to the
    main process (which may have to kill it)."""
    worker_started(stop, parent)
    _context.append(JobContext(progress=_Counter(done)))
    started.put(os.getpid())


def _run_in_worker(job: Job) -> list[DialogueRow]:
    """:func:`run_job` in a worker process, counting its dialogues on the main's queue."""
    return run_job(job, _context[0])
