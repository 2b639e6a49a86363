"""Story replay: synthetic participants tell NICO stories, and their ratings close the loop.

:func:`run_replay` reproduces the paper's user study (section III-B) in simulation: each
participant tells the 21-dialogue training story, during which NICO learns online from their
ratings, then the 10-dialogue evaluation story, rated by them and by ten annotators. The models
it needs come from the cache (:mod:`nicosim.replay.models`, built on first use); each
participant runs in a :class:`~nicosim.replay.session.Session`, in parallel worker processes
when ``workers`` > 1 (participants are independent, so the results do not depend on it).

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
import shutil
import sys
import threading
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_EXCEPTION, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Final

from affect.data.synthetic import SyntheticConfig
from affect.expression.appropriateness import AppropriatenessOracle
from affect.intrinsic import IntrinsicEmotions
from affect.io import SaveFileError, read_json, write_json
from nicosim.display import ExpressionDisplay
from nicosim.errors import InvalidInput
from nicosim.replay.conditions import Condition, check_condition
from nicosim.replay.lock import hold_folder
from nicosim.replay.log import LOG_JSONL, MOOD_PNG, SETTINGS_JSON, VIDEO_MP4, DialogueRow
from nicosim.replay.models import Models, ModelsConfig
from nicosim.replay.raters import AnnotatorPanel
from nicosim.replay.rating import Learner
from nicosim.replay.state import ParticipantState
from nicosim.replay.story import Story
from nicosim.replay.users import Recordings, SyntheticUser

__all__ = [
    "Job",
    "ReplayConfig",
    "check_out_folder",
    "read_settings",
    "run_job",
    "run_replay",
]


@dataclass(frozen=True)
class ReplayConfig:
    """What a replay does (the models are configured by :class:`ModelsConfig`)."""

    seed: int = 0
    """Seeds participants, annotators and their memories."""
    reward: str = "scripted"
    """``scripted`` (the participant's appropriateness oracle), ``human`` (a person at the
    terminal) or ``web`` (a person in the browser: :mod:`nicosim.study.participant`)."""
    learner: Learner = field(default_factory=Learner)
    """Online learning settings."""
    annotators: int = 10
    """Simulated annotators (the paper: 10)."""
    face_size: tuple[int, int] = (320, 240)
    """Size of the face images (width, height)."""
    video: bool = True
    """Write each participant's story video."""
    condition: Condition = "full"
    """What NICO runs with: ``full`` (the paper's model) or a lesion of it
    (:mod:`nicosim.replay.conditions`)."""

    def __post_init__(self) -> None:
        check_condition(self.condition, "ReplayConfig.condition")


@dataclass
class Job:
    """One participant's work, sent to a worker process."""

    user: SyntheticUser
    stories: tuple[Story, Story]
    models: Models
    config: ReplayConfig
    oracle: AppropriatenessOracle
    out: Path
    recordings: Any
    """A picklable :class:`~nicosim.replay.users.Recordings`."""
    run_key: str
    resume: bool
    queue: Any = None
    """Where each completed dialogue's row is put (progress), or None."""
    mirror: Any = None
    """A :class:`~nicosim.replay.mirror.Mirror` to NICO's physical face (in-process only)."""
    input_fn: Callable[[str], str] | None = None
    """For ``human``: how answers are read (default :func:`input`)."""
    rater: Any = None
    """For ``web``: the person's rater (made by the caller, who serves their page)."""
    perception_cache: Path | None = None
    """A :class:`~nicosim.replay.perception_cache.PerceptionCache` folder shared by runs."""


def run_key(
    users: list[SyntheticUser],
    stories: tuple[Story, Story],
    models: Models,
    cfg: ReplayConfig,
    oracle: AppropriatenessOracle,
    recordings: Recordings,
) -> str:
    """Digest of everything that determines a participant's results: resume refuses others."""
    config = asdict(cfg) | {"video": None}
    if cfg.condition == "full":  # the keys of replays made before conditions existed
        del config["condition"]
    doc = {
        "users": [asdict(u) for u in users],
        "recordings": recordings.source,
        "stories": [asdict(s) | {"source": ""} for s in stories],
        "models": [str(models.perception), str(models.perception_gwr), str(models.agent)],
        "config": config,
        "oracle": oracle.to_json(),
        # The mood's model (its ageing, the modulation's reading): a replay made with an older
        # one is refused on resume, never continued with the new one.
        "intrinsic": IntrinsicEmotions.VERSION,
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def run_job(job: Job) -> list[DialogueRow]:
    """Run one participant (in a worker, or in this process); write their video and figure."""
    import torch

    import nicosim  # noqa: F401  (chooses the GL back-end before MuJoCo loads)
    from affect.intrinsic import PerceptionMemory
    from affect.media import decoder_threads
    from nicosim.replay.perception_cache import PerceptionCache
    from nicosim.replay.raters import HumanParticipant, ScriptedParticipant
    from nicosim.replay.session import Session

    torch.set_num_threads(1)  # tiny networks; the same result with any number of workers
    folder = job.out / job.user.pid
    perception = _perception(job.models.perception)
    cache: Any = None
    if job.perception_cache is not None:
        cache = PerceptionCache(job.perception_cache, perception, job.models.perception)
    elif callable(getattr(job.recordings, "encode", None)):  # a live participant's uploads
        cache = job.recordings
    participant: Any = ScriptedParticipant(job.oracle)
    if job.config.reward == "human":
        participant = HumanParticipant(job.input_fn or input)
    elif job.config.reward == "web":
        if job.rater is None:
            raise InvalidInput("reward 'web' needs the page's rater (run_replay's rater=)")
        participant = job.rater
    session = Session(
        user=job.user,
        stories=job.stories,
        perception=perception,
        perception_gwr=PerceptionMemory.load(job.models.perception_gwr),
        pretrained=job.models.agent,
        recordings=job.recordings,
        participant=participant,
        oracle=job.oracle,
        annotators=AnnotatorPanel(job.config.annotators, seed=job.config.seed),
        learner=job.config.learner,
        folder=folder,
        state=ParticipantState.of(folder, job.run_key),
        face_size=job.config.face_size,
        on_dialogue=job.queue.put if job.queue is not None else None,
        condition=job.config.condition,
        perception_cache=cache,
    )
    if job.mirror is not None:
        session.mirror = job.mirror
    # One decoder thread too: a replay runs on one core, beside other workers on the others.
    with decoder_threads(1):
        rows = session.run(job.resume)
        from nicosim.replay.figures import plot_mood_evolution

        log = folder / LOG_JSONL
        for path, write in (
            (folder / MOOD_PNG, lambda p: plot_mood_evolution(rows, p)),
            (folder / VIDEO_MP4, lambda p: _video(rows, p) if job.config.video else None),
        ):
            # A finished participant resumed again keeps what is already up to date.
            if not (path.is_file() and path.stat().st_mtime >= log.stat().st_mtime):
                write(path)
    return rows


_MEMO = threading.local()


def _perception(path: Path) -> Any:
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
    held: tuple[Any, Any] | None = getattr(_MEMO, "perception", None)
    if held is None or held[0] != key:
        held = (key, Perception.load(path))
        _MEMO.perception = held
    return held[1]


def _video(rows: list[DialogueRow], path: Path) -> None:
    from nicosim.replay.video import write_participant_video

    write_participant_video(rows, path, progress=False)


SETTINGS_FORMAT: Final = "nicosim.replay.settings"


def read_settings(out: Path) -> dict[str, Any] | None:
    """The settings saved with the replay in ``out`` (None when there is none).

    Raises:
        SaveFileError: the settings file is unreadable or not one.
    """
    path = out / SETTINGS_JSON
    if not path.is_file():
        return None
    doc = read_json(path)
    if not (isinstance(doc, dict) and doc.get("format") == SETTINGS_FORMAT):
        raise SaveFileError(f"{path}: not a nicosim replay settings file")
    options = doc.get("options")
    if not isinstance(options, dict):
        raise SaveFileError(f"{path}: no 'options' object")
    return options


def check_out_folder(out: Path, users: list[SyntheticUser], resume: bool, overwrite: bool) -> None:
    """Refuse to lose saved state: an earlier replay in ``out`` needs --resume or --overwrite."""
    if out.exists() and not out.is_dir():
        raise InvalidInput(f"--out {out} is a file, not a folder")
    previous = [u.pid for u in users if ParticipantState.of(out / u.pid, "").exists()]
    if previous and not (resume or overwrite):
        raise InvalidInput(
            f"{out} holds a replay ({', '.join(previous)}): pass --resume to continue it, "
            "or --overwrite to start afresh (its state is then deleted)"
        )


def _prepare(out: Path, users: list[SyntheticUser], resume: bool, overwrite: bool) -> None:
    """:func:`check_out_folder`, then clear it for ``overwrite``."""
    check_out_folder(out, users, resume, overwrite)
    if overwrite:
        for u in users:
            shutil.rmtree(out / u.pid, ignore_errors=True)
    out.mkdir(parents=True, exist_ok=True)


def run_replay(
    out: Path,
    users: list[SyntheticUser],
    stories: tuple[Story, Story],
    models: Models,
    cfg: ReplayConfig,
    oracle: AppropriatenessOracle,
    recordings: Any,
    *,
    resume: bool = False,
    overwrite: bool = False,
    workers: int = 2,
    progress: bool = True,
    input_fn: Callable[[str], str] | None = None,
    settings: Mapping[str, Any] | None = None,
    robot_face: ExpressionDisplay | None = None,
    rater: Any = None,
) -> dict[str, list[DialogueRow]]:
    """Replay the stories for every participant; return their log rows by participant id.

    ``rater`` is the person's rater for ``cfg.reward == "web"`` (one participant): a
    :class:`~nicosim.study.participant.WebParticipant` whose page the caller serves.

    ``out`` is locked for the call (:func:`nicosim.replay.lock.hold_folder`; a caller may
    hold it already). ``settings`` (the command's options) are saved in ``OUT/settings.json``
    for a later ``--resume``, unless a resumed replay saved them already. With ``robot_face``
    (NICO's physical face, or any display), every face is shown there too, the participants
    one after another (:mod:`nicosim.replay.mirror`: if it goes away, the replay logs it and
    goes on in simulation; the results are the same either way).

    Raises:
        FolderInUse: another process replays into ``out``.
    """
    with hold_folder(out):
        return _run_replay(out, users, stories, models, cfg, oracle, recordings, resume,
                           overwrite, workers, progress, input_fn, settings,
                           robot_face, rater)  # fmt: skip


def _run_replay(
    out: Path,
    users: list[SyntheticUser],
    stories: tuple[Story, Story],
    models: Models,
    cfg: ReplayConfig,
    oracle: AppropriatenessOracle,
    recordings: Any,
    resume: bool,
    overwrite: bool,
    workers: int,
    progress: bool,
    input_fn: Callable[[str], str] | None,
    settings: Mapping[str, Any] | None,
    robot_face: ExpressionDisplay | None,
    rater: Any,
) -> dict[str, list[DialogueRow]]:
    from tqdm import tqdm

    from nicosim.replay.mirror import Mirror

    _prepare(out, users, resume, overwrite)
    if settings is not None and not (resume and (out / SETTINGS_JSON).is_file()):
        doc = {"format": SETTINGS_FORMAT, "version": 1, "options": dict(settings)}
        write_json(out / SETTINGS_JSON, doc)
    key = run_key(users, stories, models, cfg, oracle, recordings)
    if resume:
        _check_resumable(out, users, key)
    total = len(users) * sum(len(s) for s in stories)
    human = cfg.reward in ("human", "web")  # a person: one participant at a time
    if cfg.reward == "web" and len(users) != 1:
        raise InvalidInput(f"--reward web: one participant rates in the browser, not {len(users)}")
    one_display = robot_face is not None  # one robot: the participants take turns
    workers = 1 if human or one_display else max(1, min(workers, len(users)))
    done = sum(ParticipantState.of(out / u.pid, key).done() for u in users) if resume else 0
    bar = tqdm(total=total, initial=done, desc="replay", unit="dialogue",
               disable=not progress or cfg.reward == "human")  # fmt: skip
    jobs = [
        Job(
            u,
            stories,
            models,
            cfg,
            oracle,
            out,
            recordings,
            key,
            resume,
            input_fn=input_fn,
            rater=rater,
        )
        for u in users
    ]
    try:
        if workers == 1:
            results = {}
            mirror = Mirror(robot_face)
            for job in jobs:
                job.queue, job.mirror = _BarQueue(bar), mirror
                results[job.user.pid] = run_job(job)
        else:
            results = _run_parallel(jobs, workers, bar)
    finally:
        bar.close()  # before any message: an interruption's note starts on its own line
    print(f"replayed {total} dialogues of {len(users)} participants into {out}", file=sys.stderr)
    return {u.pid: results[u.pid] for u in users}


def _run_parallel(jobs: list[Job], workers: int, bar: Any) -> dict[str, list[DialogueRow]]:
    """Run the jobs in ``workers`` spawned processes, counting their dialogues on ``bar``."""
    ctx = multiprocessing.get_context("spawn")  # no inherited GL or torch thread state
    with ctx.Manager() as manager, ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        queue = manager.Queue()
        for job in jobs:
            job.queue = queue
        futures = {pool.submit(run_job, job): job.user.pid for job in jobs}
        pending: set[Any] = set(futures)
        while pending:
            _, pending = wait(pending, timeout=0.1, return_when=FIRST_EXCEPTION)
            while not queue.empty():  # one row per completed dialogue
                queue.get()
                bar.update(1)
        # A worker's error (e.g. a state of another run) surfaces here.
        return {pid: f.result() for f, pid in futures.items()}


def _check_resumable(out: Path, users: list[SyntheticUser], key: str) -> None:
    """Refuse, before any work, a resume of a replay made with other settings or models."""
    for u in users:
        state = ParticipantState.of(out / u.pid, key)
        if state.exists():
            state.check()


class _BarQueue:
    """A queue-like progress sink for the in-process path."""

    def __init__(self, bar: Any) -> None:
        self.bar = bar

    def put(self, row: DialogueRow) -> None:
        self.bar.update(1)


def synthetic_recordings(cache: Path, models: ModelsConfig) -> Any:
    """The synthetic participants' recordings (the perception's population) in the models
    cache: ``participants-v3-<key>/``, keyed by the seed, the difficulty and the actors'
    drawing (v2: encoded reproducibly; v3: the key holds the drawing)."""
    from nicosim.replay.users import SyntheticRecordings

    key = models.key("seed", "difficulty", drawing=True)
    return SyntheticRecordings(
        cache / f"participants-v3-{key}",
        SyntheticConfig(seed=models.seed, difficulty=models.difficulty),
    )
