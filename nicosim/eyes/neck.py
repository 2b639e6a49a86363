"""A neck that keeps the participant's face in view: pan and tilt steered toward the face box.

Each frame, the error between the face box's centre and the image centre is turned into
angles through the eye camera's focal length; the face's direction is then the neck's angle
plus that error, and the position actuators' targets move toward it by at most
:attr:`NeckConfig.max_step_deg` per frame (so the face moves little enough between frames for
the detector to keep tracking it), clipped to the actuators' control ranges. Inside the dead
band the targets hold, and the head comes to rest. The physics is stepped in time with the
frames (:meth:`NeckTracker.advance`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from affect.perception.face_crops import Box
from nicosim.head import NeckPose, NicoHead

__all__ = ["NeckConfig", "NeckTracker"]


@dataclass(frozen=True)
class NeckConfig:
    """How the neck follows the face."""

    max_step_deg: float = 1.5
    """Largest change of a target per frame (degrees): 37.5 degrees a second at 25 fps."""
    deadband_deg: float = 2.0
    """An error smaller than this leaves the target where it is: the face counts as centred,
    and a head that moves a little in its clip does not keep the neck (and the view) moving."""


class NeckTracker:
    """Steers one head's neck toward the face that ``camera`` sees.

    Args:
        head: the head (its model is stepped).
        camera: the eye camera whose image the boxes are in.
        resolution: that image's (width, height).
        config: the controller's settings.
    """

    def __init__(
        self,
        head: NicoHead,
        camera: str,
        resolution: tuple[int, int],
        config: NeckConfig | None = None,
    ) -> None:
        self.head, self.config = head, config or NeckConfig()
        model = head.model
        self.width, self.height = resolution
        fovy = math.radians(float(model.cam(camera).fovy[0]))
        self.focal = 0.5 * self.height / math.tan(0.5 * fovy)  # pixels per unit tangent
        self._act = {n: int(model.actuator(n).id) for n in ("head_pan", "head_tilt")}
        self._range = {
            n: (float(model.actuator_ctrlrange[i, 0]), float(model.actuator_ctrlrange[i, 1]))
            for n, i in self._act.items()
        }

    def reset(self) -> None:
        """The head at rest, looking straight ahead."""
        self.head.set_neck(0.0, 0.0)

    def error_deg(self, box: Box) -> tuple[float, float]:
        """Pan and tilt errors (degrees) of a box: how far the neck should turn to centre it
        (pan positive to the robot's left, tilt positive down)."""
        cx, cy = (box.left + box.right) / 2.0, (box.top + box.bottom) / 2.0
        # Image right is the robot's right (pan negative); image down is tilt positive.
        pan = -math.degrees(math.atan((cx - self.width / 2.0) / self.focal))
        tilt = math.degrees(math.atan((cy - self.height / 2.0) / self.focal))
        return pan, tilt

    def steer(self, box: Box | None) -> None:
        """New actuator targets from the face seen in the last frame (None: hold)."""
        if box is None:
            return
        now = self.head.neck
        ctrl = self.head.data.ctrl
        most = math.radians(self.config.max_step_deg)
        for name, angle, error in zip(
            ("head_pan", "head_tilt"), (now.pan, now.tilt), self.error_deg(box), strict=True
        ):
            if abs(error) < self.config.deadband_deg:
                continue
            target = float(ctrl[self._act[name]])
            toward = angle + math.radians(error)  # where the face is
            lo, hi = self._range[name]
            step = float(np.clip(toward, target - most, target + most))
            ctrl[self._act[name]] = min(hi, max(lo, step))

    def advance(self, seconds: float) -> NeckPose:
        """Step the physics by ``seconds`` (the time to the next frame); the neck's pose."""
        model, data = self.head.model, self.head.data
        for _ in range(max(1, round(seconds / model.opt.timestep))):
            mujoco.mj_step(model, data)
        return self.head.neck
