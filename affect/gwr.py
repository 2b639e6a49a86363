"""Growing-When-Required network (Marsland, Shapiro and Nehmzow, 2002), vectorised over nodes.

One training step, for an input ``x`` with optional label ``l`` (this is the whole algorithm; the
plainly written reference in ``tests/test_gwr_reference.py`` follows it line by line):

1. Find the best and second-best matching nodes ``b`` and ``s`` (Euclidean distance) and the
   activity ``a = exp(-||x - w_b||)``.
2. If ``a < activity_threshold``, ``h_b < firing_threshold`` and the network has fewer than
   ``max_nodes`` nodes: insert ``r`` with ``w_r = (w_b + x) / 2``, ``h_r = 1`` and a label
   histogram holding ``label_increment`` at ``l``; connect ``r`` to ``b`` and to ``s`` (age 0) and
   remove the edge ``b-s``.
3. Otherwise: connect ``b-s`` (age 0, created if missing); move ``b`` and each neighbour ``n`` of
   ``b`` toward ``x``: ``w += eps * h * (x - w)`` (``epsilon_b`` for ``b``, ``epsilon_n`` for
   neighbours); habituate their firing counters, ``h += tau * (kappa * (1 - h) - 1)`` (``tau_b``,
   ``tau_n``); add ``label_increment`` to ``b``'s histogram at ``l`` and take
   ``label_decrement`` from its other bins, floored at 0.
4. Age the edges: with ``edge_aging='winner'`` (Marsland et al.) every edge of ``b`` by one,
   then remove edges older than ``max_age`` and the nodes they leave without edges (highest
   index first; the last node moves into a removed node's slot). With ``edge_aging='all'``
   (Parisi's gwr-tb) every edge by one, and that removal waits for the end of each epoch.

The label histograms never steer training; they only name the nodes (:meth:`GWR.node_labels`).

Input scaling: the activity ``exp(-distance)`` needs distances of order one, but raw 300-d CNN
features lie tens of units apart, where every activity is ~0 and the network would insert a node
for nearly every sample. So, with ``normalize=True`` (the default), every sample is scaled to unit
L2 norm (all-zero samples stay at the origin): distances are then at most 2 and activities lie in
``[exp(-2), 1]``. With ``normalize=False`` samples are used as given and must already lie in the
unit ball (norm <= 1, as the prototypes of a normalised network do); larger norms are an error.

Speed: distances to all nodes are one matrix-vector product. The weight matrix carries
``|w|^2`` as an extra column and the input a constant -1/2, so ``W @ [x, -1/2]`` is
``w.x - |w|^2 / 2``, largest at the nearest node, and ``|x - w_b|^2 = |x|^2 - 2 (W @ [x, -1/2])_b``.
Edge ages are stamps: node ``i`` counts its wins ``c_i`` and edge ``i-j`` stores ``c_i + c_j``
at its last refresh, so its age is ``c_i + c_j - stamp_ij`` and ageing the winner's edges is one
counter increment (with ``edge_aging='all'`` the stamp is the step count and ageing is free).
Every node is marked as its own neighbour, so the winner and its neighbours are moved by one
gather and one scatter. All arrays grow by capacity doubling.
"""

from __future__ import annotations

import functools
import json
import math
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from threadpoolctl import ThreadpoolController

from affect.emotions import NUM_EMOTIONS
from affect.io import SaveFileError, load_npz, save_npz

__all__ = ["GWR", "GWRConfig"]

FORMAT = "nicosim.gwr"
VERSION = 1
_NORM_TOLERANCE = 1e-4  # slack for float32 rounding when checking the unit-ball rule
_SELF_STAMP = 2**30  # stamp of the self-loop marker: its "age" stays negative
_REBASE_AT = 2**28  # a node's win counter is rebased here so int32 stamps never overflow
_QUERY_BLOCK = 2048  # samples per block in batch queries, bounding their temporary memory
_STATE_KEYS = {"config", "dim", "weights", "firing", "wins", "edges", "ages", "histograms", "rng"}


@functools.cache
def _blas_threads() -> ThreadpoolController:
    """The BLAS thread controller, found once (finding the libraries takes about a millisecond)."""
    return ThreadpoolController()


@dataclass(frozen=True)
class GWRConfig:
    """Hyper-parameters of a :class:`GWR`; defaults suit unit-normalised inputs."""

    activity_threshold: float = 0.85
    """a_T: insert a node when the winner's activity is below this (gwr-tb's demos: 0.85)."""
    firing_threshold: float = 0.1
    """h_T: ... and the winner's firing counter is below this (Marsland et al., 2002)."""
    epsilon_b: float = 0.1
    """Learning rate of the winner, scaled by its firing counter (Marsland et al., 2002)."""
    epsilon_n: float = 0.01
    """Learning rate of the winner's neighbours, scaled by theirs (Marsland et al., 2002)."""
    tau_b: float = 0.3
    """Habituation rate of the winner's firing counter (Parisi's gwr-tb)."""
    tau_n: float = 0.1
    """Habituation rate of the neighbours' firing counters (Parisi's gwr-tb)."""
    kappa: float = 1.05
    """Habituation gain; counters decay from 1 toward 1 - 1/kappa (Marsland et al., 2002)."""
    max_age: int = 50
    """Edges older than this are removed (the paper's Perception GWR: 50)."""
    max_nodes: int = 2000
    """Upper bound on the node count; memory is about 5 N^2 + 4 N (dim + 1) bytes at N nodes."""
    num_labels: int = NUM_EMOTIONS
    """Number of label classes of the node histograms (the five emotions by default)."""
    label_increment: float = 1.0
    """Added to a visited node's histogram bin of the sample's label (gwr-tb's a_inc)."""
    label_decrement: float = 0.1
    """Taken from the node's other bins, floored at 0 (gwr-tb's a_dec)."""
    normalize: bool = True
    """Scale samples to unit L2 norm; if False, samples must already lie in the unit ball."""
    shuffle: bool = True
    """Present each epoch's samples in a fresh random (seeded) order."""
    dtype: Literal["float32", "float64"] = "float32"
    """Floating type of weights and counters: float32 is fast, float64 exact."""
    edge_aging: Literal["winner", "all"] = "winner"
    """'winner': the winner's edges age each step, pruned at once (Marsland et al., 2002);
    'all': every edge ages each step, pruned after each epoch (Parisi's gwr-tb)."""

    def __post_init__(self) -> None:
        def check(ok: bool, name: str, expected: str) -> None:
            if not ok:
                raise ValueError(f"GWRConfig.{name} = {getattr(self, name)!r}: expected {expected}")

        def is_int(name: str) -> bool:
            value = getattr(self, name)
            return isinstance(value, int | np.integer) and not isinstance(value, bool)

        check(0.0 < self.activity_threshold <= 1.0, "activity_threshold", "a value in (0, 1]")
        check(0.0 < self.firing_threshold <= 1.0, "firing_threshold", "a value in (0, 1]")
        check(0.0 < self.epsilon_b <= 1.0, "epsilon_b", "a value in (0, 1]")
        check(0.0 <= self.epsilon_n <= 1.0, "epsilon_n", "a value in [0, 1]")
        check(self.kappa > 1.0, "kappa", "a value > 1")
        for name in ("tau_b", "tau_n"):
            tau = getattr(self, name)
            check(tau > 0.0 and tau * self.kappa <= 1.0, name, "a value in (0, 1 / kappa]")
        check(is_int("max_age") and 1 <= self.max_age <= 2**20, "max_age", "an int in [1, 2**20]")
        check(
            is_int("max_nodes") and 2 <= self.max_nodes <= 2**20,
            "max_nodes",
            "an int in [2, 2**20]",
        )
        check(is_int("num_labels") and self.num_labels >= 1, "num_labels", "an int >= 1")
        check(self.label_increment > 0.0, "label_increment", "a value > 0")
        check(self.label_decrement >= 0.0, "label_decrement", "a value >= 0")
        check(isinstance(self.normalize, bool), "normalize", "a bool")
        check(isinstance(self.shuffle, bool), "shuffle", "a bool")
        check(self.dtype in ("float32", "float64"), "dtype", "'float32' or 'float64'")
        check(self.edge_aging in ("winner", "all"), "edge_aging", "'winner' or 'all'")


class GWR:
    """A Growing-When-Required network with per-node label histograms.

    Args:
        dim: input dimension.
        config: hyper-parameters (defaults: :class:`GWRConfig`).
        seed: seed or generator for the two initial nodes and the epoch orders; a generator is
            drawn from once, so the network owns its random stream (and saves it with itself).

    Example:
        >>> net = GWR(300, seed=0).fit(features, labels, epochs=50)
        >>> net.predict(features[:3]), net.affect_vector()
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
        cfg = self.config
        self._label_steps = np.full((cfg.num_labels, cfg.num_labels), -cfg.label_decrement)
        np.fill_diagonal(self._label_steps, cfg.label_increment)
        # Per-node storage, preallocated to a capacity that doubles (see _allocate).
        self._n: int = 0
        self._t: int = 0  # steps taken, the clock of edge_aging='all'
        self._W: np.ndarray  # (cap, dim + 1): weights, then |w|^2
        self._h: np.ndarray  # (cap,): firing counters
        self._c: np.ndarray  # (cap,) int32: wins, for edge ages
        self._adj: np.ndarray  # (cap, cap) bool: edges, and every node's self-loop marker
        self._stamp: np.ndarray  # (cap, cap) int32: c_i + c_j (or t) at an edge's refresh
        self._hist: np.ndarray  # (cap, num_labels): label histograms
        self._reset()

    # ----------------------------------------------------------------------------- training

    def fit(self, X: npt.ArrayLike, labels: npt.ArrayLike | None = None, epochs: int = 50) -> GWR:
        """Forget all nodes, then train on ``X`` for ``epochs`` epochs (see :meth:`partial_fit`).

        The default of 50 epochs is the paper's, for all three of its networks. The random
        stream is not rewound: a second ``fit`` of the same object draws fresh numbers.
        """
        self._reset()
        return self.partial_fit(X, labels, epochs)

    def partial_fit(
        self, X: npt.ArrayLike, labels: npt.ArrayLike | None = None, epochs: int = 1
    ) -> GWR:
        """Continue training on ``X`` for ``epochs`` epochs.

        An empty network first takes two distinct random samples as nodes, joined by an edge.

        Args:
            X: samples, shape ``(m, dim)``, scaled as the module docstring says.
            labels: optional int labels in ``[0, num_labels)``, one per sample; they only feed
                the node histograms (training itself is unsupervised).
            epochs: passes over ``X``.

        Raises:
            ValueError: bad shapes, non-finite values, labels out of range, inputs outside the
                unit ball with ``normalize=False``, an empty network given fewer than 2 samples.
        """
        if isinstance(epochs, bool) or not isinstance(epochs, int | np.integer) or epochs < 0:
            raise ValueError(f"epochs = {epochs!r}: expected an integer >= 0")
        x = self.preprocess(X)
        lab = self._check_labels(labels, len(x))
        if self._n == 0:
            if len(x) < 2:
                raise ValueError(f"an empty GWR needs at least 2 samples to start, got {len(x)}")
            self._init_nodes(x, lab)
        # Augmented inputs [x, -1/2]: W @ xa is w.x - |w|^2 / 2, as W's last column is |w|^2.
        xa = np.full((len(x), self.dim + 1), -0.5, dtype=self._dtype)
        xa[:, : self.dim] = x
        xx = np.einsum("ij,ij->i", x, x, dtype=np.float64).tolist()
        labs = None if lab is None else lab.tolist()
        # Each step's products are small and sequential: a second BLAS thread only adds hand-off
        # latency (and, on a busy machine, waits of milliseconds), so training uses one.
        with _blas_threads().limit(limits=1, user_api="blas"):
            for _ in range(int(epochs)):
                shuffle = self.config.shuffle
                order = self._rng.permutation(len(x)).tolist() if shuffle else range(len(x))
                self._train(xa, xx, labs, order)
                if self.config.edge_aging == "all":
                    self._prune_all()
        return self

    def _train(
        self, xa: np.ndarray, xx: list[float], labs: list[int] | None, order: Iterable[int]
    ) -> None:
        """Run the four steps of the module docstring on ``xa[i]`` for ``i`` in ``order``."""
        cfg = self.config
        d = self.dim
        a_t, h_t, max_nodes, max_age = (
            cfg.activity_threshold,
            cfg.firing_threshold,
            cfg.max_nodes,
            cfg.max_age,
        )
        eps_b, eps_n, inc = cfg.epsilon_b, cfg.epsilon_n, cfg.label_increment
        # Habituation h += tau (kappa (1 - h) - 1) is affine in h: h' = h * mul + add.
        mul_b, add_b = 1.0 - cfg.tau_b * cfg.kappa, cfg.tau_b * (cfg.kappa - 1.0)
        mul_n, add_n = 1.0 - cfg.tau_n * cfg.kappa, cfg.tau_n * (cfg.kappa - 1.0)
        steps = self._label_steps
        n = self._n
        W, h, c, adj, stamp, hist = self._W, self._h, self._c, self._adj, self._stamp, self._hist
        Wv = W[:n]
        dot, vecdot, count_nonzero, neg_inf = np.dot, np.vecdot, np.count_nonzero, -np.inf
        age_all = cfg.edge_aging == "all"
        t = self._t
        for i in order:
            x = xa[i]
            v = dot(Wv, x)  # w.x - |w|^2 / 2 for every node
            b = int(v.argmax())
            d2 = xx[i] - 2.0 * v.item(b)
            v[b] = neg_inf
            s = int(v.argmax())
            hb = h.item(b)
            if hb < h_t and n < max_nodes and math.exp(-math.sqrt(max(d2, 0.0))) < a_t:
                if n == len(h):
                    self._n = n
                    self._grow()
                    W, h, c = self._W, self._h, self._c
                    adj, stamp, hist = self._adj, self._stamp, self._hist
                r = n
                wr = W[r]
                np.add(W[b], x, out=wr)
                wr *= 0.5
                wr[d] = float(wr[:d] @ wr[:d])
                h[r] = 1.0
                c[r] = 0
                hist[r] = 0.0
                if labs is not None:
                    hist[r, labs[i]] = inc
                adj[b, s] = adj[s, b] = False
                adj[b, r] = adj[r, b] = adj[s, r] = adj[r, s] = adj[r, r] = True
                if age_all:
                    stamp[b, r] = stamp[r, b] = stamp[s, r] = stamp[r, s] = t
                else:
                    stamp[b, r] = stamp[r, b] = c.item(b)
                    stamp[s, r] = stamp[r, s] = c.item(s)
                stamp[r, r] = _SELF_STAMP
                n += 1
                Wv = W[:n]
                idx = adj[b].nonzero()[0]  # rows are all False beyond n
            else:
                adj[b, s] = adj[s, b] = True
                stamp[b, s] = stamp[s, b] = t if age_all else c.item(b) + c.item(s)
                # b is marked as its own neighbour, so idx holds b and its neighbours, sorted.
                idx = adj[b].nonzero()[0]
                p = int(idx.searchsorted(b))
                Wi = W.take(idx, 0)
                hi = h.take(idx)
                rate = hi * eps_n
                rate[p] = hb * eps_b
                Wi += (x - Wi) * rate[:, None]
                vecdot(Wi[:, :d], Wi[:, :d], out=Wi[:, d])
                W[idx] = Wi
                hi *= mul_n
                hi += add_n
                hi[p] = hb * mul_b + add_b
                h[idx] = hi
                if labs is not None:
                    row = hist[b]
                    row += steps[labs[i]]
                    np.maximum(row, 0.0, out=row)
            if age_all:  # every edge ages: one more step (pruned after the epoch)
                t += 1
                continue
            # Age b's edges (one more win for b) and drop those now older than max_age.
            cb = c.item(b) + 1
            c[b] = cb
            old = stamp[b].take(idx) - c.take(idx) < cb - max_age
            if count_nonzero(old):
                self._n = n
                self._drop_edges(b, idx[old])
                n = self._n
                Wv = W[:n]
            elif cb >= _REBASE_AT:
                self._rebase(b, idx)
        self._n = n
        self._t = t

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
        self._stamp[:2, :2] = [[_SELF_STAMP, 0], [0, _SELF_STAMP]]
        self._hist[:2] = 0.0
        if lab is not None:
            self._hist[[0, 1], lab[pick]] = self.config.label_increment
        self._n = 2

    def _drop_edges(self, b: int, others: np.ndarray) -> None:
        """Remove the edges ``b-j`` for ``j`` in ``others``, then the nodes left without edges."""
        adj = self._adj
        adj[b, others] = False
        adj[others, b] = False
        lonely = others[adj[others, : self._n].sum(axis=1) == 1]  # only the self-loop left
        for j in sorted(lonely.tolist(), reverse=True):
            self._remove_node(j)

    def _remove_node(self, j: int) -> None:
        """Remove isolated node ``j``; the last node moves into its slot."""
        last = self._n - 1
        adj, stamp = self._adj, self._stamp
        if j != last:
            for arr in (self._W, self._h, self._c, self._hist):
                arr[j] = arr[last]
            for mat in (adj, stamp):
                mat[j, : last + 1] = mat[last, : last + 1]
                mat[: last + 1, j] = mat[: last + 1, last]
            adj[j, j], stamp[j, j] = True, _SELF_STAMP
        adj[last, : last + 1] = False
        adj[: last + 1, last] = False
        self._n = last

    def _prune_all(self) -> None:
        """edge_aging='all', after an epoch: drop edges older than max_age, then lonely nodes."""
        n = self._n
        adj, stamp = self._adj[:n, :n], self._stamp[:n, :n]
        old = adj & (stamp < self._t - self.config.max_age)  # self-loops are never old
        if old.any():
            adj[old] = False
            lonely = np.flatnonzero(adj.sum(axis=1) == 1)
            for j in lonely[::-1].tolist():
                self._remove_node(j)
        if self._t >= _REBASE_AT:  # keep int32 stamps far from overflow; ages unchanged
            n = self._n
            edges = self._adj[:n, :n] & (self._stamp[:n, :n] != _SELF_STAMP)
            self._stamp[:n, :n][edges] -= self._t
            self._t = 0

    def _rebase(self, b: int, idx: np.ndarray) -> None:
        """Subtract node ``b``'s win counter from it and its edges' stamps (ages unchanged)."""
        others = idx[idx != b]
        cb = self._c[b]
        self._stamp[b, others] -= cb
        self._stamp[others, b] -= cb
        self._c[b] = 0

    # ----------------------------------------------------------------------------- queries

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
        if self.config.edge_aging == "all":
            ages = self._t - self._stamp[i, j].astype(np.int64)
        else:
            c = self._c.astype(np.int64)
            ages = c[i] + c[j] - self._stamp[i, j]
        return np.stack([i, j], axis=1).astype(np.int64), ages

    def preprocess(self, X: npt.ArrayLike) -> np.ndarray:
        """Check samples and bring them into the network's input space (see the module doc).

        Args:
            X: shape ``(m, dim)``, or ``(dim,)`` for one sample.

        Returns:
            Array ``(m, dim)`` of the network's dtype: unit-norm rows if ``normalize``, else ``X``.

        Raises:
            ValueError: not numeric, wrong shape, NaN or infinite values, or (``normalize=False``)
                a row outside the unit ball.
        """
        x = np.asarray(X)
        if x.dtype.kind not in "biuf":
            raise ValueError(f"GWR inputs: expected a numeric array, got dtype {x.dtype}")
        if x.ndim == 1:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.dim:
            raise ValueError(
                f"GWR inputs: expected shape (m, {self.dim}) or ({self.dim},), got {np.shape(X)}"
            )
        x = x.astype(np.float64)
        bad = ~np.isfinite(x)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise ValueError(
                f"GWR inputs: {int(bad.sum())} NaN or infinite values, the first at row {row}, "
                f"column {col}"
            )
        norms = np.sqrt(np.einsum("ij,ij->i", x, x))
        if self.config.normalize:
            x = x / np.where(norms > 0.0, norms, 1.0)[:, None]
        elif len(x) and norms.max() > 1.0 + _NORM_TOLERANCE:
            row = int(norms.argmax())
            raise ValueError(
                f"GWR inputs: row {row} has L2 norm {norms[row]:.4g} > 1, but normalize=False "
                "expects samples in the unit ball (activity exp(-distance) saturates on unscaled "
                "features); scale them or use GWRConfig(normalize=True)"
            )
        return x.astype(self._dtype)

    def _check_labels(self, labels: npt.ArrayLike | None, m: int) -> np.ndarray | None:
        if labels is None:
            return None
        lab = np.asarray(labels)
        if lab.shape != (m,):
            raise ValueError(f"GWR labels: expected shape ({m},), one per sample, got {lab.shape}")
        if m and lab.dtype.kind not in "iu":
            raise ValueError(f"GWR labels: expected integers, got dtype {lab.dtype}")
        L = self.config.num_labels
        out = (lab < 0) | (lab >= L)
        if out.any():
            k = int(out.argmax())
            raise ValueError(f"GWR labels: label {lab[k]} at index {k} is outside 0..{L - 1}")
        return lab.astype(np.int64)

    def best_matching_units(self, X: npt.ArrayLike, k: int = 2) -> tuple[np.ndarray, np.ndarray]:
        """The ``k`` nearest nodes of each sample, nearest first.

        Returns:
            ``(indices, distances)``, each of shape ``(m, k)``; distances are Euclidean, float64.

        Raises:
            ValueError: bad samples (see :meth:`preprocess`), or ``k`` not in ``1..num_nodes``.
        """
        if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 1 <= k <= self._n:
            raise ValueError(f"best_matching_units k = {k!r}: expected 1..{self._n} (node count)")
        x = self.preprocess(X).astype(np.float64)
        w = self._W[: self._n, : self.dim].astype(np.float64)
        ww = np.einsum("ij,ij->i", w, w)
        index = np.empty((len(x), k), dtype=np.int64)
        dist = np.empty((len(x), k), dtype=np.float64)
        for lo in range(0, len(x), _QUERY_BLOCK):
            xb = x[lo : lo + _QUERY_BLOCK]
            d2 = ww[None, :] - 2.0 * (xb @ w.T)  # |x - w|^2 - |x|^2: same order
            part = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < self._n else None
            cand = part if part is not None else np.broadcast_to(np.arange(k), (len(xb), k))
            # Exact distances of the candidates, then sort them.
            exact = np.sqrt(((xb[:, None, :] - w[cand]) ** 2).sum(axis=2))
            order = np.argsort(exact, axis=1, kind="stable")
            index[lo : lo + len(xb)] = np.take_along_axis(cand, order, axis=1)
            dist[lo : lo + len(xb)] = np.take_along_axis(exact, order, axis=1)
        return index, dist

    def node_labels(self) -> np.ndarray:
        """Label of each node: the largest bin of its histogram (lowest label on ties), or -1
        for a node whose histogram is empty (it never saw a labelled sample)."""
        hist = self._hist[: self._n]
        labels = hist.argmax(axis=1)
        labels[hist.max(axis=1, initial=0.0) <= 0.0] = -1
        return labels.astype(np.int64)

    def predict(self, X: npt.ArrayLike) -> np.ndarray:
        """Label of each sample's best-matching node (-1 where that node is unlabelled)."""
        return self.node_labels()[self.best_matching_units(X, k=1)[0][:, 0]]

    def quantization_error(self, X: npt.ArrayLike) -> float:
        """Mean distance from each sample to its best-matching node."""
        return float(self.best_matching_units(X, k=1)[1].mean())

    def affect_vector(self) -> np.ndarray:
        """Fraction of the labelled nodes per label, shape ``(num_labels,)``, summing to 1.

        With the five emotions this is the paper's affect vector, in the order of
        :data:`affect.emotions.EMOTIONS`. A network with no labelled node (empty, or trained
        without labels) gives the all-zero vector.
        """
        labels = self.node_labels()
        counts = np.bincount(labels[labels >= 0], minlength=self.config.num_labels)
        total = counts.sum()
        return counts / total if total else np.zeros(self.config.num_labels)

    def __repr__(self) -> str:
        return f"GWR(dim={self.dim}, nodes={self._n}, edges={len(self.edges()[1])})"

    # ------------------------------------------------------------------------ persistence

    def save(self, path: str | os.PathLike[str]) -> None:
        """Atomically write the network, with its random stream, to an ``.npz`` file."""
        save_npz(path, FORMAT, VERSION, self.state_arrays())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> GWR:
        """Read a network written by :meth:`save`.

        Raises:
            SaveFileError: missing, truncated, corrupt or inconsistent file, or another version.
        """
        return cls.from_state_arrays(load_npz(path, FORMAT, VERSION), source=str(path))

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The whole state as plain arrays (no objects), for embedding in another archive."""
        pairs, ages = self.edges()
        n = self._n
        return {
            "config": np.array(json.dumps(asdict(self.config))),
            "dim": np.array(self.dim, dtype=np.int64),
            "weights": self._W[:n, : self.dim].copy(),
            "firing": self._h[:n].copy(),
            "wins": self._c[:n].astype(np.int64),
            "edges": pairs,
            "ages": ages,
            "histograms": self._hist[:n].copy(),
            "rng": np.array(json.dumps(self._rng.bit_generator.state)),
        }

    @classmethod
    def from_state_arrays(cls, arrays: dict[str, np.ndarray], source: str = "GWR state") -> GWR:
        """Rebuild a network from :meth:`state_arrays`, checking every array.

        Raises:
            SaveFileError: a missing or inconsistent array; the message names ``source``.
        """
        missing = sorted(_STATE_KEYS - set(arrays))
        if missing:
            raise SaveFileError(f"{source}: not a valid {FORMAT} state (missing {missing})")
        try:
            return cls._from_arrays(arrays)
        except (ValueError, TypeError) as exc:
            raise SaveFileError(f"{source}: not a valid {FORMAT} state ({exc})") from exc

    @classmethod
    def _from_arrays(cls, data: dict[str, np.ndarray]) -> GWR:
        def field(name: str, shape: tuple[int, ...], kind: str) -> np.ndarray:
            arr = data[name]
            if arr.shape != shape or arr.dtype.kind not in kind:
                raise ValueError(
                    f"{name!r} has shape {arr.shape} and dtype {arr.dtype}, "
                    f"expected shape {shape} and kind {kind!r}"
                )
            if arr.dtype.kind == "f" and not np.isfinite(arr).all():
                raise ValueError(f"{name!r} holds NaN or infinite values")
            return arr

        raw: dict[str, Any] = json.loads(str(data["config"]))
        known = {f.name for f in fields(GWRConfig)}
        if not isinstance(raw, dict) or set(raw) - known:
            raise ValueError(f"unknown config entries {sorted(set(raw) - known)}")
        net = cls(int(field("dim", (), "iu")), GWRConfig(**raw))
        d, L = net.dim, net.config.num_labels
        w = data["weights"]
        n = w.shape[0] if w.ndim == 2 else -1
        w = field("weights", (n, d), "f")
        if n == 1 or n > net.config.max_nodes:
            raise ValueError(f"{n} nodes; expected 0 or 2..max_nodes={net.config.max_nodes}")
        h = field("firing", (n,), "f")
        wins = field("wins", (n,), "iu")
        pairs = data["edges"]
        pairs = field("edges", (len(pairs), 2) if pairs.ndim == 2 else (-1, 2), "iu")
        ages = field("ages", (len(pairs),), "iu")
        hist = field("histograms", (n, L), "f")
        norms = np.sqrt(np.einsum("ij,ij->i", w.astype(np.float64), w.astype(np.float64)))
        if n and norms.max() > 1.0 + _NORM_TOLERANCE:
            raise ValueError("weights outside the unit ball")
        if ((h <= 0.0) | (h > 1.0)).any() or (hist < 0.0).any():
            raise ValueError("firing counters outside (0, 1] or negative histogram bins")
        if (wins < 0).any() or (wins >= _REBASE_AT).any():
            raise ValueError(f"win counters outside 0..{_REBASE_AT - 1}")
        i, j = pairs.T.astype(np.int64) if len(pairs) else (np.zeros(0, int), np.zeros(0, int))
        if ((i < 0) | (i >= j) | (j >= n)).any() or len(np.unique(i * n + j)) != len(i):
            raise ValueError("edges must be unique pairs i < j of node indices")
        if (ages < 0).any() or (ages > net.config.max_age).any():
            raise ValueError(f"edge ages outside 0..max_age={net.config.max_age}")
        degree = np.bincount(np.concatenate([i, j]), minlength=n)
        if (degree == 0).any():
            raise ValueError("a node without edges (the network never keeps one)")
        state = json.loads(str(data["rng"]))
        if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
            raise ValueError("random state is not a PCG64 state")
        net._rng.bit_generator.state = state
        net._n = 0
        net._allocate(max(min(16, net.config.max_nodes), n))
        net._n = n
        net._W[:n, :d] = w
        net._W[:n, d] = np.einsum("ij,ij->i", net._W[:n, :d], net._W[:n, :d])
        net._h[:n], net._c[:n], net._hist[:n] = h, wins, hist
        net._adj[np.arange(n), np.arange(n)] = True
        net._stamp[np.arange(n), np.arange(n)] = _SELF_STAMP
        net._adj[i, j] = net._adj[j, i] = True
        if net.config.edge_aging == "all":  # the clock restarts at 0: stamps are -age
            net._stamp[i, j] = net._stamp[j, i] = -ages
        else:
            net._stamp[i, j] = net._stamp[j, i] = wins[i] + wins[j] - ages
        return net
