"""Off-screen rendering back-end, PNG stills and H.264 videos of NICO's face.

MuJoCo reads ``MUJOCO_GL`` once, when it is first imported, so :func:`select_gl_backend` runs
when :mod:`nicosim` is imported (import nicosim before mujoco or dm_control). It respects a
``MUJOCO_GL`` the user set, else it tries EGL (Mesa's llvmpipe on a machine without a GPU) and
falls back to OSMesa; it probes each with a few library calls (about 30 ms), so the choice is
made before anything has to fail inside MuJoCo.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from nicosim.errors import UserError

if TYPE_CHECKING:
    from nicosim.head import NicoHead

__all__ = [
    "DEBIAN_GL_PACKAGES",
    "GLBackendError",
    "atomic_output",
    "expression_sequence",
    "render_expression_video",
    "select_gl_backend",
    "write_mp4",
    "write_png",
]

DEBIAN_GL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6"
_BACKENDS = ("egl", "osmesa", "glfw")


class GLBackendError(UserError):
    """No off-screen OpenGL back-end works on this machine."""


def _egl_works() -> bool:
    """True when an EGL device display initialises (as MuJoCo's EGL back-end needs)."""
    try:
        egl = ctypes.CDLL("libEGL.so.1")
    except OSError:
        return False
    vp = ctypes.c_void_p
    egl.eglGetProcAddress.restype = vp
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    query_addr = egl.eglGetProcAddress(b"eglQueryDevicesEXT")
    display_addr = egl.eglGetProcAddress(b"eglGetPlatformDisplayEXT")
    if not query_addr or not display_addr:
        return False
    query = ctypes.CFUNCTYPE(
        ctypes.c_uint, ctypes.c_int, ctypes.POINTER(vp), ctypes.POINTER(ctypes.c_int)
    )(query_addr)
    get_display = ctypes.CFUNCTYPE(vp, ctypes.c_uint, vp, ctypes.POINTER(ctypes.c_int))(
        display_addr
    )
    egl.eglInitialize.argtypes = [vp, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int)]
    devices, count = (vp * 8)(), ctypes.c_int()
    if not query(8, devices, ctypes.byref(count)):
        return False
    for i in range(count.value):
        display = get_display(0x313F, devices[i], None)  # EGL_PLATFORM_DEVICE_EXT
        major, minor = ctypes.c_int(), ctypes.c_int()
        # No eglTerminate: the device display is one per process, shared with MuJoCo's and
        # dm_control's contexts, and terminating it would break any that already exist.
        if display and egl.eglInitialize(display, ctypes.byref(major), ctypes.byref(minor)):
            return True
    return False


def _osmesa_works() -> bool:
    """True when an OSMesa context can be created."""
    name = ctypes.util.find_library("OSMesa") or "libOSMesa.so.8"
    try:
        lib = ctypes.CDLL(name)
    except OSError:
        return False
    lib.OSMesaCreateContextExt.restype = ctypes.c_void_p
    lib.OSMesaCreateContextExt.argtypes = [
        ctypes.c_uint,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_int,
        ctypes.c_void_p,
    ]
    lib.OSMesaDestroyContext.argtypes = [ctypes.c_void_p]
    ctx = lib.OSMesaCreateContextExt(0x1908, 24, 8, 0, None)  # OSMESA_RGBA
    if not ctx:
        return False
    lib.OSMesaDestroyContext(ctx)
    return True


def select_gl_backend() -> str:
    """Choose MuJoCo's off-screen back-end and set ``MUJOCO_GL`` (and PyOpenGL's platform).

    Returns:
        The back-end name: the user's ``MUJOCO_GL`` if set, else ``"egl"``, else ``"osmesa"``.

    Raises:
        GLBackendError: ``MUJOCO_GL`` has an unknown value, or neither EGL nor OSMesa works;
            the message names the Debian packages to install.
    """
    chosen = os.environ.get("MUJOCO_GL", "").strip().lower()
    if chosen:
        if chosen not in _BACKENDS:
            raise GLBackendError(f"MUJOCO_GL={chosen!r} is not one of {', '.join(_BACKENDS)}")
    elif _egl_works():
        chosen = "egl"
    elif _osmesa_works():
        chosen = "osmesa"
    else:
        raise GLBackendError(
            "no off-screen OpenGL: neither EGL nor OSMesa works here; install them with "
            f"`apt-get install {DEBIAN_GL_PACKAGES}` (or set MUJOCO_GL)"
        )
    os.environ["MUJOCO_GL"] = chosen
    if chosen in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", chosen)
    return chosen


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); rename it over ``path`` on success.

    On error the temporary file is removed and nothing is left at ``path``.

    Raises:
        UserError: the folder does not exist or is not writable.
    """
    target = Path(path)
    folder = target.parent
    if not folder.is_dir():
        raise UserError(f"cannot write {target}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise UserError(f"cannot write {target}: folder {folder} is not writable")
    if target.is_dir():
        raise UserError(f"cannot write {target}: it is a folder")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix, dir=folder)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        tmp.replace(target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_png(path: str | os.PathLike[str], image: npt.ArrayLike) -> Path:
    """Atomically write an RGB (H, W, 3) or grey (H, W) uint8 image as PNG."""
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
        raise ValueError(f"image must be uint8 (H, W) or (H, W, 3), got {img.dtype} {img.shape}")
    bgr = img if img.ndim == 2 else np.ascontiguousarray(img[:, :, ::-1])
    with atomic_output(path) as tmp:
        ok, buf = cv2.imencode(".png", bgr)
        if not ok:
            raise UserError(f"cannot encode {path} as PNG")
        tmp.write_bytes(buf.tobytes())
    return Path(path)


def _smoothstep(u: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """C1 ease-in-out on [0, 1]: zero velocity at both key expressions."""
    return u * u * (3.0 - 2.0 * u)


def expression_sequence(
    keys: Sequence[npt.ArrayLike], seconds_per: float, fps: float, hold: float = 0.4
) -> npt.NDArray[np.float32]:
    """Frames of 16-parameter codes: each key is held, then eased into the next one.

    Args:
        keys: key expression codes (each 16 numbers in [-1, 1]).
        seconds_per: seconds per key (hold plus the transition to the next key).
        fps: frames per second.
        hold: fraction of ``seconds_per`` spent holding the key before moving on.

    Returns:
        (frames, 16) float32 codes; the last key is held for its whole slot.
    """
    from affect.expression.layout import validate_code

    codes = np.stack([validate_code(k, what=f"key expression #{i}") for i, k in enumerate(keys)])
    if len(codes) == 0:
        raise UserError("a video needs at least one key expression")
    if not (seconds_per > 0 and fps > 0 and 0.0 <= hold <= 1.0):
        raise UserError(f"seconds per key ({seconds_per}) and fps ({fps}) must be positive")
    per = max(1, round(seconds_per * fps))
    hold_n = round(per * hold)
    frames = []
    for i, code in enumerate(codes):
        nxt = codes[min(i + 1, len(codes) - 1)]
        u = np.clip((np.arange(per) - hold_n) / max(1, per - hold_n), 0.0, 1.0)
        w = _smoothstep(u)[:, None]
        frames.append((1.0 - w) * code[None, :] + w * nxt[None, :])
    return np.concatenate(frames).astype(np.float32)


def write_mp4(
    path: str | os.PathLike[str],
    frames: Iterable[npt.NDArray[np.uint8]],
    fps: float,
    *,
    total: int | None = None,
    progress: bool = True,
    crf: int = 20,
    preset: str = "veryfast",
    audio: Callable[[], npt.NDArray[np.float32]] | None = None,
    sample_rate: int = 16000,
) -> Path:
    """Atomically encode RGB frames to an H.264 MP4 (yuv420p, plays everywhere).

    Args:
        path: output ``.mp4`` file.
        frames: RGB uint8 frames, all of one even-sized shape.
        fps: frames per second.
        total: number of frames, for the progress bar.
        progress: show a progress bar on stderr.
        crf: x264 constant rate factor (lower is better quality).
        preset: x264 speed preset (``ultrafast`` ... ``veryslow``: faster is larger).
        audio: gives the mono sound track (floats in [-1, 1]) as AAC; it is called after the
            last frame, so a frame generator can build the track as it goes.
        sample_rate: the sound track's sample rate.
    """
    import av
    import cv2
    from tqdm import tqdm

    target = Path(path)
    if target.suffix.lower() != ".mp4":
        raise UserError(f"video path {target} must end in .mp4")
    with atomic_output(target) as tmp, av.open(str(tmp), mode="w", format="mp4") as container:
        stream = sound = None
        for frame in tqdm(
            frames,
            total=total,
            desc=f"video {target.name}",
            unit="frame",
            disable=None if progress else True,  # None: off when stderr is not a terminal
            leave=False,
        ):
            if stream is None:
                h, w = frame.shape[:2]
                if h % 2 or w % 2:
                    raise UserError(f"video frames must have even width and height, got {w}x{h}")
                stream = container.add_stream("libx264", rate=round(fps))
                stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
                stream.options = {"crf": str(crf), "preset": preset}
                # Streams must exist before the first packet is written: the sound track's
                # stream is added now, its samples encoded after the last frame.
                if audio is not None:
                    sound = container.add_stream("aac", rate=sample_rate, layout="mono")
            # OpenCV's BT.601 limited-range conversion gives swscale's exact YUV values at a
            # tenth of the cost of letting the encoder convert RGB.
            rgb = np.ascontiguousarray(frame)
            yuv = np.asarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV_I420), dtype=np.uint8)
            video_frame = av.VideoFrame.from_ndarray(yuv, format="yuv420p")
            container.mux(stream.encode(video_frame))
        if stream is None:
            raise UserError(f"no frames to write to {target}")
        container.mux(stream.encode(None))
        if sound is not None and audio is not None:
            pcm = np.clip(np.asarray(audio(), np.float32).reshape(1, -1), -1.0, 1.0)
            if pcm.size:
                af = av.AudioFrame.from_ndarray(np.ascontiguousarray(pcm), "fltp", "mono")
                af.sample_rate = sample_rate
                container.mux(sound.encode(af))
            container.mux(sound.encode(None))
    return target


def render_expression_video(
    head: NicoHead,
    path: str | os.PathLike[str],
    keys: Sequence[npt.ArrayLike],
    *,
    seconds_per: float = 1.5,
    fps: float = 25.0,
    camera: str = "front",
    size: tuple[int, int] = (640, 480),
    progress: bool = True,
) -> Path:
    """Render a video of the head moving smoothly through key expressions."""
    codes = expression_sequence(keys, seconds_per, fps)
    width, height = size
    head.check_camera(camera)
    head.check_size(width, height)

    def frames() -> Iterator[npt.NDArray[np.uint8]]:
        for code in codes:
            head.set_expression(code)
            yield head.render(camera, width, height)

    return write_mp4(path, frames(), fps, total=len(codes), progress=progress)
