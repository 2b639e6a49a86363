"""The participant across the table: where the stand-in sits and moves, and the clip on its face.

The stand-in is the ``participant`` mocap body of ``scene.xml``: a face screen of 0.40 x 0.30 m
on a torso, drawn only for the eye cameras. :class:`Seat` places it from a
:class:`~nicosim.eyes.config.SensingConfig` (relative to NICO's left eye with the head at
rest), sways it about the seat when asked, and aims the participant's light at the seat.

:class:`ScreenVideo` plays a clip on the screen. A clip's pixels have no physical size, so the
screen shows a fixed 4:3 window of the clip around its face, scaled so that the face box is
life-size (:data:`FACE_BOX_M` of the screen's 0.30 m): the window is set once per clip from
the face the detector finds in its first frame (the whole frame when it finds none). Each
frame is written into the model's ``participant_video`` texture and only the rows that
changed are sent to the GL context, as :mod:`nicosim.leds` does for the LED face.
"""

from __future__ import annotations

import math
from typing import Final

import cv2
import mujoco
import numpy as np
import numpy.typing as npt

from affect.perception.face_crops import Box
from nicosim.eyes.config import SensingConfig
from nicosim.head import NicoHead
from nicosim.leds import respecify, upload_rows

__all__ = [
    "FACE_BOX_M",
    "SCREEN_M",
    "ScreenVideo",
    "Seat",
    "SeatedScene",
    "seat_still",
    "sway",
]

SCREEN_M: Final = (0.40, 0.30)
"""The face screen's width and height (``participant_screen`` in ``scene.xml``)."""
FACE_BOX_M: Final = 0.14
"""Height of the detector's face box on a life-size adult face (brow to chin, about)."""
_LIGHT_FROM_FACE: Final = np.array([-0.5, 0.0, 0.5])
"""The participant's light: half a metre towards NICO and above the face, aimed at it."""
SWAY_PERIODS_S: Final = (4.3, 5.9, 3.2)
"""Periods of the sway along x (towards NICO), y (sideways) and z; incommensurate, so the
motion does not repeat within a dialogue."""
_SWAY_SHARE: Final = (0.5, 1.0, 0.3)  # people lean sideways more than forwards or up


def sway(t: float, amplitude: float) -> npt.NDArray[np.float64]:
    """The stand-in's displacement from its seat at ``t`` seconds into a dialogue (metres)."""
    phases = (0.0, 1.1, 0.4)
    return np.array(
        [
            amplitude * share * math.sin(2.0 * math.pi * t / period + phase)
            for share, period, phase in zip(_SWAY_SHARE, SWAY_PERIODS_S, phases, strict=True)
        ]
    )


class Seat:
    """The participant's place in one model: the stand-in's pose and the light on it.

    Args:
        model, data: a model of ``scene.xml`` (the light is aimed in ``model``).
        config: where the participant sits.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, config: SensingConfig) -> None:
        self.model, self.data, self.config = model, data, config
        body = model.body("participant")
        self._mocap = int(body.mocapid[0])
        rest = mujoco.MjData(model)  # the head at rest, whatever the neck does now
        mujoco.mj_kinematics(model, rest)
        mujoco.mj_camlight(model, rest)  # cameras are placed here, not by mj_kinematics
        self.eye = np.array(rest.cam("left_eye").xpos)
        self.centre = self.eye + np.array([config.distance_m, config.offset_m, config.height_m])
        light = model.light("participant_light")
        model.light_pos[light.id] = self.centre + _LIGHT_FROM_FACE
        model.light_dir[light.id] = -_LIGHT_FROM_FACE / np.linalg.norm(_LIGHT_FROM_FACE)
        self.geoms = np.flatnonzero(model.geom_bodyid == body.id)
        """The stand-in's geoms."""
        screen = np.array([model.geom("participant_screen").id])
        self.changing = self.geoms if config.sway_m > 0 else screen
        """The geoms whose pixels change during a dialogue: the screen, or all when moving."""
        self.place(0.0)

    @property
    def bearing_deg(self) -> float:
        """The seat's direction from the left eye, degrees to the robot's left."""
        d = self.centre - self.eye
        return math.degrees(math.atan2(d[1], d[0]))

    def place(self, t: float) -> None:
        """Put the stand-in where it is ``t`` seconds into the dialogue."""
        self.data.mocap_pos[self._mocap] = self.centre + sway(t, self.config.sway_m)


class ScreenVideo:
    """The clip on the stand-in's screen: the model's ``participant_video`` texture.

    Args:
        model: a model of ``scene.xml``.
    """

    def __init__(self, model: mujoco.MjModel, texture: str = "participant_video") -> None:
        tex = model.texture(texture)
        self.height, self.width = int(tex.height[0]), int(tex.width[0])
        self.tex_id = int(tex.id)
        self._rgba = np.full((self.height, self.width, 4), 255, np.uint8)
        self._rgb = np.zeros((self.height, self.width, 3), np.uint8)
        self._window: npt.NDArray[np.float64] | None = None
        self._changed: tuple[int, int] | None = (0, self.height)

    def frame_on(self, frame_shape: tuple[int, ...], face: Box | None) -> None:
        """Choose the clip's window for a new clip of frames of ``frame_shape``, around
        ``face`` (its first frame's face box; None: the whole frame)."""
        fh, fw = frame_shape[:2]
        if face is None:
            cx, cy, side = fw / 2.0, fh / 2.0, max(fh, fw * 3 / 4)
        else:
            cx, cy = (face.left + face.right) / 2.0, (face.top + face.bottom) / 2.0
            side = (face.bottom - face.top) * SCREEN_M[1] / FACE_BOX_M  # clip pixels in 0.30 m
        s = self.height / side  # texels per clip pixel
        # clip (x, y) -> texel: scaled about the window's centre, which lands on the screen's
        self._window = np.array(
            [[s, 0.0, self.width / 2 - s * cx], [0.0, s, self.height / 2 - s * cy]]
        )

    def write(self, frame: npt.NDArray[np.uint8]) -> None:
        """Show ``frame`` (RGB, of the shape given to :meth:`frame_on`)."""
        if self._window is None:
            self.frame_on(frame.shape, None)
        assert self._window is not None
        new = cv2.warpAffine(
            frame,
            self._window,
            (self.width, self.height),
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        )
        # Rows compared as 8-byte words (640 RGB texels are 240 of them): a third the time.
        words = (self.height, -1)
        shown = self._rgb.reshape(words).view(np.uint64)
        rows = np.flatnonzero(np.any(new.reshape(words).view(np.uint64) != shown, axis=1))
        if rows.size:
            lo, hi = int(rows[0]), int(rows[-1]) + 1
            self._rgb[lo:hi] = new[lo:hi]
            cv2.cvtColor(new[lo:hi], cv2.COLOR_RGB2RGBA, dst=self._rgba[lo:hi])
            pending = self._changed
            self._changed = (
                (lo, hi) if pending is None else (min(lo, pending[0]), max(hi, pending[1]))
            )

    def prepare(self, context: mujoco.MjrContext) -> None:
        """Give a new context the texture as it is now (its GL context current)."""
        respecify(int(context.texture[self.tex_id]), self._rgba)
        self._changed = None

    def upload(self, context: mujoco.MjrContext) -> None:
        """Send the rows changed since the last upload (the GL context current)."""
        if self._changed is not None:
            upload_rows(int(context.texture[self.tex_id]), self._rgba, *self._changed)
            self._changed = None


class SeatedScene:
    """The participant seated in one head's scene, a clip on their screen, for renders of one
    size: what the eye sensing, the eye video and a still render of the eye share.

    Args:
        head: the head whose model holds the participant (the light is aimed in it).
        config: where the participant sits.
        size: (width, height) of the renders that show the screen (their GL context gets the
            texture).
    """

    def __init__(self, head: NicoHead, config: SensingConfig, size: tuple[int, int]) -> None:
        self.head, self.size = head, size
        self.seat = Seat(head.model, head.data, config)
        self.screen = ScreenVideo(head.model)
        self._context = head.current_view(*size).context
        self.screen.prepare(self._context)

    def show(self, frame: npt.NDArray[np.uint8], t: float) -> None:
        """The stand-in where it is ``t`` seconds into the dialogue, ``frame`` on its screen
        (the physics is not stepped: the caller's next ``mj_forward`` or ``mj_step`` places
        the stand-in's geoms)."""
        self.seat.place(t)
        self.screen.write(frame)
        self.head.current_view(*self.size)  # its context current
        self.screen.upload(self._context)


def seat_still(
    head: NicoHead,
    frame: npt.NDArray[np.uint8],
    size: tuple[int, int],
    config: SensingConfig | None = None,
) -> SeatedScene:
    """Seat the participant in ``head``'s scene showing ``frame`` on their screen, for renders
    of ``size`` (a still picture: :mod:`nicosim.eyes.sensing` plays clips)."""
    from affect.perception.face_crops import FaceDetector

    scene = SeatedScene(head, config or SensingConfig(sensing="eyes"), size)
    scene.screen.frame_on(frame.shape, FaceDetector().detect(frame))
    scene.show(frame, 0.0)
    mujoco.mj_forward(head.model, head.data)
    return scene
