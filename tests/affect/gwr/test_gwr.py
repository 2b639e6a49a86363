"""affect.gwr on real data (scikit-learn's handwritten digits), its bounds, and its bad inputs."""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest
from sklearn.datasets import load_digits
from sklearn.model_selection import train_test_split

from affect.gwr import GWR, GWRConfig
from affect.gwr.kernels import REBASE_AT, SELF_STAMP

DIGITS = GWRConfig(num_labels=10)


@pytest.fixture(scope="module")
def digits() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    x, y = load_digits(return_X_y=True)
    x_train, x_test, y_train, y_test = train_test_split(
        x, y, test_size=0.3, random_state=0, stratify=y
    )
    return x_train, x_test, y_train, y_test


@pytest.fixture(scope="module")
def trained(digits: tuple[np.ndarray, ...]) -> GWR:
    x_train, _, y_train, _ = digits
    return GWR(64, DIGITS, seed=0).fit(x_train, y_train, epochs=5)


def _state(net: GWR) -> tuple[np.ndarray, ...]:
    pairs, ages = net.edges()
    return net.weights, net.firing_counters, net.label_histograms, pairs, ages


def _assert_same_state(a: GWR, b: GWR) -> None:
    for x, y in zip(_state(a), _state(b), strict=True):
        np.testing.assert_array_equal(x, y)


# ------------------------------------------------------------------------------- real data


def test_digits_held_out_accuracy(digits: tuple[np.ndarray, ...], trained: GWR) -> None:
    _, x_test, _, y_test = digits
    accuracy = float((trained.predict(x_test) == y_test).mean())
    assert accuracy >= 0.9, accuracy
    assert (trained.node_labels() >= 0).all()  # every node saw a labelled sample


def test_quantization_error_falls_with_epochs(digits: tuple[np.ndarray, ...]) -> None:
    x_train, x_test, y_train, _ = digits
    net = GWR(64, DIGITS, seed=1)
    errors = []
    for epochs in (1, 1, 2, 4):  # checkpoints after 1, 2, 4 and 8 epochs
        net.partial_fit(x_train, y_train, epochs=epochs)
        errors.append(net.quantization_error(x_train))
    assert all(later < earlier for earlier, later in itertools.pairwise(errors)), errors
    assert errors[-1] < 0.9 * errors[0], errors
    assert net.quantization_error(x_test) < 0.5  # unit-norm digits: far below the radius 1


def test_node_count_never_exceeds_the_bound(digits: tuple[np.ndarray, ...]) -> None:
    x_train, _, y_train, _ = digits
    cfg = GWRConfig(num_labels=10, max_nodes=60)
    net = GWR(64, cfg, seed=0)
    sizes = []
    for start in range(0, len(x_train), 100):
        net.partial_fit(x_train[start : start + 100], y_train[start : start + 100], epochs=2)
        sizes.append(net.num_nodes)
    assert max(sizes) == cfg.max_nodes  # reached, never passed
    assert net.weights.shape == (cfg.max_nodes, 64)
    assert net._h.shape[0] <= cfg.max_nodes  # storage grows only up to the bound


def test_same_seed_same_network(digits: tuple[np.ndarray, ...]) -> None:
    x_train, _, y_train, _ = digits
    a = GWR(64, DIGITS, seed=7).fit(x_train[:500], y_train[:500], epochs=2)
    b = GWR(64, DIGITS, seed=7).fit(x_train[:500], y_train[:500], epochs=2)
    _assert_same_state(a, b)
    c = GWR(64, DIGITS, seed=np.random.default_rng(7)).fit(x_train[:500], y_train[:500], 2)
    d = GWR(64, DIGITS, seed=np.random.default_rng(7)).fit(x_train[:500], y_train[:500], 2)
    _assert_same_state(c, d)
    e = GWR(64, DIGITS, seed=8).fit(x_train[:500], y_train[:500], epochs=2)
    assert e.num_nodes != a.num_nodes or not np.array_equal(e.weights, a.weights)


# ---------------------------------------------------------------------------------- queries


def test_best_matching_units_agree_with_brute_force(
    digits: tuple[np.ndarray, ...], trained: GWR
) -> None:
    _, x_test, _, _ = digits
    idx, dist = trained.best_matching_units(x_test[:50], k=3)
    x = trained.preprocess(x_test[:50]).astype(np.float64)
    full = np.linalg.norm(x[:, None, :] - trained.weights[None].astype(np.float64), axis=2)
    np.testing.assert_allclose(dist, np.sort(full, axis=1)[:, :3], atol=1e-9)
    np.testing.assert_array_equal(idx[:, 0], full.argmin(axis=1))
    assert (np.diff(dist, axis=1) >= 0).all()
    one, _ = trained.best_matching_units(x_test[0], k=1)  # a single sample
    assert one.shape == (1, 1) and one[0, 0] == idx[0, 0]


def _small(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """200 six-dimensional samples in five labelled clusters (a network of tens of nodes)."""
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, 5, 200)
    return rng.standard_normal((5, 6))[labels] + 0.3 * rng.standard_normal((200, 6)), labels


def test_queries_of_a_small_network_match_brute_force() -> None:
    x, labels = _small()
    net = GWR(6, seed=0).fit(x, labels, epochs=3)
    n = net.num_nodes
    assert n > 8
    q = np.random.default_rng(1).standard_normal((40, 6))
    xq = net.preprocess(q).astype(np.float64)
    full = np.linalg.norm(xq[:, None, :] - net.weights[None].astype(np.float64), axis=2)
    for k in (1, 2, 3, n // 2, n - 1, n):  # every path: partition or a full sort
        idx, dist = net.best_matching_units(q, k=k)
        assert idx.shape == dist.shape == (40, k) and dist.dtype == np.float64
        np.testing.assert_array_equal(idx, np.argsort(full, axis=1)[:, :k])
        np.testing.assert_allclose(dist, np.sort(full, axis=1)[:, :k], atol=1e-9)
    assert net.best_matching_units(q)[0].shape == (40, 2)  # k defaults to 2
    assert net.quantization_error(q) == pytest.approx(full.min(axis=1).mean(), abs=1e-9)
    np.testing.assert_array_equal(net.predict(q), net.node_labels()[full.argmin(axis=1)])
    for bad in (True, 2.0, n + 1):
        with pytest.raises(ValueError, match="best_matching_units k = "):
            net.best_matching_units(q, k=bad)  # type: ignore[arg-type]


def test_training_defaults_and_epochs_of_a_small_network() -> None:
    x, labels = _small()
    # The defaults are seed 0 and the paper's 50 epochs.
    _assert_same_state(GWR(6).fit(x, labels), GWR(6, seed=0).fit(x, labels, epochs=50))
    # fit(epochs=3) is three epochs, as three partial fits of one epoch are.
    parts = GWR(6, seed=2)
    for _ in range(3):
        parts.partial_fit(x, labels)
    _assert_same_state(GWR(6, seed=2).fit(x, labels, epochs=3), parts)
    with pytest.raises(ValueError, match="epochs = True"):
        GWR(6).partial_fit(x, labels, epochs=True)  # type: ignore[arg-type]
    # The two first nodes are samples, and they take those samples' labels.
    start = GWR(6, seed=3).partial_fit(x, labels, epochs=0)
    first = [int(np.flatnonzero((start.preprocess(x) == w).all(axis=1))[0]) for w in start.weights]
    np.testing.assert_array_equal(start.node_labels(), labels[first])
    assert start.preprocess(x).dtype == np.float32 == start.weights.dtype


def test_nodes_without_labels_are_minus_one_and_the_vector_keeps_every_label() -> None:
    x, labels = _small()
    net = GWR(6, seed=0).fit(x, epochs=2)  # unlabelled nodes first
    keep = labels < 2
    net.partial_fit(x[keep][:10], labels[keep][:10])  # then a few labels 0 and 1
    hist = net.label_histograms
    expected = np.where(hist.max(axis=1) > 0, hist.argmax(axis=1), -1)
    node_labels = net.node_labels()
    np.testing.assert_array_equal(node_labels, expected)
    assert (node_labels == -1).any() and (node_labels >= 0).any()
    vector = net.affect_vector()
    assert vector.shape == (5,) and vector[2:].sum() == 0 and vector.sum() == pytest.approx(1)


def test_kernel_constants_are_rounded_to_the_weights_dtype() -> None:
    from affect.gwr.kernels import kernel_params

    cfg = GWRConfig(epsilon_n=0.0123, tau_n=0.0317)
    p32, p64 = (
        kernel_params(cfg),
        kernel_params(GWRConfig(epsilon_n=0.0123, tau_n=0.0317, dtype="float64")),
    )
    assert p32.dtype == np.float64
    for i in (5, 6, 7):  # the neighbours' rate and habituation constants
        assert p32[i] == np.float32(p64[i]) and p32[i] != p64[i]
    np.testing.assert_array_equal(np.delete(p32, [5, 6, 7]), np.delete(p64, [5, 6, 7]))


def test_affect_vector_is_the_fraction_of_nodes_per_label(trained: GWR) -> None:
    vector = trained.affect_vector()
    expected = np.bincount(trained.node_labels(), minlength=10) / trained.num_nodes
    np.testing.assert_allclose(vector, expected)
    assert vector.sum() == pytest.approx(1.0)


def test_label_mass_counts_how_often_a_label_came_and_the_affect_vector_does_not() -> None:
    """Two clusters of the same size, one shown five times as often: as many nodes each (the
    affect vector), five times the histogram mass (the label mass)."""
    rng = np.random.default_rng(0)
    centres = np.eye(8)[:2] * 3.0
    clusters = [c + 0.3 * rng.standard_normal((30, 8)) for c in centres]
    x = np.concatenate([np.tile(clusters[0], (5, 1)), clusters[1]])
    labels = np.array([0] * 150 + [1] * 30)
    net = GWR(8, GWRConfig(num_labels=2, label_decrement=0.0), seed=0).fit(x, labels, epochs=5)
    vector, mass = net.affect_vector(), net.label_mass()
    assert abs(vector[0] - vector[1]) < 0.25, vector
    np.testing.assert_allclose(mass, [5 / 6, 1 / 6], atol=0.01)  # less what removed nodes held


def test_empty_or_unlabelled_network_has_a_zero_affect_vector() -> None:
    net = GWR(8)
    np.testing.assert_array_equal(net.affect_vector(), np.zeros(5))
    np.testing.assert_array_equal(net.label_mass(), np.zeros(5))
    rng = np.random.default_rng(0)
    net.fit(rng.standard_normal((40, 8)), epochs=2)
    np.testing.assert_array_equal(net.affect_vector(), np.zeros(5))
    assert (net.node_labels() == -1).all()
    assert (net.predict(rng.standard_normal((3, 8))) == -1).all()


def test_inputs_are_scaled_to_unit_norm_or_checked() -> None:
    net = GWR(3)
    x = net.preprocess([[3.0, 4.0, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(x, [[0.6, 0.8, 0.0], [0.0, 0.0, 0.0]], rtol=1e-6)
    raw = GWR(3, GWRConfig(normalize=False))
    np.testing.assert_allclose(raw.preprocess([[0.3, 0.4, 0.0]]), [[0.3, 0.4, 0.0]], rtol=1e-6)
    with pytest.raises(ValueError, match=r"row 1 has L2 norm 5 > 1.*normalize"):
        raw.preprocess([[0.3, 0.4, 0.0], [3.0, 4.0, 0.0]])


@pytest.mark.parametrize("aging", ["winner", "all", "interaction"])
def test_no_edge_outlives_max_age(digits: tuple[np.ndarray, ...], aging: str) -> None:
    x_train, _, y_train, _ = digits
    cfg = GWRConfig(num_labels=10, max_age=10, edge_aging=aging)  # type: ignore[arg-type]
    net = GWR(64, cfg, seed=0).fit(x_train[:400], y_train[:400], epochs=3)
    pairs, ages = net.edges()
    assert len(pairs) and ages.max() <= cfg.max_age and ages.min() >= 0
    degree = np.bincount(pairs.ravel(), minlength=net.num_nodes)
    assert (degree > 0).all()  # no node is left without edges


def test_stamp_rebase_keeps_edge_ages(digits: tuple[np.ndarray, ...]) -> None:
    """The int32 age stamps are rebased long before overflow; ages must not change."""
    x_train, _, y_train, _ = digits
    net = GWR(64, DIGITS, seed=0).fit(x_train[:300], y_train[:300], epochs=2)
    before = net.edges()
    for b in range(net.num_nodes):
        net._rebase(b, net._adj[b].nonzero()[0])
    after = net.edges()
    np.testing.assert_array_equal(before[0], after[0])
    np.testing.assert_array_equal(before[1], after[1])
    assert (net._c[: net.num_nodes] == 0).all()
    n = net.num_nodes  # the self-loop markers keep their stamp (they must never age)
    assert (np.diag(net._stamp[:n, :n]) == SELF_STAMP).all()


def test_training_rebases_win_counters_without_changing_anything(
    digits: tuple[np.ndarray, ...],
) -> None:
    """Win counters near the rebase point are rebased during training: same network after."""
    x_train, _, y_train, _ = digits
    net = GWR(64, DIGITS, seed=0).fit(x_train[:300], y_train[:300], epochs=2)
    shifted = copy.deepcopy(net)
    n = net.num_nodes
    shift = REBASE_AT - 1 - int(net._c[:n].min())  # every node's next win reaches REBASE_AT
    edges = net._adj[:n, :n] & ~np.eye(n, dtype=bool)
    shifted._c[:n] += shift
    shifted._stamp[:n, :n][edges] += 2 * shift  # stamps are c_i + c_j: ages unchanged
    net.partial_fit(x_train[:300], y_train[:300], epochs=2)
    shifted.partial_fit(x_train[:300], y_train[:300], epochs=2)
    for got, want in zip(shifted.edges(), net.edges(), strict=True):
        np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(shifted.weights, net.weights)
    np.testing.assert_array_equal(shifted.label_histograms, net.label_histograms)
    assert (shifted._c[: shifted.num_nodes] < shift).sum() > n // 2  # most were rebased


def test_step_clock_rebase_keeps_edge_ages(digits: tuple[np.ndarray, ...]) -> None:
    """edge_aging='all' stamps edges with the step count; rebasing it must not change ages."""
    x_train, _, y_train, _ = digits
    cfg = GWRConfig(num_labels=10, edge_aging="all")
    net = GWR(64, cfg, seed=0).fit(x_train[:300], y_train[:300], epochs=2)
    before = net.edges()
    n, shift = net.num_nodes, 2**28  # as if 2**28 more steps had run, every edge refreshed too
    edges = net._adj[:n, :n] & ~np.eye(n, dtype=bool)
    net._stamp[:n, :n][edges] += shift
    net._t += shift
    net._prune_all()
    assert net._t == 0
    assert (np.diag(net._stamp[:n, :n]) == SELF_STAMP).all()
    after = net.edges()
    np.testing.assert_array_equal(before[0], after[0])
    np.testing.assert_array_equal(before[1], after[1])
