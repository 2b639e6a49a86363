"""What one trial of ``nicosim tune`` computes: a Dask task, from plain values to plain values.

* ``expression``: pre-train a DDPG of the trial's configuration for ``episodes`` episodes of
  the paper's pre-training (``nico_head/express``, scripted symmetry reward, exploration), then
  score the actor *without* noise on 200 held-out moods (100 plausible, 100 softmax-noise: the
  same held-out score as ``nicosim train expression``'s reward curve); the value is the mean
  over ``seeds``.
* ``perception``: train the MCCNN of the trial's configuration (on the tuning's vision
  channel and audio swap, the project's by default) on the front-end inputs the tuning
  prepared once (:func:`prepare_perception`); the value is the fused network's accuracy
  on the held-out validation actors, averaged over ``seeds`` (each seed also draws the split).
  Tuning on the validation actors makes the best value optimistic: judge the chosen
  configuration on other actors (``nicosim train perception`` with it, or a replay).

A trial is a pure function of its configuration and settings: the same trial gives the same
value on any worker, so a trial retried after a worker's death gives what it would have.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

__all__ = [
    "expression_config",
    "expression_trial",
    "perception_configs",
    "perception_trial",
    "prepare_perception",
]


def expression_config(params: dict[str, Any], seed: int, episodes: int) -> Any:
    """The :class:`DDPGConfig` of a point of the expression space."""
    from affect.expression.ddpg import DDPGConfig

    p = dict(params)
    ratio = p.pop("noise_final_ratio")
    return DDPGConfig(
        **p,
        noise_sigma_final=p["noise_sigma"] * ratio,
        noise_decay_episodes=int(0.8 * episodes),
        seed=seed,
    )


def expression_trial(params: dict[str, Any], settings: dict[str, Any]) -> dict[str, Any]:
    """Pre-train and score one configuration (see the module docstring)."""
    import numpy as np

    from affect.expression.ddpg import DDPG
    from affect.expression.replay_buffer import ReplayBuffer
    from affect.runtime import torch_threads
    from nicosim import tasks
    from nicosim.training.expression import held_out_score, pretrain

    t = time.perf_counter()
    scores, last = [], []
    # Tiny networks: one thread is the fastest, and reproducible (the caller's count restored).
    with torch_threads(1):
        for seed in settings["seeds"]:
            config = expression_config(params, seed, settings["episodes"])
            kwargs = {"random": seed, "moods": None, "reward": "scripted"}
            env = tasks.load("nico_head", "express", task_kwargs=kwargs)
            agent, buffer = DDPG(config), ReplayBuffer(config.buffer_size)
            rewards: list[float] = []
            pretrain(env, agent, buffer, settings["episodes"], rewards, progress=False)
            scores.append(held_out_score(seed)(agent))
            last.append(float(np.mean(rewards[-100:])))
    return {
        "value": float(np.mean(scores)),
        "per_seed": scores,
        "training_reward": float(np.mean(last)),
        "seconds": time.perf_counter() - t,
    }


def perception_configs(params: dict[str, Any], seed: int, settings: dict[str, Any]) -> Any:
    """The (:class:`TrainConfig`, :class:`MCCNNConfig`) of a point of the perception space."""
    from affect.perception.mccnn import MCCNNConfig
    from affect.perception.training import TrainConfig

    p = dict(params)
    net = MCCNNConfig(
        vision=settings["vision"], dropout=p.pop("dropout"), channel_dense=p.pop("channel_dense")
    )
    train = TrainConfig(
        **p,
        epochs_vision=settings["epochs_vision"],
        epochs_audio=settings["epochs_audio"],
        epochs_joint=settings["epochs_joint"],
        audio_swap=settings["audio_swap"],
        seed=seed,
        threads=1,
    )
    return train, net


def prepare_perception(settings: dict[str, Any], progress: bool = True) -> None:
    """Generate the synthetic actors (if synthetic) and their front-end inputs, once, into the
    tuning's folder (``settings["data"]`` and ``settings["cache"]``), before any trial."""
    from affect.data import read_dataset
    from affect.data.synthetic import SyntheticConfig, generate
    from affect.perception.audio import AudioConfig
    from affect.perception.face_crops import FaceConfig
    from affect.perception.features import extract_dataset

    if settings["vision"] == "fer2013":
        from affect.perception.fer2013 import load_fer2013

        load_fer2013()  # a missing weights file is said now, not after the front-end
    if settings["dataset"] == "synthetic":
        synthetic = SyntheticConfig(
            n_actors=settings["actors"],
            statements=settings["statements"],
            difficulty=settings["difficulty"],
            seed=settings["data_seed"],
        )
        generate(settings["data"], synthetic, progress=progress)
    index = read_dataset(settings["dataset"], settings["data"])
    face = FaceConfig(detector=settings["detector"])
    extract_dataset(index, face, AudioConfig(), settings["cache"], progress=progress)


def perception_trial(params: dict[str, Any], settings: dict[str, Any]) -> dict[str, Any]:
    """Train and validate one configuration (see the module docstring)."""
    import numpy as np

    from affect.data import read_dataset
    from affect.perception.audio import AudioConfig
    from affect.perception.face_crops import FaceConfig
    from affect.perception.features import extract_dataset
    from affect.perception.training import train_mccnn

    t = time.perf_counter()
    index = read_dataset(settings["dataset"], Path(settings["data"]))
    face = FaceConfig(detector=settings["detector"])
    feats = extract_dataset(index, face, AudioConfig(), settings["cache"], 1, progress=False)
    scores = []
    for seed in settings["seeds"]:
        train, net = perception_configs(params, seed, settings)
        result = train_mccnn(feats, train, net, progress=False)
        scores.append(float(result.metrics["val_accuracy_fused"]))
    return {
        "value": float(np.mean(scores)),
        "per_seed": scores,
        "seconds": time.perf_counter() - t,
    }
