"""A study's design: conditions x participants x seeds, the population and the runs' replay.

A study file is TOML (every key optional; the defaults are those of :class:`StudyConfig`)::

    format = 2
    conditions = ["full", "no-memory", "mimicry", "pretrained", "random"]
    seeds = [0, 1]

    [population]            # see nicosim.participants.population
    kind = "drawn"          # or "paper": the replay's six profiles
    seed = 0
    fidelity_beta = [6.0, 1.5]
    min_fidelity = 0.3
    substitution_probability = 0.5
    strong_probability = 0.3

    [replay]                # every run's ReplayConfig, as settings.json's "config" holds it
    participants = 12
    annotators = 10
    video = false
    training_story = "my_training.toml"     # paths relative to the study file
    evaluation_story = "my_evaluation.toml"

    [replay.learner]        # nicosim.replay.config.Learner
    updates_per_dialogue = 50
    rehearsal = true

    [replay.models]         # nicosim.cache.models.ModelsConfig: built once for the study
    seed = 0
    actors = 16

    [replay.sensing]        # nicosim.eyes.config.SensingConfig: how the clips are seen
    sensing = "eyes"
    distance_m = 1.0

``[replay]`` is read by :meth:`~nicosim.replay.config.ReplayConfig.from_json` over the study's
defaults (:data:`STUDY_REPLAY`), so every replay setting is a study setting, checked by the
replay's own rules; a study's run is that replay with a condition and a seed. Format 1 (the
replay's keys at the top, with ``[models]`` and ``[sensing]`` tables) is read by translating it.
``nicosim study``'s options for the runs are the replay's options marked for studies
(:attr:`~nicosim.replay.config.Option.study`), applied over the file
(:func:`study_from_options`). A bad file stops with :class:`StudyError` naming the file, the key
and what was expected.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, Literal, cast

from nicosim.cache.models import ModelsConfig
from nicosim.errors import InvalidInput, InvalidSetting
from nicosim.participants.population import PopulationConfig
from nicosim.replay.conditions import CONDITIONS, Condition, check_condition
from nicosim.replay.config import PATH_FIELDS, ReplayConfig

__all__ = ["STUDY_REPLAY", "StudyConfig", "StudyError", "load_study", "study_from_options"]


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
        """Plain JSON types (``study.json``, the design a rerun must match)."""
        return {
            "conditions": list(self.conditions),
            "seeds": list(self.seeds),
            "population": dataclasses.asdict(self.population),
            # The models cache does not change the results: a study goes on from another.
            "replay": {k: v for k, v in self.replay.to_json().items() if k != "cache"},
        }


STUDY_FORMAT: Final = 2
"""2: the runs' replay in a ``[replay]`` table (1: its keys at the top level)."""
_TOP: Final = ("format", "conditions", "seeds", "population", "replay")
_FORMAT_1: Final = {
    **{k: k for k in ("participants", "annotators", "video")},
    **{k: k for k in ("training_story", "evaluation_story")},
    **{
        k: f"learner.{k}"
        for k in ("updates_per_dialogue", "batch_size", "rehearsal", "rated_fraction")
    },
    "models": "models",
    "sensing": "sensing",
}
"""Each format-1 top-level key, as its place in format 2's ``[replay]`` (dotted)."""


def _format_1(raw: dict[str, Any]) -> dict[str, Any]:
    """A format-1 document as format 2: its replay keys and tables moved into ``replay``."""
    unknown = sorted(set(raw) - {*_TOP, *_FORMAT_1} - {"replay"})
    if unknown:
        raise ValueError(
            f"{unknown[0]}: unknown key; expected one of {sorted({*_TOP, *_FORMAT_1} - {'replay'})}"
        )
    if "replay" in raw:
        raise ValueError("replay: a [replay] table needs format = 2")
    out = {k: v for k, v in raw.items() if k not in _FORMAT_1}
    replay: dict[str, Any] = {}
    for key, place in _FORMAT_1.items():
        if key in raw:
            head, _, tail = place.partition(".")
            if tail:
                replay.setdefault(head, {})[tail] = raw[key]
            else:
                replay[head] = raw[key]
    if replay:
        out["replay"] = replay
    return out


def _merged(base: dict[str, Any], table: Any, where: str) -> dict[str, Any]:
    """``base`` (a config's JSON) with ``table``'s keys in place of its own, table by table."""
    if not isinstance(table, dict):
        raise ValueError(f"[{where}]: expected a table")
    out = dict(base)
    for k, v in table.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            out[k] = _merged(base[k], v, f"{where}.{k}")
        else:
            out[k] = v
    return out


def _resolved(table: dict[str, Any], folder: Path) -> dict[str, Any]:
    """The ``[replay]`` table with its paths relative to ``folder`` (the study file's)."""
    return {
        k: str((folder / v).expanduser()) if k in PATH_FIELDS and isinstance(v, str) else v
        for k, v in table.items()
    }


def _population(raw: Any) -> PopulationConfig:
    if not isinstance(raw, dict):
        raise ValueError("[population]: expected a table")
    names = {f.name for f in dataclasses.fields(PopulationConfig)}
    unknown = sorted(set(raw) - names)
    if unknown:
        raise ValueError(f"[population] {unknown[0]}: unknown key; expected one of {sorted(names)}")
    values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in raw.items()}
    return PopulationConfig(**values)


def load_study(path: str | os.PathLike[str]) -> StudyConfig:
    """Read a study file (format 2, or format 1 translated).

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
        version = raw.pop("format", 1)
        if version == 1:
            raw = _format_1(raw)
        elif version != STUDY_FORMAT:
            raise ValueError(f"format = {version!r}: this version reads formats 1 and 2")
        unknown = sorted(set(raw) - set(_TOP))
        if unknown:
            raise ValueError(f"{unknown[0]}: unknown key; expected one of {sorted(_TOP)}")
        kwargs: dict[str, Any] = {
            k: tuple(raw[k]) if isinstance(raw[k], list) else raw[k]
            for k in ("conditions", "seeds")
            if k in raw
        }
        if "population" in raw:
            kwargs["population"] = _population(raw["population"])
        if "replay" in raw:
            table = _resolved(_merged({}, raw["replay"], "replay"), p.parent)
            doc = _merged(STUDY_REPLAY.to_json(), table, "replay")
            try:
                kwargs["replay"] = ReplayConfig.from_json(doc, "replay")
            except InvalidSetting as exc:  # named as the file names it
                named = exc.named(lambda field: _file_key(field, version))
                raise StudyError(f"{p}: {named.removeprefix('replay: ')}") from None
        return StudyConfig(**kwargs)
    except (TypeError, ValueError) as exc:
        raise StudyError(f"{p}: {exc}") from None


def _file_key(field: str, version: int) -> str:
    """How a study file of ``version`` names a replay's setting (a dotted field)."""
    head, _, key = field.rpartition(".")
    if version == 1:
        if head in ("", "learner"):
            return key
        return f"[{head}] {key}"
    return f"[replay{'.' + head if head else ''}] {key}"


def study_from_options(
    path: str | os.PathLike[str] | None = None,
    *,
    conditions: tuple[str, ...] | None = None,
    seeds: tuple[int, ...] | None = None,
    population: str | None = None,
    replay: Mapping[str, Any] | None = None,
) -> StudyConfig:
    """The study of a command line: the study file at ``path`` (None: the defaults), with the
    options given (None: not given) in place of its keys; ``replay``: the runs' options by
    :attr:`~nicosim.replay.config.Option.name` (a study's, :attr:`Option.study`).

    Raises:
        StudyError: a bad file or design.
        InvalidSetting: a run option that cannot be used (naming the setting).
    """
    study = load_study(path) if path is not None else StudyConfig()
    runs = study.replay.with_options(replay or {})
    try:
        changes: dict[str, Any] = {"replay": runs}
        if conditions is not None:
            changes["conditions"] = conditions
        if seeds is not None:
            changes["seeds"] = seeds
        if population is not None:
            kind = cast(Literal["drawn", "paper"], population)  # checked by the population
            changes["population"] = dataclasses.replace(study.population, kind=kind)
        return dataclasses.replace(study, **changes)
    except (TypeError, ValueError) as exc:
        raise StudyError(str(exc)) from None
