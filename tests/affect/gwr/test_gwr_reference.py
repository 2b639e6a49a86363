"""The vectorised GWR against a plainly written one, step by step on the same inputs.

The reference below keeps nodes in Python lists and edges in a dict of ages, computes every
distance with ``np.linalg.norm`` and follows the four steps of the :mod:`affect.gwr` docstring
literally. After every sample both must hold the same nodes, edges, ages, firing counters,
label histograms and weights.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from affect.gwr import GWR, GWRConfig


class ReferenceGWR:
    """The GWR of the :mod:`affect.gwr` docstring, one plain statement at a time."""

    def __init__(self, cfg: GWRConfig, w0: np.ndarray, hist0: np.ndarray) -> None:
        self.cfg = cfg
        self.w = [np.array(row, dtype=np.float64) for row in w0]
        self.h = [1.0 for _ in w0]
        self.hist = [list(map(float, row)) for row in hist0]
        self.ages: dict[tuple[int, int], int] = {(0, 1): 0}
        self.idle = [0 for _ in w0]  # 'interaction': interactions since each node last won
        self.events = {"insert": 0, "edge_drop": 0, "node_drop": 0}

    @staticmethod
    def key(i: int, j: int) -> tuple[int, int]:
        return (i, j) if i < j else (j, i)

    def neighbours(self, i: int) -> list[int]:
        return [b if a == i else a for (a, b) in self.ages if i in (a, b)]

    def step(self, x: np.ndarray, label: int | None) -> None:
        cfg = self.cfg
        dist = [float(np.linalg.norm(x - w)) for w in self.w]
        order = sorted(range(len(dist)), key=lambda k: dist[k])
        b, s = order[0], order[1]
        activity = math.exp(-dist[b])
        if (
            activity < cfg.activity_threshold
            and self.h[b] < cfg.firing_threshold
            and len(self.w) < cfg.max_nodes
        ):
            r = len(self.w)
            self.w.append((self.w[b] + x) / 2.0)
            self.h.append(1.0)
            new_hist = [0.0] * cfg.num_labels
            if label is not None:
                new_hist[label] = cfg.label_increment
            self.hist.append(new_hist)
            self.idle.append(0)
            self.ages[self.key(b, r)] = 0
            self.ages[self.key(s, r)] = 0
            self.ages.pop(self.key(b, s), None)
            self.events["insert"] += 1
        else:
            self.ages[self.key(b, s)] = 0
            self.idle[b] = 0
            self.w[b] = self.w[b] + cfg.epsilon_b * self.h[b] * (x - self.w[b])
            for n in self.neighbours(b):
                self.w[n] = self.w[n] + cfg.epsilon_n * self.h[n] * (x - self.w[n])
                self.h[n] += cfg.tau_n * (cfg.kappa * (1.0 - self.h[n]) - 1.0)
            self.h[b] += cfg.tau_b * (cfg.kappa * (1.0 - self.h[b]) - 1.0)
            if label is not None:
                for k in range(cfg.num_labels):
                    if k == label:
                        self.hist[b][k] += cfg.label_increment
                    else:
                        self.hist[b][k] = max(0.0, self.hist[b][k] - cfg.label_decrement)
        for e in list(self.ages):
            if (b in e and cfg.edge_aging == "winner") or cfg.edge_aging == "all":
                self.ages[e] += 1
        if cfg.edge_aging == "winner":
            self.prune()

    def end_epoch(self) -> None:
        if self.cfg.edge_aging == "all":
            self.prune()

    def end_interaction(self) -> None:
        """edge_aging='interaction': every edge ages once when a training call ends."""
        if self.cfg.edge_aging == "interaction":
            for e in self.ages:
                self.ages[e] += 1
            self.idle = [k + 1 for k in self.idle]
            for j, k in enumerate(self.idle):  # a node that has not won for max_age goes
                if k > self.cfg.max_age:
                    for e in [e for e in self.ages if j in e]:
                        del self.ages[e]
                        self.events["edge_drop"] += 1
            self.prune()

    def prune(self) -> None:
        for e in [e for e, age in self.ages.items() if age > self.cfg.max_age]:
            del self.ages[e]
            self.events["edge_drop"] += 1
        degree = [0] * len(self.w)
        for a, c in self.ages:
            degree[a] += 1
            degree[c] += 1
        lonely = [i for i in range(len(self.w)) if degree[i] == 0]
        for j in sorted(lonely, reverse=True):
            self.remove(j)

    def remove(self, j: int) -> None:
        """Remove isolated node j; the last node takes its index."""
        last = len(self.w) - 1
        self.w[j], self.h[j], self.hist[j] = self.w[last], self.h[last], self.hist[last]
        self.idle[j] = self.idle[last]
        self.w.pop()
        self.h.pop()
        self.hist.pop()
        self.idle.pop()
        renamed = {}
        for (a, b), age in self.ages.items():
            a, b = (j if a == last else a), (j if b == last else b)
            renamed[self.key(a, b)] = age
        self.ages = renamed
        self.events["node_drop"] += 1


def _clustered(seed: int, m: int, dim: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    centres = rng.standard_normal((6, dim))
    lab = rng.integers(0, 6, m)
    x = centres[lab] + 0.6 * rng.standard_normal((m, dim))
    return x, lab % 5


def _assert_same(net: GWR, ref: ReferenceGWR, step: int, atol: float) -> None:
    where = f"after step {step}"
    assert net.num_nodes == len(ref.w), where
    pairs, ages = net.edges()
    got = {(int(a), int(b)): int(age) for (a, b), age in zip(pairs, ages, strict=True)}
    assert got == ref.ages, where
    np.testing.assert_allclose(net.weights, np.array(ref.w), rtol=0, atol=atol, err_msg=where)
    np.testing.assert_allclose(net.firing_counters, ref.h, rtol=0, atol=atol, err_msg=where)
    np.testing.assert_allclose(net.label_histograms, ref.hist, rtol=0, atol=1e-12, err_msg=where)


@pytest.mark.parametrize(("dtype", "atol"), [("float64", 1e-9), ("float32", 1e-5)])
def test_matches_reference_step_by_step(dtype: str, atol: float) -> None:
    # Every threshold and rate differs from the others, so none can stand in for another.
    cfg = GWRConfig(
        max_age=6,
        max_nodes=40,
        shuffle=False,
        dtype=dtype,
        activity_threshold=0.6,
        firing_threshold=0.15,
    )
    x_raw, lab = _clustered(seed=3, m=1500, dim=12)
    net = GWR(12, cfg, seed=5).partial_fit(x_raw, lab, epochs=0)  # just the two initial nodes
    x = net.preprocess(x_raw).astype(np.float64)
    ref = ReferenceGWR(cfg, net.weights, net.label_histograms)
    _assert_same(net, ref, 0, atol)
    for t in range(len(x)):
        net.partial_fit(x_raw[t], lab[t : t + 1])
        ref.step(x[t], int(lab[t]))
        _assert_same(net, ref, t + 1, atol)
    # The run must have exercised every branch, and reached the node bound.
    assert ref.events["insert"] >= 30 and ref.events["edge_drop"] >= 100
    assert ref.events["node_drop"] >= 3
    assert net.num_nodes == cfg.max_nodes


def test_matches_reference_epoch_by_epoch_with_global_aging() -> None:
    """edge_aging='all': every edge ages every step, and pruning waits for the epoch's end."""
    cfg = GWRConfig(
        max_age=20,
        max_nodes=60,
        shuffle=False,
        dtype="float64",
        edge_aging="all",
        activity_threshold=0.6,
    )
    x_raw, lab = _clustered(seed=4, m=1200, dim=12)
    net = GWR(12, cfg, seed=2).partial_fit(x_raw, lab, epochs=0)
    x = net.preprocess(x_raw).astype(np.float64)
    ref = ReferenceGWR(cfg, net.weights, net.label_histograms)
    for start in range(0, len(x), 30):  # epochs of 30 samples
        net.partial_fit(x_raw[start : start + 30], lab[start : start + 30])
        for t in range(start, min(start + 30, len(x))):
            ref.step(x[t], int(lab[t]))
        ref.end_epoch()
        _assert_same(net, ref, start + 30, 1e-9)
    assert ref.events["insert"] >= 30 and ref.events["edge_drop"] >= 30
    assert ref.events["node_drop"] >= 3


def test_matches_reference_interaction_by_interaction_with_per_call_aging() -> None:
    """edge_aging='interaction': no edge ages during a call of several epochs; all age once at
    its end, and those not refreshed in the last max_age calls go, with their lonely nodes; so
    does a node that won in none of the last max_age calls, with its edges."""
    cfg = GWRConfig(
        max_age=3,
        max_nodes=80,
        shuffle=False,
        dtype="float64",
        edge_aging="interaction",
        activity_threshold=0.6,
    )
    x_raw, lab = _clustered(seed=6, m=600, dim=12)
    # Each "interaction" shows mostly one cluster, so what it does not refresh ages out.
    order = np.argsort(lab, kind="stable")
    x_raw, lab = x_raw[order], lab[order]
    net = GWR(12, cfg, seed=3).partial_fit(x_raw, lab, epochs=0)
    x = net.preprocess(x_raw).astype(np.float64)
    ref = ReferenceGWR(cfg, net.weights, net.label_histograms)
    for start in range(0, len(x), 40):  # interactions of 40 samples, 3 epochs each
        net.partial_fit(x_raw[start : start + 40], lab[start : start + 40], epochs=3)
        for _ in range(3):
            for t in range(start, min(start + 40, len(x))):
                ref.step(x[t], int(lab[t]))
        ref.end_interaction()
        _assert_same(net, ref, start + 40, 1e-9)
    assert ref.events["insert"] >= 20 and ref.events["edge_drop"] >= 20
    assert ref.events["node_drop"] >= 3


def test_matches_reference_without_labels_and_with_growth() -> None:
    """Unlabelled training and several capacity doublings keep the two in step."""
    cfg = GWRConfig(max_age=20, max_nodes=300, shuffle=False, dtype="float64")
    x_raw, _ = _clustered(seed=8, m=700, dim=30)
    net = GWR(30, cfg, seed=1).partial_fit(x_raw, epochs=0)
    x = net.preprocess(x_raw).astype(np.float64)
    ref = ReferenceGWR(cfg, net.weights, net.label_histograms)
    for t in range(len(x)):
        net.partial_fit(x_raw[t])
        ref.step(x[t], None)
    _assert_same(net, ref, len(x), 1e-9)
    assert net.num_nodes > 64  # grew through several capacity doublings
    assert not net.label_histograms.any()
