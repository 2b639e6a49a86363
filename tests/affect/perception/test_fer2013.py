"""The FER2013 port is exact: every layer type against a plain NumPy computation from the file's
own arrays (read here with h5py, not through the loader), the whole graph too, and a real face
(scikit-image's astronaut, a public-domain NASA portrait) read as happy."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import dlib
import h5py
import numpy as np
import pytest
import skimage.data
import torch

from affect.errors import InvalidInput
from affect.perception.fer2013 import (
    FER2013_CLASSES,
    _same_pad,
    default_weights,
    load_fer2013,
    preprocess_faces,
)
from tests.support import ROOT

WEIGHTS = default_weights()


@pytest.fixture(scope="module")
def net():
    assert WEIGHTS.is_file(), f"{WEIGHTS} missing: scripts/setup.sh fetches it"
    return load_fer2013()


@pytest.fixture(scope="module")
def keras():
    """The file's config (name -> layer) and raw arrays (name -> {weight: array})."""
    with h5py.File(WEIGHTS, "r") as f:
        cfg = json.loads(f.attrs["model_config"])
        arrays = {}
        for name in f["model_weights"]:
            g = f["model_weights"][name]
            arrays[name] = {
                n.decode().rsplit("/", 1)[-1].split(":")[0]: np.asarray(g[n], np.float64)
                for n in g.attrs["weight_names"]
            }
    return {layer["config"]["name"]: layer for layer in cfg["config"]["layers"]}, arrays


# --- plain NumPy layers, channels last as Keras computes them -------------------------------


def tf_same(x: np.ndarray, k: int, s: int, value: float) -> np.ndarray:
    """TensorFlow's 'same': out = ceil(n / s), the odd padding pixel at the end."""
    n = x.shape[0]
    total = max((-(-n // s) - 1) * s + k - n, 0)
    a, b = total // 2, total - total // 2
    return np.pad(x, ((a, b), (a, b), (0, 0)), constant_values=value)


def np_conv(x, kernel, stride, padding, bias=None):
    k = kernel.shape[0]
    if padding == "same":
        x = tf_same(x, k, stride, 0.0)
    h = (x.shape[0] - k) // stride + 1
    out = np.zeros((h, h, kernel.shape[3]))
    for i in range(h):
        for j in range(h):
            patch = x[i * stride : i * stride + k, j * stride : j * stride + k]
            out[i, j] = np.einsum("abc,abcd->d", patch, kernel)
    return out + (0 if bias is None else bias)


def np_depthwise(x, kernel, padding):
    k = kernel.shape[0]
    if padding == "same":
        x = tf_same(x, k, 1, 0.0)
    h = x.shape[0] - k + 1
    out = np.zeros((h, h, x.shape[2]))
    for i in range(h):
        for j in range(h):
            out[i, j] = np.einsum("abc,abc->c", x[i : i + k, j : j + k], kernel[..., 0])
    return out


def np_bn(x, w):
    return (x - w["moving_mean"]) / np.sqrt(w["moving_variance"] + 1e-3) * w["gamma"] + w["beta"]


def np_maxpool(x, k, s):
    x = tf_same(x, k, s, -np.inf)
    h = (x.shape[0] - k) // s + 1
    return np.array(
        [
            [x[i * s : i * s + k, j * s : j * s + k].max(axis=(0, 1)) for j in range(h)]
            for i in range(h)
        ]
    )


def np_forward(layers, arrays, x):
    """The whole graph in NumPy from the config, for one (64, 64, 1) image: the 7 logits."""
    values = {}
    for name, layer in layers.items():
        kind, cfg = layer["class_name"], layer["config"]
        ins = [values[i[0]] for i in layer["inbound_nodes"][0]] if layer["inbound_nodes"] else []
        w = arrays.get(name, {})
        if kind == "InputLayer":
            y = x
        elif kind == "Conv2D":
            y = np_conv(ins[0], w["kernel"], cfg["strides"][0], cfg["padding"], w.get("bias"))
        elif kind == "SeparableConv2D":
            y = np_conv(
                np_depthwise(ins[0], w["depthwise_kernel"], cfg["padding"]),
                w["pointwise_kernel"],
                1,
                "valid",
            )
        elif kind == "BatchNormalization":
            y = np_bn(ins[0], w)
        elif kind == "MaxPooling2D":
            y = np_maxpool(ins[0], cfg["pool_size"][0], cfg["strides"][0])
        elif kind == "Add":
            y = ins[0] + ins[1]
        elif kind == "GlobalAveragePooling2D":
            y = ins[0].mean(axis=(0, 1))
        else:  # Activation
            y = ins[0]
        act = cfg.get("activation", "linear")
        if act == "relu":
            y = np.maximum(y, 0)
        values[name] = y
    return y


def to_torch(x: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(x.transpose(2, 0, 1))[None]).float()


def to_np(t: torch.Tensor) -> np.ndarray:
    return t.detach().numpy()[0].transpose(1, 2, 0).astype(np.float64)


# --- the tests --------------------------------------------------------------------------------


def test_same_padding_puts_the_odd_pixel_last() -> None:
    # Hand-worked: 30 -> ceil(30/2) = 15 outputs of a 3-wide window need 14*2+3 = 31 pixels.
    assert _same_pad(30, 3, 2) == (0, 1)
    assert _same_pad(60, 1, 2) == (0, 0)
    assert _same_pad(15, 3, 1) == (1, 1)
    assert _same_pad(15, 3, 2) == (1, 1)
    assert _same_pad(8, 3, 2) == (0, 1)


@pytest.mark.parametrize(
    ("name", "shape"),
    [
        ("conv2d_1", (64, 64, 1)),  # Conv2D, valid
        ("conv2d_4", (15, 15, 16)),  # Conv2D 1x1, stride 2, same (odd size)
        ("conv2d_7", (4, 4, 128)),  # Conv2D 3x3 same with a bias (the classifier)
        ("separable_conv2d_3", (15, 15, 16)),  # SeparableConv2D, same
        ("batch_normalization_7", (8, 8, 32)),
        ("max_pooling2d_2", (15, 15, 32)),  # MaxPooling2D 3x3 stride 2, same, odd size
        ("max_pooling2d_1", (30, 30, 16)),  # even size: one pixel of -inf padding below/right
    ],
)
def test_each_layer_type_matches_numpy(net, keras, name: str, shape: tuple[int, ...]) -> None:
    layers, arrays = keras
    kind, cfg, w = layers[name]["class_name"], layers[name]["config"], arrays.get(name, {})
    # Negative inputs too: a max-pool padded with zeros instead of -inf would differ.
    x = np.random.default_rng(7).normal(size=shape) - 0.5
    if kind == "Conv2D":
        want = np_conv(x, w["kernel"], cfg["strides"][0], cfg["padding"], w.get("bias"))
    elif kind == "SeparableConv2D":
        want = np_conv(
            np_depthwise(x, w["depthwise_kernel"], "same"), w["pointwise_kernel"], 1, "valid"
        )
    elif kind == "BatchNormalization":
        want = np_bn(x, w)
    else:
        want = np_maxpool(x, cfg["pool_size"][0], cfg["strides"][0])
    with torch.no_grad():
        got = to_np(net.layers[name](to_torch(x)))
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)


def test_the_whole_graph_matches_numpy(net, keras) -> None:
    layers, arrays = keras
    x = np.random.default_rng(3).uniform(-1, 1, size=(64, 64, 1))
    want = np_forward(layers, arrays, x)
    with torch.no_grad():
        got = net(to_torch(x))[0].numpy()
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-4)
    assert net.features(to_torch(x)).shape == (1, 128)
    assert sum(p.numel() for p in net.parameters()) == 56951


def test_the_astronaut_reads_as_happy(net) -> None:
    img = skimage.data.astronaut()
    box = dlib.get_frontal_face_detector()(img, 0)[0]
    crop = img[box.top() : box.bottom(), box.left() : box.right()]
    with torch.no_grad():
        p = net.probabilities(preprocess_faces(crop[None]))[0].numpy()
    assert FER2013_CLASSES[int(p.argmax())] == "happy"
    assert p.max() > 0.9


def test_bad_weight_files_are_named(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match=r"missing.*setup\.sh"):
        load_fer2013(tmp_path / "none.hdf5")
    other = tmp_path / "other.hdf5"
    shutil.copy(WEIGHTS, other)
    with h5py.File(other, "a") as f:
        f.attrs["model_config"] = json.dumps({"class_name": "Sequential", "config": []})
    with pytest.raises(InvalidInput, match="sha256"):
        load_fer2013(other)
    with pytest.raises(InvalidInput, match=r"other\.hdf5.*not a Keras functional Model"):
        load_fer2013(other, check_sha256=False)
    junk = tmp_path / "junk.hdf5"
    junk.write_bytes(b"not hdf5")
    with pytest.raises(InvalidInput, match=r"junk\.hdf5: not a readable Keras model"):
        load_fer2013(junk, check_sha256=False)


def test_the_setup_checks_the_same_file() -> None:
    from affect.perception.fer2013 import FER2013_SHA256

    setup = (ROOT / "scripts" / "setup.sh").read_text()
    assert f'fer_sha="{FER2013_SHA256}"' in setup
