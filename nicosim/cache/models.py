"""The trained models a replay needs, built on first use and cached.

Three models, each in its own cache folder named by a digest of what it was built from, so a
changed setting builds a new one and never overwrites another:

* ``perception-<key>/``: exactly what :func:`nicosim.training.perception.train_perception`
  (``nicosim train perception --out``) writes (the MCCNN ``mccnn.pt``, ``metrics.json`` and
  plots), on generated synthetic actors or on ``--data``;
  with the default vision channel (:data:`nicosim.training.perception.DEFAULT_VISION`),
  plus ``perception_gwr.npz``, the Perception GWR trained on the MCCNN's 300-d features of
  every training window (paper, section II-A: 50 epochs, maximum age 50). On ``--data``, the
  actors who are the replay's participants are held out of both, as the paper's participants
  were not in the data sets its perception learnt from.
* ``expression-<key>/``: what :func:`nicosim.training.expression.train_expression` writes: the
  DDPG actor pre-trained with the symmetry reward (paper, section III-A), ``agent.pt``.

Every key holds :data:`CACHE_VERSION` and, on synthetic actors, their drawing version
(:data:`affect.data.synthetic.DRAWING`), as does ``participants-<key>/``, the synthetic
participants' recordings (:func:`nicosim.participants.recordings.synthetic_recordings`): a
cache of an earlier version, or of faces drawn before, is never served; it is built again
beside it.

The cache defaults to :func:`nicosim.cache.cache_root`: ``$NICOSIM_CACHE``, else
``$XDG_CACHE_HOME/nicosim``, else ``~/.cache/nicosim``. Every file in it is written atomically,
and a model's folder counts only once its ``complete.json`` is written (last), so a build
killed half-way is built again.
Two replays needing the same model do not build it twice: each build holds a lock
(:func:`nicosim.folders.build_lock`), and the second waits for it, then uses the model.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from affect.data.synthetic.actors import DRAWING
from affect.io import write_json
from affect.perception.face_crops import DetectorName
from nicosim.cache import cache_root
from nicosim.folders import build_lock

if TYPE_CHECKING:
    from affect.perception.mccnn import VisionName

__all__ = [
    "CACHE_VERSION",
    "VISION_CHANNELS",
    "Models",
    "ModelsConfig",
    "cache_root",
    "default_cache",
    "ensure_models",
]

CACHE_VERSION: Final = 4
"""The version of everything the models cache holds, in every key: bumped whenever a model or
a recording built from the same settings would differ, or a folder's layout changes, so an old
entry is rebuilt, never reused (4: one version for every entry)."""

VISION_CHANNELS: Final[tuple[VisionName, ...]] = ("paper", "fer2013")
"""The perception's vision channels (:data:`affect.perception.mccnn.VISIONS`, named here so
that checking a configuration or parsing ``--vision`` does not import torch)."""


default_cache = cache_root
"""The models cache folder: :func:`nicosim.cache.cache_root` (see the module docstring)."""


@dataclass(frozen=True)
class ModelsConfig:
    """How the cached models are built (defaults: the project's, as the paper's)."""

    seed: int = 0
    """Seeds data generation and every training."""
    dataset: str = "synthetic"
    """Perception training data: ``synthetic``, ``ravdess`` or ``savee``."""
    data: str | None = None
    """Data set folder (not used for synthetic)."""
    held_out: tuple[str, ...] = ()
    """Actors of ``data`` the perception never sees (the replay's participants)."""
    actors: int = 16
    """Synthetic actors of the perception's training set."""
    statements: int = 2
    """Statements each synthetic actor speaks (1 or 2)."""
    difficulty: float = 1.0
    """Synthetic difficulty."""
    detector: DetectorName = "dlib"
    """Face detector of the perception (dlib, haar, none)."""
    vision: VisionName = "fer2013"
    """Vision channel of the perception: ``paper`` or ``fer2013`` (the default, as
    ``nicosim train perception``'s, :data:`nicosim.training.perception.DEFAULT_VISION`)."""
    epochs_vision: int | None = None
    """Perception epochs per stage (None: the training defaults)."""
    epochs_audio: int | None = None
    """See ``epochs_vision``."""
    epochs_joint: int | None = None
    """See ``epochs_vision``."""
    gwr_epochs: int = 50
    """Perception GWR epochs (the paper: 50)."""
    expression_episodes: int = 1000
    """DDPG pre-training episodes (the paper: 1000)."""

    def __post_init__(self) -> None:
        if self.vision not in VISION_CHANNELS:
            raise ValueError(
                f"vision = {self.vision!r}: expected one of {', '.join(VISION_CHANNELS)}"
            )

    def key(self, *fields: str) -> str:
        """Digest of the named fields (all when none) and :data:`CACHE_VERSION`: the cache
        folder's suffix. On synthetic data the actors' drawing version (:data:`DRAWING`) joins
        them: what is rendered from or trained on those clips is redone after a redrawing."""
        d = asdict(self)
        picked: dict[str, Any] = {k: d[k] for k in (fields or tuple(d))}
        picked["cache_version"] = CACHE_VERSION
        if self.dataset == "synthetic":
            picked["drawing"] = DRAWING
        if self.dataset == "manifest" and self.data is not None and Path(self.data).is_file():
            # A manifest edited in place lists other clips: its models are others.
            picked["manifest"] = hashlib.sha256(Path(self.data).read_bytes()).hexdigest()
        return hashlib.sha256(json.dumps(picked, sort_keys=True).encode()).hexdigest()[:12]


PERCEPTION_FIELDS: Final = (
    "seed",
    "dataset",
    "data",
    "held_out",
    "actors",
    "statements",
    "difficulty",
    "detector",
    "vision",
    "epochs_vision",
    "epochs_audio",
    "epochs_joint",
)
"""The fields the perception's cache folder is named by (the GWR's adds ``gwr_epochs``)."""


@dataclass(frozen=True)
class Models:
    """Paths of the cached models and what building them cost."""

    perception: Path
    """The MCCNN checkpoint."""
    perception_gwr: Path
    """The Perception GWR."""
    agent: Path
    """The pre-trained DDPG checkpoint."""
    seconds: dict[str, float]
    """Build time of each model in this call (0 when it came from the cache)."""
    metrics: dict[str, Any]
    """The perception's held-out accuracies (from its ``metrics.json``)."""


def _train_perception(folder: Path, cfg: ModelsConfig, progress: bool) -> None:
    from nicosim.training.perception import PerceptionTraining, train_perception

    epochs = {
        f"epochs_{stage}": getattr(cfg, f"epochs_{stage}")
        for stage in ("vision", "audio", "joint")
        if getattr(cfg, f"epochs_{stage}") is not None
    }
    training = PerceptionTraining(
        out=folder,
        dataset=cfg.dataset,
        data=Path(cfg.data) if cfg.data is not None else None,
        seed=cfg.seed,
        actors=cfg.actors,
        statements=cfg.statements,
        difficulty=cfg.difficulty,
        detector=cfg.detector,
        vision=cfg.vision,
        exclude_actors=cfg.held_out,
        progress=progress,
        **epochs,
    )
    train_perception(training)


def _train_perception_gwr(folder: Path, target: Path, cfg: ModelsConfig, progress: bool) -> None:
    import dataclasses

    import torch

    from affect.data import read_dataset
    from affect.intrinsic import PerceptionConfig, PerceptionMemory
    from affect.perception.checkpoint import load_checkpoint
    from affect.perception.features import extract_dataset

    ckpt = load_checkpoint(folder / "mccnn.pt")
    data = Path(cfg.data) if cfg.data is not None else folder / "synthetic"
    index = read_dataset(cfg.dataset, data).without_actors(cfg.held_out)
    # The front-end inputs are in the training's cache: this reads them, nothing is decoded.
    feats = extract_dataset(
        index, ckpt.face_config, ckpt.audio_config, folder / "cache", 2, progress=progress
    )
    features, _ = ckpt.model.encode(torch.from_numpy(feats.faces), torch.from_numpy(feats.mels))
    pcfg = dataclasses.replace(PerceptionConfig(), epochs=cfg.gwr_epochs)
    memory = PerceptionMemory(features.shape[1], pcfg, seed=cfg.seed)
    memory.fit(features.numpy(), feats.labels)
    memory.save(target)
    print(f"Perception GWR: {memory.gwr.num_nodes} nodes from {len(features)} windows")


def _train_expression(folder: Path, cfg: ModelsConfig, progress: bool) -> None:
    from nicosim.training.expression import ExpressionTraining, train_expression

    training = ExpressionTraining(
        out=folder,
        episodes=cfg.expression_episodes,
        seed=cfg.seed,
        checkpoint_every=0,
        progress=progress,
    )
    train_expression(training)


COMPLETE_JSON: Final = "complete.json"
"""Written last into a model's folder: a folder without it is an unfinished build."""


def _complete(folder: Path | None, path: Path) -> bool:
    """Whether a model was built to the end (a single file is written atomically)."""
    return path.is_file() and (folder is None or (folder / COMPLETE_JSON).is_file())


def _check_loadable(mccnn: Path, gwr: Path, agent: Path) -> None:
    """Load each cached model once: a broken one is named with the folder to delete.

    Raises:
        SaveFileError: a cached model is corrupt or not one.
    """
    from affect.expression.ddpg import DDPG
    from affect.expression.rehearsal import pretraining_experience
    from affect.intrinsic import PerceptionMemory
    from affect.io import SaveFileError
    from affect.perception.checkpoint import load_checkpoint

    loaders = (
        (mccnn, load_checkpoint),
        (gwr, PerceptionMemory.load),
        (agent, DDPG.load),
        (agent, pretraining_experience),  # the online learner rehearses it
    )
    for path, load in loaders:
        try:
            load(path)
        except ValueError as exc:  # SaveFileError and the loaders' own checks
            raise SaveFileError(
                f"{exc} -- a broken model cache entry: delete {path.parent} and run again to "
                "rebuild it"
            ) from None


def _build(
    cache: Path,
    name: str,
    folder: Path | None,
    path: Path,
    build: Callable[[], None],
    announce: Callable[[], None],
) -> float:
    """Build one model unless it is complete in the cache (waiting for another replay that
    builds it), after ``announce()``; return the build's seconds (0 when it came from the
    cache)."""
    if _complete(folder, path):
        return 0.0
    what = f"the {name} model into {path.parent}"
    with build_lock(cache / f".{(folder or path).name}.lock", what):
        if _complete(folder, path):  # another replay built it while this one waited
            print(f"nicosim replay: using {what}, built by another replay", file=sys.stderr)
            return 0.0
        announce()
        print(f"nicosim replay: building {what}", file=sys.stderr)
        t = time.perf_counter()
        if folder is not None:  # what a killed build left: never taken for a model
            shutil.rmtree(folder, ignore_errors=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            build()
        except BaseException:  # an interruption, a failure: no half-built model is left
            if folder is not None:
                shutil.rmtree(folder, ignore_errors=True)
            path.unlink(missing_ok=True)
            raise
        seconds = round(time.perf_counter() - t, 2)
        if folder is not None:
            write_json(folder / COMPLETE_JSON, {"model": name, "seconds": seconds})
    return seconds


BUILD_TIME: Final = "about 3 min on a 2-core machine without a GPU"
"""How long the default models take to build (the README's figure)."""


def _building(cache: Path, cfg: ModelsConfig, missing: list[tuple[str, Path]]) -> str:
    """The line said before a build: which models, why (none in the cache for these settings
    and this model seed, by folder) and how long it takes."""
    names = " and ".join(dict.fromkeys(n.removesuffix("_gwr") for n, _ in missing))
    folders = ", ".join(dict.fromkeys(p.name for _, p in missing))
    took = BUILD_TIME
    if cfg != ModelsConfig(seed=cfg.seed):
        took += " with the default settings (more or less with these)"
    return (
        f"nicosim replay: building the {names} models, {took}, once: the cache {cache} has "
        f"none for these model settings and model seed {cfg.seed} (--model-seed, which "
        f"follows --seed unless given; {folders}); later runs with the same ones use them"
    )


def ensure_models(cache: Path, cfg: ModelsConfig, *, progress: bool = True) -> Models:
    """Build whatever is missing from ``cache`` (progress bars unless not ``progress``),
    saying first which models, why and about how long; an interrupted or failed build leaves
    no half-built model folder (the next call builds it again)."""
    perception = cache / f"perception-{cfg.key(*PERCEPTION_FIELDS)}"
    gwr_key = cfg.key(*PERCEPTION_FIELDS, "gwr_epochs")
    expression = cache / f"expression-{cfg.key('seed', 'expression_episodes')}"
    gwr_path = perception / f"perception_gwr-{gwr_key}.npz"
    steps = (
        (
            "perception",
            perception,
            perception / "mccnn.pt",
            lambda: _train_perception(perception, cfg, progress),
        ),
        (
            "perception_gwr",
            None,
            gwr_path,
            lambda: _train_perception_gwr(perception, gwr_path, cfg, progress),
        ),
        (
            "expression",
            expression,
            expression / "agent.pt",
            lambda: _train_expression(expression, cfg, progress),
        ),
    )
    said: list[bool] = []

    def announce() -> None:
        """Before the first build of this call (not for a model another process built): what
        is built, why and how long it takes."""
        if not said:
            said.append(True)
            missing = [(n, f or p) for n, f, p, _ in steps if not _complete(f, p)]
            print(_building(cache, cfg, missing), file=sys.stderr, flush=True)

    seconds = {
        name: _build(cache, name, folder, path, build, announce)
        for name, folder, path, build in steps
    }
    _check_loadable(perception / "mccnn.pt", gwr_path, expression / "agent.pt")
    metrics_file = perception / "metrics.json"
    metrics = json.loads(metrics_file.read_text()) if metrics_file.is_file() else {}
    keep = (
        "val_accuracy_fused",
        "val_accuracy_vision",
        "val_accuracy_audio",
        "real_face_happiness",
        "real_face_happiness_vision",
        "vision",
        "dataset",
    )
    return Models(
        perception / "mccnn.pt",
        gwr_path,
        expression / "agent.pt",
        seconds,
        {k: metrics[k] for k in keep if k in metrics},
    )
