"""The Gymnasium adapter: registration, spaces, one-step episodes, seeding, the env checker."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import nicosim.gym  # noqa: F401  (registers nicosim/Express-v0)
from affect.expression.layout import preset
from affect.expression.rewards import SymmetryReward, optimal_code


def test_spaces_and_one_step_episodes() -> None:
    env = gym.make("nicosim/Express-v0")
    assert env.observation_space == gym.spaces.Box(0.0, 1.0, (5,), np.float32)
    assert env.action_space == gym.spaces.Box(-1.0, 1.0, (16,), np.float32)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs) and obs.sum() == pytest.approx(1.0, abs=1e-5)
    obs2, reward, terminated, truncated, info = env.step(preset("happiness"))
    assert terminated and not truncated
    # The symmetry reward of the face for the observed mood; 1 for the mood's best face.
    assert reward == pytest.approx(SymmetryReward()(obs, preset("happiness")), abs=1e-6)
    np.testing.assert_array_equal(obs2, obs)
    np.testing.assert_allclose(info["expression"], preset("happiness"))
    obs, _ = env.reset()
    assert env.step(optimal_code(obs))[1] == pytest.approx(1.0, abs=1e-6)


def test_seeding_is_reproducible() -> None:
    a, b = gym.make("nicosim/Express-v0"), gym.make("nicosim/Express-v0")
    moods_a = [a.reset(seed=7)[0]] + [a.reset()[0] for _ in range(4)]
    moods_b = [b.reset(seed=7)[0]] + [b.reset()[0] for _ in range(4)]
    np.testing.assert_array_equal(moods_a, moods_b)
    assert not np.array_equal(a.reset(seed=8)[0], moods_a[0])


@pytest.mark.render
def test_passes_gymnasiums_env_checker_and_renders() -> None:
    env = gym.make("nicosim/Express-v0", render_mode="rgb_array", render_width=64, render_height=48)
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    env.step(preset("sadness"))
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    env.close()
