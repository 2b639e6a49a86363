"""The left eye's view, rendered whole only when the eye has turned.

On a software rasteriser a 1920x1080 view of the room costs far more than the few hundred
thousand pixels of it that change while NICO looks at a participant: the screen playing their
clip, and the stand-in when it moves. :class:`EyeView` keeps the last image and renders the
whole view again only when the camera has moved by more than :data:`POSE_TOLERANCE_PX` of a
pixel since the last whole render; otherwise it renders only the stand-in's rectangle
(its projected bounds now and in the last frame), from exactly the camera pose of that whole
render, through an off-axis frustum (:meth:`nicosim.head.NicoHead.render_region`). The image is
then exactly a render from that pose: everything outside the rectangle is static.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
import numpy.typing as npt

from nicosim.head import CameraPose, NicoHead, Region

__all__ = ["POSE_TOLERANCE_PX", "EyeView"]

POSE_TOLERANCE_PX: Final = 0.25
"""Largest shift of the image, in pixels, that still counts as the same pose: a change of the
camera's axes of 0.25 / focal length (radians; 2.4e-4 at 1920x1080 and 60 degrees), or of its
position by as many metres (a quarter pixel at 1 m)."""
_PAD: Final = 3  # pixels around the projected bounds (edges, filtering of the texture)
_CORNERS: Final = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
"""The 8 corners of a unit box, as signs of its half-sizes."""


class EyeView:
    """One camera's image of the scene, kept between frames.

    Args:
        head: the head whose camera renders.
        camera: the camera (``left_eye``).
        resolution: (width, height).
        moving: the geoms whose pixels may change while the camera stands still.
    """

    def __init__(
        self,
        head: NicoHead,
        camera: str,
        resolution: tuple[int, int],
        moving: npt.NDArray[np.int64],
    ) -> None:
        self.head, self.camera = head, camera
        self.width, self.height = resolution
        self._moving = moving
        self._image: npt.NDArray[np.uint8] | None = None
        self._pose: CameraPose | None = None
        self._stood: npt.NDArray[np.float64] | None = None  # camera position and axes then
        self._last: Region | None = None
        fovy = math.radians(float(head.model.cam(camera).fovy[0]))
        self._focal = 0.5 * self.height / math.tan(0.5 * fovy)
        self._tolerance = POSE_TOLERANCE_PX / self._focal
        self.whole = self.partial = 0
        """Whole renders and region renders so far."""

    @property
    def bounds(self) -> Region | None:
        """The changing geoms' pixel rectangle in the last frame (None: none yet, or out of
        view)."""
        return self._last

    def invalidate(self) -> None:
        """Start afresh: render the next frame whole and forget the last frame's bounds (the
        pixels at a region's edges may differ from a whole render's by the rasteriser's
        rounding, so a clip's images depend on nothing that came before it)."""
        self._image, self._pose, self._last, self._stood = None, None, None, None

    def frame(self) -> npt.NDArray[np.uint8]:
        """The camera's image now: (height, width, 3) RGB, an array this view reuses (copy
        it to keep it past the next frame)."""
        head, w, h = self.head, self.width, self.height
        cam = head.data.cam(self.camera)
        stood = np.concatenate([cam.xpos, cam.xmat])
        now = self._bounds()
        moved = self._stood is None or np.max(np.abs(stood - self._stood)) > self._tolerance
        if self._image is None or self._pose is None or moved:
            self._image = head.render(self.camera, w, h)
            self._pose, self._stood = head.rendered_pose(w, h), stood
            self.whole += 1
        else:
            region = now if self._last is None else _union(now, self._last)
            if region is not None:
                x, y, rw, rh = region
                self._image[y : y + rh, x : x + rw] = head.render_region(
                    self.camera, w, h, region, self._pose
                )
            self.partial += 1
        self._last = now
        return self._image

    def _bounds(self) -> Region | None:
        """The moving geoms' pixel rectangle (None: out of view), padded, inside the image."""
        data, model = self.head.data, self.head.model
        cam = data.cam(self.camera)
        corners = []
        for g in self._moving:
            local = model.geom_aabb[g, :3] + _CORNERS * model.geom_aabb[g, 3:]
            corners.append(data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T)
        pts = (np.concatenate(corners) - cam.xpos) @ cam.xmat.reshape(3, 3)  # camera frame
        depth = -pts[:, 2]  # MuJoCo cameras look along -z
        if np.any(depth <= 1e-6):
            return (0, 0, self.width, self.height)  # reaches behind the camera
        u = self.width / 2.0 + self._focal * pts[:, 0] / depth
        v = self.height / 2.0 - self._focal * pts[:, 1] / depth
        x0 = max(0, math.floor(u.min()) - _PAD)
        y0 = max(0, math.floor(v.min()) - _PAD)
        x1 = min(self.width, math.ceil(u.max()) + _PAD)
        y1 = min(self.height, math.ceil(v.max()) + _PAD)
        if x1 <= x0 or y1 <= y0:
            return None
        return (x0, y0, x1 - x0, y1 - y0)


def _union(a: Region | None, b: Region | None) -> Region | None:
    if a is None or b is None:
        return a or b
    x0, y0 = min(a[0], b[0]), min(a[1], b[1])
    x1, y1 = max(a[0] + a[2], b[0] + b[2]), max(a[1] + a[3], b[1] + b[3])
    return (x0, y0, x1 - x0, y1 - y0)
