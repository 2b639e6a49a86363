"""Story replay: synthetic participants tell NICO stories, and their ratings close the loop.

:func:`run_participants` (called by :func:`nicosim.replay.run_replay`) reproduces the paper's
user study (section III-B) in simulation: each participant tells the 21-dialogue training
story, during which NICO learns online from their ratings, then the 10-dialogue evaluation
story, rated by them and by ten annotators. Each participant is a
:class:`~nicosim.replay.jobs.Job`, run in this process or in parallel worker processes when
``workers`` > 1 (:mod:`nicosim.replay.pool`; participants are independent, so the results do
not depend on it); a study submits the jobs itself (:mod:`nicosim.study.execute`).

``OUT/`` receives (the names are in :mod:`nicosim.replay.log`), per participant
``OUT/<pid>/``: ``log.jsonl`` (every dialogue), ``faces/`` (NICO's face after each dialogue),
``mood.png`` (the paper's Fig. 7), ``story.mp4`` (the clip, NICO's face and a live mood chart)
and ``state/`` (for ``--resume``); across participants (:mod:`nicosim.replay.output.report`):
``appropriateness.png`` (Fig. 9, with Cohen's kappa), ``moods.png``, ``summary.json`` and the
pages, ``index.html`` the one to open first.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import TYPE_CHECKING

from nicosim.cache.models import Models
from nicosim.errors import InvalidInput
from nicosim.folders import check_folder_kind, hold_folder
from nicosim.interrupt import signals_interrupt
from nicosim.participants.recordings import Recordings
from nicosim.participants.profile import SyntheticUser
from nicosim.replay.conditions import FacePolicy
from nicosim.replay.jobs import Job, JobContext, run_key
from nicosim.replay.log import SETTINGS_JSON, DialogueRow
from nicosim.replay.pool import run_here, run_in_workers
from nicosim.replay.state import ParticipantState

if TYPE_CHECKING:
    from nicosim.replay.plan import ReplayPlan

__all__ = ["check_out_folder", "run_participants"]


def check_out_folder(
    out: Path, users: tuple[SyntheticUser, ...] | list[SyntheticUser], resume: bool, overwrite: bool
) -> None:
    """Refuse to lose saved state (an earlier replay in ``out`` needs --resume or --overwrite)
    and to start afresh when asked to continue (``resume`` with no replay in ``out``)."""
    if resume and overwrite:
        raise InvalidInput("--resume and --overwrite contradict each other: choose one")
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"--out {out} is a file, not a folder")
    check_folder_kind(out, "replay")  # a study's, a gallery's folder: refused, unchanged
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


def run_participants(
    out: Path,
    plan: ReplayPlan,
    models: Models,
    recordings: Recordings,
    *,
    resume: bool = False,
    overwrite: bool = False,
    workers: int = 2,
    progress: bool = True,
    face: FacePolicy | None = None,
    context: JobContext | None = None,
) -> dict[str, list[DialogueRow]]:
    """Replay the stories for every participant of ``plan``; return their rows by id.

    Args:
        out: the replay's folder.
        plan: what is replayed.
        models: the models (:func:`~nicosim.cache.models.ensure_models`'s).
        recordings: the participants' clips.
        resume: continue the replay in ``out``.
        overwrite: delete a replay in ``out`` first.
        workers: participants in parallel, in worker processes (1: in this process).
        progress: a progress bar.
        face: where NICO's face comes from instead of the condition's policy (picklable when
            ``workers`` > 1).
        context: how the jobs are shown and driven. A person (a reward other than
            ``scripted``), NICO's physical face (``context.mirror``) or a live participant's
            encodings (``context.encoder``) run the participants one after another, here.

    ``out`` is locked for the call (:func:`nicosim.folders.hold_folder`; a caller may
    hold it already). SIGTERM, SIGINT or SIGHUP stops it: the workers at their next dialogue
    boundary, then the lock is released and :class:`~nicosim.interrupt.Interrupted` (a
    :class:`KeyboardInterrupt`) is raised (:mod:`nicosim.interrupt`).

    Raises:
        InvalidInput: ``workers`` < 1; a replay in ``out`` without ``resume`` or ``overwrite``.
        FolderInUse: another process replays into ``out``.
        SaveFileError: with ``resume``, a participant's state of other settings or models.
    """
    from tqdm import tqdm

    if workers < 1:
        raise InvalidInput(f"--workers must be >= 1, got {workers}")
    context = context or JobContext()
    cfg, users = plan.config, plan.users
    with signals_interrupt(), hold_folder(out):
        _prepare(out, users, resume, overwrite)
        key = run_key(users, plan.stories, models, cfg, plan.oracle, recordings, face)
        if resume:
            _check_resumable(out, users, key)
        total = len(users) * sum(len(s) for s in plan.stories)
        here = cfg.reward != "scripted" or context.mirror is not None or context.encoder is not None
        workers = 1 if here else max(1, min(workers, len(users)))
        done = sum(ParticipantState.of(out / u.pid, key).done() for u in users) if resume else 0
        bar = tqdm(
            total=total,
            initial=done,
            desc="replay",
            unit="dialogue",
            disable=not progress or cfg.reward == "human",
        )
        jobs = [
            Job(u, plan.stories, models, cfg, plan.oracle, out, recordings, key, resume, face=face)
            for u in users
        ]
        try:
            if workers == 1:
                results = run_here(jobs, bar, context)
            else:
                results = run_in_workers(jobs, workers, bar)
        finally:
            bar.close()  # before any message: an interruption's note starts on its own line
    return {u.pid: results[u.pid] for u in users}


def _check_resumable(out: Path, users: tuple[SyntheticUser, ...], key: str) -> None:
    """Refuse, before any work, a resume of a replay made with other settings or models."""
    for u in users:
        state = ParticipantState.of(out / u.pid, key)
        if state.exists():
            state.check()
