"""Back-end choice, interpolation of expression sequences, atomic PNG/MP4 writing."""

from __future__ import annotations

import contextlib
import os
import resource
import signal
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import pytest

from affect import media
from affect.expression.layout import preset
from nicosim import render, video
from nicosim.errors import InvalidInput


def test_backend_respects_mujoco_gl(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert render.select_gl_backend() == "osmesa"
    monkeypatch.setenv("MUJOCO_GL", "vulkan")
    with pytest.raises(render.GLBackendError, match="not one of egl, osmesa, glfw"):
        render.select_gl_backend()


def test_backend_prefers_egl_then_osmesa(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.setattr(render, "_egl_works", lambda: False)
    monkeypatch.setattr(render, "_osmesa_works", lambda: True)
    assert render.select_gl_backend() == "osmesa"
    assert "MUJOCO_GL" not in os.environ and "PYOPENGL_PLATFORM" not in os.environ  # only read
    monkeypatch.setattr(render, "_egl_works", lambda: True)
    assert render.select_gl_backend() == "egl"


def test_no_backend_names_the_debian_packages(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(render, "_egl_works", lambda: False)
    monkeypatch.setattr(render, "_osmesa_works", lambda: False)
    with pytest.raises(render.GLBackendError) as exc:
        render.select_gl_backend()
    assert "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6" in str(
        exc.value
    )


@pytest.mark.render
def test_this_machine_has_a_working_backend() -> None:
    """The setup installs both back-ends; the probes find them, and probing again while
    contexts exist leaves those contexts working."""
    from nicosim.head import NicoHead

    with NicoHead() as head:
        before = head.render("front", 64, 48)
        assert render._egl_works() or render._osmesa_works()
        np.testing.assert_array_equal(head.render("front", 64, 48), before)
    with NicoHead() as head:  # a new context after the probe
        np.testing.assert_array_equal(head.render("front", 64, 48), before)


def test_sequence_holds_then_eases_between_keys() -> None:
    a, b, c = preset("anger"), preset("happiness"), preset("sadness")
    frames = video.expression_sequence([a, b, c], seconds_per=1.0, fps=20, hold=0.4)
    assert frames.shape == (60, 16) and frames.dtype == np.float32
    np.testing.assert_allclose(frames[:8], np.tile(a, (8, 1)))  # held 40 %
    np.testing.assert_allclose(frames[20], b)  # the next key is reached at its slot
    np.testing.assert_allclose(frames[-1], c)
    steps = np.abs(np.diff(frames, axis=0)).max(axis=1)
    assert steps.max() < 0.25, "no jumps: the parameters move smoothly"
    # Ease-in-out: the step size grows and then shrinks within one transition.
    seg = steps[8:19]
    assert seg[0] < seg[len(seg) // 2] > seg[-1]
    assert np.all(np.abs(frames) <= 1.0)


def test_sequence_rejects_bad_keys() -> None:
    with pytest.raises(ValueError, match="key expression #1"):
        video.expression_sequence([preset("anger"), np.full(16, 2.0)], 1.0, 25)
    with pytest.raises(InvalidInput, match="positive"):
        video.expression_sequence([preset("anger")], -1.0, 25)


@contextlib.contextmanager
def _disk_full_after(limit: int) -> Iterator[None]:
    """Writes past ``limit`` bytes of any file fail with EFBIG, as on a full disk."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    handler = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the error, not the signal
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
        signal.signal(signal.SIGXFSZ, handler)


def test_write_png_is_atomic_and_validated(tmp_path: Path) -> None:
    out = tmp_path / "x.png"
    with pytest.raises(ValueError, match="uint8"):
        render.write_png(out, np.zeros((4, 4, 3), np.float32))
    assert not out.exists()
    render.write_png(out, np.zeros((4, 6, 3), np.uint8))
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["x.png"]
    # A write that fails halfway (the disk fills up) leaves the older picture whole.
    older = out.read_bytes()
    noise = np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8)
    with _disk_full_after(len(older) + 100), pytest.raises(OSError):
        render.write_png(out, noise)
    assert out.read_bytes() == older
    assert [p.name for p in tmp_path.iterdir()] == ["x.png"]
    # Someone reading the older picture while a new one is written reads the older one whole.
    with out.open("rb") as reader:
        render.write_png(out, noise)
        assert reader.read() == older
    np.testing.assert_array_equal(cv2.imread(str(out))[:, :, ::-1], noise)


def test_failed_video_leaves_the_old_file(tmp_path: Path) -> None:
    out = tmp_path / "v.mp4"
    out.write_bytes(b"an older video")

    def frames():  # type: ignore[no-untyped-def]
        yield np.zeros((16, 16, 3), np.uint8)
        raise RuntimeError("renderer died")

    with pytest.raises(RuntimeError, match="renderer died"):
        media.write_mp4(out, frames(), fps=25)
    assert out.read_bytes() == b"an older video"
    assert [p.name for p in tmp_path.iterdir()] == ["v.mp4"]
