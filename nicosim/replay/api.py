"""The replay's one entry point: :func:`run_replay` (``nicosim replay`` is an adapter to it).

It checks the config (:func:`~nicosim.replay.plan.plan_replay`), builds or finds the models in
the cache, replays every participant's stories (:mod:`nicosim.replay.run`, in parallel worker
processes), saves the config as ``OUT/settings.json`` and writes the figures, ``summary.json``
and the pages (:mod:`nicosim.replay.output.report`)::

    from nicosim.replay import ReplayConfig, run_replay

    result = run_replay(Path("out"), ReplayConfig(participants=2))
    print(result.page)
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from nicosim.cache.models import Models, ensure_models
from nicosim.cache.perception import ClipEncoder
from nicosim.display import ExpressionDisplay
from nicosim.errors import InvalidInput
from nicosim.folders import claim_folder, hold_folder
from nicosim.interrupt import signals_interrupt
from nicosim.participants.recordings import Recordings, synthetic_recordings
from nicosim.replay.conditions import FacePolicy
from nicosim.replay.config import ReplayConfig, read_settings, write_settings
from nicosim.replay.jobs import JobContext
from nicosim.replay.log import SETTINGS_JSON, DialogueRow
from nicosim.replay.mirror import Mirror
from nicosim.replay.plan import ReplayPlan, plan_replay
from nicosim.replay.raters import Rater
from nicosim.replay.run import check_out_folder, run_participants, worker_processes
from nicosim.spawning import check_guarded, refuse_in_reimported_main
from nicosim.words import counted

if TYPE_CHECKING:
    from collections.abc import Callable

    from affect.perception.encoder import Perception

__all__ = ["LiveClips", "LivePage", "ReplayResult", "resumed_config", "run_replay"]


class LiveClips(Recordings, ClipEncoder, Protocol):
    """A live person's recordings: the session's clips, perceived as they were uploaded."""


class LivePage(Protocol):
    """The live participant's page (:class:`nicosim.web.participant_page.ParticipantPage`)."""

    def recordings(self, perception: Perception) -> LiveClips:
        """The person's recordings, perceived by ``perception`` (the replay's)."""
        ...


@dataclass(frozen=True)
class ReplayResult:
    """A finished replay."""

    rows: dict[str, list[DialogueRow]]
    """Every participant's log rows, by participant id."""
    page: Path
    """The summary page (``OUT/index.html``)."""
    models: Models
    seconds: dict[str, float]
    """Wall time of the models' preparation and of the replay."""

    @property
    def skipped(self) -> list[DialogueRow]:
        """The dialogues whose clip could not be used."""
        return [r for rows in self.rows.values() for r in rows if r["status"] != "ok"]

    def describe(self) -> str:
        """One line that says what was replayed, and where (for a command to print)."""
        dialogues = sum(len(rows) for rows in self.rows.values())
        return (
            f"replayed {counted(dialogues, 'dialogue')} of "
            f"{counted(len(self.rows), 'participant')} into {self.page.parent}"
        )


def resumed_config(out: Path) -> ReplayConfig:
    """The config the replay in ``out`` was started with (for a resume).

    Raises:
        InvalidInput: no replay settings in ``out``.
    """
    saved = read_settings(out)
    if saved is None:
        raise InvalidInput(f"{out}: no replay to resume ({SETTINGS_JSON} is missing)")
    return saved


def run_replay(
    out: Path,
    config: ReplayConfig | ReplayPlan,
    *,
    resume: bool = False,
    overwrite: bool = False,
    workers: int = 2,
    rater: Rater | None = None,
    live: LivePage | None = None,
    display: ExpressionDisplay | None = None,
    face: FacePolicy | None = None,
    progress: bool = True,
    input_fn: Callable[[str], str] | None = None,
) -> ReplayResult:
    """Replay ``config`` into ``out``: every participant, then the figures and the pages.

    Args:
        out: the replay's folder (locked for the call; a caller may hold it already).
        config: what to replay (or its plan, :func:`~nicosim.replay.plan.plan_replay`'s).
        resume: continue the replay in ``out`` (to an uninterrupted run's results) with the
            config it was started with (:func:`resumed_config`).
        overwrite: delete a replay in ``out`` first.
        workers: participants in parallel, in worker processes (1: in this process; the
            results do not depend on it).
        rater: the person's rater for the ``web`` reward (one participant; the caller serves
            their page).
        live: the live participant's page (``config.live``), whose recordings are perceived
            by the replay's perception once it is built.
        display: NICO's physical face (or any display) shows every face too.
        face: where NICO's face comes from instead of the condition's policy.
        progress: progress bars.
        input_fn: for the ``human`` reward, how answers are read (default :func:`input`).

    Raises:
        InvalidInput: a bad config, story, table or data set; a replay in ``out`` without
            ``resume`` or ``overwrite``; a call that would start worker processes from a
            script's unguarded top level (:func:`nicosim.spawning.check_guarded`).
        FolderInUse: another process replays into ``out``.
        RatingStopped: a person's input ended before the last rating (every one given is kept).
        Interrupted: SIGINT, SIGTERM or SIGHUP (a :class:`KeyboardInterrupt`); the workers
            stopped at a dialogue boundary before the folder's lock was released, and
            ``resume`` continues.
    """
    from nicosim.replay.output.report import saved_real_annotators, write_outputs

    refuse_in_reimported_main("run_replay")
    t0 = time.perf_counter()
    plan = config if isinstance(config, ReplayPlan) else plan_replay(config)
    check_out_folder(out, plan.users, resume, overwrite)  # before models are built
    if workers < 1:
        raise InvalidInput(f"--workers must be >= 1, got {workers}")
    if worker_processes(plan, workers, shown=display is not None, live=plan.config.live):
        check_guarded("run_replay")  # spawned workers import the script again
    real = saved_real_annotators(out) if resume else None
    with signals_interrupt(), hold_folder(out):  # a signal: Interrupted, workers ended first
        models = ensure_models(plan.cache, plan.models, progress=progress)
        recordings, encoder = _recordings(plan, models, live)
        t1 = time.perf_counter()
        claim_folder(out, "replay")  # the folder says what made it (others refuse it)
        if not (resume and (out / SETTINGS_JSON).is_file()):  # before any dialogue: a kill
            write_settings(out, plan.config)  # mid-replay leaves what --resume needs
        mirror = None if display is None else Mirror(display)
        context = JobContext(mirror=mirror, input_fn=input_fn, rater=rater, encoder=encoder)
        rows = run_participants(
            out,
            plan,
            models,
            recordings,
            resume=resume,
            overwrite=overwrite,
            workers=workers,
            progress=progress,
            face=face,
            context=context,
        )
        seconds = {
            "models": round(t1 - t0, 1),
            "replay": round(time.perf_counter() - t1, 1),
            **{f"build_{k}": v for k, v in models.seconds.items()},
        }
        page = write_outputs(
            out,
            rows,
            list(plan.users),
            plan.stories,
            models,
            plan.config,
            plan.oracle,
            seconds,
            face=face,
            real=real,  # a resumed replay's faces are the same: its real ratings still hold
        )
    return ReplayResult(rows, page, models, seconds)


def _recordings(
    plan: ReplayPlan, models: Models, live: LivePage | None
) -> tuple[Recordings, ClipEncoder | None]:
    """The participants' clips (and, live, their encodings) once the models are there."""
    if plan.config.live:
        from affect.perception.encoder import Perception

        if live is None:
            raise InvalidInput("a live replay needs the participant's page (run_replay's live=)")
        clips = live.recordings(Perception.load(models.perception))
        return clips, clips
    if plan.recordings is not None:
        return plan.recordings, None
    return synthetic_recordings(plan.cache, plan.models), None
