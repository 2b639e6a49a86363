"""From a :class:`~nicosim.replay.config.ReplayConfig` to what a replay runs: its plan.

:func:`plan_replay` reads and checks everything a config names (the stories, the
appropriateness table, the data set) before anything is built or written, and decides what
follows from it: the participants (the data set's last actors, held out of the perception's
training; a person at the camera with ``live``), the models' final configuration (with those
held-out actors) and, on a data set, the recordings.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from affect.expression.appropriateness import AppropriatenessOracle
from nicosim.cache.models import ModelsConfig, default_cache
from nicosim.errors import InvalidInput
from nicosim.participants.profile import ExpressivityProfile, SyntheticUser, default_participants
from nicosim.participants.recordings import DatasetRecordings, Recordings
from nicosim.participants.story import Story, builtin_story, load_story
from nicosim.replay.config import ReplayConfig

__all__ = ["ReplayPlan", "cache_of", "plan_replay"]

LIVE_PERSON = ExpressivityProfile(1.0, description="a person at the camera (--live)")
"""A live participant's profile: they show what each dialogue asks (the annotators' premise)."""


@dataclass(frozen=True)
class ReplayPlan:
    """A checked config and what follows from it."""

    config: ReplayConfig
    users: tuple[SyntheticUser, ...]
    """The participants, in order."""
    stories: tuple[Story, Story]
    """The training and the evaluation story."""
    oracle: AppropriatenessOracle
    """The participants' appropriateness (and the annotators')."""
    models: ModelsConfig
    """The models' configuration, with the data set and its held-out actors."""
    recordings: Recordings | None
    """A data set's clips; None: synthetic actors' (rendered into the cache once the models
    are there) or a live person's."""

    @property
    def cache(self) -> Path:
        """The models cache."""
        return cache_of(self.config)


def cache_of(config: ReplayConfig) -> Path:
    """The models cache of ``config``."""
    return Path(config.cache) if config.cache is not None else default_cache()


def _stories(config: ReplayConfig) -> tuple[Story, Story]:
    train, ev = config.training_story, config.evaluation_story
    return (
        load_story(train) if train else builtin_story("training"),
        load_story(ev) if ev else builtin_story("evaluation"),
    )


def held_out_participants(
    config: ReplayConfig,
) -> tuple[list[SyntheticUser], DatasetRecordings]:
    """A data set's participants (its last actors) and its recordings.

    Raises:
        InvalidInput: no clip in the folder, or too few actors left to train the perception
            (it trains on one actor and validates on another).
    """
    from affect.data import read_dataset

    assert config.data is not None
    index = read_dataset(config.dataset, Path(config.data))
    n, most, wanted = len(index.actors), len(index.actors) - 2, config.participants
    if n == 0 and config.dataset == "manifest":
        raise InvalidInput(f"--data {config.data}: the manifest lists no clip")
    if n == 0:
        raise InvalidInput(
            f"--data {config.data}: no {config.dataset.upper()}-named clip in it or its "
            "subfolders (e.g. Actor_01/01-01-03-01-01-01-01.mp4 for ravdess)"
        )
    if wanted > most:
        raise InvalidInput(
            f"{config.data}: of its {n} actors, {min(wanted, n)} would be participants (held "
            f"out of the perception's training), leaving {max(0, n - wanted)} to train and "
            "validate the perception, which needs 2: "
            + (f"use --participants {most} or fewer" if most > 0 else "too few actors")
        )
    users = default_participants(wanted, config.seed, index.actors[::-1])
    return users, DatasetRecordings(index)


def plan_replay(config: ReplayConfig) -> ReplayPlan:
    """Check what ``config`` names and plan the replay (nothing is built or written).

    Raises:
        InvalidInput: a bad story, appropriateness table or data set (naming the file), or a
            participant without a clip of an emotion the stories need (naming the participant,
            the emotion and the data set: a manifest's lines of that actor).
    """
    try:
        stories = _stories(config)  # a bad story file stops here, before anything runs
        oracle = (
            AppropriatenessOracle.from_json(config.appropriateness)
            if config.appropriateness
            else AppropriatenessOracle()
        )
        recordings: Recordings | None = None
        models = replace(config.models, dataset="synthetic")
        if config.data is not None:
            users, dataset = held_out_participants(config)
            held_out = tuple(sorted(u.actor for u in users))
            models = replace(models, dataset=config.dataset, data=config.data, held_out=held_out)
            recordings = dataset
            if not config.live:  # a clip of every emotion the stories need, before the run
                dataset.check(users, stories)
        else:
            users = default_participants(config.participants, config.seed)
        if config.live:
            users = [replace(users[0], actor="camera", profile=LIVE_PERSON)]
    except (FileNotFoundError, ValueError) as exc:
        raise InvalidInput(str(exc)) from None
    return ReplayPlan(config, tuple(users), stories, oracle, models, recordings)
