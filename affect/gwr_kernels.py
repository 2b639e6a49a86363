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
The storage is that of :mod:`affect.gwr_graph`, kept consistent by the compiled edge bookkeeping
of :mod:`affect.gwr_edges` (ageing, pruning, node removal); only growing the capacity is left to
the caller.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
import numpy.typing as npt

from affect.gwr_config import GWRConfig
from affect.gwr_edges import SELF_STAMP, age_winner, prune_all

__all__ = ["kernel_params", "train_epoch"]


def kernel_params(config: GWRConfig) -> npt.NDArray[np.float64]:
    """The ``params`` vector of :func:`train_epoch` for ``config``.

    Habituation ``h += tau (kappa (1 - h) - 1)`` is affine in ``h``: ``h * mul + add``. The
    neighbours' constants are rounded to the weights' dtype, as numpy rounds a Python scalar that
    multiplies a float32 array; the winner's are not (its update is scalar arithmetic).
    """
    cfg = config
    f = np.dtype(cfg.dtype).type
    return np.array(
        [
            cfg.activity_threshold,
            cfg.firing_threshold,
            cfg.epsilon_b,
            1.0 - cfg.tau_b * cfg.kappa,
            cfg.tau_b * (cfg.kappa - 1.0),
            f(cfg.epsilon_n),
            f(1.0 - cfg.tau_n * cfg.kappa),
            f(cfg.tau_n * (cfg.kappa - 1.0)),
            cfg.label_increment,
            cfg.max_nodes,
            cfg.max_age,
            cfg.edge_aging == "all",
        ],
        dtype=np.float64,
    )


Floats = npt.NDArray[np.floating]
Ints = npt.NDArray[np.int32]
Bools = npt.NDArray[np.bool_]


@numba.njit(cache=True, fastmath={"reassoc"})
def _row_dot(W: Floats, j: int, x: Floats, d: int) -> np.floating[Any]:  # pragma: no cover
    """``W[j, :d] . x[:d]``, summed in the weights' dtype in any order (so it vectorises)."""
    acc = W.dtype.type(0.0)
    for k in range(d):
        acc += W[j, k] * x[k]
    return acc


@numba.njit(cache=True)
def train_epoch(
    W: Floats,
    h: Floats,
    c: Ints,
    adj: Bools,
    stamp: Ints,
    hist: Floats,
    x: Floats,
    xx: npt.NDArray[np.float64],
    labs: npt.NDArray[np.int64],
    steps: npt.NDArray[np.float64],
    order: npt.NDArray[np.int64],
    start: int,
    n: int,
    t: int,
    params: npt.NDArray[np.float64],
) -> tuple[int, int, int]:  # pragma: no cover - compiled; checked by tests/test_gwr_reference.py
    """Steps 1-4 of :mod:`affect.gwr` on ``x[i]`` for ``i`` in ``order[start:]``.

    Args:
        W, h, c, adj, stamp, hist: the :class:`~affect.gwr_graph.GWRGraph` arrays, updated in
            place; their length is the capacity.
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
    a_t, h_t, eps_b, mul_b, add_b = params[0], params[1], params[2], params[3], params[4]
    eps_n, mul_n, add_n, inc = params[5], params[6], params[7], params[8]
    max_nodes, max_age, age_all = int(params[9]), int(params[10]), params[11] != 0.0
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
            c[r] = 0
            hist[r] = 0.0
            if labelled:
                hist[r, labs[i]] = inc
            adj[b, s] = adj[s, b] = False
            adj[b, r] = adj[r, b] = adj[s, r] = adj[r, s] = adj[r, r] = True
            if age_all:
                stamp[b, r] = stamp[r, b] = stamp[s, r] = stamp[r, s] = t
            else:
                stamp[b, r] = stamp[r, b] = c[b]
                stamp[s, r] = stamp[r, s] = c[s]
            stamp[r, r] = SELF_STAMP
            n += 1
        else:
            # 3. Refresh the edge b-s; move b and its neighbours toward x; habituate them.
            adj[b, s] = adj[s, b] = True
            stamp[b, s] = stamp[s, b] = t if age_all else c[b] + c[s]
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
        # 4. Age the edges: all of them (pruned after the epoch), or b's (pruned now).
        if age_all:
            t += 1
        else:
            n = age_winner(W, h, c, adj, stamp, hist, b, n, max_age, old)
    if age_all:
        n, t = prune_all(W, h, c, adj, stamp, hist, n, t, max_age)
    return order.shape[0], n, t
