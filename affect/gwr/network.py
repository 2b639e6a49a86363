"""The :class:`GWR` network: training, queries, labels (the algorithm: :mod:`affect.gwr`)."""

from __future__ import annotations

import contextlib
import functools

import numpy as np
import numpy.typing as npt
from threadpoolctl import ThreadpoolController

from affect.gwr.config import GWRConfig
from affect.gwr.inputs import check_labels, preprocess
from affect.gwr.io import FORMAT, VERSION, GWRState
from affect.gwr.kernels import kernel_params, prune_interaction, train_epoch

__all__ = ["FORMAT", "GWR", "VERSION", "GWRConfig", "small_product"]

_QUERY_BLOCK = 2048  # samples per block in batch queries, bounding their temporary memory
# Queries of fewer multiply-adds (a few milliseconds on one core) run BLAS on one thread: handing
# a small product to a second thread costs more than it saves, and far more on a busy machine.
_ONE_THREAD_WORK = 1 << 24


@functools.cache
def _blas_threads() -> ThreadpoolController:
    """The BLAS thread controller, found once (finding the libraries takes about a millisecond)."""
    return ThreadpoolController()


def small_product(work: int) -> contextlib.AbstractContextManager[object]:
    """BLAS held to one thread while a product of ``work`` multiply-adds runs, if it is small
    (see ``_ONE_THREAD_WORK``); otherwise nothing changes."""
    if work < _ONE_THREAD_WORK:
        return _blas_threads().limit(limits=1, user_api="blas")
    return contextlib.nullcontext()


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
        self._kernel_params = kernel_params(cfg)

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
        x = np.ascontiguousarray(x)  # the kernel is compiled for C-ordered arrays
        xx = np.einsum("ij,ij->i", x, x, dtype=np.float64)
        labs = np.zeros(0, dtype=np.int64) if lab is None else lab
        for _ in range(int(epochs)):
            if self.config.shuffle:
                order = self._rng.permutation(len(x)).astype(np.int64, copy=False)
            else:
                order = np.arange(len(x), dtype=np.int64)
            self._train(x, xx, labs, order)
        if self.config.edge_aging == "interaction" and epochs:
            # The call was one interaction: everything ages once, and what is old goes.
            self._t += 1
            self._n = prune_interaction(self._graph(), self._n, self._t, self.config.max_age)
        return self

    def _train(self, x: np.ndarray, xx: np.ndarray, labs: np.ndarray, order: np.ndarray) -> None:
        """Run the four steps of the module docstring on ``x[i]`` for ``i`` in ``order``.

        ``xx`` holds each ``|x[i]|^2`` and ``labs`` the labels (empty for unlabelled samples).

        The steps run compiled (:func:`affect.gwr.kernels.train_epoch`); it returns early only
        when a node must be inserted into full storage, which is grown here before going on.
        """
        pos, end = 0, len(order)
        while True:
            pos, self._n, self._t = train_epoch(
                self._graph(),
                x,
                xx,
                labs,
                self._label_steps,
                order,
                pos,
                self._n,
                self._t,
                self._kernel_params,
            )
            if pos == end:
                return
            self._grow()

    # ----------------------------------------------------------------------------- queries

    def preprocess(self, X: npt.ArrayLike) -> np.ndarray:
        """Check samples and bring them into the network's input space.

        See :func:`affect.gwr.inputs.preprocess`; ``(dim,)`` is taken as one sample.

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
        with small_product(len(x) * self._n * self.dim):
            for lo in range(0, len(x), _QUERY_BLOCK):
                self._query_block(x[lo : lo + _QUERY_BLOCK], w, ww, index[lo:], dist[lo:])
        return index, dist

    def _query_block(
        self, xb: np.ndarray, w: np.ndarray, ww: np.ndarray, index: np.ndarray, dist: np.ndarray
    ) -> None:
        """:meth:`best_matching_units` of the samples ``xb`` into the first rows of the outputs."""
        k = index.shape[1]
        d2 = ww[None, :] - 2.0 * (xb @ w.T)  # |x - w|^2 - |x|^2: same order
        part = np.argpartition(d2, k - 1, axis=1)[:, :k] if k < self._n else None
        cand = part if part is not None else np.broadcast_to(np.arange(k), (len(xb), k))
        # Exact distances of the candidates, then sort them.
        exact = np.sqrt(((xb[:, None, :] - w[cand]) ** 2).sum(axis=2))
        order = np.argsort(exact, axis=1, kind="stable")
        index[: len(xb)] = np.take_along_axis(cand, order, axis=1)
        dist[: len(xb)] = np.take_along_axis(exact, order, axis=1)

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

    def label_mass(self) -> np.ndarray:
        """Each label's share of the mass in all the nodes' histograms, shape ``(num_labels,)``.

        A node's histogram gains ``label_increment`` for the label of every sample it wins (and
        loses ``label_decrement`` for the others), so this counts how often each label was
        presented, where :meth:`affect_vector` counts how much of the input space each covers:
        a label shown five times as often over the same region has about five times the mass,
        but no more nodes. All zero for a network without labelled nodes.
        """
        mass = self._hist[: self._n].sum(axis=0)
        total = float(mass.sum())
        return mass / total if total > 0.0 else np.zeros(self.config.num_labels)
