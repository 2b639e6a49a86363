"""Every registered task, in the manner of dm_control's own ``suite_test.py``."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import dm_env
import numpy as np
import pytest
from dm_control.rl import control

from affect.expression.layout import preset
from affect.expression.rewards import (
    RatingStopped,
    RewardSourceError,
    SymmetryReward,
    optimal_code,
)
from nicosim import tasks
from nicosim.errors import InvalidInput

TASKS = [pytest.param(d, t, id=f"{d}-{t}") for d, t in tasks.ALL_TASKS]


def _uniform_policy(env: control.Environment, seed: int) -> Callable[[dm_env.TimeStep], np.ndarray]:
    spec = env.action_spec()
    rng = np.random.RandomState(seed)
    return lambda _ts: rng.uniform(spec.minimum, spec.maximum).astype(spec.dtype)


def _trajectory(
    domain: str, task: str, seed: int, episodes: int = 5, **task_kwargs: object
) -> Iterator[dm_env.TimeStep]:
    env = tasks.load(domain, task, task_kwargs={"random": seed, **task_kwargs})
    policy = _uniform_policy(env, seed)
    for _ in range(episodes):
        ts = env.reset()
        yield ts
        steps = 0
        while not ts.last() and steps < 10:
            ts = env.step(policy(ts))
            steps += 1
            yield ts


def test_registry() -> None:
    assert ("nico_head", "express") in tasks.ALL_TASKS
    assert len(tasks.ALL_TASKS) == sum(len(t) for t in tasks.TASKS_BY_DOMAIN.values())
    with pytest.raises(ValueError, match="unknown domain 'cartpole'; domains: nico_head"):
        tasks.load("cartpole", "swingup")
    with pytest.raises(ValueError, match=r"unknown task 'smile'.*tasks: express"):
        tasks.load("nico_head", "smile")


@pytest.mark.parametrize(("domain", "task"), TASKS)
def test_task_conforms_to_spec(domain: str, task: str) -> None:
    env = tasks.load(domain, task)
    obs_spec, act_spec = env.observation_spec(), env.action_spec()
    if (domain, task) in tasks.BENCHMARKING:
        assert np.all(act_spec.minimum == -1.0) and np.all(act_spec.maximum == 1.0)
    for ts in _trajectory(domain, task, seed=0):
        assert set(ts.observation) == set(obs_spec)
        for name, spec in obs_spec.items():
            arr = ts.observation[name]
            assert arr.shape == spec.shape and arr.dtype == spec.dtype, name
            assert np.all(np.isfinite(arr)), name
            spec.validate(arr)
        if ts.first():
            assert ts.reward is None and ts.discount is None
        else:
            assert isinstance(ts.reward, float) and 0.0 <= ts.reward <= 1.0
            assert isinstance(ts.discount, float) and 0.0 <= ts.discount <= 1.0


@pytest.mark.parametrize(("domain", "task"), TASKS)
def test_environment_is_deterministic(domain: str, task: str) -> None:
    pairs = zip(_trajectory(domain, task, 3), _trajectory(domain, task, 3), strict=True)
    for a, b in pairs:
        assert a.step_type == b.step_type and a.reward == b.reward and a.discount == b.discount
        for key in a.observation:
            np.testing.assert_array_equal(a.observation[key], b.observation[key])
    first = [ts.observation["mood"] for ts in _trajectory(domain, task, 3) if ts.first()]
    other = [ts.observation["mood"] for ts in _trajectory(domain, task, 4) if ts.first()]
    assert not np.array_equal(first, other), "another seed must give other episodes"


@pytest.mark.parametrize(("domain", "task"), TASKS)
def test_initial_state_is_randomized(domain: str, task: str) -> None:
    starts = [ts.observation for ts in _trajectory(domain, task, 0, episodes=6) if ts.first()]
    for name in starts[0]:
        values = np.stack([o[name] for o in starts])
        assert len({v.tobytes() for v in values}) == len(values), f"{name} repeats across resets"
        # No element stays constant over episodes (dm_control's constant-elements check).
        assert np.all(values.std(axis=0) > 0), name


@pytest.mark.parametrize(("domain", "task"), TASKS)
def test_supports_environment_kwargs_and_fresh_arrays(domain: str, task: str) -> None:
    env = tasks.load(domain, task, environment_kwargs={"flat_observation": True})
    assert set(env.observation_spec()) == {control.FLAT_OBSERVATION_KEY}
    env = tasks.load(domain, task)
    first = env.reset()
    second = env.step(np.zeros(env.action_spec().shape))
    for name, arr in first.observation.items():
        assert not np.may_share_memory(arr, second.observation[name]), name


@pytest.mark.parametrize(("domain", "task"), TASKS)
def test_model_components_have_names_and_two_cameras(domain: str, task: str) -> None:
    model = tasks.load(domain, task).physics.model
    for kind, size in (
        ("body", "nbody"),
        ("joint", "njnt"),
        ("geom", "ngeom"),
        ("camera", "ncam"),
        ("light", "nlight"),
        ("material", "nmat"),
        ("texture", "ntex"),
        ("actuator", "nu"),
    ):
        for i in range(getattr(model, size)):
            assert model.id2name(i, kind), f"unnamed {kind} {i}"
    assert model.ncam >= 2


def test_express_episode_is_one_terminal_step() -> None:
    env = tasks.load("nico_head", "express", task_kwargs={"random": 1})
    ts = env.reset()
    mood = ts.observation["mood"]
    assert mood.sum() == pytest.approx(1.0, abs=1e-5)
    np.testing.assert_allclose(env.physics.expression(), preset("neutral"))
    code = np.linspace(-1, 1, 16, dtype=np.float32)
    ts = env.step(code)
    assert ts.last() and ts.discount == 0.0
    np.testing.assert_array_equal(env.physics.expression(), code)
    np.testing.assert_array_equal(ts.observation["mood"], mood)
    assert env.physics.leds().any()
    # The reward is the symmetry reward of this face for this episode's mood: 1 for the mood's
    # best face, less for others, and not the same for every face.
    assert ts.reward == pytest.approx(SymmetryReward()(mood, code), abs=1e-6)
    rewards = []
    for face in (optimal_code(mood), preset("anger"), preset("happiness")):
        mood = env.reset().observation["mood"]
        ts = env.step(face)
        assert ts.reward == pytest.approx(SymmetryReward()(mood, face), abs=1e-6)
        rewards.append(ts.reward)
    assert len(set(rewards)) == 3
    env.reset()
    assert env.step(optimal_code(env.physics.mood())).reward == pytest.approx(1.0, abs=1e-6)


def test_express_bad_actions_and_reward_sources() -> None:
    env = tasks.load("nico_head", "express", task_kwargs={"random": 0})
    env.reset()
    with pytest.raises(InvalidInput, match=r"action: .* outside \[-1, 1\]"):
        env.step(np.full(16, 1.5))
    with pytest.raises(InvalidInput, match="16 numbers"):
        env.step(np.zeros(3))
    with pytest.raises(InvalidInput, match="non-finite"):
        env.step(np.full(16, np.nan))
    clipped = tasks.load("nico_head", "express", task_kwargs={"random": 0, "clip_actions": True})
    clipped.reset()
    clipped.step(np.full(16, 1.5))
    np.testing.assert_array_equal(clipped.physics.expression(), np.ones(16))

    def broken(mood: np.ndarray, code: np.ndarray) -> float:
        raise ZeroDivisionError("oops")

    env = tasks.load("nico_head", "express", task_kwargs={"reward": broken})
    env.reset()
    with pytest.raises(RewardSourceError, match="'broken' failed: ZeroDivisionError"):
        env.step(np.zeros(16))

    def stop(mood: np.ndarray, code: np.ndarray) -> float:
        raise RatingStopped

    env = tasks.load("nico_head", "express", task_kwargs={"reward": stop})
    env.reset()
    with pytest.raises(RatingStopped):
        env.step(np.zeros(16))
    skip = tasks.load("nico_head", "express", task_kwargs={"reward": lambda m, c: None})
    skip.reset()
    assert np.isnan(skip.step(np.zeros(16)).reward)
    with pytest.raises(InvalidInput, match="unknown reward 'smiles'"):
        tasks.load("nico_head", "express", task_kwargs={"reward": "smiles"})
    with pytest.raises(InvalidInput, match="row 0 has negative values"):
        tasks.load("nico_head", "express", task_kwargs={"moods": -np.eye(5)})


def test_express_mood_file(tmp_path: Path) -> None:
    from affect.expression.mood_vectors import save_moods

    path = tmp_path / "story_moods.npz"
    save_moods(path, np.eye(5))
    env = tasks.load("nico_head", "express", task_kwargs={"moods": path, "n_noise": 0})
    moods = {tuple(env.reset().observation["mood"]) for _ in range(30)}
    assert moods <= {tuple(r) for r in np.eye(5, dtype=np.float32)}
    with pytest.raises(InvalidInput, match="no such file"):
        tasks.load("nico_head", "express", task_kwargs={"moods": tmp_path / "none.npz"})


@pytest.mark.render
def test_pixels_show_the_face() -> None:
    env = tasks.load(
        "nico_head", "express", task_kwargs={"random": 0, "pixels": True, "width": 64, "height": 48}
    )
    first = env.reset().observation["pixels"]
    happy = env.step(preset("happiness")).observation["pixels"]
    assert first.shape == happy.shape == (48, 64, 3) and happy.dtype == np.uint8
    assert np.abs(first.astype(int) - happy.astype(int)).sum() > 0


def test_lazy_leds_show_the_last_code() -> None:
    # Without pixels the task defers rasterising; anything that looks must see the last code.
    from nicosim.wavelet import rasterize

    env = tasks.load("nico_head", "express", task_kwargs={"random": 0})
    for code in (preset("happiness"), preset("sadness")):
        env.reset()
        env.step(code)
        face = rasterize(code)
        assert env.physics.head.leds == face
        expected = np.concatenate(
            [face.left_brow.ravel(), face.right_brow.ravel(), face.mouth.ravel()]
        )
        np.testing.assert_array_equal(env.physics.leds(), expected)
    env.reset()  # the neutral face of a new episode, also when looked at through the head
    assert env.physics.head.leds == rasterize(preset("neutral"))
