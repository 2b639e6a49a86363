"""Storage and graph bookkeeping of a GWR: nodes, edges, edge ages, capacity doubling.

Speed: the weight matrix carries ``|w|^2`` as an extra column, so ranking the nodes by distance
takes one dot product per node: ``w.x - |w|^2 / 2`` is largest at the nearest node, and
``|x - w_b|^2 = |x|^2 - 2 (w_b.x - |w_b|^2 / 2)``.
Edge ages are stamps: node ``i`` counts its wins ``c_i`` and edge ``i-j`` stores ``c_i + c_j``
at its last refresh, so its age is ``c_i + c_j - stamp_ij`` and ageing the winner's edges is one
counter increment (with ``edge_aging='all'`` the stamp is the step count and ageing is free;
with ``'interaction'`` it is the count of :meth:`~affect.gwr.GWR.partial_fit` calls).
Every node is marked as its own neighbour, so one pass over the winner's adjacency row visits the
winner and its neighbours. All arrays grow by capacity doubling.

:class:`GWRGraph` holds this state and keeps it consistent (inserting, moving and removing
nodes, ageing and pruning edges, the last two with the compiled functions of
:mod:`affect.gwr.kernels` that training uses); the learning rule itself is in :mod:`affect.gwr`.
"""

from __future__ import annotations

import numpy as np

from affect.gwr.config import GWRConfig
from affect.gwr.kernels import REBASE_AT, SELF_STAMP, Graph, prune_all, rebase_node

__all__ = ["REBASE_AT", "SELF_STAMP", "GWRGraph"]


class GWRGraph:
    """The state of a GWR network: node arrays and the edge graph (see the module docstring).

    Args:
        dim: input dimension.
        config: hyper-parameters (defaults: :class:`GWRConfig`).
        seed: seed or generator for the network's own random stream.
    """

    def __init__(
        self, dim: int, config: GWRConfig | None = None, seed: int | np.random.Generator = 0
    ) -> None:
        if isinstance(dim, bool) or not isinstance(dim, int | np.integer) or dim < 1:
            raise ValueError(f"GWR dim = {dim!r}: expected an integer >= 1")
        self.dim = int(dim)
        self.config = config if config is not None else GWRConfig()
        if not isinstance(self.config, GWRConfig):
            raise TypeError(f"GWR config: expected a GWRConfig, got {type(self.config).__name__}")
        if isinstance(seed, np.random.Generator):
            seed = int(seed.integers(2**63))
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self._dtype = np.dtype(self.config.dtype)
        # Per-node storage, preallocated to a capacity that doubles (see _allocate).
        self._n: int = 0
        self._t: int = 0  # the clock of edge_aging 'all' (steps) and 'interaction' (calls)
        self._W: np.ndarray  # (cap, dim + 1): weights, then |w|^2
        self._h: np.ndarray  # (cap,): firing counters
        self._c: np.ndarray  # (cap,) int32: wins, for edge ages
        self._adj: np.ndarray  # (cap, cap) bool: edges, and every node's self-loop marker
        self._stamp: np.ndarray  # (cap, cap) int32: c_i + c_j (or t) at an edge's refresh
        self._hist: np.ndarray  # (cap, num_labels): label histograms
        self._reset()

    # -------------------------------------------------------------------- graph bookkeeping

    def _reset(self) -> None:
        """Drop all nodes and shrink the storage to its starting capacity."""
        self._n = 0
        self._t = 0
        self._allocate(min(16, self.config.max_nodes))

    def _allocate(self, cap: int) -> None:
        """(Re)allocate every per-node array at capacity ``cap``, keeping the first ``_n`` nodes."""
        n, d, L = self._n, self.dim, self.config.num_labels
        W = np.zeros((cap, d + 1), dtype=self._dtype)
        h = np.ones(cap, dtype=self._dtype)
        c = np.zeros(cap, dtype=np.int32)
        adj = np.zeros((cap, cap), dtype=bool)
        stamp = np.zeros((cap, cap), dtype=np.int32)
        hist = np.zeros((cap, L), dtype=np.float64)
        if n:
            W[:n], h[:n], c[:n], hist[:n] = self._W[:n], self._h[:n], self._c[:n], self._hist[:n]
            adj[:n, :n], stamp[:n, :n] = self._adj[:n, :n], self._stamp[:n, :n]
        self._W, self._h, self._c, self._adj, self._stamp, self._hist = W, h, c, adj, stamp, hist

    def _grow(self) -> None:
        """Double the capacity (up to ``max_nodes``)."""
        self._allocate(min(2 * len(self._h), self.config.max_nodes))

    def _init_nodes(self, x: np.ndarray, lab: np.ndarray | None) -> None:
        """Start an empty network from two distinct random samples joined by an edge."""
        pick = self._rng.choice(len(x), size=2, replace=False)
        d = self.dim
        self._W[:2, :d] = x[pick]
        self._W[:2, d] = np.einsum("ij,ij->i", x[pick], x[pick])
        self._h[:2] = 1.0
        self._c[:2] = 0
        self._adj[:2, :2] = True
        self._stamp[:2, :2] = [[SELF_STAMP, 0], [0, SELF_STAMP]]
        self._hist[:2] = 0.0
        if lab is not None:
            self._hist[[0, 1], lab[pick]] = self.config.label_increment
        self._n = 2

    def _graph(self) -> Graph:
        """The arrays the compiled functions of :mod:`affect.gwr.kernels` take and change."""
        return self._W, self._h, self._c, self._adj, self._stamp, self._hist

    def _prune_all(self) -> None:
        """edge_aging='all', after an epoch: drop old edges, then lonely nodes (see
        :func:`affect.gwr.kernels.prune_all`; training runs it itself)."""
        self._n, self._t = prune_all(self._graph(), self._n, self._t, self.config.max_age)

    def _rebase(self, b: int, idx: np.ndarray | None = None) -> None:
        """Subtract node ``b``'s win counter from it and its edges' stamps (ages unchanged).

        ``idx`` (``b``'s neighbours) may be given but is not needed: the adjacency row is read.
        """
        rebase_node(self._graph(), b, self._n)

    @property
    def num_nodes(self) -> int:
        """Current number of nodes."""
        return self._n

    @property
    def weights(self) -> np.ndarray:
        """Copy of the node weights, shape ``(num_nodes, dim)``, in the normalised input space."""
        return self._W[: self._n, : self.dim].copy()

    @property
    def firing_counters(self) -> np.ndarray:
        """Copy of the habituating firing counters, in ``(1 - 1/kappa, 1]``."""
        return self._h[: self._n].copy()

    @property
    def label_histograms(self) -> np.ndarray:
        """Copy of the per-node label histograms, shape ``(num_nodes, num_labels)``."""
        return self._hist[: self._n].copy()

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Edges as ``(pairs, ages)``: pairs ``(E, 2)`` with ``i < j``, sorted; ages ``(E,)``."""
        n = self._n
        i, j = np.triu(self._adj[:n, :n], k=1).nonzero()
        if self.config.edge_aging != "winner":  # stamped with the clock (steps, interactions)
            ages = self._t - self._stamp[i, j].astype(np.int64)
        else:
            c = self._c.astype(np.int64)
            ages = c[i] + c[j] - self._stamp[i, j]
        return np.stack([i, j], axis=1).astype(np.int64), ages

    def __repr__(self) -> str:
        return f"GWR(dim={self.dim}, nodes={self._n}, edges={len(self.edges()[1])})"
