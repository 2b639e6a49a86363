"""``nicosim train expression``: :func:`nicosim.training.expression.train_expression` on the
command line (what it writes is described there). The help a user reads is
:data:`DESCRIPTION`, :data:`EPILOG` and the options' help, never this docstring."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["DESCRIPTION", "EPILOG", "add_train_arguments", "register", "train_command"]

DESCRIPTION = """\
Pre-train the expression generator, the DDPG actor that turns a mood into NICO's 16 face
parameters, with the paper's scripted reward (the face's symmetry with the mood's emotions);
or go on training a checkpoint with your own ratings at the terminal (--reward human). Writes
OUT/agent.pt, OUT/replay_buffer.npz, OUT/reward_curve.png and a gallery of faces; a run
continues from its checkpoint with --resume.
"""

EPILOG = """\
examples:
  nicosim train expression --out runs/expression              1000 episodes, scripted reward
  nicosim train expression --out runs/expression --episodes 2000 --resume   go on to 2000
  nicosim train expression --out runs/expression --reward human --episodes 1050   rate 50
"""


def register(subparsers: Any) -> None:
    """No top-level command: this module is reached through ``nicosim train expression``."""
    del subparsers


def add_train_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``nicosim train expression``."""
    from nicosim.training.expression import ExpressionTraining

    d = ExpressionTraining(out=Path())
    p.description, p.epilog = DESCRIPTION, EPILOG
    p.add_argument("--out", type=Path, required=True, help="output folder (checkpoint, plots)")
    p.add_argument(
        "--episodes",
        type=int,
        default=d.episodes,
        help="total episodes to reach (with --reward human: faces to rate)",
    )
    p.add_argument(
        "--moods",
        type=Path,
        help="file of mood vectors to train on (default: the documented plausible moods)",
    )
    p.add_argument("--seed", type=int, default=d.seed, help="seed of the agent and the task")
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
        default=d.reward,
        help="scripted pre-training, or a person's ratings (continues a checkpoint)",
    )
    p.add_argument(
        "--checkpoint-every", type=int, default=d.checkpoint_every, help="episodes between saves"
    )
    p.add_argument("--no-faces", action="store_true", help="skip rendering the face gallery")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def train_command(args: argparse.Namespace) -> int:
    """Run ``nicosim train expression`` and print what it did."""
    from nicosim.training.expression import ExpressionTraining, train_expression

    cfg = ExpressionTraining(
        out=args.out,
        episodes=args.episodes,
        moods=args.moods,
        seed=args.seed,
        updates_per_episode=args.updates_per_episode,
        resume=args.resume,
        reward=args.reward,
        checkpoint_every=args.checkpoint_every,
        faces=not args.no_faces,
        progress=not args.quiet,
    )
    result = train_expression(cfg)
    out = result.out
    if result.stopped:
        print(f"stopped: {result.rated} rated faces stored in {out / 'replay_buffer.npz'}")
        return 0
    print(f"average reward of the last 100 episodes: {np.nanmean(result.rewards[-100:]):.3f}")
    if result.evals:
        score = result.evals[-1][1]
        print(f"reward of the actor without exploration noise, held-out moods: {score:.3f}")
    print(f"saved {out / 'agent.pt'}, {out / 'replay_buffer.npz'}, {out / 'reward_curve.png'}")
    if result.faces:
        print(f"faces: {result.faces[-1]} (and {len(result.faces) - 1} PNGs beside it)")
    return 0
