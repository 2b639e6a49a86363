"""How the mood carries the user's history, on the project's models; one JSON line.

The participants (``default_participants``, the replay's six profiles) tell the outlier stories
(``assets/stories/outlier.toml``: five happy dialogues, one sad, four happy; and its mirror,
``outlier-mirror.toml``) for each seed. Their clips are rendered and perceived once (through
the replay's recordings and a perception cache under ``--cache``); then each participant's
memory and mood take the dialogues under each reading of the memory's modulation (``history``
for the ``full`` condition; ``history-nodes``, the same with the dominance read from the
memory's node fractions; ``literal``; and ``none`` for ``no-memory``: :data:`READINGS`), so
the readings are compared on exactly the same perception.

Keys:
    seeds: the seeds tried.
    outlier_share: per reading, per seed, the mean over participants and both stories of the
        outlier emotion's share of the mood at the outlier dialogue.
    full_below_no_memory: per seed, whether ``history``'s share is below ``none``'s.
    full_below_no_memory_every_seed: all of them.
    participants_below: per seed, the fraction of participant-stories whose own share is
        lower with ``history`` than with ``none``.
    outlier_linger: per reading, per seed, the outlier emotion's summed share over the four
        dialogues after the outlier (how long it stays: lower returns sooner).
    linger_below: per seed, the fraction of participant-stories whose own summed share after
        the outlier is lower with ``history`` than with ``none``.
    after_outlier: per reading, the outlier emotion's share of the mood at the outlier and at
        each dialogue after it, the mean over seeds, participants and both stories.
    dialogues_to_return: per reading, per seed, the mean number of dialogues after the
        outlier until its emotion holds under 0.1 of the mood.
    update_ms_median, update_ms_p95: one ``IntrinsicEmotions.interact`` (memory and mood, 50
        epochs each, the history reading), over every dialogue above.
    retention: the mood's retention (``--retention``, default the model's).

Usage: ``MUJOCO_GL=egl python benchmarks/bench_mood.py [--seeds 0,1,2,3,4] [--cache DIR]``
(the first run renders 20 clips per participant and seed and builds the models if the cache
has none).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from affect.emotions import EMOTIONS
from affect.intrinsic import (
    MOOD_RETENTION,
    IntrinsicConfig,
    IntrinsicEmotions,
    PerceptionMemory,
    default_mood_config,
)
from affect.perception.encoder import Perception
from nicosim.cache.models import ModelsConfig, default_cache, ensure_models
from nicosim.cache.perception import PerceptionCache
from nicosim.participants.profile import default_participants
from nicosim.participants.recordings import synthetic_recordings
from nicosim.participants.story import builtin_story

READINGS: dict[str, dict[str, str]] = {
    "history": {},  # the full condition: the model's own
    "history-nodes": {"dominance": "nodes"},  # the same, dominance from the node fractions
    "literal": {"modulation": "literal", "dominance": "nodes"},
    "none": {"modulation": "none"},
}
"""Each reading's ``IntrinsicConfig`` fields (the ``literal`` condition is the paper's sentence
read literally: copies of this dialogue's winners, dominance from the memory affect vector)."""
OUTLIER_AT = 5


def perceive(cache: Path, seeds: list[int]) -> dict[int, list[tuple[str, list[np.ndarray]]]]:
    """Per seed: each participant-story's window features, dialogue by dialogue."""
    cfg = ModelsConfig()
    models = ensure_models(cache, cfg)
    recordings = synthetic_recordings(cache, cfg)
    perception = Perception.load(models.perception)
    encoder = PerceptionCache(cache / "bench-mood-perception", perception, models.perception)
    stories = {"sadness": builtin_story("outlier"), "happiness": builtin_story("outlier-mirror")}
    out: dict[int, list[tuple[str, list[np.ndarray]]]] = {}
    for seed in seeds:
        out[seed] = []
        for user in default_participants(6, seed):
            for outlier, story in stories.items():
                phase = "training" if outlier == "sadness" else "evaluation"
                feats = []
                for i, d in enumerate(story.dialogues):
                    take = recordings.clip(user, phase, i, d, user.expressed(phase, i, d))
                    feats.append(encoder.encode(take.video, take.audio).features)
                out[seed].append((f"{user.pid}:{outlier}", feats))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", default="0,1,2,3,4", help="comma-separated seeds")
    p.add_argument("--cache", type=Path, default=None, help="models cache (default: the replay's)")
    p.add_argument("--retention", type=int, default=MOOD_RETENTION, help="the mood's retention")
    args = p.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    cache = args.cache or default_cache()
    feats = perceive(cache, seeds)
    gwr = PerceptionMemory.load(ensure_models(cache, ModelsConfig(), progress=False).perception_gwr)
    share: dict[str, dict[int, float]] = {r: {} for r in READINGS}
    linger: dict[str, dict[int, float]] = {r: {} for r in READINGS}
    back: dict[str, dict[int, float]] = {r: {} for r in READINGS}
    below: dict[int, float] = {}
    linger_below: dict[int, float] = {}
    curves: dict[str, list[np.ndarray]] = {r: [] for r in READINGS}
    times: list[float] = []
    for seed in seeds:
        at: dict[str, list[float]] = {r: [] for r in READINGS}
        lings: dict[str, list[float]] = {r: [] for r in READINGS}
        for reading in READINGS:
            cfg = IntrinsicConfig(mood=default_mood_config(args.retention), **READINGS[reading])  # type: ignore[arg-type]
            ling, ret = [], []
            for k, (who, dialogues) in enumerate(feats[seed]):
                emotion = EMOTIONS.index(who.split(":")[1])
                user = IntrinsicEmotions(gwr, cfg, seed=np.random.default_rng([seed, k]))
                moods = []
                for f in dialogues:
                    t = time.perf_counter()
                    moods.append(user.interact(f).mood[emotion])
                    if reading == "history":
                        times.append(time.perf_counter() - t)
                after = np.array(moods[OUTLIER_AT:])
                at[reading].append(moods[OUTLIER_AT])
                ling.append(float(after[1:].sum()))
                curves[reading].append(after)
                ret.append(int((after < 0.1).argmax()) if (after < 0.1).any() else len(after))
            share[reading][seed] = round(float(np.mean(at[reading])), 4)
            linger[reading][seed] = round(float(np.mean(ling)), 4)
            lings[reading] = ling
            back[reading][seed] = round(float(np.mean(ret)), 2)
        below[seed] = round(float(np.mean(np.less(at["history"], at["none"]))), 3)
        linger_below[seed] = round(float(np.mean(np.less(lings["history"], lings["none"]))), 3)
    full_below = {s: share["history"][s] < share["none"][s] for s in seeds}
    print(
        json.dumps(
            {
                "seeds": seeds,
                "retention": args.retention,
                "outlier_share": share,
                "full_below_no_memory": full_below,
                "full_below_no_memory_every_seed": all(full_below.values()),
                "participants_below": below,
                "outlier_linger": linger,
                "linger_below": linger_below,
                "dialogues_to_return": back,
                "after_outlier": {
                    r: [round(float(v), 4) for v in np.mean(c, axis=0)] for r, c in curves.items()
                },
                "update_ms_median": round(1000 * float(np.median(times)), 2),
                "update_ms_p95": round(1000 * float(np.percentile(times, 95)), 2),
            }
        )
    )


if __name__ == "__main__":
    main()
