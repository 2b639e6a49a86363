"""Compiled bookkeeping of a GWR's edge graph: ageing and pruning edges, removing nodes.

These operate in place on the arrays of :class:`affect.gwr_graph.GWRGraph` (whose docstring
describes them: weights ``W`` with a ``|w|^2`` column, firing counters ``h``, win counters ``c``,
adjacency ``adj`` with every node its own neighbour, edge ``stamp`` s, label histograms
``hist``), for the first ``n`` nodes. They are compiled with numba because the training loop of
:mod:`affect.gwr_kernels` calls them at every step; :class:`~affect.gwr_graph.GWRGraph` calls
the same functions, so there is one implementation of each rule.

Removal order matters for the result, and is that of the plain reference in
``tests/test_gwr_reference.py``: the edges first, then the nodes they leave without edges,
highest index first, the last node moving into each removed node's slot.
"""

from __future__ import annotations

import numba
import numpy as np
import numpy.typing as npt

__all__ = ["REBASE_AT", "SELF_STAMP", "age_winner", "prune_all", "rebase_node", "remove_node"]

SELF_STAMP = 2**30
"""Stamp of the self-loop marker: its "age" stays negative, so it is never pruned."""
REBASE_AT = 2**28
"""A win counter (or the step clock) is rebased here, so int32 stamps never overflow."""

Floats = npt.NDArray[np.floating]
Ints = npt.NDArray[np.int32]
Bools = npt.NDArray[np.bool_]


@numba.njit(cache=True)
def remove_node(
    W: Floats,
    h: Floats,
    c: Ints,
    adj: Bools,
    stamp: Ints,
    hist: Floats,
    j: int,
    n: int,
) -> int:  # pragma: no cover - compiled
    """Remove isolated node ``j`` of the ``n``; the last node moves into its slot.

    Returns:
        The new node count, ``n - 1``.
    """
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
def age_winner(
    W: Floats,
    h: Floats,
    c: Ints,
    adj: Bools,
    stamp: Ints,
    hist: Floats,
    b: int,
    n: int,
    max_age: int,
    old: npt.NDArray[np.int64],
) -> int:  # pragma: no cover - compiled
    """Age winner ``b``'s edges by one win; drop those older than ``max_age``, then lonely nodes.

    ``old`` is a work buffer of at least ``n`` entries. Without drops, a win counter that has
    reached :data:`REBASE_AT` is rebased (:func:`rebase_node`).

    Returns:
        The new node count.
    """
    cb = c[b] + 1
    c[b] = cb
    limit = cb - max_age
    k = 0
    for j in range(n):
        if adj[b, j] and stamp[b, j] - c[j] < limit:  # never b itself (its stamp is huge)
            old[k] = j
            k += 1
    if k:
        for q in range(k):
            adj[b, old[q]] = False
            adj[old[q], b] = False
        lonely = 0  # those left with only their self-loop marker, kept in old[:lonely]
        for q in range(k):
            degree = 0
            for i in range(n):
                degree += adj[old[q], i]
            if degree == 1:
                old[lonely] = old[q]
                lonely += 1
        for q in range(lonely - 1, -1, -1):  # highest index first
            n = remove_node(W, h, c, adj, stamp, hist, old[q], n)
    elif cb >= REBASE_AT:
        rebase_node(c, adj, stamp, b, n)
    return n


@numba.njit(cache=True)
def rebase_node(c: Ints, adj: Bools, stamp: Ints, b: int, n: int) -> None:  # pragma: no cover
    """Subtract node ``b``'s win counter from it and from its edges' stamps (ages unchanged)."""
    cb = c[b]
    for j in range(n):
        if adj[b, j] and j != b:
            stamp[b, j] -= cb
            stamp[j, b] -= cb
    c[b] = 0


@numba.njit(cache=True)
def prune_all(
    W: Floats,
    h: Floats,
    c: Ints,
    adj: Bools,
    stamp: Ints,
    hist: Floats,
    n: int,
    t: int,
    max_age: int,
) -> tuple[int, int]:  # pragma: no cover - compiled
    """``edge_aging='all'``, after an epoch: drop edges older than ``max_age``, then lonely nodes.

    Edge ``i-j`` is stamped with the step clock ``t`` at its last refresh, so its age is
    ``t - stamp``. A clock that has reached :data:`REBASE_AT` is then subtracted from it and
    from every edge's stamp (ages unchanged).

    Returns:
        ``(n, t)``: the new node count and clock.
    """
    limit = t - max_age
    dropped = False
    for i in range(n):
        for j in range(n):
            if adj[i, j] and stamp[i, j] < limit:  # never a self-loop marker
                adj[i, j] = False
                dropped = True
    if dropped:
        lonely = np.empty(n, dtype=np.int64)
        k = 0
        for i in range(n):
            degree = 0
            for j in range(n):
                degree += adj[i, j]
            if degree == 1:  # only its self-loop marker left
                lonely[k] = i
                k += 1
        for q in range(k - 1, -1, -1):
            n = remove_node(W, h, c, adj, stamp, hist, lonely[q], n)
    if t >= REBASE_AT:
        for i in range(n):
            for j in range(n):
                if adj[i, j] and i != j:
                    stamp[i, j] -= t
        t = 0
    return n, t
