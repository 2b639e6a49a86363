"""Story replay: synthetic participants tell NICO stories, and their ratings close the loop.

:func:`run_participants` (called by :func:`nicosim.replay.run_replay`) reproduces the paper's
user study (section III-B) in simulation: each participant tells the 21-dialogue training
story, during which NICO learns online from their ratings, then the 10-dialogue evaluation
story, rated by them and by ten annotators. Each participant is a :class:`Job`, run in a
:class:`~nicosim.replay.session.Session`, in parallel worker processes when ``workers`` > 1
(participants are independent, so the results do not depend on it); a study submits the jobs
itself (:mod:`nicosim.study.execute`).

``OUT/`` receives (the names are in :mod:`nicosim.replay.log`), per participant
``OUT/<pid>/``: ``log.jsonl`` (every dialogue), ``faces/``
(NICO's face after each dialogue), ``mood.png`` (the paper's Fig. 7), ``story.mp4`` (the clip,
NICO's face and a live mood chart) and ``state/`` (for ``--resume``); across participants:
``appropriateness.png`` (Fig. 9, with Cohen's kappa), ``moods.png``, ``summary.json`` and
``index.md``, the page to open first.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_EXCEPTION, Future, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from affect.expression.appropriateness import AppropriatenessOracle
from affect.intrinsic import IntrinsicEmotions
from nicosim.cache.models import CACHE_VERSION, Models
from nicosim.cache.perception import ClipEncoder
from nicosim.display import ExpressionDisplay
from nicosim.errors import InvalidInput
from nicosim.folders import hold_folder
from nicosim.interrupt import (
    GRACE_S,
    Interrupted,
    Stopped,
    at_boundary,
    signals_interrupt,
    worker_started,
)
from nicosim.participants.clips import Recordings
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.story import Story
from nicosim.replay.conditions import Behaviour, FacePolicy, behaviour
from nicosim.replay.config import ReplayConfig
from nicosim.replay.log import EYES_MP4, LOG_JSONL, MOOD_PNG, SETTINGS_JSON, VIDEO_MP4, DialogueRow
from nicosim.replay.mirror import Mirror
from nicosim.replay.raters import AnnotatorPanel, Rater
from nicosim.replay.state import ParticipantState
from nicosim.words import counted

if TYPE_CHECKING:
    from affect.perception.encoder import Perception
    from nicosim.replay.plan import ReplayPlan

__all__ = [
    "Job",
    "RowSink",
    "check_out_folder",
    "run_job",
    "run_key",
    "run_participants",
]


class RowSink(Protocol):
    """Where each completed dialogue's row goes (a progress bar, a process queue)."""

    def put(self, row: DialogueRow) -> None:
        """Take one row."""
        ...


@dataclass
class Job:
    """One participant's work, sent to a worker process."""

    user: SyntheticUser
    stories: tuple[Story, Story]
    models: Models
    config: ReplayConfig
    oracle: AppropriatenessOracle
    out: Path
    recordings: Recordings
    """A picklable source of the participant's clips."""
    run_key: str
    resume: bool
    queue: RowSink | None = None
    """Where each completed dialogue's row is put (progress), or None."""
    mirror: Mirror | None = None
    """NICO's physical face (in-process only), or None."""
    input_fn: Callable[[str], str] | None = None
    """For ``human``: how answers are read (default :func:`input`)."""
    rater: Rater | None = None
    """For ``web``: the person's rater (made by the caller, who serves their page)."""
    encoder: ClipEncoder | None = None
    """Gives the clips' encodings instead of the session's perception (a live participant's
    recordings, perceived as they were uploaded), or None."""
    perception_cache: Path | None = None
    """A :class:`~nicosim.cache.perception.PerceptionCache` folder shared by runs."""
    face: FacePolicy | None = None
    """Where NICO's face comes from instead of the condition's policy, or None."""
    boundary: Callable[[], None] = at_boundary
    """Called before the first dialogue, after each one (once it is saved) and before the
    figures: it raises to stop the job there (:func:`nicosim.interrupt.at_boundary`)."""

    def behaviour(self) -> Behaviour:
        """What NICO runs with: the condition's behaviour, with :attr:`face` if given."""
        b = behaviour(self.config.condition)
        return b if self.face is None else replace(b, face=self.face)


def run_key(
    users: tuple[SyntheticUser, ...] | list[SyntheticUser],
    stories: tuple[Story, Story],
    models: Models,
    cfg: ReplayConfig,
    oracle: AppropriatenessOracle,
    recordings: Recordings,
    face: FacePolicy | None = None,
) -> str:
    """Digest of everything that determines a participant's results: resume refuses others."""
    config = {k: getattr(cfg, k) for k in ("seed", "reward", "annotators", "condition")}
    doc = {
        "cache_version": CACHE_VERSION,
        "face": (face or behaviour(cfg.condition).face).name,
        "users": [asdict(u) for u in users],
        "recordings": recordings.source,
        "stories": [asdict(s) | {"source": ""} for s in stories],
        "models": [str(models.perception), str(models.perception_gwr), str(models.agent)],
        "config": config | {"learner": asdict(cfg.learner), "face_size": list(cfg.face_size)},
        "oracle": oracle.to_json(),
        # The mood's model (its ageing, the modulation's reading): a replay made with an older
        # one is refused on resume, never continued with the new one.
        "intrinsic": IntrinsicEmotions.VERSION,
    }
    if cfg.sensing.eyes:  # a direct replay's key is what it always was
        doc["sensing"] = asdict(cfg.sensing)
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def _rater(job: Job) -> Rater:
    """The participant's rater of the job's reward."""
    from nicosim.replay.raters import HumanParticipant, ScriptedParticipant

    if job.config.reward == "human":
        return HumanParticipant(job.input_fn or input)
    if job.config.reward == "web":
        if job.rater is None:
            raise InvalidInput("reward 'web' needs the page's rater (run_replay's rater=)")
        return job.rater
    return ScriptedParticipant(job.oracle)


def run_job(job: Job) -> list[DialogueRow]:
    """Run one participant (in a worker, or in this process); write their video and figure."""
    import torch

    import nicosim  # noqa: F401  (chooses the GL back-end before MuJoCo loads)
    from affect.intrinsic import PerceptionMemory
    from affect.media import decoder_threads
    from nicosim.cache.perception import PerceptionCache
    from nicosim.replay.session import Session

    torch.set_num_threads(1)  # tiny networks; the same result with any number of workers
    job.boundary()
    folder = job.out / job.user.pid
    perception = _perception(job.models.perception)
    encoder = job.encoder
    sensing = job.config.sensing
    if job.perception_cache is not None:
        encoder = PerceptionCache(job.perception_cache, perception, job.models.perception, sensing)
    elif encoder is not None and sensing.eyes:
        raise InvalidInput("--sensing eyes sees recorded clips: it cannot see a live encoder's")
    eyes = None
    if sensing.eyes:
        from nicosim.eyes.sensing import EyeSensing

        eyes = EyeSensing(perception, sensing)
    session = Session(
        user=job.user,
        stories=job.stories,
        perception=perception,
        perception_gwr=PerceptionMemory.load(job.models.perception_gwr),
        pretrained=job.models.agent,
        recordings=job.recordings,
        participant=_rater(job),
        oracle=job.oracle,
        annotators=AnnotatorPanel(job.config.annotators, seed=job.config.seed),
        learner=job.config.learner,
        folder=folder,
        state=ParticipantState.of(folder, job.run_key),
        face_size=job.config.face_size,
        on_dialogue=lambda row: _dialogue_done(job, row),
        behaviour=job.behaviour(),
        perception_cache=encoder,
        mirror=job.mirror or Mirror(None),
        eyes=eyes,
    )
    # One decoder thread too: a replay runs on one core, beside other workers on the others.
    try:
        with decoder_threads(1):
            rows = session.run(job.resume)
            job.boundary()
            _figures(job, folder, rows)
    finally:
        if eyes is not None:
            eyes.close()
    return rows


def _dialogue_done(job: Job, row: DialogueRow) -> None:
    """After a dialogue is saved: count it, and stop there if asked."""
    if job.queue is not None:
        job.queue.put(row)
    job.boundary()


def _figures(job: Job, folder: Path, rows: list[DialogueRow]) -> None:
    """The participant's mood figure and story video (unless up to date)."""
    from nicosim.replay.output.figures import plot_mood_evolution

    log = folder / LOG_JSONL
    from nicosim.replay.output.eye_video import write_eye_video

    sensing, video = job.config.sensing, job.config.video
    for path, write in (
        (folder / MOOD_PNG, lambda p: plot_mood_evolution(rows, p)),
        (folder / VIDEO_MP4, lambda p: _video(rows, p) if video else None),
        (
            folder / EYES_MP4,
            lambda p: write_eye_video(rows, folder, sensing, p) if video and sensing.eyes else None,
        ),
    ):
        # A finished participant resumed again keeps what is already up to date.
        if not (path.is_file() and path.stat().st_mtime >= log.stat().st_mtime):
            write(path)


_MEMO = threading.local()


def _perception(path: Path) -> Perception:
    """The perception of checkpoint ``path``, loaded once per process and thread.

    Building it costs about a second (dlib's face detector is deserialised each time), which
    every run of a study or replay paid again in the same worker process. It is kept while the
    file's path, inode, size and modification time stay the same. A
    :class:`~affect.perception.encoder.Perception` keeps nothing from one clip to the next, so
    sharing it leaves the results unchanged; it is not shared between threads (a lab's Dask
    worker may run several tasks at once, and dlib's detector is not documented as safe to
    call concurrently).
    """
    from affect.perception.encoder import Perception

    st = Path(path).stat()
    key = (str(Path(path).resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    held: tuple[tuple[str, int, int, int], Perception] | None = getattr(_MEMO, "perception", None)
    if held is None or held[0] != key:
        held = (key, Perception.load(path))
        _MEMO.perception = held
    return held[1]


def _video(rows: list[DialogueRow], path: Path) -> None:
    from nicosim.replay.output.video import write_participant_video

    write_participant_video(rows, path, progress=False)


def check_out_folder(
    out: Path, users: tuple[SyntheticUser, ...] | list[SyntheticUser], resume: bool, overwrite: bool
) -> None:
    """Refuse to lose saved state (an earlier replay in ``out`` needs --resume or --overwrite)
    and to start afresh when asked to continue (``resume`` with no replay in ``out``)."""
    if resume and overwrite:
        raise InvalidInput("--resume and --overwrite contradict each other: choose one")
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"--out {out} is a file, not a folder")
    if resume and not (out / SETTINGS_JSON).is_file():
        raise InvalidInput(
            f"--resume: no replay in {out} to continue (no {SETTINGS_JSON}): leave out --resume "
            "to start one, or pass --resume-if-any to continue one only if it is there"
        )
    previous = [u.pid for u in users if ParticipantState.of(out / u.pid, "").exists()]
    if previous and not (resume or overwrite):
        raise InvalidInput(
            f"{out} holds a replay ({', '.join(previous)}): pass --resume to continue it, "
            "or --overwrite to start afresh (its state is then deleted)"
        )


def _prepare(out: Path, users: tuple[SyntheticUser, ...], resume: bool, overwrite: bool) -> None:
    """:func:`check_out_folder`, then clear it for ``overwrite``."""
    check_out_folder(out, users, resume, overwrite)
    if overwrite:
        for u in users:
            shutil.rmtree(out / u.pid, ignore_errors=True)
    out.mkdir(parents=True, exist_ok=True)


@dataclass(frozen=True)
class Running:
    """How the participants are run (none of it changes their results)."""

    resume: bool = False
    overwrite: bool = False
    workers: int = 2
    progress: bool = True
    display: ExpressionDisplay | None = None
    """NICO's physical face (or any display): every face is shown there too, the participants
    one after another (:mod:`nicosim.replay.mirror`)."""
    rater: Rater | None = None
    """The person's rater for the ``web`` reward (one participant)."""
    input_fn: Callable[[str], str] | None = None
    """For the ``human`` reward: how answers are read (default :func:`input`)."""
    face: FacePolicy | None = None
    """Where NICO's face comes from instead of the condition's policy."""

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise InvalidInput(f"--workers must be >= 1, got {self.workers}")


def run_participants(
    out: Path,
    plan: ReplayPlan,
    models: Models,
    recordings: Recordings,
    how: Running,
    encoder: ClipEncoder | None = None,
) -> dict[str, list[DialogueRow]]:
    """Replay the stories for every participant of ``plan``; return their rows by id.

    ``out`` is locked for the call (:func:`nicosim.folders.hold_folder`; a caller may
    hold it already). SIGTERM, SIGINT or SIGHUP stops it: the workers at their next dialogue
    boundary, then the lock is released and :class:`~nicosim.interrupt.Interrupted` (a
    :class:`KeyboardInterrupt`) is raised (:mod:`nicosim.interrupt`).

    Raises:
        FolderInUse: another process replays into ``out``.
        SaveFileError: with ``resume``, a participant's state of other settings or models.
    """
    from tqdm import tqdm

    cfg, users = plan.config, plan.users
    with signals_interrupt(), hold_folder(out):
        _prepare(out, users, how.resume, how.overwrite)
        key = run_key(users, plan.stories, models, cfg, plan.oracle, recordings, how.face)
        if how.resume:
            _check_resumable(out, users, key)
        total = len(users) * sum(len(s) for s in plan.stories)
        one_at_a_time = cfg.reward != "scripted" or how.display is not None  # a person, a robot
        workers = 1 if one_at_a_time else max(1, min(how.workers, len(users)))
        done = sum(ParticipantState.of(out / u.pid, key).done() for u in users) if how.resume else 0
        bar = tqdm(
            total=total,
            initial=done,
            desc="replay",
            unit="dialogue",
            disable=not how.progress or cfg.reward == "human",
        )
        jobs = [
            Job(
                u,
                plan.stories,
                models,
                cfg,
                plan.oracle,
                out,
                recordings,
                key,
                how.resume,
                input_fn=how.input_fn,
                rater=how.rater,
                encoder=encoder,
                face=how.face,
            )
            for u in users
        ]
        try:
            if workers == 1:
                results = _run_here(jobs, bar, Mirror(how.display))
            else:
                results = _run_parallel(jobs, workers, bar)
        finally:
            bar.close()  # before any message: an interruption's note starts on its own line
    print(
        f"replayed {counted(total, 'dialogue')} of {counted(len(users), 'participant')} into {out}",
        file=sys.stderr,
    )
    return {u.pid: results[u.pid] for u in users}


def _run_here(jobs: list[Job], bar: Bar, mirror: Mirror) -> dict[str, list[DialogueRow]]:
    """Run the jobs one after another in this process, showing their faces on ``mirror``."""
    results = {}
    for job in jobs:
        job.queue, job.mirror = _BarQueue(bar), mirror
        results[job.user.pid] = run_job(job)
    return results


def _run_parallel(jobs: list[Job], workers: int, bar: Bar) -> dict[str, list[DialogueRow]]:
    """Run the jobs in ``workers`` spawned processes, counting their dialogues on ``bar``.

    On any exception here (an interruption, a worker's error) the workers are asked to stop
    at their next dialogue boundary, waited for at most :data:`~nicosim.interrupt.GRACE_S`,
    killed if they have not stopped, and only then is the exception raised (so the caller's
    folder lock outlives them); they also die with this process (:mod:`nicosim.interrupt`).
    """
    ctx = multiprocessing.get_context("spawn")  # no inherited GL or torch thread state
    done, stop = ctx.SimpleQueue(), ctx.Event()
    pool = ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_worker_started, initargs=(done, stop, os.getpid())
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
        _stop_workers(pool, done)
        if isinstance(exc, Stopped):  # a worker that was sent a signal itself
            raise Interrupted(signal.SIGTERM) from None
        raise
    pool.shutdown()
    return results


def _stop_workers(pool: ProcessPoolExecutor, done: Any) -> None:
    """End the pool's workers (asked to stop already): at their boundary, else killed."""
    # The pool's processes (a private attribute, there since Python 3.2): shutdown() alone
    # would wait for every submitted job to run to its end.
    procs = list(getattr(pool, "_processes", {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + GRACE_S
    while any(p.is_alive() for p in procs) and time.monotonic() < deadline:
        while not done.empty():  # a worker blocked on a full pipe would never exit
            done.get()
        time.sleep(0.05)
    for p in procs:
        if p.is_alive():
            p.kill()  # its saved state is its last completed dialogue's
        p.join()
    pool.shutdown(wait=True)


class _Counter:
    """A worker's progress sink: one item per completed dialogue on the main's queue."""

    def __init__(self, queue: Any) -> None:
        self.queue = queue

    def put(self, row: DialogueRow) -> None:
        self.queue.put(1)


_WORKER: dict[str, _Counter] = {}


def _worker_started(done: Any, stop: Any, parent: int) -> None:
    """A worker process's first call: its progress sink, and how it stops."""
    worker_started(stop, parent)
    _WORKER["sink"] = _Counter(done)


def _run_in_worker(job: Job) -> list[DialogueRow]:
    """:func:`run_job` in a worker process, counting its dialogues on the main's queue."""
    job.queue = _WORKER["sink"]
    return run_job(job)


def _check_resumable(out: Path, users: tuple[SyntheticUser, ...], key: str) -> None:
    """Refuse, before any work, a resume of a replay made with other settings or models."""
    for u in users:
        state = ParticipantState.of(out / u.pid, key)
        if state.exists():
            state.check()


class Bar(Protocol):
    """A progress bar (tqdm's)."""

    def update(self, n: float | None = 1) -> bool | None:
        """Count ``n`` more."""
        ...


class _BarQueue:
    """A queue-like progress sink for the in-process path."""

    def __init__(self, bar: Bar) -> None:
        self.bar = bar

    def put(self, row: DialogueRow) -> None:
        self.bar.update(1)
