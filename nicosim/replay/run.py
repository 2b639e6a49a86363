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

import json
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from affect.io import SaveFileError, write_json
from nicosim.cache.models import Models
from nicosim.errors import InvalidInput
from nicosim.folders import check_folder_kind, hold_folder
from nicosim.interrupt import signals_interrupt
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.recordings import Recordings
from nicosim.replay.conditions import FacePolicy
from nicosim.replay.jobs import Job, JobContext, run_key
from nicosim.replay.log import SETTINGS_JSON, DialogueRow
from nicosim.replay.pool import run_here, run_in_workers
from nicosim.replay.state import ParticipantState

if TYPE_CHECKING:
    from nicosim.replay.plan import ReplayPlan

__all__ = [
    "FACE_POLICY_JSON",
    "check_out_folder",
    "face_record",
    "recorded_face",
    "run_participants",
    "worker_processes",
]

FACE_POLICY_JSON: Final = "face-policy.json"
"""``OUT/face-policy.json``: the custom face policy a replay was started with
(:func:`face_record`), where it has one; a resume with another is refused, naming both."""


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
            _check_resumable(out, users, key, face)
        else:
            _record_face(out, face)
        total = len(users) * sum(len(s) for s in plan.stories)
        spawned = worker_processes(
            plan, workers, shown=context.mirror is not None, live=context.encoder is not None
        )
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
        staged = _StagedBar(bar, total)
        try:
            if spawned == 0:
                results = run_here(jobs, staged, context)
            else:
                results = run_in_workers(jobs, spawned, staged)
        finally:
            bar.close()  # before any message: an interruption's note starts on its own line
    return {u.pid: results[u.pid] for u in users}


WRITING: Final = "writing the videos and pages"
"""What the replay's bar says once every dialogue is counted: the last participant's videos,
then the figures and pages, are still being written (tens of seconds)."""


class _StagedBar:
    """The replay's progress bar, which says :data:`WRITING` once the last dialogue is
    counted (its last line, left on the screen while the pages are written)."""

    def __init__(self, bar: Any, total: int) -> None:
        self.bar, self.total = bar, total
        self._stage()

    def update(self, n: float | None = 1) -> bool | None:
        shown = self.bar.update(n)
        self._stage()
        return shown

    def _stage(self) -> None:
        if not self.bar.disable and self.bar.n >= self.total:
            self.bar.set_postfix_str(WRITING, refresh=True)


def worker_processes(plan: ReplayPlan, workers: int, *, shown: bool, live: bool) -> int:
    """How many worker processes replay ``plan``'s participants (0: this process does, one
    after another): at most one per participant; none for one participant or ``workers=1``,
    nor for a person's ratings (a reward other than ``scripted``), a face ``shown`` on a
    display or a ``live`` participant's encodings (objects of this process)."""
    if plan.config.reward != "scripted" or shown or live:
        return 0
    n = min(workers, len(plan.users))
    return n if n > 1 else 0


def face_record(face: FacePolicy | None) -> dict[str, str] | None:
    """What a custom face policy is recorded as (``OUT/face-policy.json``, ``summary.json``):
    its name and its own ``description``, if it has one; None for the condition's faces."""
    if face is None:
        return None
    doc = {"name": str(face.name)}
    description = getattr(face, "description", None)
    if isinstance(description, str) and description.strip():
        doc["description"] = " ".join(description.split())
    return doc


def recorded_face(out: Path) -> dict[str, str] | None:
    """The custom face policy the replay in ``out`` was started with (None: the condition's,
    or an unreadable record)."""
    try:
        doc = json.loads((out / FACE_POLICY_JSON).read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and isinstance(doc.get("name"), str) else None


def _record_face(out: Path, face: FacePolicy | None) -> None:
    """Record the custom face policy of a replay started now (and no stale one without)."""
    doc = face_record(face)
    if doc is None:
        (out / FACE_POLICY_JSON).unlink(missing_ok=True)
    else:
        write_json(out / FACE_POLICY_JSON, doc)


def _check_resumable(
    out: Path, users: tuple[SyntheticUser, ...], key: str, face: FacePolicy | None
) -> None:
    """Refuse, before any work, a resume of a replay made with other settings, models or face
    policy (the policy named when it is what differs)."""
    for u in users:
        state = ParticipantState.of(out / u.pid, key)
        if state.exists():
            try:
                state.check()
            except SaveFileError:
                _check_same_face(out, face)
                raise


def _check_same_face(out: Path, face: FacePolicy | None) -> None:
    """Refuse a resume whose face policy is not the one the replay was started with."""
    then, now = recorded_face(out), face_record(face)
    then_name, now_name = (d["name"] if d else None for d in (then, now))
    if then_name == now_name:
        return

    def said(name: str | None) -> str:
        return f"the face policy {name!r}" if name else "the condition's own faces"

    raise SaveFileError(
        f"{out} was replayed with {said(then_name)}, and this resume has {said(now_name)} "
        f"(run_replay's face=): resume it with {said(then_name)}, or use another --out folder"
    )
