"""Running a tuning: Optuna's TPE sampler proposes, Dask workers run the trials, a storage keeps
the study.

The sampler is Optuna's tree-structured Parzen estimator (``TPESampler``: the algorithm of
Hyperopt, which the paper used), seeded, with the constant liar for the trials in flight; its
first ten trials are random draws (the first of all the project's defaults). The client asks
the study for a trial, submits it as one Dask task (:mod:`nicosim.tune.objectives`), and tells
the study its value when it returns, keeping one trial in flight per worker.

The study lives in ``OUT/tune.journal`` (Optuna's ``JournalStorage`` on a file) by default, or
in a database given by a SQLAlchemy URL (``sqlite:///tune.db``, ``postgresql://...``) for a
cluster. Rerunning the same command continues the same study up to ``--trials`` finished
trials: a trial that was running when the tuning was killed is recorded as failed and its
configuration run again. One tuning at a time per ``OUT`` (a lock says so); a study made with
other settings (another episode count, other seeds, other data) is refused.

With one worker the trials run in order and a seed gives the same study; with several, which
trial finishes first decides what the sampler knows when it proposes the next.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import math
import os
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Literal

from nicosim.cache.models import VISION_CHANNELS
from nicosim.cluster import dask_client
from nicosim.errors import InvalidInput, NicosimError
from nicosim.folders import claim_folder
from nicosim.interrupt import signals_interrupt
from nicosim.training import SEED_MOST
from nicosim.tune.space import SPACES, defaults, suggest

__all__ = ["JOURNAL", "TuneConfig", "TuneError", "TuneResult", "open_study", "run_tuning"]

JOURNAL: Final = "tune.journal"
"""The default storage, in the tuning's folder."""
LOCK: Final = ".nicosim-tune.lock"
ATTR: Final = "nicosim"
"""The study's user attribute holding the settings its trials were run with."""

Kind = Literal["expression", "perception"]


class TuneError(InvalidInput):
    """A tuning that cannot run as asked (settings, storage, folder)."""


@dataclass(frozen=True)
class TuneConfig:
    """What a tuning searches and how each trial is scored (defaults: the paper's scale)."""

    kind: Kind = "expression"
    """``expression`` (the DDPG) or ``perception`` (the MCCNN)."""
    trials: int = 50
    """Finished trials to reach (a rerun with more continues)."""
    seeds: tuple[int, ...] = (0,)
    """Each trial's value is the mean over these training seeds."""
    sampler_seed: int = 0
    """Seeds the TPE sampler."""
    episodes: int = 1000
    """expression: pre-training episodes per trial (the paper: 1000)."""
    dataset: str = "synthetic"
    """perception: ``synthetic`` (generated once into OUT/data), ``ravdess`` or ``savee``."""
    data: str | None = None
    """perception: the data set folder (not for synthetic)."""
    actors: int = 16
    """perception, synthetic: actors generated."""
    statements: int = 2
    """perception, synthetic: statements per actor."""
    difficulty: float = 1.0
    """perception, synthetic: difficulty."""
    data_seed: int = 0
    """perception, synthetic: seed of the generated actors."""
    detector: str = "dlib"
    """perception: face detector."""
    epochs_vision: int = 10
    """perception: epochs of the vision pre-training."""
    epochs_audio: int = 8
    """perception: epochs of the audio pre-training."""
    epochs_joint: int = 10
    """perception: epochs of the joint stage."""
    vision: str = "fer2013"
    """perception: the vision channel, ``fer2013`` (the project's default, frozen) or ``paper``."""
    audio_swap: float = 0.3
    """perception: the joint stage's fraction of windows heard with another window's audio
    (the project's default, as ``nicosim train perception --audio-swap``)."""

    def __post_init__(self) -> None:
        if self.kind not in SPACES:
            raise ValueError(f"kind = {self.kind!r}: expected one of {', '.join(SPACES)}")
        if self.trials < 1:
            raise ValueError(f"--trials must be >= 1, got {self.trials}")
        if (
            not self.seeds
            or len(set(self.seeds)) != len(self.seeds)
            or not all(0 <= s <= SEED_MOST for s in self.seeds)
        ):
            raise ValueError(
                f"--seeds {list(self.seeds)}: expected distinct integers in 0..{SEED_MOST}"
            )
        if not 0 <= self.sampler_seed <= SEED_MOST:
            raise ValueError(
                f"--sampler-seed {self.sampler_seed}: expected an integer in 0..{SEED_MOST}"
            )
        if self.episodes < 1:
            raise ValueError(f"--episodes must be >= 1, got {self.episodes}")
        if self.kind == "perception":
            if self.dataset == "synthetic" and not 2 <= self.actors <= 99:
                raise ValueError(f"--actors must be in 2..99, got {self.actors}")
            if self.statements not in (1, 2):
                raise ValueError(f"--statements must be 1 or 2, got {self.statements}")
            if not (math.isfinite(self.difficulty) and self.difficulty >= 0):
                raise ValueError(f"--difficulty must be a number >= 0, got {self.difficulty}")
            if self.dataset != "synthetic" and self.data is None:
                raise ValueError(f"--data is required for --dataset {self.dataset}")
            if self.dataset == "manifest" and self.data is not None:
                from affect.data.manifest import read_manifest

                try:  # every row, before the tuning's folder is made
                    read_manifest(self.data)
                except FileNotFoundError as exc:
                    raise ValueError(str(exc)) from None
            if min(self.epochs_vision, self.epochs_audio, self.epochs_joint) < 0:
                raise ValueError("--epochs-vision, --epochs-audio and --epochs-joint must be >= 0")
            if self.vision not in VISION_CHANNELS:
                channels = ", ".join(VISION_CHANNELS)
                raise ValueError(f"--vision must be one of {channels}, got {self.vision!r}")
            if not 0.0 <= self.audio_swap < 1.0:
                raise ValueError(f"--audio-swap must be in [0, 1), got {self.audio_swap}")

    def identity(self) -> dict[str, Any]:
        """What determines a trial's value: a study continues only with the same."""
        keep = ["kind", "seeds"]
        if self.kind == "expression":
            keep += ["episodes"]
        else:
            keep += ["dataset", "data", "detector", "epochs_vision", "epochs_audio"]
            keep += ["epochs_joint", "vision", "audio_swap"]
            if self.dataset == "synthetic":
                keep += ["actors", "statements", "difficulty", "data_seed"]
        d = dataclasses.asdict(self)
        return {k: list(d[k]) if isinstance(d[k], tuple) else d[k] for k in keep}

    def settings(self, out: Path) -> dict[str, Any]:
        """A trial's fixed inputs (plain values, sent with every task)."""
        s = self.identity()
        if self.kind == "perception":
            s["data"] = str(out / "data") if self.dataset == "synthetic" else self.data
            s["cache"] = str(out / "frontend-cache")
        return s


@dataclass
class TuneResult:
    """How a tuning went."""

    study: Any
    """The :class:`optuna.Study` (every trial so far)."""
    ran: int
    """Trials run now."""
    storage: str
    """Where the study is kept (the journal file, or the URL)."""


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    """One tuning per folder (the kernel releases the lock when its process dies)."""
    fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise TuneError(f"{out} is in use by another nicosim tune: wait for it") from None
        yield
    finally:
        os.close(fd)


def _storage(out: Path, url: str | None) -> tuple[Any, str]:
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    if url is None:
        path = out / JOURNAL
        return JournalStorage(JournalFileBackend(str(path))), str(path)
    if "://" not in url:
        raise TuneError(f"--storage {url!r}: expected a database URL such as sqlite:///tune.db")
    try:
        return optuna.storages.RDBStorage(url), url
    except Exception as exc:  # SQLAlchemy's errors: a bad URL, a missing driver, no server
        raise TuneError(f"--storage {url}: cannot open the database ({exc})") from None


def open_study(out: Path, cfg: TuneConfig, storage: str | None, name: str | None) -> Any:
    """The tuning's Optuna study (made on first use), its settings checked against ``cfg``."""
    import optuna

    backend, where = _storage(out, storage)
    sampler = optuna.samplers.TPESampler(seed=cfg.sampler_seed, constant_liar=True)
    study = optuna.create_study(
        storage=backend,
        study_name=name or cfg.kind,
        direction="maximize",
        sampler=sampler,
        load_if_exists=True,
    )
    saved = study.user_attrs.get(ATTR)
    ident = cfg.identity()
    if saved is None:
        if study.trials:
            raise TuneError(f"{where}: study {study.study_name!r} was not made by nicosim tune")
        study.set_user_attr(ATTR, ident)
        study.enqueue_trial(defaults(SPACES[cfg.kind]), user_attrs={"default": True})
    elif saved != ident:
        changed = sorted(k for k in set(saved) | set(ident) if saved.get(k) != ident.get(k))
        raise TuneError(
            f"{where}: study {study.study_name!r} was run with other settings (it differs in "
            f"{', '.join(changed)}: {', '.join(f'{k}={saved.get(k)!r}' for k in changed)}); "
            "give the same settings to continue it, or another --out, --storage or --study-name"
        )
    return study


def _recover(study: Any) -> None:
    """Trials left running by a killed tuning: record them failed, run their configuration
    again (first)."""
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        study.tell(t.number, state=TrialState.FAIL)
        attrs = {"redo_of": t.number, "default": bool(t.user_attrs.get("default", False))}
        study.enqueue_trial(t.params, user_attrs=attrs)
        print(
            f"tune: trial {t.number} was interrupted; its configuration runs again", file=sys.stderr
        )


def finished(study: Any) -> list[Any]:
    """Trials that count towards ``--trials``: complete, or failed by their own error (not the
    ones an interruption failed, which are run again)."""
    from optuna.trial import TrialState

    return [
        t
        for t in study.get_trials(deepcopy=False)
        if t.state == TrialState.COMPLETE
        or (t.state == TrialState.FAIL and "error" in t.user_attrs)
    ]


def run_tuning(
    out: Path,
    cfg: TuneConfig,
    *,
    storage: str | None = None,
    study_name: str | None = None,
    scheduler: str | None = None,
    workers: int = 2,
    progress: bool = True,
) -> TuneResult:
    """Run trials on Dask until the study has ``cfg.trials`` finished ones."""
    import optuna
    from distributed import wait
    from optuna.trial import TrialState
    from tqdm import tqdm

    from nicosim.tune import objectives

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if out.exists() and not out.is_dir():
        raise TuneError(f"--out {out} is a file, not a folder")
    claim_folder(out, "tuning")  # a replay's, a study's folder: refused, unchanged
    # A signal: Interrupted, once the cluster (the trials in flight) is closed, before the lock.
    with signals_interrupt(), _lock(out):
        settings = cfg.settings(out)
        trial_fn = objectives.expression_trial
        if cfg.kind == "perception":
            trial_fn = objectives.perception_trial
            try:  # the data first: a bad --data leaves no study behind (cached: quick)
                objectives.prepare_perception(settings, progress=progress)
            except (FileNotFoundError, ValueError) as exc:
                raise TuneError(f"--data {settings['data']}: {exc}") from None
        study = open_study(out, cfg, storage, study_name)
        where = str(out / JOURNAL) if storage is None else storage
        _recover(study)
        todo = max(0, cfg.trials - len(finished(study)))
        space = SPACES[cfg.kind]
        if todo:
            with dask_client(scheduler, workers) as client:
                slots = workers if scheduler is None else len(client.scheduler_info()["workers"])
                bar = tqdm(
                    total=cfg.trials,
                    initial=cfg.trials - todo,
                    desc=f"tune {cfg.kind}",
                    unit="trial",
                    disable=not progress,
                )
                running: dict[Any, Any] = {}
                asked = 0
                try:
                    while asked < todo or running:
                        while asked < todo and len(running) < max(1, slots):
                            trial = study.ask()
                            params = suggest(trial, space)
                            key = f"trial-{study.study_name}-{trial.number}"
                            fut = client.submit(
                                trial_fn, params, settings, key=key, pure=False, retries=2
                            )
                            running[fut] = trial
                            asked += 1
                        done, _ = wait(list(running), return_when="FIRST_COMPLETED")
                        for fut in done:
                            _tell(study, running.pop(fut), fut, TrialState)
                            bar.update(1)
                finally:
                    bar.close()
        if not any(t.state == TrialState.COMPLETE for t in study.trials):
            raise NicosimError(f"{where}: every trial failed (each error is in trials.csv)")
        return TuneResult(study, todo, where)


def _tell(study: Any, trial: Any, fut: Any, states: Any) -> None:
    """Record a finished task's value (or its error) in the study."""
    try:
        res = fut.result()
    except Exception as exc:  # the trial's own failure (e.g. a diverging configuration)
        trial.set_user_attr("error", f"{type(exc).__name__}: {exc}"[:500])
        study.tell(trial, state=states.FAIL)
        print(f"tune: trial {trial.number} failed: {exc}", file=sys.stderr)
        return
    for k in ("per_seed", "training_reward", "seconds"):
        if k in res:
            trial.set_user_attr(k, res[k])
    if not math.isfinite(res["value"]):
        trial.set_user_attr("error", f"value {res['value']}")
        study.tell(trial, state=states.FAIL)
        return
    study.tell(trial, res["value"])
