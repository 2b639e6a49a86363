"""The DDPG agent: the paper's architecture, learning, determinism, checkpoints, noise."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

from affect.expression.ddpg import DDPG, Actor, Critic, DDPGConfig
from affect.expression.layout import wavelet_slice
from affect.expression.mood_vectors import plausible_moods, softmax_noise_moods, training_moods
from affect.expression.noise import GaussianNoise, OrnsteinUhlenbeckNoise, make_noise
from affect.expression.replay_buffer import ReplayBuffer
from affect.expression.rewards import SymmetryReward
from affect.io import SaveFileError

REWARD = SymmetryReward()
torch.set_num_threads(1)  # tiny networks: threads only add overhead


def _train(
    agent: DDPG, episodes: int, seed: int = 0, buffer: ReplayBuffer | None = None
) -> tuple[ReplayBuffer, list[float]]:
    rng = np.random.default_rng(seed)
    moods = training_moods(rng, n_data=200, n_noise=100)
    buffer = ReplayBuffer(10_000) if buffer is None else buffer
    rewards: list[float] = []
    for _ in range(episodes):
        mood = moods[rng.integers(len(moods))]
        code = agent.act(mood, explore=True)
        rewards.append(REWARD(mood, code))
        buffer.add(mood, code, rewards[-1])
        agent.end_episode(buffer)
    return buffer, rewards


def _shapes(module: torch.nn.Module) -> list[tuple[int, ...]]:
    return [tuple(p.shape) for p in module.parameters()]


def test_architecture_is_the_papers() -> None:
    actor, critic = Actor(), Critic()
    # Three branches: Dense(5 -> 50) then their own output layers of 4, 4 and 8 units.
    assert _shapes(actor) == [(50, 5), (50,)] * 3 + [(4, 50), (4,), (4, 50), (4,), (8, 50), (8,)]
    assert list(actor.hidden) == list(actor.out) == ["left_brow", "right_brow", "mouth"]
    # Critic: mood -> 50, action -> 50, concatenated -> 10 -> 1.
    assert _shapes(critic) == [(50, 5), (50,), (50, 16), (50,), (10, 100), (10,), (1, 10), (1,)]
    codes = actor(torch.rand(7, 5))
    assert codes.shape == (7, 16) and codes.abs().max() <= 1.0
    assert critic(torch.rand(7, 5), codes).shape == (7,)
    # The mouth branch drives exactly the lips: perturbing it moves nothing else.
    with torch.no_grad():
        before = actor(torch.full((1, 5), 0.2))
        head = actor.out["mouth"]
        assert isinstance(head, torch.nn.Linear)
        head.bias.add_(0.5)
        changed = (actor(torch.full((1, 5), 0.2)) != before)[0].numpy()
    lips = np.zeros(16, bool)
    lips[wavelet_slice("upper_lip")] = lips[wavelet_slice("lower_lip")] = True
    np.testing.assert_array_equal(changed, lips)


def test_config_is_frozen_and_validated() -> None:
    config = DDPGConfig()
    assert config.gamma == 0.0 and config.branch_units == 50 and config.critic_joint_units == 10
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.gamma = 0.5  # type: ignore[misc]
    for bad in (
        {"gamma": 1.0},
        {"tau": 0.0},
        {"batch_size": 0},
        {"noise": "pink"},
        {"activation": "gelu"},
    ):
        with pytest.raises(ValueError, match="DDPGConfig"):
            DDPGConfig(**bad)


def test_same_seed_same_agent_and_targets_track_softly() -> None:
    a, b = DDPG(DDPGConfig(seed=3)), DDPG(DDPGConfig(seed=3))
    _, ra = _train(a, 45)
    _, rb = _train(b, 45)
    assert ra == rb
    for pa, pb in zip(a.actor.parameters(), b.actor.parameters(), strict=True):
        assert torch.equal(pa, pb)
    c = DDPG(DDPGConfig(seed=4))
    assert not torch.equal(next(c.actor.parameters()), next(a.actor.parameters()))
    # Targets moved toward the online networks but did not jump onto them (tau < 1).
    online, target = next(a.critic.parameters()), next(a.critic_target.parameters())
    assert not torch.equal(online, target)
    assert not torch.equal(target, next(DDPG(DDPGConfig(seed=3)).critic_target.parameters()))


@pytest.mark.slow
def test_learns_the_symmetry_reward() -> None:
    agent = DDPG(DDPGConfig(seed=0))
    _, rewards = _train(agent, 400)
    rng = np.random.default_rng(99)
    moods = np.concatenate([plausible_moods(50, rng), softmax_noise_moods(50, rng)])
    learned = REWARD.batch(moods, agent.act_batch(moods)).mean()
    random = REWARD.batch(moods, rng.uniform(-1, 1, (100, 16))).mean()
    assert np.mean(rewards[-100:]) > np.mean(rewards[:100]) + 0.2
    assert learned > random + 0.35


def test_checkpoint_round_trip_resumes_exactly(tmp_path: Path) -> None:
    agent = DDPG(DDPGConfig(seed=1))
    buffer, _ = _train(agent, 50)
    agent.save(tmp_path / "agent.pt")
    buffer.save(tmp_path / "buffer.npz")
    again = DDPG.load(tmp_path / "agent.pt", DDPGConfig(seed=1))
    buffer2 = ReplayBuffer.load(tmp_path / "buffer.npz")
    assert again.episodes == 50 and again.updates == agent.updates
    moods = np.eye(5, dtype=np.float32)
    np.testing.assert_array_equal(again.act_batch(moods), agent.act_batch(moods))
    # Continuing both gives identical agents: optimiser, noise and sampling states came along.
    _, ra = _train(agent, 20, seed=5, buffer=buffer)
    _, rb = _train(again, 20, seed=5, buffer=buffer2)
    assert ra == rb
    np.testing.assert_array_equal(again.act_batch(moods), agent.act_batch(moods))


def test_bad_checkpoints_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "agent.pt"
    DDPG(DDPGConfig(seed=1)).save(path)
    with pytest.raises(SaveFileError, match=r"another config: seed=1 \(expected 2\)"):
        DDPG.load(path, DDPGConfig(seed=2))
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(path.read_bytes()[:500])
    with pytest.raises(SaveFileError, match=r"truncated\.pt: not a readable DDPG checkpoint"):
        DDPG.load(truncated)
    foreign = tmp_path / "foreign.pt"
    torch.save({"format": "something.else", "version": 1}, foreign)
    with pytest.raises(SaveFileError, match="not a DDPG checkpoint"):
        DDPG.load(foreign)
    with pytest.raises(SaveFileError, match="no such checkpoint"):
        DDPG.load(tmp_path / "missing.pt")
    # A failed save leaves the previous checkpoint intact.
    agent = DDPG(DDPGConfig(seed=1))

    def disk_full() -> dict[str, object]:
        raise OSError("disk full")

    agent.state_dict = disk_full  # type: ignore[method-assign]
    with pytest.raises(OSError, match="disk full"):
        agent.save(path)
    assert DDPG.load(path).config.seed == 1
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_noise() -> None:
    g = GaussianNoise(16, 0.4, np.random.default_rng(0), sigma_final=0.1, decay_steps=10)
    assert g.sigma == pytest.approx(0.4)
    draws = np.stack([g() for _ in range(10)])
    assert g.sigma == pytest.approx(0.1) and draws.shape == (10, 16)
    state = g.get_state()
    nxt = g()
    g.set_state(state)
    np.testing.assert_array_equal(g(), nxt)
    ou = make_noise("ou", 4, 0.3, np.random.default_rng(1))
    assert isinstance(ou, OrnsteinUhlenbeckNoise)
    x1, x2 = ou(), ou()
    assert not np.array_equal(x1, x2)
    ou.reset()
    np.testing.assert_array_equal(ou.x, 0)
    with pytest.raises(ValueError, match="unknown noise kind"):
        make_noise("pink", 4, 0.3, np.random.default_rng(1))


@pytest.mark.parametrize("activation", ["silu", "elu", "tanh", "relu"])
@pytest.mark.parametrize("permuted", [False, True])
def test_written_out_gradients_equal_autograds(activation: str, permuted: bool) -> None:
    from affect.expression.losses import losses_and_grads

    agent = DDPG(DDPGConfig(activation=activation, seed=5))
    actor, critic = agent.actor, agent.critic
    if permuted:  # the code-order path, which the paper's branch layout never needs
        actor._identity = False
        actor._perm = torch.randperm(16, generator=torch.Generator().manual_seed(0))
    rng = np.random.default_rng(1)
    m = torch.from_numpy(rng.dirichlet(np.ones(5), 64).astype(np.float32))
    a = torch.from_numpy(rng.uniform(-1, 1, (64, 16)).astype(np.float32))
    r = torch.from_numpy(rng.uniform(0, 1, 64).astype(np.float32))
    l2 = 1e-2
    # The reference: the same losses through autograd (the actor's via a frozen critic).
    h = critic.mood_features(m)
    critic_loss = torch.mean((critic.q_from_features(h, a) - r) ** 2)
    z = actor.preactivations(m)
    q = critic.q_from_features(h.detach(), torch.tanh(z), frozen=True)
    actor_loss = -q.mean() + l2 * (z * z).mean()
    (critic_loss + actor_loss).backward()
    params = [*actor.parameters(), *critic.parameters()]
    want = [p.grad.clone() for p in params if p.grad is not None]
    assert len(want) == len(params)
    got_losses = losses_and_grads(actor, critic, activation, m, a, r, l2)
    assert float(got_losses[0]) == pytest.approx(critic_loss.item(), rel=1e-6)
    assert float(got_losses[1]) == pytest.approx(actor_loss.item(), rel=1e-6)
    for p, g in zip(params, want, strict=True):
        assert p.grad is not None and p.grad.shape == p.shape
        torch.testing.assert_close(p.grad, g, rtol=1e-5, atol=1e-6 * float(g.abs().max()) + 1e-12)


def test_direct_fused_adam_step_equals_optimizer_step(tmp_path: Path) -> None:
    # The update calls Adam's fused kernel itself; it must leave what optimizer.step() would.
    def run(direct: bool, episodes: int = 60) -> DDPG:
        agent = DDPG(DDPGConfig(seed=2, learning_starts=8, updates_per_episode=2))
        if not direct:
            agent._adam_step.step = agent.optimizer.step  # type: ignore[method-assign]
        _train(agent, episodes)
        return agent

    fast, slow = run(True), run(False)
    assert fast._adam_step._groups is not None  # the direct path was taken
    for p, q in zip(fast._online, slow._online, strict=True):
        assert torch.equal(p, q)
    a, b = fast.optimizer.state_dict()["state"], slow.optimizer.state_dict()["state"]
    for k in a:
        for name in ("step", "exp_avg", "exp_avg_sq"):
            assert torch.equal(a[k][name], b[k][name])
    # After a load (new state tensors) the direct path follows the loaded state.
    fast.save(tmp_path / "a.pt")
    loaded = DDPG.load(tmp_path / "a.pt")
    _train(loaded, 20, seed=1)  # a fresh buffer past learning_starts: updates run
    _train(slow, 20, seed=1)
    assert loaded.updates == slow.updates > fast.updates
    for p, q in zip(loaded._online, slow._online, strict=True):
        assert torch.equal(p, q)
