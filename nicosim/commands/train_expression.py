"""Pre-train NICO's expression generator (DDPG) on the nico_head/express task, as in the paper.

``nicosim train expression --episodes 1000 --out DIR`` runs the paper's offline pre-training:
1000 one-step episodes on 1000 moods mixed with 500 softmax-normal noise moods, the scripted
symmetry reward, ``updates_per_episode`` gradient updates after each episode. DIR receives

* ``agent.pt`` and ``replay_buffer.npz``: the checkpoint (atomic, versioned, safe to load);
* ``progress.npz``: every episode's reward and the task's random state, for ``--resume``;
* ``reward_curve.png``: the average reward over the episodes (the paper's Fig. 6a), with the
  reward of the actor without exploration noise on 200 held-out moods every 50 episodes;
* ``faces/``: the learned faces for the five pure emotions and some mixed moods, one PNG each,
  and ``faces/gallery.png`` with all of them.

``--reward human`` continues from DIR's checkpoint with a person's ratings in the terminal:
every face is saved under ``DIR/ratings/`` and its path printed; each rated interaction is
stored in the replay buffer and saved at once, so ending the input (Ctrl-D) loses nothing.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any, Final

import numpy as np

from affect.expression.ddpg import DDPG, DDPGConfig
from affect.expression.replay_buffer import ReplayBuffer
from affect.expression.rewards import RatingStopped, RewardSourceError
from affect.io import SaveFileError, load_npz, save_npz
from nicosim.errors import UserError
from nicosim.expression_outputs import plot_reward_curve, render_gallery

__all__ = ["add_train_arguments", "pretrain", "register", "train_command"]

PROGRESS_FORMAT: Final = "nicosim.train_expression.progress"
PROGRESS_VERSION: Final = 1


def register(subparsers: Any) -> None:
    """No top-level command: this module is reached through ``nicosim train expression``."""
    del subparsers


def add_train_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``nicosim train expression``."""
    d = DDPGConfig()
    p.add_argument("--out", type=Path, required=True, help="output folder (checkpoint, plots)")
    p.add_argument(
        "--episodes",
        type=int,
        default=1000,
        help="total episodes to reach (with --reward human: faces to rate)",
    )
    p.add_argument("--moods", type=Path, help="file of mood vectors (default: plausible moods)")
    p.add_argument("--seed", type=int, default=0, help="seed of the agent and the task")
    p.add_argument(
        "--updates-per-episode",
        type=int,
        default=d.updates_per_episode,
        help="gradient updates after each episode",
    )
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    p.add_argument(
        "--reward",
        choices=("scripted", "human"),
        default="scripted",
        help="scripted pre-training, or a person's ratings (continues a checkpoint)",
    )
    p.add_argument("--checkpoint-every", type=int, default=100, help="episodes between saves")
    p.add_argument("--no-faces", action="store_true", help="skip rendering the face gallery")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def pretrain(
    env: Any,
    agent: DDPG,
    buffer: ReplayBuffer,
    episodes: int,
    rewards: list[float],
    *,
    progress: bool = True,
    on_checkpoint: Any = None,
    checkpoint_every: int = 0,
    evaluate: Callable[[DDPG], float] | None = None,
    evals: list[tuple[int, float]] | None = None,
    eval_every: int = 50,
) -> list[float]:
    """Run ``episodes`` one-step episodes of ``env`` with exploration, learning after each.

    Args:
        env: a ``nico_head/express`` environment.
        agent: the learner.
        buffer: where the interactions go (skipped ratings, with a NaN reward, do not).
        episodes: how many to run.
        rewards: every episode's reward is appended here, so a caller keeps them all even
            when the reward source raises.
        progress: show a tqdm progress bar with the running average reward.
        on_checkpoint: called as ``on_checkpoint()`` every ``checkpoint_every`` episodes.
        checkpoint_every: 0 for never.
        evaluate: scores the actor without exploration noise (e.g. on held-out moods); it
            is called every ``eval_every`` episodes and ``(episode, score)`` goes to ``evals``.
        evals: where the evaluations go.
        eval_every: episodes between evaluations.

    Returns:
        ``rewards``.
    """
    from tqdm import tqdm

    bar = tqdm(total=episodes, desc="expression", unit="ep", disable=not progress)
    for i in range(episodes):
        ts = env.reset()
        mood = ts.observation["mood"]
        code = agent.act(mood, explore=True)
        ts = env.step(code)
        reward = float(ts.reward)
        rewards.append(reward)
        if np.isfinite(reward):
            buffer.add(mood, code, reward)
        agent.end_episode(buffer)
        if i % 20 == 19 or i == episodes - 1:
            bar.set_postfix(avg_reward=f"{np.nanmean(rewards[-100:]):.3f}")
        bar.update(1)
        if evaluate is not None and evals is not None and agent.episodes % eval_every == 0:
            evals.append((agent.episodes, evaluate(agent)))
        if on_checkpoint is not None and checkpoint_every and (i + 1) % checkpoint_every == 0:
            on_checkpoint()
    bar.close()
    return rewards


class _Run:
    """The files of one training folder."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.agent, self.buffer = out / "agent.pt", out / "replay_buffer.npz"
        self.progress = out / "progress.npz"
        self.evals: list[tuple[int, float]] = []

    def save(self, agent: DDPG, buffer: ReplayBuffer, rewards: list[float], env: Any) -> None:
        agent.save(self.agent)
        buffer.save(self.buffer)
        _, keys, pos, has_gauss, gauss = env.task.random.get_state()
        save_npz(self.progress, PROGRESS_FORMAT, PROGRESS_VERSION, {
            "rewards": np.asarray(rewards, dtype=np.float64),
            "episodes": np.int64(agent.episodes),
            "rng_keys": keys, "rng_pos": np.int64(pos),
            "rng_gauss": np.array([has_gauss, gauss], dtype=np.float64),
            "evals": np.asarray(self.evals, dtype=np.float64).reshape(-1, 2),
        })  # fmt: skip

    def load(self, env: Any, config: DDPGConfig | None) -> tuple[DDPG, ReplayBuffer, list[float]]:
        agent = DDPG.load(self.agent, config)
        buffer = ReplayBuffer.load(self.buffer)
        p = load_npz(self.progress, PROGRESS_FORMAT, PROGRESS_VERSION)
        if int(p["episodes"]) != agent.episodes:
            raise SaveFileError(
                f"{self.out}: checkpoint files disagree (agent at episode {agent.episodes}, "
                f"progress at {int(p['episodes'])}); delete the folder or restore a backup"
            )
        has_gauss, gauss = p["rng_gauss"]
        env.task.random.set_state(
            ("MT19937", p["rng_keys"], int(p["rng_pos"]), int(has_gauss), float(gauss))
        )
        self.evals = [(int(e), float(v)) for e, v in p.get("evals", np.zeros((0, 2)))]
        return agent, buffer, [float(r) for r in p["rewards"]]


def _held_out_score(seed: int) -> Callable[[DDPG], float]:
    """Mean scripted reward of the noise-free actor on 200 held-out moods (as the benchmark)."""
    from affect.expression.moods import plausible_moods, softmax_noise_moods
    from affect.expression.rewards import SymmetryReward

    rng = np.random.default_rng(seed + 10_000)
    moods = np.concatenate([plausible_moods(100, rng), softmax_noise_moods(100, rng)])
    reward = SymmetryReward()
    return lambda agent: float(reward.batch(moods, agent.act_batch(moods)).mean())


def train_command(args: argparse.Namespace) -> int:
    """Run ``nicosim train expression``."""
    import torch

    from nicosim import tasks

    # The networks are tiny: one thread avoids thread start-up and contention costs that
    # exceed the arithmetic (several times faster on a 2-core machine).
    torch.set_num_threads(1)

    if args.episodes <= 0 or args.checkpoint_every < 0:
        raise UserError("--episodes must be positive and --checkpoint-every non-negative")
    out: Path = args.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create output folder {out}: {exc}") from None
    run = _Run(out)
    human = args.reward == "human"
    config = dataclasses.replace(
        DDPGConfig(), seed=args.seed, updates_per_episode=args.updates_per_episode
    )
    env_ref: list[Any] = []
    reward: Any = "scripted"
    if human:
        from affect.expression.human import HumanReward

        if not run.agent.is_file():
            raise UserError(f"--reward human continues a pre-trained agent: no {run.agent}")
        reward = HumanReward(
            lambda code: env_ref[0].physics.face_pixels("front", 320, 240), out / "ratings"
        )
    task_kwargs = {"random": args.seed, "moods": args.moods, "reward": reward}
    env = tasks.load("nico_head", "express", task_kwargs=task_kwargs)
    env_ref.append(env)
    if args.resume or human:
        agent, buffer, rewards = run.load(env, None if human else config)
    else:
        agent, buffer, rewards = DDPG(config), ReplayBuffer(config.buffer_size), []
    todo = max(0, args.episodes - len(rewards)) if not human else args.episodes
    print(f"nicosim train expression: {len(rewards)} episodes done, running {todo} more "
          f"({args.reward} reward) into {out}")  # fmt: skip

    try:
        pretrain(
            env,
            agent,
            buffer,
            todo,
            rewards,
            progress=not args.quiet,
            on_checkpoint=lambda: run.save(agent, buffer, rewards, env),
            checkpoint_every=1 if human else args.checkpoint_every,
            evaluate=None if human else _held_out_score(args.seed),
            evals=run.evals,
        )
    except RatingStopped:
        run.save(agent, buffer, rewards, env)
        rated = sum(r.reward is not None for r in reward.ratings)
        print(f"stopped: {rated} rated faces stored in {run.buffer} ({len(buffer)} in all)")
        return 0
    except (RewardSourceError, KeyboardInterrupt) as exc:
        run.save(agent, buffer, rewards, env)  # the failed episode left no trace: save the rest
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise UserError(f"{exc}; everything before it is saved in {out}") from None
    run.save(agent, buffer, rewards, env)
    plot_reward_curve(out / "reward_curve.png", rewards, run.evals)
    print(f"average reward of the last 100 episodes: {np.nanmean(rewards[-100:]):.3f}")
    if run.evals:
        score = run.evals[-1][1]
        print(f"reward of the actor without exploration noise, held-out moods: {score:.3f}")
    print(f"saved {run.agent}, {run.buffer}, {out / 'reward_curve.png'}")
    if not args.no_faces:
        faces = render_gallery(out / "faces", agent)
        print(f"faces: {faces[-1]} (and {len(faces) - 1} PNGs beside it)")
    return 0
