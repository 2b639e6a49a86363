"""NicoHead: the simulated NICO head with its LED face, neck and cameras.

The head either owns a MuJoCo model and renders it with :class:`mujoco.Renderer`, or wraps a
dm_control :class:`~dm_control.mujoco.Physics` built from the same scene and renders through
``physics.render`` (so dm_control tasks show the face). The LED matrices become texture
images in ``model.tex_data``; a GL context is sent only the LED rows that changed since it
last drew (see :mod:`nicosim.leds`), and frames are read back as RGBA (see ``_View``).
"""

from __future__ import annotations

import atexit
import ctypes
import math
import sys
import weakref
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import numpy.typing as npt

from affect.expression.layout import preset, validate_code
from nicosim import paths
from nicosim.errors import InvalidInput
from nicosim.leds import LedTextures, bare_gl
from nicosim.render import DEBIAN_GL_PACKAGES, ensure_gl_backend
from nicosim.wavelet import LedFace, rasterize, rasterize_valid

if TYPE_CHECKING:
    from dm_control.mujoco import Physics

__all__ = [
    "EYE_CAMERAS",
    "MAX_SIZE",
    "MIN_SIZE",
    "PARTICIPANT_GROUP",
    "CameraPose",
    "NeckPose",
    "NicoHead",
    "Region",
]

MIN_SIZE = 16
MAX_SIZE = 4096
EYE_CAMERAS: tuple[str, ...] = ("left_eye", "right_eye")
"""The robot's own cameras: they see the participant and the table (``scene.xml``)."""
PARTICIPANT_GROUP = 4
"""Geom group of what only the eye cameras draw: the participant and their table, so the
viewing cameras' renders of NICO's face are those of a scene without them."""
Region = tuple[int, int, int, int]
"""A pixel rectangle of an image: (left, top, width, height), rows counted from the top."""

_OPEN_HEADS: weakref.WeakSet[NicoHead] = weakref.WeakSet()


def _close_open_heads() -> None:
    # MuJoCo's EGL module terminates the process-wide EGL display at exit, which breaks
    # dm_control's own exit-time clean-up when both rendered in one process. This handler is
    # (re-)registered after every new GL context, so it runs first and frees them all.
    for head in list(_OPEN_HEADS):
        head.close()
        physics = head._physics
        lock = getattr(physics, "_contexts_lock", None)
        if lock is not None and getattr(physics, "_contexts", None):
            with lock:
                physics._free_rendering_contexts()  # type: ignore[union-attr]


def _track(head: NicoHead) -> None:
    _OPEN_HEADS.add(head)
    atexit.unregister(_close_open_heads)
    atexit.register(_close_open_heads)


def _egl_current() -> int | None:
    return bare_gl("eglGetCurrentContext", restype=ctypes.c_void_p)()


class _View:
    """A :class:`mujoco.Renderer` of one size, rendered with a faster read-back.

    ``Renderer.render`` reads RGB, which Mesa converts pixel by pixel (0.4 ms at 640x480 on
    llvmpipe); RGBA is a plain copy, and OpenCV drops alpha and flips the rows in 0.2 ms.
    Multisampled contexts, which MuJoCo resolves first, use ``Renderer.render``.
    """

    def __init__(self, renderer: mujoco.Renderer, seen: int) -> None:
        self.renderer, self.context = renderer, renderer._mjr_context
        self.seen = seen  # the texture version this context holds
        gl, h, w = renderer._gl_context, renderer.height, renderer.width
        egl = sys.modules.get("mujoco.egl")  # imported by MuJoCo when it renders with EGL
        handle = getattr(gl, "_context", None) if egl and isinstance(gl, egl.GLContext) else None
        self._egl = ctypes.cast(handle, ctypes.c_void_p).value if handle else None
        self._rect = mujoco.MjrRect(0, 0, w, h)
        self._rgba, self._rgb = np.empty((h, w, 4), np.uint8), np.empty((h, w, 3), np.uint8)

    def make_current(self) -> None:
        """Make the GL context current, unless EGL says it already is."""
        if self._egl is None or self._egl != _egl_current():
            self.renderer._gl_context.make_current()

    def draw(
        self,
        data: mujoco.MjData,
        camera: str,
        option: mujoco.MjvOption,
        region: Region | None = None,
        pose: CameraPose | None = None,
    ) -> npt.NDArray[np.uint8]:
        """Render ``camera`` (its context current): a new (height, width, 3) RGB array, or
        only the pixels of ``region`` of it, seen from ``pose`` when one is given."""
        self.renderer.update_scene(data, camera, scene_option=option)
        scene = self.renderer.scene
        if pose is not None:
            pose.apply(scene)
        if self.context.offSamples:
            if region is not None:  # glReadPixels cannot read a multisampled buffer
                raise ValueError("a region render needs a scene without multisampling")
            return np.asarray(self.renderer.render(), dtype=np.uint8)
        import cv2

        h, w = self._rgb.shape[:2]
        rect, rgba, rgb = self._rect, self._rgba, self._rgb
        if region is not None:
            _frame_region(scene, w, h, region)
            w, h = region[2], region[3]
            rect = mujoco.MjrRect(0, 0, w, h)
            rgba, rgb = np.empty((h, w, 4), np.uint8), np.empty((h, w, 3), np.uint8)
        u, i = ctypes.c_uint, ctypes.c_int
        mujoco.mjr_render(rect, scene, self.context)
        bare_gl("glBindFramebuffer", u, u)(0x8CA8, self.context.offFBO)  # GL_READ_FRAMEBUFFER
        bare_gl("glReadBuffer", u)(0x8CE0)  # GL_COLOR_ATTACHMENT0, as mjr_readPixels reads
        read = bare_gl("glReadPixels", i, i, i, i, u, u, ctypes.c_void_p)
        read(0, 0, w, h, 0x1908, 0x1401, rgba.ctypes.data)  # GL_RGBA, GL_UNSIGNED_BYTE
        cv2.cvtColor(rgba, cv2.COLOR_RGBA2RGB, dst=rgb)
        return np.asarray(cv2.flip(rgb, 0), dtype=np.uint8)  # GL's rows run bottom-up


def _frame_region(scene: mujoco.MjvScene, width: int, height: int, region: Region) -> None:
    """Narrow the scene's frustum to ``region`` of a ``width`` x ``height`` image, so that a
    viewport of the region's size shows exactly those pixels of the whole image (an
    off-axis projection, as a camera's region-of-interest read-out)."""
    left, top, w, h = region
    for cam in scene.camera[:2]:  # a mono render averages the two
        half = cam.frustum_top  # the whole image's half-height on the near plane
        pixel = 2.0 * half / height
        x0 = -half * width / height + left * pixel
        cam.frustum_center = x0 + 0.5 * w * pixel
        cam.frustum_width = 0.5 * w * pixel
        cam.frustum_top = half - top * pixel
        cam.frustum_bottom = half - (top + h) * pixel


@dataclass(frozen=True)
class CameraPose:
    """Where a rendered camera stood (its two GL cameras' positions and axes), to render
    more of the same view later from exactly there."""

    pos: tuple[tuple[float, ...], ...]
    forward: tuple[tuple[float, ...], ...]
    up: tuple[tuple[float, ...], ...]

    @classmethod
    def of(cls, scene: mujoco.MjvScene) -> CameraPose:
        """The pose of the scene's cameras as :meth:`mujoco.Renderer.update_scene` set them."""
        cams = scene.camera[:2]
        return cls(
            tuple(tuple(map(float, c.pos)) for c in cams),
            tuple(tuple(map(float, c.forward)) for c in cams),
            tuple(tuple(map(float, c.up)) for c in cams),
        )

    def apply(self, scene: mujoco.MjvScene) -> None:
        """Put the scene's cameras back where this pose was taken."""
        for c, pos, fwd, up in zip(scene.camera[:2], self.pos, self.forward, self.up, strict=True):
            c.pos, c.forward, c.up = pos, fwd, up


@dataclass(frozen=True)
class NeckPose:
    """Neck angles in radians: pan (yaw, positive turns the face to the robot's left) and tilt
    (pitch, positive looks down)."""

    pan: float
    tilt: float


class NicoHead:
    """The NICO head: set an expression and a neck pose, render any camera off-screen.

    Args:
        physics: a dm_control Physics of :func:`nicosim.paths.scene_xml` to wrap; without one
            the head loads the scene itself and renders with :class:`mujoco.Renderer`.
        code: initial expression code (default: the neutral preset).
    """

    def __init__(self, physics: Physics | None = None, code: npt.ArrayLike | None = None) -> None:
        self._physics = physics
        if physics is not None:
            self.model: mujoco.MjModel = physics.model.ptr
            self.data: mujoco.MjData = physics.data.ptr
        else:
            self.model = mujoco.MjModel.from_xml_path(str(paths.scene_xml()))
            self.data = mujoco.MjData(self.model)
        self.cameras: tuple[str, ...] = tuple(
            self.model.cam(i).name for i in range(self.model.ncam)
        )
        self._textures = LedTextures(self.model)
        self._options = {name: self._option(name) for name in self.cameras}
        self._views: dict[tuple[int, int], _View] = {}
        self._seen: dict[int, int] = {}  # id(physics contexts) -> texture version they hold
        self._joint = {n: self.model.joint(n) for n in ("head_pan", "head_tilt")}
        self._code = validate_code(preset("neutral") if code is None else code)
        self._leds = rasterize(self._code)
        self._textures.write(self._leds)
        mujoco.mj_forward(self.model, self.data)

    # -- state ---------------------------------------------------------------------------
    @property
    def code(self) -> npt.NDArray[np.float32]:
        """The current 16-parameter expression code (a copy)."""
        return self._code.copy()

    @property
    def leds(self) -> LedFace:
        """The LED matrices currently shown."""
        return self._leds

    @property
    def texture_version(self) -> int:
        """Counts texture rewrites; it changes only when the LEDs change."""
        return self._textures.version

    def set_expression(self, code: npt.ArrayLike, *, clip: bool = False) -> bool:
        """Show a 16-parameter expression code.

        Returns:
            True when the LEDs changed (and so the textures will be re-uploaded).

        Raises:
            InvalidInput: wrong length, NaN, or (without ``clip``) values outside [-1, 1].
        """
        return self.show_valid(validate_code(code, clip=clip))

    def show_valid(self, code: npt.NDArray[np.float32]) -> bool:
        """:meth:`set_expression` for a code already validated (a float32 vector of 16 in
        [-1, 1], e.g. from :func:`affect.expression.layout.validate_code`): the public entry
        points validate once and pass trusted arrays inward.

        Returns:
            True when the LEDs changed.
        """
        self._code = code
        leds = rasterize_valid(code)
        self._leds = leds
        return self._textures.write(leds)  # compares panel by panel, writes what changed

    def joint_range(self, name: str) -> tuple[float, float]:
        """(low, high) of ``head_pan`` or ``head_tilt``, radians."""
        lo, hi = self._joint[name].range
        return float(lo), float(hi)

    def set_neck(self, pan: float, tilt: float) -> None:
        """Pose the neck (radians) and hold it: sets the joints and the actuator targets.

        Raises:
            InvalidInput: a non-finite angle or one outside the joint's range.
        """
        for name, value in (("head_pan", pan), ("head_tilt", tilt)):
            lo, hi = self.joint_range(name)
            if not math.isfinite(value) or not lo - 1e-9 <= value <= hi + 1e-9:
                raise InvalidInput(
                    f"{name} = {value:.4g} rad ({math.degrees(value):.1f} degrees) is outside "
                    f"its range [{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] degrees"
                )
            self.data.qpos[self._joint[name].qposadr[0]] = value
            self.data.qvel[self._joint[name].dofadr[0]] = 0.0
            self.data.ctrl[self.model.actuator(name).id] = value
        mujoco.mj_forward(self.model, self.data)

    @property
    def neck(self) -> NeckPose:
        """The current neck angles."""
        qpos = self.data.qpos
        return NeckPose(
            pan=float(qpos[self._joint["head_pan"].qposadr[0]]),
            tilt=float(qpos[self._joint["head_tilt"].qposadr[0]]),
        )

    # -- rendering -----------------------------------------------------------------------
    def check_camera(self, camera: str) -> None:
        """Raise a InvalidInput listing the valid cameras when ``camera`` is not one of them."""
        if camera not in self.cameras:
            raise InvalidInput(
                f"unknown camera {camera!r}; valid cameras: {', '.join(self.cameras)}"
            )

    def scene_option(self, camera: str) -> mujoco.MjvOption:
        """What a render of ``camera`` draws: the eye cameras draw the participant's group."""
        return self._options[camera]

    @staticmethod
    def _option(camera: str) -> mujoco.MjvOption:
        option = mujoco.MjvOption()
        option.geomgroup[PARTICIPANT_GROUP] = camera in EYE_CAMERAS
        return option

    @staticmethod
    def check_size(width: int, height: int) -> None:
        """Raise a InvalidInput for an image size outside [16, 4096] pixels."""
        for what, v in (("width", width), ("height", height)):
            if not isinstance(v, int | np.integer) or not MIN_SIZE <= v <= MAX_SIZE:
                raise InvalidInput(
                    f"image {what} {v!r} must be an integer in [{MIN_SIZE}, {MAX_SIZE}]"
                )

    def render(
        self, camera: str = "front", width: int = 320, height: int = 240
    ) -> npt.NDArray[np.uint8]:
        """Render one camera off-screen (an eye camera sees the participant too).

        Returns:
            (height, width, 3) RGB uint8 image.
        """
        self.check_camera(camera)
        self.check_size(width, height)
        if self._physics is not None:
            return self._render_physics(camera, width, height)
        return self.current_view(width, height).draw(self.data, camera, self._options[camera])

    def render_region(
        self, camera: str, width: int, height: int, region: Region, pose: CameraPose | None
    ) -> npt.NDArray[np.uint8]:
        """The pixels of ``region`` of :meth:`render`'s image (seen from ``pose``, when
        given), rendered alone: what changed in a view whose camera has not moved.

        Raises:
            InvalidInput: a region not inside the image.
        """
        self.check_camera(camera)
        self.check_size(width, height)
        left, top, w, h = region
        if not (
            0 <= left and 0 <= top and 0 < w and 0 < h and left + w <= width and top + h <= height
        ):
            raise InvalidInput(f"region {region} is not inside the {width}x{height} image")
        view = self.current_view(width, height)
        return view.draw(self.data, camera, self._options[camera], region, pose)

    def rendered_pose(self, width: int, height: int) -> CameraPose:
        """Where the camera of the last render of this size stood."""
        return CameraPose.of(self._view(width, height).renderer.scene)

    def current_view(self, width: int, height: int) -> _View:
        """The renderer of this size, its context current and holding the LEDs as they are."""
        view = self._view(width, height)
        view.make_current()
        if view.seen != self._textures.version:
            self._textures.upload(view.context, since=view.seen)
            view.seen = self._textures.version
        return view

    def _view(self, width: int, height: int) -> _View:
        key = (width, height)
        if key not in self._views:
            ensure_gl_backend()
            # The off-screen buffer is sized from the model when a context is made: one of
            # exactly the image's size renders faster than a larger one (less to clear).
            vis = self.model.vis.global_
            saved = (vis.offwidth, vis.offheight)
            vis.offwidth, vis.offheight = width, height
            try:
                renderer = mujoco.Renderer(self.model, height, width)
            except Exception as exc:  # MuJoCo raises plain exceptions for GL failures
                raise InvalidInput(
                    f"cannot create an off-screen GL context ({exc}); install "
                    f"`apt-get install {DEBIAN_GL_PACKAGES}` or set MUJOCO_GL=egl|osmesa"
                ) from exc
            finally:
                vis.offwidth, vis.offheight = saved
            _track(self)
            # A new context gets its own copy of the LED atlas as it is now.
            renderer._gl_context.make_current()
            self._textures.prepare(renderer._mjr_context)
            self._views[key] = _View(renderer, self._textures.version)
        return self._views[key]

    def _render_physics(self, camera: str, width: int, height: int) -> npt.NDArray[np.uint8]:
        physics: Any = self._physics
        vis = self.model.vis.global_
        if width > vis.offwidth or height > vis.offheight:
            raise InvalidInput(
                f"{width}x{height} exceeds the physics' off-screen buffer "
                f"{vis.offwidth}x{vis.offheight}"
            )
        if physics._contexts is None:
            ensure_gl_backend()
        contexts = physics.contexts  # created on first use, with the textures as they are now
        if id(contexts) not in self._seen:
            _track(self)
        seen = self._seen.get(id(contexts), -1)
        with contexts.gl.make_current() as ctx:
            # dm_control skips making its context current when its own bookkeeping says it
            # already is; a mujoco.Renderer on this thread may have switched contexts since.
            ctx.call(contexts.gl._platform_make_current)
            if seen != self._textures.version:
                # dm_control may render on its own thread: a direct call would do nothing.
                ctx.call(self._textures.upload, contexts.mujoco.ptr, seen)
        self._seen[id(contexts)] = self._textures.version
        option = None
        if camera in EYE_CAMERAS:
            from dm_control.mujoco.wrapper.core import MjvOption

            option = MjvOption()  # dm_control's wrapper of mujoco.MjvOption
            option.geomgroup[PARTICIPANT_GROUP] = 1
        return np.asarray(
            physics.render(height=height, width=width, camera_id=camera, scene_option=option)
        )

    def close(self) -> None:
        """Free the renderers' GL contexts."""
        for view in self._views.values():
            view.renderer.close()
        self._views.clear()
        self._seen.clear()

    def __enter__(self) -> NicoHead:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
