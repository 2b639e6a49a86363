"""Expression-learning benchmark: speed and quality of the paper's DDPG pre-training.

Prints ONE JSON line with

* ``env_steps_per_s``: one-step episodes (reset + step, scripted reward, no rendering) per
  second on ``nico_head/express``, random actions;
* ``pretrain_seconds``: wall time of the paper's 1000-episode pre-training (the default
  :class:`~affect.expression.ddpg.DDPGConfig`, i.e. its ``updates_per_episode``);
* ``reward_learned``, ``reward_optimal``, ``reward_random``: mean scripted reward on 200
  held-out moods (100 plausible, 100 softmax-normal; another seed than training) of the
  learned actor, of :func:`~affect.expression.rewards.optimal_code` and of uniform codes;
* ``normalized_score``: (learned - random) / (optimal - random);
* ``reward_learned_pure``: the learned actor's reward for each of the five pure moods;
* ``normalized_score_seeds`` / ``normalized_score_mean``: the same score for ``--seeds`` seeds
  (0, 1, ...) of agent and task, each a full pre-training (the first is the one above);
* ``ours_seconds_equal_work`` / ``sb3_seconds_equal_work`` / ``speedup_vs_sb3``: 1000 episodes
  on the Gymnasium adapter with one gradient update per episode (batch 128, same noise), ours
  against stable-baselines3's DDPG (optional dependency; null when it is not installed).
  SB3's networks get the same widths in its own MLP shape: actor [150] (our three branches of
  50), critic [100, 10]. Timings are the best of ``--repeats`` interleaved runs;
* ``ours_cpu_seconds_equal_work`` / ``sb3_cpu_seconds_equal_work`` / ``speedup_vs_sb3_cpu``:
  the same runs' process CPU time (``time.process_time``, best of the repeats), which other
  load on a shared machine disturbs less than the wall time (both sides use one thread).

Run: ``MUJOCO_GL=egl python benchmarks/bench_expression.py [--episodes 1000] [--seed 0]``.
Both sides run with one torch thread (the networks are tiny).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from typing import Any

import numpy as np
import torch

from affect.expression.ddpg import DDPG, DDPGConfig
from affect.expression.mood_vectors import plausible_moods, softmax_noise_moods
from affect.expression.replay_buffer import ReplayBuffer
from affect.expression.rewards import SymmetryReward, optimal_code
from nicosim import tasks
from nicosim.training.expression import pretrain


def env_steps_per_s(n: int = 1000) -> float:
    env = tasks.load("nico_head", "express", task_kwargs={"random": 0})
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (n, 16)).astype(np.float32)
    start = time.perf_counter()
    for a in actions:
        env.reset()
        env.step(a)
    return n / (time.perf_counter() - start)


def quality(agent: DDPG, seed: int) -> dict[str, Any]:
    reward = SymmetryReward()
    rng = np.random.default_rng(seed + 10_000)  # held out: another stream than training
    moods = np.concatenate([plausible_moods(100, rng), softmax_noise_moods(100, rng)])
    learned = float(reward.batch(moods, agent.act_batch(moods)).mean())
    best = float(reward.batch(moods, np.stack([optimal_code(m) for m in moods])).mean())
    rand = float(reward.batch(moods, rng.uniform(-1, 1, (len(moods), 16))).mean())
    pure = reward.batch(np.eye(5), agent.act_batch(np.eye(5)))
    return {
        "reward_learned": round(learned, 4),
        "reward_optimal": round(best, 4),
        "reward_random": round(rand, 4),
        "normalized_score": round((learned - rand) / (best - rand), 4),
        "reward_learned_pure": [round(float(v), 3) for v in pure],
    }


def ours_on_gym(episodes: int, config: DDPGConfig) -> tuple[float, float]:
    import gymnasium as gym

    import nicosim.gym  # noqa: F401

    env = gym.make("nicosim/Express-v0", random=config.seed)
    agent = DDPG(dataclasses.replace(config, updates_per_episode=1))
    buffer = ReplayBuffer(config.buffer_size)
    start, cpu = time.perf_counter(), time.process_time()
    obs, _ = env.reset(seed=config.seed)
    for _ in range(episodes):
        action = agent.act(obs, explore=True)
        _, reward, _, _, _ = env.step(action)
        buffer.add(obs, action, float(reward))
        agent.end_episode(buffer)
        obs, _ = env.reset()
    return time.perf_counter() - start, time.process_time() - cpu


def sb3_on_gym(episodes: int, config: DDPGConfig) -> tuple[float, float] | None:
    try:
        from stable_baselines3 import DDPG as SB3DDPG
        from stable_baselines3.common.noise import NormalActionNoise
    except ImportError:
        return None
    import gymnasium as gym

    import nicosim.gym  # noqa: F401

    env = gym.make("nicosim/Express-v0", random=config.seed)
    model = SB3DDPG(
        "MlpPolicy",
        env,
        learning_rate=config.actor_lr,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        tau=config.tau,
        gamma=config.gamma,
        train_freq=(1, "episode"),
        gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(16), np.full(16, config.noise_sigma)),
        policy_kwargs={"net_arch": {"pi": [150], "qf": [100, 10]}},
        seed=config.seed,
        device="cpu",
        verbose=0,
    )
    start, cpu = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=episodes)
    return time.perf_counter() - start, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seeds", type=int, default=3, help="seeds for the score's spread")
    parser.add_argument("--repeats", type=int, default=3, help="timing repeats (best is kept)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = dataclasses.replace(DDPGConfig(), seed=args.seed)

    steps = env_steps_per_s()
    env = tasks.load("nico_head", "express", task_kwargs={"random": args.seed})
    agent, buffer = DDPG(config), ReplayBuffer(config.buffer_size)
    start = time.perf_counter()
    rewards = pretrain(env, agent, buffer, args.episodes, [], progress=False)
    pretrain_s = time.perf_counter() - start

    scores = [quality(agent, args.seed)["normalized_score"]]
    for seed in range(args.seed + 1, args.seed + args.seeds):
        other = DDPG(dataclasses.replace(config, seed=seed))
        env = tasks.load("nico_head", "express", task_kwargs={"random": seed})
        pretrain(env, other, ReplayBuffer(config.buffer_size), args.episodes, [], progress=False)
        scores.append(quality(other, seed)["normalized_score"])

    # Interleaved repeats, best of each: the machine is shared, and the minimum is the run
    # least disturbed by other load (both sides get the same chances).
    ours_runs: list[tuple[float, float]] = []
    sb3_runs: list[tuple[float, float]] = []
    for _ in range(args.repeats):
        ours_runs.append(ours_on_gym(args.episodes, config))
        sb3_time = sb3_on_gym(args.episodes, config)
        if sb3_time is not None:
            sb3_runs.append(sb3_time)
    ours, ours_cpu = min(r[0] for r in ours_runs), min(r[1] for r in ours_runs)
    sb3 = min(r[0] for r in sb3_runs) if sb3_runs else None
    sb3_cpu = min(r[1] for r in sb3_runs) if sb3_runs else None
    result = {
        "env_steps_per_s": round(steps, 1),
        "pretrain_seconds": round(pretrain_s, 2),
        "pretrain_episodes": args.episodes,
        "updates_per_episode": config.updates_per_episode,
        "final_avg_reward_last100": round(float(np.mean(rewards[-100:])), 4),
        **quality(agent, args.seed),
        "normalized_score_seeds": scores,
        "normalized_score_mean": round(float(np.mean(scores)), 4),
        "ours_seconds_equal_work": round(ours, 2),
        "sb3_seconds_equal_work": None if sb3 is None else round(sb3, 2),
        "speedup_vs_sb3": None if sb3 is None else round(sb3 / ours, 2),
        "ours_cpu_seconds_equal_work": round(ours_cpu, 2),
        "sb3_cpu_seconds_equal_work": None if sb3_cpu is None else round(sb3_cpu, 2),
        "speedup_vs_sb3_cpu": None if sb3_cpu is None else round(sb3_cpu / ours_cpu, 2),
        "torch_threads": torch.get_num_threads(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
