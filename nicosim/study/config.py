"""A study's design: conditions x participants x seeds, the population and the models.

A study file is TOML (every key optional; the defaults are those of :class:`StudyConfig`)::

    format = 1
    conditions = ["full", "no-memory", "mimicry", "pretrained", "random"]
    participants = 12
    seeds = [0, 1]
    annotators = 10
    updates_per_dialogue = 50
    batch_size = 32
    rehearsal = true        # replay the pre-training's experience beside the ratings
    rated_fraction = 0.5
    video = false
    training_story = "my_training.toml"     # relative to the study file; default built-in
    evaluation_story = "my_evaluation.toml"

    [population]            # see nicosim.participants.population
    kind = "drawn"          # or "paper": the replay's six profiles
    seed = 0
    fidelity_beta = [6.0, 1.5]
    min_fidelity = 0.3
    substitution_probability = 0.5
    strong_probability = 0.3

    [models]                # nicosim.cache.models.ModelsConfig: built once for the study
    seed = 0
    actors = 16
    expression_episodes = 1000

    [sensing]               # nicosim.eyes.config.SensingConfig: how the clips are seen
    sensing = "eyes"        # or "direct" (the default): through NICO's left eye
    distance_m = 1.0
    resolution = [1920, 1080]

The keys from ``participants`` to ``evaluation_story`` and the ``[models]`` and ``[sensing]``
tables are the
runs' :class:`~nicosim.replay.config.ReplayConfig` (:attr:`StudyConfig.replay`; the learner's
two keys are its ``learner``'s): a study's run is that replay with a condition and a seed.
A bad file stops with :class:`StudyError` naming the file, the key and what was expected.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nicosim.cache.models import ModelsConfig
from nicosim.errors import InvalidInput
from nicosim.eyes.config import SensingConfig
from nicosim.participants.population import PopulationConfig
from nicosim.replay.conditions import CONDITIONS, Condition, check_condition
from nicosim.replay.config import Learner, ReplayConfig

__all__ = ["StudyConfig", "StudyError", "load_study", "study_from_options"]


class StudyError(InvalidInput):
    """A study file or option that cannot be used."""


STUDY_REPLAY: ReplayConfig = ReplayConfig(participants=12, video=False)
"""A study's replay unless told otherwise: 12 participants, no story videos (slow)."""


@dataclass(frozen=True)
class StudyConfig:
    """What a study runs: every (condition, seed) is one replay, :meth:`run`, of the
    participants drawn from the population."""

    conditions: tuple[Condition, ...] = CONDITIONS
    """The conditions (``full`` first: the others are compared against it)."""
    seeds: tuple[int, ...] = (0, 1)
    """Run seeds (expressivity draws, annotators, memories, exploration)."""
    population: PopulationConfig = field(default_factory=PopulationConfig)
    """Where the participants come from."""
    replay: ReplayConfig = STUDY_REPLAY
    """Every run's replay (its ``participants`` are drawn from the population; its models
    are built once for the whole study)."""

    def __post_init__(self) -> None:
        if not self.conditions:
            raise ValueError("conditions: expected at least one")
        for c in self.conditions:
            check_condition(c, "conditions")
        if len(set(self.conditions)) != len(self.conditions):
            raise ValueError(f"conditions = {list(self.conditions)}: each at most once")
        if not self.seeds or len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds = {list(self.seeds)}: expected distinct integers")
        r = self.replay
        if r.data is not None or r.reward != "scripted" or r.live:
            raise ValueError(
                "a study's participants are synthetic and scripted: no data, "
                "reward scripted, not live"
            )
        if r.models.actors >= 17:
            raise ValueError(
                f"models.actors = {r.models.actors}: the participants are actors 17, 18, ..."
                " and must stay out of the perception's training: expected 16 or fewer"
            )

    @property
    def participants(self) -> int:
        """Participants drawn from the population."""
        return self.replay.participants

    @property
    def models(self) -> ModelsConfig:
        """The models, built once for the whole study."""
        return self.replay.models

    def run(self, condition: Condition, seed: int) -> ReplayConfig:
        """The replay of one (condition, seed) of the study."""
        return dataclasses.replace(self.replay, condition=condition, seed=seed)

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types (``study.json``)."""
        return {
            "conditions": list(self.conditions),
            "seeds": list(self.seeds),
            "population": dataclasses.asdict(self.population),
            "replay": self.replay.to_json(),
        }


_REPLAY_KEYS = ("participants", "annotators", "video", "training_story", "evaluation_story")
_LEARNER_KEYS = ("updates_per_dialogue", "batch_size", "rehearsal", "rated_fraction")
_TOP = {
    "format",
    "conditions",
    "seeds",
    "population",
    "models",
    "sensing",
    *_REPLAY_KEYS,
    *_LEARNER_KEYS,
}


def _table(raw: Any, cls: type, where: str) -> Any:
    if not isinstance(raw, dict):
        raise ValueError(f"[{where}]: expected a table")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(raw) - names)
    if unknown:
        raise ValueError(f"[{where}] {unknown[0]}: unknown key; expected one of {sorted(names)}")
    return {k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()}


def _study(
    raw: dict[str, Any],
    models: dict[str, Any] | None = None,
    sensing: dict[str, Any] | None = None,
) -> StudyConfig:
    """A study from the file's (or the options') keys: the replay's keys go into its replay."""
    replay = {k: raw.pop(k) for k in _REPLAY_KEYS if raw.get(k) is not None}
    learner = {k: raw.pop(k) for k in _LEARNER_KEYS if raw.get(k) is not None}
    for k in (*_REPLAY_KEYS, *_LEARNER_KEYS):
        raw.pop(k, None)
    base = STUDY_REPLAY
    if learner:
        replay["learner"] = dataclasses.replace(Learner(), **learner)
    if models:
        replay["models"] = dataclasses.replace(base.models, **models)
    if sensing:
        replay["sensing"] = dataclasses.replace(base.sensing, **sensing)
    if replay:
        raw["replay"] = dataclasses.replace(base, **replay)
    return StudyConfig(**raw)


def load_study(path: str | os.PathLike[str], **overrides: Any) -> StudyConfig:
    """Read a study file; ``overrides`` (not None) replace its top-level keys.

    Raises:
        StudyError: missing file, bad TOML, unknown key or bad value (naming it).
    """
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StudyError(f"{p}: no such study file") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise StudyError(f"{p}: not a readable TOML study file ({exc})") from None
    try:
        if raw.get("format", 1) != 1:
            raise ValueError(f"format = {raw['format']!r}: this version reads format 1")
        unknown = sorted(set(raw) - _TOP)
        if unknown:
            raise ValueError(f"{unknown[0]}: unknown key; expected one of {sorted(_TOP)}")
        raw.pop("format", None)
        if "population" in raw:
            raw["population"] = PopulationConfig(
                **_table(raw["population"], PopulationConfig, "population")
            )
        models = _table(raw.pop("models"), ModelsConfig, "models") if "models" in raw else None
        sensing = _table(raw.pop("sensing"), SensingConfig, "sensing") if "sensing" in raw else None
        for key in ("training_story", "evaluation_story"):
            if isinstance(raw.get(key), str):
                raw[key] = str((p.parent / raw[key]).resolve())
        for key in ("conditions", "seeds"):
            if isinstance(raw.get(key), list):
                raw[key] = tuple(raw[key])
        raw.update({k: v for k, v in overrides.items() if v is not None})
        return _study(raw, models, sensing)
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{p}: {exc}") from None


def study_from_options(**options: Any) -> StudyConfig:
    """A study from options alone (None: the default)."""
    try:
        return _study({k: v for k, v in options.items() if v is not None})
    except (TypeError, ValueError) as exc:
        raise StudyError(str(exc)) from None
