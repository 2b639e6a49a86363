"""Running a study on Dask: one task per (condition, seed, participant) replay.

The study's folder ``STUDY/``:

* ``study.json``: the design (a rerun with another design is refused: use another folder);
* ``runs/<condition>/seed-<s>/<pid>/``: one replay, exactly the folder ``nicosim replay
  --condition C --seed S --model-seed M --out STUDY/runs/C/seed-S`` writes for that participant
  (its log, faces, mood figure and resumable state);
* ``perception/``: the shared :class:`~nicosim.cache.perception.PerceptionCache`, so a
  recording met under several conditions and seeds is perceived once.

The models are built (or found in the cache) once, here, before any task; the recordings are
rendered into the cache on first use, atomically. A task resumes its run's saved state, so a
worker process that dies mid-run (killed, out of memory) loses at most one dialogue: Dask gives
the task to another worker, which continues from the last saved dialogue to exactly the results
of an uninterrupted run. A run whose state is complete is not submitted again.

The cluster is a :class:`distributed.LocalCluster` of worker processes bound to 127.0.0.1 by
default; ``scheduler="tcp://HOST:PORT"`` joins a running scheduler (started by hand, by
dask-jobqueue on Slurm or PBS, or on Kubernetes), whose workers must see the same file system.
"""

from __future__ import annotations

import contextlib
import gc
import sys
import threading
import time
import uuid
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from affect.io import write_json
from nicosim.cache.models import Models, ensure_models
from nicosim.cluster import dask_client
from nicosim.folders import KIND_FILE, LOCK_FILE, check_folder_kind, claim_folder, hold_folder
from nicosim.interrupt import GRACE_S, Stopped, signals_interrupt
from nicosim.participants.population import draw_participants
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.recordings import synthetic_recordings
from nicosim.replay.jobs import Job, JobContext, run_job, run_key
from nicosim.replay.log import LOG_JSONL, MOOD_PNG, DialogueRow, read_log
from nicosim.replay.plan import cache_of, plan_replay
from nicosim.replay.state import ParticipantState
from nicosim.spawning import check_guarded, refuse_in_reimported_main
from nicosim.study.config import StudyConfig, StudyError
from nicosim.words import counted

__all__ = ["RunSpec", "StudyResult", "plan_study", "run_study"]

STUDY_JSON = "study.json"
RUNS_DIR = "runs"
PERCEPTION_DIR = "perception"


@dataclass(frozen=True)
class RunSpec:
    """One replay of a study: everything a worker needs (paths, no open objects)."""

    condition: str
    seed: int
    job: Job

    @property
    def name(self) -> str:
        """``<condition>/seed-<s>/<pid>``."""
        return f"{self.condition}/seed-{self.seed}/{self.job.user.pid}"

    @property
    def folder(self) -> Path:
        """The run's replay folder."""
        return self.job.out / self.job.user.pid

    def finished(self) -> bool:
        """Its state is complete and its mood figure written: nothing left to do."""
        total = sum(len(s) for s in self.job.stories)
        state = ParticipantState.of(self.folder, self.job.run_key)
        return (
            state.exists()
            and (self.folder / LOG_JSONL).is_file()
            and (self.folder / MOOD_PNG).is_file()
            and state.done() >= total
        )


@dataclass
class StudyResult:
    """The rows of every run, and how the study went."""

    rows: dict[tuple[str, int, str], list[DialogueRow]]
    """(condition, seed, pid) -> that run's log rows."""
    users: dict[str, SyntheticUser]
    """The participants (their seed-0 form: profiles and actors)."""
    ran: int
    """Runs done now (the others were finished before)."""
    seconds: dict[str, float]
    """Wall time of the models' preparation (``models``), of the cluster's start (``cluster``)
    and of the runs, from the first submission to the last result (``runs``)."""
    models: Models


def plan_study(
    out: Path, study: StudyConfig, models: Models, cache: Path, *, share_perception: bool = True
) -> list[RunSpec]:
    """Every run of the study, in the order they are submitted: by seed, condition, participant.

    Runs that a study's workers run side by side are then of different participants, who need
    different recordings; the runs of the next conditions find those recordings rendered and
    perceived (rather than waiting on the lock of a clip another worker is perceiving).
    """
    plan = plan_replay(study.replay)  # the stories and the oracle every run shares
    stories, oracle = plan.stories, plan.oracle
    recordings = synthetic_recordings(cache, plan.models)
    shared = out / PERCEPTION_DIR if share_perception else None
    specs: dict[tuple[int, str, str], RunSpec] = {}
    order: dict[str, int] = {c: i for i, c in enumerate(study.conditions)}
    for seed in study.seeds:
        users = draw_participants(study.population, study.participants, seed)
        for condition in study.conditions:
            cfg = study.run(condition, seed)
            # The key of ``nicosim replay`` over the same participants: its --resume accepts it.
            key = run_key(users, stories, models, cfg, oracle, recordings)
            run_out = out / RUNS_DIR / condition / f"seed-{seed}"
            for user in users:
                job = Job(
                    user,
                    stories,
                    models,
                    cfg,
                    oracle,
                    run_out,
                    recordings,
                    key,
                    resume=True,
                    perception_cache=shared,
                )
                specs[(seed, user.pid, condition)] = RunSpec(condition, seed, job)
    return [specs[k] for k in sorted(specs, key=lambda k: (k[0], order[k[2]], int(k[1][1:])))]


def run_spec(spec: RunSpec, stop: str | None = None) -> str | None:
    """A Dask task: run (or resume) one replay; return its name (None: it was stopped).

    ``stop`` names a :class:`distributed.Event`: once it is set, the run stops at its next
    dialogue boundary, its state saved (the study is being interrupted).
    """
    job = replace(spec.job, resume=True)
    context = JobContext()
    if stop is not None:
        from distributed import Event

        event = Event(stop)

        def boundary() -> None:
            if event.is_set():
                raise Stopped(f"{spec.name}: stopped at a dialogue boundary by the study")

        context = JobContext(boundary=boundary)
    try:
        run_job(job, context)
    except Stopped:
        return None  # not an error for Dask to log and retry
    _settle_heap()
    return spec.name


_settled = threading.Event()


def _settle_heap() -> None:
    """After a worker process's first run, keep what is alive then out of the collector's walks.

    What lives then (the imported modules, the networks loaded once per process) lives as
    long as the worker: about half a million objects, which every full collection of the
    cyclic garbage collector walks, and the interpreter's exit walks several times over: a
    1-worker cluster took 1.9 s to close, 0.24 s frozen (``benchmarks/bench_study.py``,
    ``fixed_s``). ``gc.freeze`` moves them to the permanent generation once; the objects of
    later runs are collected as before (and frozen ones are still freed when their last
    reference goes). Only in a worker process (a Dask nanny's, or any process multiprocessing
    started): a process that calls :func:`run_spec` itself keeps its collector as it was.
    """
    import multiprocessing

    if multiprocessing.parent_process() is None:
        return
    if not _settled.is_set():
        _settled.set()
        gc.collect()
        gc.freeze()


def _stop_runs(client: Any, stop: str, futures: list[Any]) -> None:
    """Ask the runs to stop at their next dialogue boundary and wait (at most
    :data:`~nicosim.interrupt.GRACE_S`) for them: the cluster is closed (or left) after."""
    from distributed import Event, wait

    with contextlib.suppress(Exception):  # a cluster already gone has nothing left to stop
        Event(stop, client=client).set()
        wait(futures, timeout=GRACE_S)


def _check_design(out: Path, study: StudyConfig) -> bool:
    """Refuse a folder of another study; create the folder and write the design there.

    Returns:
        Whether the design was written now (so a failure before any run can take it away).

    Raises:
        StudyError: ``out`` is a file or holds another study.
        UnwritablePath: ``out`` cannot be created or written (naming it and why).
    """
    import json

    path = out / STUDY_JSON
    if out.exists() and not out.is_dir():
        raise StudyError(f"--out {out} is a file, not a folder")
    check_folder_kind(out, "study")  # a replay's, a gallery's folder: refused, unchanged
    doc = json.loads(json.dumps(study.to_json()))
    if path.is_file():
        try:
            saved = json.loads(path.read_text())
        except (OSError, ValueError) as exc:
            raise StudyError(f"{path}: unreadable ({exc}); remove it to start afresh") from None
        if saved != doc:
            unset = object()  # a key one of the designs lacks

            def differences(a: Any, b: Any, at: str) -> list[str]:
                """Each dotted setting whose value differs, with both values."""
                if isinstance(a, dict) and isinstance(b, dict):
                    keys = sorted(set(a) | set(b))
                    return [
                        d
                        for k in keys
                        for d in differences(a.get(k, unset), b.get(k, unset), f"{at}{k}.")
                    ]
                if a == b:
                    return []
                there, now = ("unset" if v is unset else json.dumps(v) for v in (a, b))
                return [f"{at.removesuffix('.')}: {there} there, {now} now"]

            changed = differences(saved, doc, "")
            more = f"; and {len(changed) - 3} more" if changed[3:] else ""
            shown = "; ".join(changed[:3]) + more
            raise StudyError(
                f"{out} holds another study (it differs in {shown or 'format'}): "
                "use another --out folder"
            )
    claim_folder(out, "study")
    if path.is_file():
        return False
    write_json(path, doc)
    return True


def _remove_if_new(out: Path, wrote: bool) -> None:
    """Take away the design written now when the folder holds nothing else (the folder's lock
    takes the folder away if it made it)."""
    if wrote and {p.name for p in out.iterdir()} - {LOCK_FILE, KIND_FILE} == {STUDY_JSON}:
        (out / STUDY_JSON).unlink(missing_ok=True)
        (out / KIND_FILE).unlink(missing_ok=True)  # claimed with it: the folder is free again


def run_study(
    out: Path,
    study: StudyConfig,
    *,
    cache: Path | None = None,
    scheduler: str | None = None,
    workers: int = 2,
    share_perception: bool = True,
    progress: bool = True,
) -> StudyResult:
    """Run every unfinished replay of ``study`` into ``out`` on Dask; return all rows.

    ``cache`` is the models cache (default: the study's replay's, else
    :func:`~nicosim.cache.models.default_cache`). With ``workers=1`` and no ``scheduler`` the
    runs go one after another in this process (no cluster, the same results); a local cluster
    of more workers is refused from a script's unguarded top level
    (:func:`nicosim.spawning.check_guarded`), before anything is built.

    Raises:
        InvalidInput: the call is in a script's unguarded top level (or in a worker importing
            such a script) and would start worker processes.
    """
    from distributed import as_completed
    from tqdm import tqdm

    refuse_in_reimported_main("run_study")
    here = scheduler is None and workers == 1  # no cluster: the runs one after another here
    if scheduler is None and not here:
        check_guarded("run_study")  # a local cluster's workers import the script again
    t0 = time.perf_counter()
    plan_replay(study.replay)  # a bad story or table stops here, before the folder is made
    # One study per folder; a signal ends the runs (at a dialogue boundary) before the lock.
    with signals_interrupt(), hold_folder(out):
        wrote = _check_design(out, study)
        cache = cache or cache_of(study.replay)
        try:
            models = ensure_models(cache, study.models)
        except BaseException:  # missing weights, an interrupted build: leave no empty study
            _remove_if_new(out, wrote)
            raise
        specs = plan_study(out, study, models, cache, share_perception=share_perception)
        todo = [s for s in specs if not s.finished()]
        t1 = t2 = t3 = time.perf_counter()
        if todo and here:
            t2 = time.perf_counter()
            with tqdm(
                total=len(specs),
                initial=len(specs) - len(todo),
                desc="study",
                unit="run",
                disable=not progress,
            ) as bar:
                for s in todo:
                    run_spec(s)
                    bar.update(1)
            t3 = time.perf_counter()
        elif todo:
            with dask_client(scheduler, workers) as client:
                t2 = time.perf_counter()
                stop = f"nicosim-stop-{uuid.uuid4().hex}"
                # pure=False: a run is a side effect on disk; keys name it for the dashboard.
                futures = [
                    client.submit(run_spec, s, stop, key=f"run-{s.name}", pure=False, retries=2)
                    for s in todo
                ]
                bar = tqdm(
                    total=len(specs),
                    initial=len(specs) - len(todo),
                    desc="study",
                    unit="run",
                    disable=not progress,
                )
                try:
                    for fut in as_completed(futures):
                        fut.result()  # a run's error stops the study here, with its traceback
                        bar.update(1)
                    t3 = time.perf_counter()
                except BaseException:
                    _stop_runs(client, stop, futures)
                    raise
                finally:
                    bar.close()
    rows = {(s.condition, s.seed, s.job.user.pid): read_log(s.folder / LOG_JSONL) for s in specs}
    users = {u.pid: u for u in draw_participants(study.population, study.participants, 0)}
    print(
        f"study: {counted(len(todo), 'run')} done now, {len(specs) - len(todo)} before, in {out}",
        file=sys.stderr,
    )
    return StudyResult(
        rows,
        users,
        len(todo),
        {
            "models": round(t1 - t0, 2),
            "cluster": round(t2 - t1, 2),
            "runs": round(t3 - t2, 2),
        },
        models,
    )
