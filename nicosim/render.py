"""Off-screen rendering back-end and atomic files: PNG stills (videos: :mod:`nicosim.video`).

The back-end is chosen when the first GL context is made (:func:`ensure_gl_backend`, called by
:class:`~nicosim.head.NicoHead` before it makes a renderer), not when nicosim is imported:
importing nicosim changes no environment variable. A ``MUJOCO_GL`` the user set is respected;
else EGL (Mesa's llvmpipe on a machine without a GPU) and then OSMesa are probed with a few
library calls (about 30 ms), so the choice is made before anything has to fail inside MuJoCo.

MuJoCo and dm_control read ``MUJOCO_GL`` once, when they are imported, and without it both
default to GLFW, which needs a display. Where they were imported without it,
:func:`ensure_gl_backend` points their context factories (``mujoco.GLContext``, dm_control's
``_render.Renderer``) at the chosen back-end instead of writing the variable; MuJoCo's and
dm_control's EGL and OSMesa modules set ``PYOPENGL_PLATFORM`` themselves when they are loaded.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib
import os
import sys
import threading
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from affect.io import atomic_write
from nicosim.errors import InvalidInput, NicosimError

__all__ = [
    "DEBIAN_GL_PACKAGES",
    "GLBackendError",
    "ensure_gl_backend",
    "select_gl_backend",
    "write_png",
]

DEBIAN_GL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri libopengl0 libosmesa6"
_BACKENDS = ("egl", "osmesa", "glfw")


class GLBackendError(NicosimError):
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
    """The off-screen back-end to use; reads the environment, changes nothing.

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
    return chosen


_chosen: list[str] = []  # the process's back-end, once chosen
_choosing = threading.Lock()


def ensure_gl_backend() -> str:
    """Choose the back-end (once per process) and make MuJoCo's and dm_control's GL contexts
    use it; call it before making a GL context (cheap once chosen).

    Returns:
        The back-end name (see :func:`select_gl_backend`).

    Raises:
        GLBackendError: as :func:`select_gl_backend`.
    """
    with _choosing:
        if not _chosen:
            _chosen.append(select_gl_backend())
        backend = _chosen[0]
        _point_mujoco(backend)
        _point_dm_control(backend)
    return backend


def _point_mujoco(backend: str) -> None:
    """Make ``mujoco.Renderer`` create ``backend``'s contexts (MuJoCo chose GLFW at import
    when ``MUJOCO_GL`` was unset then)."""
    import mujoco

    # mujoco.Renderer looks GLContext up in its gl_context module at each construction: in
    # mujoco.rendering.classic in recent MuJoCo (mujoco.gl_context re-exports it), in
    # mujoco.gl_context in older ones.
    names = ("mujoco.rendering.classic.gl_context", "mujoco.gl_context")
    modules = [sys.modules[n] for n in names if n in sys.modules]
    current = getattr(modules[0] if modules else mujoco, "GLContext", None)
    if getattr(current, "__module__", None) == f"mujoco.{backend}":
        return
    try:
        context = importlib.import_module(f"mujoco.{backend}").GLContext
    except ImportError as exc:
        raise GLBackendError(
            f"MuJoCo's {backend} back-end cannot be loaded ({exc}); install "
            f"`apt-get install {DEBIAN_GL_PACKAGES}` (or set MUJOCO_GL)"
        ) from exc
    for module in (*modules, mujoco):
        setattr(module, "GLContext", context)  # noqa: B010  (a name mujoco's stubs lack)


def _point_dm_control(backend: str) -> None:
    """Make dm_control's physics create ``backend``'s contexts, if dm_control is loaded (it
    chose one at import, GLFW first when ``MUJOCO_GL`` was unset then)."""
    render: Any = sys.modules.get("dm_control._render")
    if render is None or render.BACKEND == backend:
        return
    render.Renderer = getattr(render, f"_import_{backend}")()
    render.BACKEND = backend
    render.USING_GPU = backend in ("egl", "glfw")


IMAGE_SUFFIXES = {".png": ".png", ".jpg": ".jpg", ".jpeg": ".jpg"}
"""File name suffixes :func:`write_image` writes, and the format each gets."""


def check_image_path(path: str | os.PathLike[str]) -> None:
    """Refuse an image name whose suffix is not PNG or JPEG (before anything is rendered).

    Raises:
        InvalidInput: the suffix, with those that work.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in IMAGE_SUFFIXES and not Path(path).is_dir():  # a folder: atomic_write says so
        raise InvalidInput(
            f"--out {path}: {suffix or 'no suffix'} is not an image format nicosim writes; "
            "name it .png or .jpg"
        )


def write_image(path: str | os.PathLike[str], image: npt.ArrayLike) -> Path:
    """Atomically write an image as PNG or JPEG (quality 95), as its suffix says."""
    check_image_path(path)
    return write_png(path, image, IMAGE_SUFFIXES.get(Path(path).suffix.lower(), ".png"))


def write_png(path: str | os.PathLike[str], image: npt.ArrayLike, fmt: str = ".png") -> Path:
    """Atomically write an RGB (H, W, 3) or grey (H, W) uint8 image as PNG (or ``fmt``)."""
    import cv2

    img = np.asarray(image)
    if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
        raise ValueError(f"image must be uint8 (H, W) or (H, W, 3), got {img.dtype} {img.shape}")
    bgr = img if img.ndim == 2 else np.ascontiguousarray(img[:, :, ::-1])
    params = [cv2.IMWRITE_JPEG_QUALITY, 95] if fmt == ".jpg" else []
    ok, buf = cv2.imencode(fmt, bgr, params)
    if not ok:
        raise InvalidInput(f"cannot encode {path} as {fmt[1:].upper()}")
    with atomic_write(path) as fh:
        fh.write(buf.tobytes())
    return Path(path)
