"""Rehearsal (affect.expression.rehearsal): the pre-training's experience replayed beside a
participant's ratings, so online learning does not make the critic forget."""

from __future__ import annotations

import copy
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from affect.emotions import EMOTIONS
from affect.expression.appropriateness import AppropriatenessOracle
from affect.expression.ddpg import DDPG, DDPGConfig
from affect.expression.mood_vectors import plausible_moods, training_moods
from affect.expression.rehearsal import PRETRAINING_BUFFER, mixed_batch, pretraining_experience
from affect.expression.replay_buffer import ReplayBuffer
from affect.expression.rewards import SymmetryReward
from affect.io import SaveFileError
from nicosim.errors import InvalidSetting
from nicosim.replay.config import Learner, ReplayConfig, flag

torch.set_num_threads(1)  # tiny networks: threads only add overhead
REWARD = SymmetryReward()


def _buffer(n: int, reward: float, seed: int) -> ReplayBuffer:
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(max(n, 1))
    for mood in plausible_moods(n, rng):
        buf.add(mood, rng.uniform(-1, 1, 16), reward)
    return buf


def test_a_minibatch_takes_its_share_from_the_ratings_and_the_rest_from_the_rehearsal() -> None:
    rated, old = _buffer(3, 5.0, 0), _buffer(50, 0.5, 1)  # rewards tell the two apart
    rng = np.random.default_rng(2)
    for fraction, expected in ((0.5, 16), (0.25, 8), (1.0, 32), (0.0, 0)):
        batch = mixed_batch(rated, old, 32, fraction, rng)
        assert len(batch.rewards) == len(batch.moods) == len(batch.actions) == 32
        assert int((batch.rewards == 5.0).sum()) == expected
    assert (mixed_batch(rated, None, 32, 0.5, rng).rewards == 5.0).all()  # no rehearsal
    with pytest.raises(ValueError, match=r"rated_fraction = 1.5: expected a value in \[0, 1\]"):
        mixed_batch(rated, old, 32, 1.5, rng)
    with pytest.raises(ValueError, match="empty replay buffer"):
        mixed_batch(ReplayBuffer(4), old, 32, 0.5, rng)


def test_the_same_generator_draws_the_same_minibatch() -> None:
    rated, old = _buffer(5, 5.0, 0), _buffer(50, 0.5, 1)
    a = mixed_batch(rated, old, 32, 0.5, np.random.default_rng(7))
    b = mixed_batch(rated, old, 32, 0.5, np.random.default_rng(7))
    np.testing.assert_array_equal(a.actions, b.actions)


def test_the_pre_training_buffer_is_read_from_beside_the_checkpoint(tmp_path: Path) -> None:
    with pytest.raises(SaveFileError, match=rf"{PRETRAINING_BUFFER}: no pre-training buffer"):
        pretraining_experience(tmp_path / "agent.pt")
    ReplayBuffer(4).save(tmp_path / PRETRAINING_BUFFER)
    with pytest.raises(SaveFileError, match="pre-training buffer is empty"):
        pretraining_experience(tmp_path / "agent.pt")
    saved = _buffer(20, 0.3, 3)
    saved.save(tmp_path / PRETRAINING_BUFFER)
    got = pretraining_experience(tmp_path / "agent.pt")
    np.testing.assert_array_equal(got.moods[: len(got)], saved.moods[:20])


def test_a_model_cache_without_its_pre_training_buffer_is_refused_before_a_replay(
    tiny_models: Path, tmp_path: Path
) -> None:
    """The cache is checked once when the models are loaded, not in each participant's
    worker at its first rated dialogue."""
    from nicosim.cache.models import ensure_models
    from tests.support import tiny_models_config

    cache = tmp_path / "cache"
    shutil.copytree(tiny_models, cache)
    agent = ensure_models(cache, tiny_models_config(), progress=False).agent
    (agent.parent / PRETRAINING_BUFFER).unlink()
    with pytest.raises(SaveFileError, match=r"no pre-training buffer.*delete .* and run again"):
        ensure_models(cache, tiny_models_config(), progress=False)


def test_the_learner_settings_are_validated_by_setting() -> None:
    """By field for a Python caller, by option at the command line; a rated fraction without
    the rehearsal does nothing, so it is refused."""
    with pytest.raises(InvalidSetting, match=r"^learner.rated_fraction must be <= 1, got 2"):
        ReplayConfig(learner=Learner(rated_fraction=2))
    with pytest.raises(InvalidSetting) as caught:
        ReplayConfig.from_options({"rated_fraction": -0.5})
    assert caught.value.named(flag) == "--rated-fraction must be >= 0, got -0.5"
    with pytest.raises(InvalidSetting) as caught:
        ReplayConfig.from_options({"no_rehearsal": True, "rated_fraction": 0.25})
    assert caught.value.named(flag).startswith("--rated-fraction does nothing here")
    config = ReplayConfig.from_options({"no_rehearsal": True})
    assert config.learner == Learner(rehearsal=False)


def _critic_fit(agent: DDPG, rng: np.random.Generator) -> float:
    """Correlation of the critic's Q with the scripted reward near the actor's own faces."""
    moods = plausible_moods(300, rng).astype(np.float32)
    faces = np.clip(agent.act_batch(moods) + 0.3 * rng.standard_normal((300, 16)), -1, 1)
    q = agent.q_values(moods, faces.astype(np.float32)).ravel()
    return float(np.corrcoef(q, REWARD.batch(moods, faces))[0, 1])


@pytest.mark.slow
def test_rehearsal_keeps_what_pre_training_taught_the_critic() -> None:
    """Twenty-one ratings, 50 updates after each (the replay's learner): from the ratings alone
    the critic forgets the scripted reward and the actor's faces move far from the pre-trained
    ones; with the pre-training's buffer rehearsed beside them it keeps most of it and the faces
    move less."""
    pretrained = DDPG(DDPGConfig(seed=0))
    rng = np.random.default_rng(0)
    moods = training_moods(rng, n_data=200, n_noise=100)
    experience = ReplayBuffer(1000)
    for _ in range(600):
        mood = moods[rng.integers(len(moods))]
        code = pretrained.act(mood, explore=True)
        experience.add(mood, code, REWARD(mood, code))
        pretrained.end_episode(experience)
    before = _critic_fit(pretrained, np.random.default_rng(5))
    assert before > 0.5, before  # the pre-trained critic knows the reward

    oracle, learner = AppropriatenessOracle(), Learner()
    probe = plausible_moods(100, np.random.default_rng(6)).astype(np.float32)
    fits, shifts = {}, {}
    for rehearse in (False, True):
        agent, ratings = copy.deepcopy(pretrained), ReplayBuffer(100)
        stream = np.random.default_rng(1)
        for mood in plausible_moods(21, stream):
            code = agent.act(mood, explore=True)
            ratings.add(mood, code, oracle.judge(EMOTIONS[int(np.argmax(mood))], code)[1])
            for _ in range(learner.updates_per_dialogue):
                old = experience if rehearse else None
                fraction = learner.rated_fraction
                agent.update(mixed_batch(ratings, old, learner.batch_size, fraction, stream))
        fits[rehearse] = _critic_fit(agent, np.random.default_rng(5))
        moved = agent.act_batch(probe) - pretrained.act_batch(probe)
        shifts[rehearse] = float(np.sqrt(np.mean(moved**2)))
    assert fits[True] > fits[False] + 0.1, fits
    assert fits[True] > before - 0.25, (fits, before)
    assert shifts[True] < 0.75 * shifts[False], shifts
