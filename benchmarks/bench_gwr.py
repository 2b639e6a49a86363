"""Speed of affect.gwr training and of one affect.intrinsic interaction update; one JSON line.

Keys:
    us_per_sample_2000, nodes_2000: one epoch from an empty network over 2000 300-d samples
        (microseconds per sample, and the nodes it grew).
    us_per_sample_20000, nodes_20000: the same over 20,000 samples.
    samples_per_s_2000, samples_per_s_20000: the same speeds as samples per second.
    interaction_update_ms: one IntrinsicEmotions.interact on a 6 s dialogue (12 windows of
        0.5 s): perception winners, then the affective memory and the mood, 50 epochs each
        (the paper's), for a user whose memory is positive after three happy dialogues, so
        every winner of the (happy) dialogue is copied and the memory's happy history recalled
        (the default reading): the largest mood input. Best of runs;
        interaction_update_ms_median is their median (what a busy machine gives).
    memory_nodes, mood_nodes, mood_samples: sizes in that update.
    cpu_*: the same timings in this process's CPU time, which waits for a busy core do not
        inflate (the machine these were written on is shared).
    warmup_s: the first (untimed) training call of this process, which loads the compiled
        training loop from numba's cache, or compiles it (tens of seconds) if there is none.
    load_1min: the machine's 1-minute load average at the end.

The samples are procedural stand-ins for MCCNN features (non-negative, five emotions, eight
actors, as in tests/affect/intrinsic/test_intrinsic.py). For the epoch timings their noise is 0.22
(not 1.0), the spread at which one 2000-sample epoch grows about 600 nodes: the size of the figure
"<= 50 us per sample at about 600 nodes". The interaction uses the tests' noise of 1.0.
Each timing is the best of a few repetitions, so a moment of contention on a shared machine
does not count; all of them follow the warm-up.

Usage: ``python benchmarks/bench_gwr.py [--repeats N]``
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import time

import numpy as np

from affect.emotions import Emotion
from affect.gwr import GWR
from affect.intrinsic import IntrinsicEmotions, PerceptionConfig, PerceptionMemory

DIM = 300


class Features:
    """Window features of five emotions acted by eight actors (as in
    tests/affect/intrinsic/test_intrinsic.py)."""

    def __init__(self, seed: int = 0, noise: float = 1.0) -> None:
        self.noise = noise
        rng = np.random.default_rng(seed)
        self.base = rng.standard_normal(DIM)
        self.emotion = rng.standard_normal((5, DIM))
        self.actor = rng.standard_normal((8, DIM))

    def windows(
        self, emotions: np.ndarray, actors: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        mean = self.base + 0.7 * self.emotion[emotions] + 0.3 * self.actor[actors]
        noise = self.noise * rng.standard_normal((len(emotions), DIM))
        return np.maximum(mean + noise, 0.0)

    def sample(self, m: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        emotions = rng.integers(0, 5, m)
        return self.windows(emotions, rng.integers(0, 8, m), rng), emotions


def warm_up(features: Features) -> float:
    """Seconds of a first, untimed training call (numba's cache or compiler; see affect.gwr)."""
    x, y = features.sample(50, np.random.default_rng(0))
    start = time.perf_counter()
    GWR(DIM, seed=0).fit(x, y, epochs=1)
    return time.perf_counter() - start


def time_epoch(features: Features, m: int, repeats: int) -> tuple[float, float, int]:
    """Best wall and CPU microseconds per sample of one epoch over m samples, and the nodes."""
    x, y = features.sample(m, np.random.default_rng(m))
    wall, cpu, nodes = np.inf, np.inf, 0
    for _ in range(repeats):
        net = GWR(DIM, seed=0)
        start, start_cpu = time.perf_counter(), time.process_time()
        net.fit(x, y, epochs=1)
        wall = min(wall, (time.perf_counter() - start) / m * 1e6)
        cpu = min(cpu, (time.process_time() - start_cpu) / m * 1e6)
        nodes = net.num_nodes
    return wall, cpu, nodes


def time_interaction(features: Features, repeats: int) -> dict[str, float]:
    rng = np.random.default_rng(7)
    x, y = features.sample(400, rng)
    perception = PerceptionMemory(DIM, PerceptionConfig(epochs=10), seed=0).fit(x, y)
    happy = np.full(12, int(Emotion.HAPPINESS))
    user = IntrinsicEmotions(perception, seed=1)
    for _ in range(3):
        user.interact(features.windows(happy, np.zeros(12, int), rng))
    dialogue = features.windows(happy, np.zeros(12, int), rng)
    times, cpu = [], []
    for _ in range(repeats):
        branch = copy.deepcopy(user, memo={id(perception): perception})
        start, start_cpu = time.perf_counter(), time.process_time()
        state = branch.interact(dialogue)
        times.append((time.perf_counter() - start) * 1e3)
        cpu.append((time.process_time() - start_cpu) * 1e3)
    assert state.valence == 1  # every happy winner was copied
    return {
        "interaction_update_ms": float(np.min(times)),
        "interaction_update_ms_median": round(float(np.median(times)), 1),
        "cpu_interaction_update_ms": round(float(np.min(cpu)), 1),
        "memory_nodes": branch.memory.gwr.num_nodes,
        "mood_nodes": branch.mood.gwr.num_nodes,
        "mood_samples": len(user.mood_input(dialogue)[0]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="repetitions per timing")
    args = parser.parse_args()
    dense = Features(noise=0.22)
    warmup_s = warm_up(dense)
    us_2k, cpu_2k, nodes_2k = time_epoch(dense, 2000, args.repeats)
    us_20k, cpu_20k, nodes_20k = time_epoch(dense, 20_000, max(1, args.repeats // 2))
    result = {
        "us_per_sample_2000": round(us_2k, 2),
        "nodes_2000": nodes_2k,
        "us_per_sample_20000": round(us_20k, 2),
        "nodes_20000": nodes_20k,
        "samples_per_s_2000": round(1e6 / us_2k),
        "samples_per_s_20000": round(1e6 / us_20k),
        "cpu_us_per_sample_2000": round(cpu_2k, 2),
        "cpu_us_per_sample_20000": round(cpu_20k, 2),
    }
    interaction = time_interaction(Features(), 5 * args.repeats)
    result["interaction_update_ms"] = round(interaction.pop("interaction_update_ms"), 1)
    result.update(interaction)
    result["warmup_s"] = round(warmup_s, 2)
    result["load_1min"] = round(os.getloadavg()[0], 2)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
