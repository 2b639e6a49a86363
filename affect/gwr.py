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

Input scaling is described in :mod:`affect.gwr_inputs`, the storage that makes a step cheap in
:mod:`affect.gwr_graph`, and the save format in :mod:`affect.gwr_io`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt
from threadpoolctl import ThreadpoolController

from affect.gwr_config import GWRConfig
from affect.gwr_graph import REBASE_AT, SELF_STAMP
from affect.gwr_inputs import check_labels, preprocess
from affect.gwr_io import FORMAT, VERSION, GWRState

__all__ = ["FORMAT", "GWR", "VERSION", "GWRConfig"]

_QUERY_BLOCK = 2048  # samples per block in batch queries, bounding their temporary memory
_SMALL_NET = 64  # up to this many nodes, the two best are found in a Python list (faster)

# A winner's neighbourhood: its indices (itself included, sorted) as an array and as a list, the
# winner's position among them, then work buffers and views for the update (see _train): the
# weights, their first dim columns and |w|^2 column, the step, the rates as a column and for stores.
_Hood = tuple[
    np.ndarray, list[int], int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, Any
]


def _scalars(a: np.ndarray) -> Any:
    """A memoryview of ``a``: reads give Python scalars, stores round to ``a``'s dtype."""
    return a.data


def _neighbourhood(row: np.ndarray, b: int, dtype: np.dtype[Any], d: int) -> _Hood:
    """Node ``b``'s neighbourhood from its adjacency row (see ``_Hood``), with fresh buffers."""
    idx = row.nonzero()[0]
    k = len(idx)
    weights = np.empty((k, d + 1), dtype=dtype)
    rate = np.empty(k, dtype=dtype)
    return (
        idx,
        idx.tolist(),
        int(idx.searchsorted(b)),
        weights,
        weights[:, :d],
        weights[:, d],
        np.empty((k, d + 1), dtype=dtype),
        rate[:, None],
        _scalars(rate),
    )


@functools.cache
def _blas_threads() -> ThreadpoolController:
    """The BLAS thread controller, found once (finding the libraries takes about a millisecond)."""
    return ThreadpoolController()


class GWR(GWRState):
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
        super().__init__(dim, config, seed)
        cfg = self.config
        self._label_steps = np.full((cfg.num_labels, cfg.num_labels), -cfg.label_decrement)
        np.fill_diagonal(self._label_steps, cfg.label_increment)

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
        """Run the four steps of the module docstring on ``xa[i]`` for ``i`` in ``order``.

        A step on a small network costs its numpy calls (a microsecond or more each on a busy
        machine), not its arithmetic, so only the work over ``dim`` stays in numpy: the
        distances and the weight update, into buffers kept per winner (``hoods``) until an
        edge or node of its neighbourhood changes. The few scalars per neighbour (firing
        counters, learning rates, edge ages, label bins) are plain Python through memoryviews
        of the arrays. That is exact: a float32 product or sum of float32 values computed in
        float64 and stored as float32 (a memoryview store rounds to nearest) is the correctly
        rounded float32 result numpy gives; ``sc`` rounds the one intermediate that numpy
        rounds before the next operation. So results are those of the vectorised step.
        """
        cfg = self.config
        d = self.dim
        a_t, h_t, max_nodes, max_age = (
            cfg.activity_threshold,
            cfg.firing_threshold,
            cfg.max_nodes,
            cfg.max_age,
        )
        eps_b, inc = cfg.epsilon_b, cfg.label_increment
        # Habituation h += tau (kappa (1 - h) - 1) is affine in h: h' = h * mul + add.
        mul_b, add_b = 1.0 - cfg.tau_b * cfg.kappa, cfg.tau_b * (cfg.kappa - 1.0)
        # numpy takes a Python scalar with a float32 array as a float32: round them alike.
        f = self._dtype.type
        eps_n = float(f(cfg.epsilon_n))
        mul_n = float(f(1.0 - cfg.tau_n * cfg.kappa))
        add_n = float(f(cfg.tau_n * (cfg.kappa - 1.0)))
        sc = _scalars(np.empty(1, dtype=self._dtype))  # rounds a float to the dtype
        steps = self._label_steps.tolist()
        L = cfg.num_labels
        n = self._n
        W, h, c, adj, stamp, hist = self._W, self._h, self._c, self._adj, self._stamp, self._hist
        hm, cm = _scalars(h), _scalars(c)
        sm, histm = _scalars(stamp.reshape(-1)), _scalars(hist.reshape(-1))
        cap = len(h)
        Wv = W[:n]
        dot, vecdot, subtract, neg_inf = np.dot, np.vecdot, np.subtract, -np.inf
        age_all = cfg.edge_aging == "all"
        t = self._t
        hoods: dict[int, _Hood] = {}  # winner -> its neighbourhood, while its edges last
        for i in order:
            x = xa[i]
            v = dot(Wv, x)  # w.x - |w|^2 / 2 for every node
            if n <= _SMALL_NET:  # first maxima, as argmax gives them (float32 -> float exact)
                vl = v.tolist()
                top = max(vl)
                b = vl.index(top)
                vl[b] = neg_inf
                s = vl.index(max(vl))
            else:
                b = int(v.argmax())
                top = v.item(b)
                v[b] = neg_inf
                s = int(v.argmax())
            d2 = xx[i] - 2.0 * top
            hb = hm[b]
            if hb < h_t and n < max_nodes and math.exp(-math.sqrt(max(d2, 0.0))) < a_t:
                if n == cap:
                    self._n = n
                    self._grow()
                    W, h, c = self._W, self._h, self._c
                    adj, stamp, hist = self._adj, self._stamp, self._hist
                    hm, cm = _scalars(h), _scalars(c)
                    sm, histm = _scalars(stamp.reshape(-1)), _scalars(hist.reshape(-1))
                    cap = len(h)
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
                    stamp[b, r] = stamp[r, b] = cm[b]
                    stamp[s, r] = stamp[r, s] = cm[s]
                stamp[r, r] = SELF_STAMP
                n += 1
                Wv = W[:n]
                hoods.pop(b, None)
                hoods.pop(s, None)
                idx = adj[b].nonzero()[0]  # rows are all False beyond n
                nbrs = idx.tolist()
            else:
                if not adj.item(b, s):  # a new edge: b's and s's neighbourhoods change
                    adj[b, s] = adj[s, b] = True
                    hoods.pop(b, None)
                    hoods.pop(s, None)
                sm[b * cap + s] = sm[s * cap + b] = t if age_all else cm[b] + cm[s]
                hood = hoods.get(b)
                if hood is None:
                    hood = hoods[b] = _neighbourhood(adj[b], b, W.dtype, d)
                idx, nbrs, p, Wi, Wi_d, Wi_sq, step, rate_col, rm = hood
                # Learning rates and habituation of b and its neighbours (b is its own).
                for q, j in enumerate(nbrs):
                    hj = hm[j]
                    rm[q] = hj * eps_n
                    sc[0] = hj * mul_n
                    hm[j] = sc[0] + add_n
                rm[p] = hb * eps_b
                hm[b] = hb * mul_b + add_b
                W.take(idx, 0, out=Wi)
                subtract(x, Wi, out=step)
                step *= rate_col
                Wi += step
                vecdot(Wi_d, Wi_d, out=Wi_sq)
                W[idx] = Wi
                if labs is not None:  # bins += steps[label], floored at 0
                    o = b * L
                    for k, dk in enumerate(steps[labs[i]]):
                        histm[o + k] = max(histm[o + k] + dk, 0.0)
            if age_all:  # every edge ages: one more step (pruned after the epoch)
                t += 1
                continue
            # Age b's edges (one more win for b) and drop those now older than max_age.
            cb = cm[b] + 1
            cm[b] = cb
            o, limit = b * cap, cb - max_age
            old = [j for j in nbrs if sm[o + j] - cm[j] < limit]
            if old:
                self._n = n
                self._drop_edges(b, np.array(old, dtype=idx.dtype))
                n = self._n
                Wv = W[:n]
                hoods.clear()  # edges went, and nodes may have moved
            elif cb >= REBASE_AT:
                self._rebase(b, idx)
        self._n = n
        self._t = t

    # ----------------------------------------------------------------------------- queries

    def preprocess(self, X: npt.ArrayLike) -> np.ndarray:
        """Check samples and bring them into the network's input space.

        See :func:`affect.gwr_inputs.preprocess`; ``(dim,)`` is taken as one sample.

        Raises:
            ValueError: not numeric, wrong shape, NaN or infinite values, or (``normalize=False``)
                a row outside the unit ball.
        """
        return preprocess(X, self.dim, self.config.normalize, self._dtype)

    def _check_labels(self, labels: npt.ArrayLike | None, m: int) -> np.ndarray | None:
        return check_labels(labels, m, self.config.num_labels)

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
