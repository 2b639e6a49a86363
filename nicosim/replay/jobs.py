"""One participant's replay: what is run (a :class:`Job`), how it is shown and driven (a
:class:`JobContext`), and :func:`run_job`, which runs it in a
:class:`~nicosim.replay.session.Session` and writes the participant's figure and videos.

A :class:`Job` is frozen and picklable: the same job runs here or in a worker process
(:mod:`nicosim.replay.pool`), or as a study's Dask task (:mod:`nicosim.study.execute`). Its
:attr:`Job.run_key` (:func:`run_key`) is the digest of everything that determines the
participant's results; their saved state carries it, so a resume with other settings or
models is refused. The :class:`JobContext` holds what belongs to the process that runs the job
and changes nothing in its results: where progress goes, NICO's physical face, a person's
input or rater, a live participant's encodings, and where the job may be stopped.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Protocol

from affect.expression.appropriateness import AppropriatenessOracle
from affect.intrinsic import IntrinsicEmotions
from affect.runtime import torch_threads
from nicosim.cache.models import CACHE_VERSION, Models
from nicosim.cache.perception import ClipEncoder
from nicosim.errors import InvalidInput
from nicosim.interrupt import at_boundary
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.recordings import Recordings
from nicosim.participants.story import Story
from nicosim.replay.conditions import Behaviour, FacePolicy, behaviour
from nicosim.replay.config import ReplayConfig
from nicosim.replay.log import DialogueRow
from nicosim.replay.mirror import Mirror
from nicosim.replay.raters import Annotators, HumanParticipant, Rater, ScriptedParticipant
from nicosim.replay.state import ParticipantState

__all__ = ["Job", "JobContext", "RowSink", "run_job", "run_key"]


class RowSink(Protocol):
    """Where each completed dialogue's row goes (a progress bar, a process queue)."""

    def put(self, row: DialogueRow) -> None:
        """Take one row."""
        ...


@dataclass(frozen=True)
class Job:
    """One participant's replay: everything that says what is run (picklable, for a worker
    process, as long as :attr:`face` is)."""

    user: SyntheticUser
    stories: tuple[Story, Story]
    models: Models
    config: ReplayConfig
    oracle: AppropriatenessOracle
    out: Path
    """The replay's folder; the participant's is :attr:`folder`."""
    recordings: Recordings
    """A picklable source of the participant's clips."""
    run_key: str
    """:func:`run_key` of the replay: the participant's saved state must carry it."""
    resume: bool
    """Continue the participant's saved state (else start afresh)."""
    perception_cache: Path | None = None
    """A :class:`~nicosim.cache.perception.PerceptionCache` folder shared by runs."""
    face: FacePolicy | None = None
    """Where NICO's face comes from instead of the condition's policy, or None."""

    @property
    def folder(self) -> Path:
        """The participant's folder, ``OUT/<pid>/``."""
        return self.out / self.user.pid

    def behaviour(self) -> Behaviour:
        """What NICO runs with: the condition's behaviour, with :attr:`face` if given."""
        b = behaviour(self.config.condition)
        return b if self.face is None else replace(b, face=self.face)


@dataclass(frozen=True)
class JobContext:
    """How a job is shown and driven in the process that runs it (none of it changes its
    results, and none of it needs to be picklable)."""

    progress: RowSink | None = None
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
    boundary: Callable[[], None] = at_boundary
    """Called before the first dialogue, after each one (once it is saved) and before the
    figures: it raises to stop the job there (:func:`nicosim.interrupt.at_boundary`)."""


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


def _rater(job: Job, context: JobContext) -> Rater:
    """The participant's rater of the job's reward."""
    if job.config.reward == "human":
        return HumanParticipant(context.input_fn or input)
    if job.config.reward == "web":
        if context.rater is None:
            raise InvalidInput("reward 'web' needs the page's rater (run_replay's rater=)")
        return context.rater
    return ScriptedParticipant(job.oracle)


def run_job(job: Job, context: JobContext | None = None) -> list[DialogueRow]:
    """Run one participant (in a worker, or in this process); write their figure and videos.

    The work runs on one torch thread and one decoder thread (tiny networks: the same result
    with any number of workers, each on a core of its own); the caller's thread counts are
    restored afterwards.
    """
    with torch_threads(1):
        return _run(job, context or JobContext())


def _run(job: Job, context: JobContext) -> list[DialogueRow]:
    from affect.intrinsic import PerceptionMemory
    from affect.media import decoder_threads
    from nicosim.cache.perception import PerceptionCache, loaded_perception
    from nicosim.replay.output.participant_files import write_participant_outputs
    from nicosim.replay.session import Session

    context.boundary()
    folder = job.folder
    perception = loaded_perception(job.models.perception)
    encoder = context.encoder
    sensing = job.config.sensing
    if job.perception_cache is not None:
        encoder = PerceptionCache(job.perception_cache, perception, job.models.perception, sensing)
    elif encoder is not None and sensing.eyes:
        raise InvalidInput("--sensing eyes sees recorded clips: it cannot see a live encoder's")
    eyes = None
    if sensing.eyes:
        from nicosim.eyes.sensing import EyeSensing

        eyes = EyeSensing(perception, sensing)

    def dialogue_done(row: DialogueRow) -> None:
        """After a dialogue is saved: count it, and stop there if asked."""
        if context.progress is not None:
            context.progress.put(row)
        context.boundary()

    session = Session(
        user=job.user,
        stories=job.stories,
        perception=perception,
        perception_gwr=PerceptionMemory.load(job.models.perception_gwr),
        pretrained=job.models.agent,
        recordings=job.recordings,
        participant=_rater(job, context),
        oracle=job.oracle,
        annotators=Annotators(job.config.annotators, seed=job.config.seed),
        learner=job.config.learner,
        folder=folder,
        state=ParticipantState.of(folder, job.run_key),
        face_size=job.config.face_size,
        on_dialogue=dialogue_done,
        behaviour=job.behaviour(),
        perception_cache=encoder,
        mirror=context.mirror or Mirror(None),
        eyes=eyes,
    )
    # One decoder thread too: a replay runs on one core, beside other workers on the others.
    try:
        with decoder_threads(1):
            rows = session.run(job.resume)
            context.boundary()
            write_participant_outputs(
                folder, rows, video=job.config.video, sensing=job.config.sensing
            )
    finally:
        if eyes is not None:
            eyes.close()
    return rows
