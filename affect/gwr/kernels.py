"""The GWR training loop compiled with numba: one epoch of the steps of :mod:`affect.gwr`.

A step on a small network (the affective memory and the mood hold a few dozen nodes) costs a
Python loop its interpreter overhead, not its arithmetic; compiled, the whole epoch runs without
returning to Python, so an interaction update (about 5000 steps) takes milliseconds. On large
networks the distances to all nodes dominate a step; computed here row by row, vectorised, they
cost what a BLAS matrix-vector product costs at the sizes the networks reach (thousands of nodes).

Arithmetic: the dot products (distances, ``|w|^2``) are summed in the weights' dtype, as BLAS
sums them, in an order of the compiler's choosing (``fastmath={"reassoc"}`` on those sums only,
so they vectorise). Every update that numpy would do element-wise (weights, firing counters,
learning rates) is done in the weights' dtype one rounded operation at a time, as numpy does it:
float32 operands give float32 results, and a value computed in float64 is rounded by storing it.

State: the arrays of :class:`affect.gwr.graph.GWRGraph` (see its docstring), passed as one tuple
``g = (W, h, c, adj, stamp, hist)`` (weights with a ``|w|^2`` column, firing counters, win
counters, adjacency with every node its own neighbour, edge stamps, label histograms) and changed
in place for the first ``n`` nodes; their length is the capacity, which only the caller grows.
Node removal follows the reference in ``tests/affect/gwr/test_gwr_reference.py``: edges first, then
the nodes left without edges, highest index first, the last node moving into each one's slot.

Everything compiled is in this one file on purpose: numba's on-disk cache (``cache=True``) is
keyed on the file that defines a function and misses changes to compiled functions (or
constants) it imports from other files, which would then run stale.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from affect.gwr.config import GWRConfig

# Short local names keep the compiled signatures on one line each.
from affect.types import AnyFloatArray as Floats
from affect.types import BoolArray as Bools
from affect.types import Float64Array
from affect.types import Int32Array as Ints
from affect.types import Int64Array as Idx

__all__ = [
    "AGING_CODES",
    "REBASE_AT",
    "SELF_STAMP",
    "kernel_params",
    "prune_all",
    "prune_interaction",
    "rebase_node",
    "train_epoch",
]

SELF_STAMP = 2**30
"""Stamp of the self-loop marker: its "age" stays negative, so it is never pruned."""
REBASE_AT = 2**28
"""A win counter (or the step clock) is rebased here, so int32 stamps never overflow."""

Graph = tuple[Floats, Floats, Ints, Bools, Ints, Float64Array]
"""``(W, h, c, adj, stamp, hist)``, see the module docstring."""

AGING_CODES = {"winner": 0.0, "all": 1.0, "interaction": 2.0}
"""``params[11]`` of :func:`train_epoch` for each :attr:`GWRConfig.edge_aging`."""


def kernel_params(config: GWRConfig) -> Float64Array:
    """The ``params`` vector of :func:`train_epoch` for ``config``.

    Habituation ``h += tau (kappa (1 - h) - 1)`` is affine in ``h``: ``h * mul + add``. The
    neighbours' constants are rounded to the weights' dtype, as numpy rounds a Python scalar that
    multiplies a float32 array; the winner's are not (its update is scalar arithmetic).
    """
    cfg = config
    f = np.dtype(cfg.dtype).type
    mul_b, add_b = 1.0 - cfg.tau_b * cfg.kappa, cfg.tau_b * (cfg.kappa - 1.0)
    eps_n, mul_n = float(f(cfg.epsilon_n)), float(f(1.0 - cfg.tau_n * cfg.kappa))
    add_n = float(f(cfg.tau_n * (cfg.kappa - 1.0)))
    values = [cfg.activity_threshold, cfg.firing_threshold, cfg.epsilon_b, mul_b, add_b]
    values += [eps_n, mul_n, add_n, cfg.label_increment]
    values += [cfg.max_nodes, cfg.max_age, AGING_CODES[cfg.edge_aging]]
    return np.array(values, dtype=np.float64)


@numba.njit(cache=True, fastmath={"reassoc"})
def _row_dot(W: Floats, j: int, x: Floats, d: int) -> np.floating[Any]:  # pragma: no cover
    """``W[j, :d] . x[:d]``, summed in the weights' dtype in any order (so it vectorises)."""
    acc = W.dtype.type(0.0)
    for k in range(d):
        acc += W[j, k] * x[k]
    return acc


@numba.njit(cache=True)
def _remove_node(g: Graph, j: int, n: int) -> int:  # pragma: no cover - compiled
    """Remove isolated node ``j`` of the ``n``; the last moves into its slot. Returns ``n - 1``."""
    W, h, c, adj, stamp, hist = g
    last = n - 1
    if j != last:
        W[j] = W[last]
        h[j] = h[last]
        c[j] = c[last]
        hist[j] = hist[last]
        for k in range(last + 1):
            adj[j, k] = adj[last, k]
            stamp[j, k] = stamp[last, k]
        for k in range(last + 1):
            adj[k, j] = adj[k, last]
            stamp[k, j] = stamp[k, last]
        adj[j, j] = True
        stamp[j, j] = SELF_STAMP
    for k in range(last + 1):
        adj[last, k] = False
        adj[k, last] = False
    return last


@numba.njit(cache=True)
def _remove_lonely(g: Graph, cand: Idx, k: int, n: int) -> int:  # pragma: no cover - compiled
    """Remove those of nodes ``cand[:k]`` (ascending) left with no edge; returns the count."""
    adj = g[3]
    lonely = 0  # kept in cand[:lonely]
    for q in range(k):
        degree = 0
        for i in range(n):
            degree += adj[cand[q], i]
        if degree == 1:  # only its self-loop marker left
            cand[lonely] = cand[q]
            lonely += 1
    for q in range(lonely - 1, -1, -1):  # highest index first
        n = _remove_node(g, cand[q], n)
    return n


@numba.njit(cache=True)
def rebase_node(g: Graph, b: int, n: int) -> None:  # pragma: no cover - compiled
    """Subtract node ``b``'s win counter from it and from its edges' stamps (ages unchanged)."""
    c, adj, stamp = g[2], g[3], g[4]
    cb = c[b]
    for j in range(n):
        if adj[b, j] and j != b:
            stamp[b, j] -= cb
            stamp[j, b] -= cb
    c[b] = 0


@numba.njit(cache=True)
def _age_winner(g: Graph, b: int, n: int, max_age: int, old: Idx) -> int:  # pragma: no cover
    """Age winner ``b``'s edges by one win; drop those older than ``max_age``, then lonely nodes.

    ``old`` is a work buffer of ``n`` or more. Without drops, a win counter that has reached
    :data:`REBASE_AT` is rebased (:func:`rebase_node`). Returns the new node count.
    """
    c, adj, stamp = g[2], g[3], g[4]
    cb = c[b] + 1
    c[b] = cb
    limit = cb - max_age
    k = 0
    for j in range(n):
        if adj[b, j] and stamp[b, j] - c[j] < limit:  # edge age c_b + c_j - stamp > max_age
            old[k] = j  # (never b itself: the self-loop stamp is huge)
            k += 1
    if k:
        for q in range(k):
            adj[b, old[q]] = False
            adj[old[q], b] = False
        n = _remove_lonely(g, old, k, n)
    elif cb >= REBASE_AT:
        rebase_node(g, b, n)
    return n


@numba.njit(cache=True)
def prune_all(g: Graph, n: int, t: int, max_age: int) -> tuple[int, int]:  # pragma: no cover
    """``edge_aging='all'`` after an epoch (``'interaction'`` after an interaction): drop edges
    older than ``max_age``, then lonely nodes.

    Edge ``i-j`` is stamped with the clock ``t`` (steps, or interactions) at its last refresh,
    so its age is
    ``t - stamp``. A clock that has reached :data:`REBASE_AT` is then subtracted from it and
    from every edge's stamp (ages unchanged). Returns ``(n, t)``, the new count and clock.
    """
    adj, stamp = g[3], g[4]
    limit = t - max_age
    dropped = False
    for i in range(n):
        for j in range(n):
            if adj[i, j] and stamp[i, j] < limit:  # never a self-loop marker
                adj[i, j] = False
                dropped = True
    if dropped:
        n = _remove_lonely(g, np.arange(n), n, n)
    if t >= REBASE_AT:
        for i in range(n):
            for j in range(n):
                if adj[i, j] and i != j:
                    stamp[i, j] -= t
        t = 0
    return n, t


@numba.njit(cache=True)
def prune_interaction(g: Graph, n: int, t: int, max_age: int) -> int:  # pragma: no cover
    """``edge_aging='interaction'``, after a call: drop the nodes that won in none of the last
    ``max_age`` interactions (``c`` holds each node's last winning interaction) with their
    edges, then the edges older than ``max_age``, then the nodes left without edges.

    A node's edges alone do not keep it: an edge is refreshed whenever the node is the
    second-best match, so without the win rule a node next to what the network is shown now
    would never go. Returns the new node count.
    """
    c, adj = g[2], g[3]
    dropped = False
    for j in range(n):
        if t - c[j] > max_age:
            for k in range(n):
                if k != j and adj[j, k]:
                    adj[j, k] = False
                    adj[k, j] = False
                    dropped = True
    n, _ = prune_all(g, n, t, max_age)
    if dropped:
        n = _remove_lonely(g, np.arange(n), n, n)
    return n


@numba.njit(cache=True)
def train_epoch(
    g: Graph,
    x: Floats,
    xx: Float64Array,
    labs: Idx,
    steps: Float64Array,
    order: Idx,
    start: int,
    n: int,
    t: int,
    params: Float64Array,
) -> tuple[
    int, int, int
]:  # pragma: no cover - compiled; checked by tests/affect/gwr/test_gwr_reference.py
    """Steps 1-4 of :mod:`affect.gwr` on ``x[i]`` for ``i`` in ``order[start:]``.

    Args:
        g: the network's arrays (see the module docstring), updated in place.
        x: samples ``(m, dim)``, of the weights' dtype.
        xx: ``|x|^2`` of each sample, float64.
        labs: a label per sample, or an empty array for unlabelled training.
        steps: ``steps[l]`` is added to the winner's histogram for label ``l`` (floored at 0).
        order: the epoch's sample order.
        start: position in ``order`` to start from.
        n, t: node count and step clock.
        params: :func:`kernel_params` of the network's config.

    Returns:
        ``(position, n, t)``: ``position == len(order)`` when the epoch is done; otherwise the
        step at ``position`` must insert a node into a full capacity: nothing of it has been
        done, and the caller grows the arrays and calls again from there.
    """
    W, h, c, adj, stamp, hist = g
    a_t, h_t, eps_b, mul_b, add_b = params[0], params[1], params[2], params[3], params[4]
    eps_n, mul_n, add_n, inc = params[5], params[6], params[7], params[8]
    max_nodes, max_age, aging = int(params[9]), int(params[10]), params[11]
    age_all = aging == 1.0
    per_call = aging == 2.0
    clocked = aging != 0.0  # 'all' and 'interaction' stamp edges with the clock t
    d = x.shape[1]
    cap = h.shape[0]
    labelled = labs.shape[0] > 0
    old = np.empty(cap, dtype=np.int64)
    one = np.empty(1, dtype=W.dtype)  # storing here rounds a float64 to the weights' dtype
    for pos in range(start, order.shape[0]):
        i = order[pos]
        xi = x[i]
        # 1. The two best nodes (first maxima, as argmax gives them) of w.x - |w|^2 / 2.
        b, s, top, second = -1, -1, -np.inf, -np.inf
        for j in range(n):
            v = _row_dot(W, j, xi, d) - 0.5 * W[j, d]
            if v > top:
                s, second = b, top
                b, top = j, v
            elif v > second:
                s, second = j, v
        d2 = xx[i] - 2.0 * top
        hb = h[b]
        if hb < h_t and n < max_nodes and math.exp(-math.sqrt(max(d2, 0.0))) < a_t:
            # 2. Insert r halfway between b and x, joined to b and s.
            if n == cap:
                return pos, n, t
            r = n
            for k in range(d):
                W[r, k] = (W[b, k] + xi[k]) * 0.5
            W[r, d] = _row_dot(W, r, W[r], d)
            h[r] = 1.0
            c[r] = t if per_call else 0  # 'interaction': the clock of the node's last win
            hist[r] = 0.0
            if labelled:
                hist[r, labs[i]] = inc
            adj[b, s] = adj[s, b] = False
            adj[b, r] = adj[r, b] = adj[s, r] = adj[r, s] = adj[r, r] = True
            if clocked:
                stamp[b, r] = stamp[r, b] = stamp[s, r] = stamp[r, s] = t
            else:
                stamp[b, r] = stamp[r, b] = c[b]
                stamp[s, r] = stamp[r, s] = c[s]
            stamp[r, r] = SELF_STAMP
            n += 1
        else:
            # 3. Refresh the edge b-s; move b and its neighbours toward x; habituate them.
            adj[b, s] = adj[s, b] = True
            stamp[b, s] = stamp[s, b] = t if clocked else c[b] + c[s]
            if per_call:
                c[b] = t
            for j in range(n):
                if not adj[b, j]:
                    continue
                if j == b:
                    one[0] = hb * eps_b
                    h[b] = hb * mul_b + add_b
                else:
                    hj = h[j]
                    one[0] = hj * eps_n
                    h[j] = hj * mul_n
                    h[j] = h[j] + add_n
                rate = one[0]
                for k in range(d):
                    W[j, k] += (xi[k] - W[j, k]) * rate
                W[j, d] = _row_dot(W, j, W[j], d)
            if labelled:
                row = steps[labs[i]]
                for k in range(hist.shape[1]):
                    hist[b, k] = max(hist[b, k] + row[k], 0.0)
        # 4. Age the edges: all of them (pruned after the epoch), b's (pruned now), or none
        # ('interaction': the caller ages them all once the interaction's epochs are done).
        if age_all:
            t += 1
        elif not clocked:
            n = _age_winner(g, b, n, max_age, old)
    if age_all:
        n, t = prune_all(g, n, t, max_age)
    return order.shape[0], n, t
