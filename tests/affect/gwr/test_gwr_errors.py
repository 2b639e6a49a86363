"""affect.gwr: bad inputs, bad configs and bad save files each give a clear error."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from affect.gwr import GWR, GWRConfig
from affect.io import SaveFileError, load_npz, save_npz


@pytest.fixture
def net() -> GWR:
    rng = np.random.default_rng(0)
    x = rng.standard_normal((120, 6))
    return GWR(6, seed=0).fit(x, rng.integers(0, 5, 120), epochs=3)


@pytest.fixture
def saved(net: GWR, tmp_path: Path) -> Path:
    path = tmp_path / "net.npz"
    net.save(path)
    return path


# ------------------------------------------------------------------------------- inputs


@pytest.mark.parametrize(
    ("x", "message"),
    [
        (np.full((3, 6), np.nan), r"NaN or infinite values, the first at row 0, column 0"),
        (np.array([[0.0] * 6, [1.0] * 5 + [np.inf]]), r"row 1, column 5"),
        (np.ones((3, 5)), r"expected shape \(m, 6\) or \(6,\), got \(3, 5\)"),
        (np.ones((2, 3, 6)), r"expected shape \(m, 6\)"),
        (np.array([["a"] * 6]), r"expected a numeric array"),
    ],
)
def test_bad_samples_are_refused_everywhere(net: GWR, x: np.ndarray, message: str) -> None:
    for call in (net.partial_fit, net.predict, net.quantization_error, net.best_matching_units):
        with pytest.raises(ValueError, match=message):
            call(x)


@pytest.mark.parametrize(
    ("labels", "message"),
    [
        ([0, 1, 5], r"label 5 at index 2 is outside 0..4"),
        ([-1, 0, 0], r"label -1 at index 0 is outside 0..4"),
        ([0, 1], r"expected shape \(3,\), one per sample"),
        ([0.0, 1.0, 2.0], r"expected integers"),
    ],
)
def test_bad_labels_are_refused(net: GWR, labels: list[float], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        net.partial_fit(np.ones((3, 6)), labels)


def test_other_bad_calls(net: GWR) -> None:
    with pytest.raises(ValueError, match=r"needs at least 2 samples"):
        GWR(6).partial_fit(np.ones((1, 6)))
    with pytest.raises(ValueError, match=r"epochs = -1"):
        net.partial_fit(np.ones((3, 6)), epochs=-1)
    with pytest.raises(ValueError, match=r"k = 0: expected 1\.\."):
        net.best_matching_units(np.ones((1, 6)), k=0)
    with pytest.raises(ValueError, match=r"expected 1\.\.2 \(node count\)"):
        GWR(6).partial_fit(np.eye(6)[:2], epochs=0).best_matching_units(np.ones(6), k=3)
    with pytest.raises(ValueError, match=r"dim = 0"):
        GWR(0)
    with pytest.raises(TypeError, match=r"expected a GWRConfig"):
        GWR(6, config={"max_age": 3})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("activity_threshold", 0.0),
        ("activity_threshold", 1.5),
        ("firing_threshold", -0.1),
        ("epsilon_b", 0.0),
        ("epsilon_n", 2.0),
        ("kappa", 1.0),
        ("tau_b", 0.99),  # tau * kappa > 1 would send firing counters below 0
        ("max_age", 0),
        ("max_age", 2.5),
        ("max_nodes", 1),
        ("num_labels", 0),
        ("label_increment", 0.0),
        ("label_decrement", -1.0),
        ("normalize", "yes"),
        ("dtype", "float16"),
        ("edge_aging", "never"),
    ],
)
def test_bad_config_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=rf"GWRConfig\.{field} = "):
        GWRConfig(**{field: value})  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- save/load


def test_save_load_round_trip_resumes_exactly(net: GWR, saved: Path) -> None:
    back = GWR.load(saved)
    assert back.config == net.config and back.num_nodes == net.num_nodes
    np.testing.assert_array_equal(back.weights, net.weights)
    np.testing.assert_array_equal(back.firing_counters, net.firing_counters)
    np.testing.assert_array_equal(back.label_histograms, net.label_histograms)
    for a, b in zip(back.edges(), net.edges(), strict=True):
        np.testing.assert_array_equal(a, b)
    # Training on resumes identically: the random stream was saved too.
    rng = np.random.default_rng(1)
    x, y = rng.standard_normal((50, 6)), rng.integers(0, 5, 50)
    net.partial_fit(x, y, epochs=2)
    back.partial_fit(x, y, epochs=2)
    np.testing.assert_array_equal(back.weights, net.weights)
    for a, b in zip(back.edges(), net.edges(), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("aging", "max_age"), [("all", 15), ("interaction", 2)])
def test_save_load_round_trip_with_clocked_aging(tmp_path: Path, aging: str, max_age: int) -> None:
    rng = np.random.default_rng(2)
    x, y = rng.standard_normal((60, 6)), rng.integers(0, 5, 60)
    cfg = GWRConfig(edge_aging=aging, max_age=max_age, dtype="float64")  # type: ignore[arg-type]
    net = GWR(6, cfg, seed=3).fit(x, y, epochs=2)
    for lo in (0, 20, 40):  # interactions that each refresh part of the graph
        net.partial_fit(x[lo : lo + 20], y[lo : lo + 20], epochs=2)
    net.save(tmp_path / "all.npz")
    back = GWR.load(tmp_path / "all.npz")
    for a, b in zip(back.edges(), net.edges(), strict=True):
        np.testing.assert_array_equal(a, b)
    net.partial_fit(x[:30], y[:30], epochs=2)
    back.partial_fit(x[:30], y[:30], epochs=2)
    np.testing.assert_array_equal(back.weights, net.weights)
    for a, b in zip(back.edges(), net.edges(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_truncated_file(saved: Path) -> None:
    data = saved.read_bytes()
    saved.write_bytes(data[: len(data) // 2])
    with pytest.raises(SaveFileError, match=r"net\.npz: corrupt, or not a nicosim\.gwr file"):
        GWR.load(saved)


def test_corrupted_file(saved: Path) -> None:
    data = bytearray(saved.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 64] = bytes(64)  # zero a stretch inside an array's bytes
    saved.write_bytes(bytes(data))
    with pytest.raises(SaveFileError, match=r"net\.npz"):
        GWR.load(saved)


def test_missing_file_and_other_format(tmp_path: Path) -> None:
    with pytest.raises(SaveFileError, match=r"no such file"):
        GWR.load(tmp_path / "absent.npz")
    save_npz(tmp_path / "other.npz", "nicosim.ddpg", 1, {"x": np.zeros(3)})
    with pytest.raises(SaveFileError, match=r"expected a nicosim\.gwr file"):
        GWR.load(tmp_path / "other.npz")
    save_npz(tmp_path / "future.npz", "nicosim.gwr", 99, {"x": np.zeros(3)})
    with pytest.raises(SaveFileError, match=r"version 99"):
        GWR.load(tmp_path / "future.npz")


def _tampered(saved: Path, tmp_path: Path, **changes: object) -> Path:
    arrays = load_npz(saved, "nicosim.gwr", 1)
    for key, value in changes.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = np.asarray(value)
    out = tmp_path / "tampered.npz"
    save_npz(out, "nicosim.gwr", 1, arrays)
    return out


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"weights": None}, r"missing \['weights'\]"),
        ({"weights": np.full((4, 6), 0.1)}, r"'firing' has shape \(\d+,\) .*expected shape \(4,\)"),
        ({"edges": np.array([[0, 999]])}, r"'ages' has shape \(\d+,\) .*expected shape \(1,\)"),
        ({"config": '{"max_age": 3, "bogus": 1}'}, r"unknown config entries \['bogus'\]"),
        ({"config": '{"max_age": -3}'}, r"GWRConfig\.max_age = -3"),
        ({"rng": '{"bit_generator": "MT19937"}'}, r"not a PCG64 state"),
        ({"dim": np.array(7)}, r"'weights' has shape"),
    ],
)
def test_inconsistent_file_contents(
    saved: Path, tmp_path: Path, change: dict[str, object], message: str
) -> None:
    with pytest.raises(SaveFileError, match=message):
        GWR.load(_tampered(saved, tmp_path, **change))


def test_inconsistent_graph_in_file(net: GWR, saved: Path, tmp_path: Path) -> None:
    weights = net.weights
    weights[1, 2] = np.nan
    with pytest.raises(SaveFileError, match=r"'weights' holds NaN or infinite values"):
        GWR.load(_tampered(saved, tmp_path, weights=weights))
    with pytest.raises(SaveFileError, match=r"weights outside the unit ball"):
        GWR.load(_tampered(saved, tmp_path, weights=net.weights * 3.0))
    pairs, ages = net.edges()
    with pytest.raises(SaveFileError, match=r"edges must be unique pairs i < j"):
        GWR.load(_tampered(saved, tmp_path, edges=pairs[:, ::-1]))
    bad_age = ages.copy()
    bad_age[0] = net.config.max_age + 1
    with pytest.raises(SaveFileError, match=r"edge ages outside"):
        GWR.load(_tampered(saved, tmp_path, ages=bad_age))
    keep = (pairs != pairs[0, 0]).all(axis=1)  # drop every edge of one node
    with pytest.raises(SaveFileError, match=r"a node without edges"):
        GWR.load(_tampered(saved, tmp_path, edges=pairs[keep], ages=ages[keep]))
    assert zipfile.is_zipfile(saved)  # the original stays intact


def test_empty_network_round_trip(tmp_path: Path) -> None:
    GWR(4, GWRConfig(max_age=7)).save(tmp_path / "empty.npz")
    back = GWR.load(tmp_path / "empty.npz")
    assert back.num_nodes == 0 and back.config.max_age == 7
    np.testing.assert_array_equal(back.affect_vector(), np.zeros(5))
    back.partial_fit(np.eye(4), epochs=1)  # and it starts training like a new one
    assert back.num_nodes >= 2
