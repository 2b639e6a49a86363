"""Pre-train NICO's expression generator (DDPG) on the nico_head/express task, as in the paper.

:func:`train_expression` (``nicosim train expression --episodes 1000 --out DIR`` on the command
line) runs the paper's offline pre-training:
1000 one-step episodes on 1000 moods mixed with 500 softmax-normal noise moods, the scripted
symmetry reward, ``updates_per_episode`` gradient updates after each episode. DIR receives

* ``agent.pt`` and ``replay_buffer.npz``: the checkpoint (atomic, versioned, safe to load);
* ``progress.npz``: every episode's reward and the task's random state, for ``--resume``;
* ``reward_curve.png``: the average reward over the episodes (the paper's Fig. 6a), with the
  reward of the actor without exploration noise on 200 held-out moods every 50 episodes;
* ``faces/``: the learned faces for the five pure emotions and some mixed moods, one PNG each,
  and ``faces/gallery.png`` with all of them.

``reward="human"`` continues from DIR's checkpoint with a person's ratings in the terminal:
every face is saved under ``DIR/ratings/`` and its path printed; each rated interaction is
stored in the replay buffer and saved at once, so ending the input (Ctrl-D) loses nothing.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np

from affect.expression.ddpg import DDPG, DDPGConfig
from affect.expression.rehearsal import PRETRAINING_BUFFER
from affect.expression.replay_buffer import ReplayBuffer
from affect.expression.rewards import RatingStopped, RewardSourceError
from affect.io import SaveFileError, load_npz, save_npz
from affect.runtime import torch_threads
from nicosim.errors import InvalidInput, NicosimError
from nicosim.training import SEED_MOST
from nicosim.training.expression_outputs import plot_reward_curve, render_gallery

__all__ = [
    "ExpressionResult",
    "ExpressionTraining",
    "held_out_score",
    "pretrain",
    "train_expression",
]

PROGRESS_FORMAT: Final = "nicosim.expression_progress"
PROGRESS_VERSION: Final = 1


@dataclass(frozen=True)
class ExpressionTraining:
    """One pre-training run (defaults: the paper's)."""

    out: Path
    """Output folder (checkpoint, buffer, progress, plots, faces)."""
    episodes: int = 1000
    """Total episodes to reach (with ``reward="human"``: faces to rate)."""
    moods: Path | None = None
    """File of mood vectors (None: the documented plausible moods)."""
    seed: int = 0
    """Seed of the agent and the task."""
    updates_per_episode: int = DDPGConfig().updates_per_episode
    """Gradient updates after each episode."""
    resume: bool = False
    """Continue from the checkpoint in ``out``."""
    reward: str = "scripted"
    """``scripted`` pre-training, or ``human`` ratings (continues a checkpoint)."""
    checkpoint_every: int = 100
    """Episodes between saves (0: only at the end)."""
    faces: bool = True
    """Render the face gallery at the end."""
    progress: bool = True
    """Show a progress bar."""


@dataclass
class ExpressionResult:
    """What a run did."""

    out: Path
    episodes_done: int
    """Episodes the agent has seen in all (earlier runs included)."""
    rewards: list[float]
    """Every episode's reward."""
    evals: list[tuple[int, float]]
    """(episode, reward of the noise-free actor on held-out moods)."""
    stopped: bool = False
    """The person ended the ratings early (everything rated is saved)."""
    rated: int = 0
    """Faces a person rated in this run."""
    faces: list[Path] = field(default_factory=list)
    """The gallery's PNGs (the contact sheet last)."""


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
        self.agent, self.buffer = out / "agent.pt", out / PRETRAINING_BUFFER
        self.progress = out / "progress.npz"
        self.evals: list[tuple[int, float]] = []

    def save(self, agent: DDPG, buffer: ReplayBuffer, rewards: list[float], env: Any) -> None:
        agent.save(self.agent)
        buffer.save(self.buffer)
        _, keys, pos, has_gauss, gauss = env.task.random.get_state()
        save_npz(
            self.progress,
            PROGRESS_FORMAT,
            PROGRESS_VERSION,
            {
                "rewards": np.asarray(rewards, dtype=np.float64),
                "episodes": np.int64(agent.episodes),
                "rng_keys": keys,
                "rng_pos": np.int64(pos),
                "rng_gauss": np.array([has_gauss, gauss], dtype=np.float64),
                "evals": np.asarray(self.evals, dtype=np.float64).reshape(-1, 2),
            },
        )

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


def held_out_score(seed: int) -> Callable[[DDPG], float]:
    """Mean scripted reward of the noise-free actor on 200 held-out moods (as the benchmark)."""
    from affect.expression.mood_vectors import plausible_moods, softmax_noise_moods
    from affect.expression.rewards import SymmetryReward

    rng = np.random.default_rng(seed + 10_000)
    moods = np.concatenate([plausible_moods(100, rng), softmax_noise_moods(100, rng)])
    reward = SymmetryReward()
    return lambda agent: float(reward.batch(moods, agent.act_batch(moods)).mean())


def train_expression(cfg: ExpressionTraining) -> ExpressionResult:
    """Pre-train (or, with a person's ratings, continue training) the expression actor.

    Raises:
        InvalidInput: bad episode counts, an output folder that cannot be made, ``human``
            without a checkpoint to continue, a bad moods file.
        NicosimError: the reward source failed (everything before it is saved).
    """
    # The networks are tiny: one thread avoids thread start-up and contention costs that
    # exceed the arithmetic (several times faster on a 2-core machine). The caller's thread
    # count is restored afterwards.
    with torch_threads(1):
        return _train_expression(cfg)


def _train_expression(cfg: ExpressionTraining) -> ExpressionResult:
    """:func:`train_expression`'s body, on one torch thread."""
    from nicosim import tasks

    if cfg.episodes <= 0 or cfg.checkpoint_every < 0:
        raise InvalidInput("--episodes must be positive and --checkpoint-every non-negative")
    if not 0 <= cfg.seed <= SEED_MOST:  # before the folder: the task's seeding refuses it
        raise InvalidInput(f"--seed must be in 0..{SEED_MOST}, got {cfg.seed}")
    if cfg.updates_per_episode < 0:
        raise InvalidInput(f"--updates-per-episode must be >= 0, got {cfg.updates_per_episode}")
    if cfg.moods is not None:  # a bad moods file is refused before the folder is made
        from affect.expression.mood_vectors import load_moods

        load_moods(cfg.moods)
    out = cfg.out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidInput(f"cannot create output folder {out}: {exc}") from None
    run = _Run(out)
    human = cfg.reward == "human"
    config = dataclasses.replace(
        DDPGConfig(), seed=cfg.seed, updates_per_episode=cfg.updates_per_episode
    )
    env_ref: list[Any] = []
    reward: Any = "scripted"
    if human:
        from affect.expression.human import HumanReward

        if not run.agent.is_file():
            raise InvalidInput(f"--reward human continues a pre-trained agent: no {run.agent}")
        reward = HumanReward(
            lambda code: env_ref[0].physics.face_pixels("front", 320, 240), out / "ratings"
        )
    task_kwargs = {"random": cfg.seed, "moods": cfg.moods, "reward": reward}
    env = tasks.load("nico_head", "express", task_kwargs=task_kwargs)
    env_ref.append(env)
    if cfg.resume or human:
        agent, buffer, rewards = run.load(env, None if human else config)
    else:
        agent, buffer, rewards = DDPG(config), ReplayBuffer(config.buffer_size), []
    todo = max(0, cfg.episodes - len(rewards)) if not human else cfg.episodes
    print(
        f"nicosim train expression: {len(rewards)} episodes done, running {todo} more "
        f"({cfg.reward} reward) into {out}",
        file=sys.stderr,
    )

    def result(**kw: Any) -> ExpressionResult:
        return ExpressionResult(out, agent.episodes, rewards, run.evals, **kw)

    try:
        pretrain(
            env,
            agent,
            buffer,
            todo,
            rewards,
            progress=cfg.progress,
            on_checkpoint=lambda: run.save(agent, buffer, rewards, env),
            checkpoint_every=1 if human else cfg.checkpoint_every,
            evaluate=None if human else held_out_score(cfg.seed),
            evals=run.evals,
        )
    except RatingStopped:
        run.save(agent, buffer, rewards, env)
        return result(stopped=True, rated=sum(r.reward is not None for r in reward.ratings))
    except (RewardSourceError, KeyboardInterrupt) as exc:
        run.save(agent, buffer, rewards, env)  # the failed episode left no trace: save the rest
        if isinstance(exc, KeyboardInterrupt):
            raise
        raise NicosimError(f"{exc}; everything before it is saved in {out}") from None
    run.save(agent, buffer, rewards, env)
    plot_reward_curve(out / "reward_curve.png", rewards, run.evals)
    rated = sum(r.reward is not None for r in reward.ratings) if human else 0
    faces = render_gallery(out / "faces", agent) if cfg.faces else []
    return result(rated=rated, faces=faces)
