"""Procedural faces for the synthetic actors: a shaded head with hair, eyes, brows, nose and
lips, drawn with OpenCV so that dlib's real HOG face detector finds it.

What is drawn (identity, expression, pose) is described in
:mod:`affect.data.synthetic.face_params`, whose names are re-exported here.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np
import numpy.typing as npt

from affect.data.synthetic.face_params import (
    EMOTION_EXPRESSIONS,
    Expression,
    FaceIdentity,
    Pose,
    random_identity,
)

__all__ = [
    "EMOTION_EXPRESSIONS",
    "Expression",
    "FaceIdentity",
    "Pose",
    "draw_features",
    "finish",
    "random_identity",
    "render_face",
    "render_head",
]


def _pt(cx: float, cy: float, h: float, x: float, y: float) -> tuple[int, int]:
    return round(cx + x * h), round(cy + y * h)


def render_face(
    ident: FaceIdentity,
    expr: Expression,
    pose: Pose,
    size: tuple[int, int],
    light: float = 0.0,
    background: float = 115.0,
) -> npt.NDArray[np.uint8]:
    """Draw one RGB frame (height x width x 3) of the face.

    Args:
        ident: the face.
        expr: the expression now.
        pose: where the head is.
        size: (width, height) of the frame.
        light: side-lighting strength in [-1, 1] (shading from left or right).
        background: grey level of the backdrop.
    """
    img = render_head(ident, pose, size, light, background)
    draw_features(img, ident, expr, pose)
    return finish(img, pose, 0.0, 0.0)


def render_head(
    ident: FaceIdentity,
    pose: Pose,
    size: tuple[int, int],
    light: float = 0.0,
    background: float = 115.0,
) -> npt.NDArray[np.uint8]:
    """Backdrop, neck, hair and the shaded face oval, without the moving features.

    A clip draws this once and moves it with :func:`finish`: the shading is the costly part.
    """
    w, hgt = size
    cx, cy, h = pose.cx, pose.cy, pose.half_height
    fw = ident.width * h
    skin = np.array(ident.skin, np.float32)
    yy, xx = _grid(hgt, w)
    img = np.empty((hgt, w, 3), np.float32)
    img[:] = background * (0.85 + 0.3 * yy[..., None] / hgt)
    hair = tuple(float(c) for c in ident.hair)
    cv2.rectangle(
        img,
        _pt(cx, cy, h, -0.42, 0.5),
        _pt(cx, cy, h, 0.42, 3.0),
        tuple((skin * 0.78).tolist()),
        -1,
    )  # neck
    cv2.ellipse(
        img, _pt(cx, cy, h, 0, -0.15), (round(fw * 1.1), round(h * 0.98)), 0, 0, 360, hair, -1
    )
    # Shade only the face's bounding rectangle: most of the frame is backdrop.
    x0, x1 = max(0, int(cx - fw) - 1), min(w, int(cx + fw) + 2)
    y0, y1 = max(0, int(cy - h) - 1), min(hgt, int(cy + h) + 2)
    u = (xx[y0:y1, x0:x1] - cx) / fw
    d = u**2 + ((yy[y0:y1, x0:x1] - cy) / h) ** 2
    shade = 1.0 - 0.35 * d + 0.25 * light * u
    region = img[y0:y1, x0:x1]
    inside = d <= 1.0
    region[inside] = skin[None, :] * shade[inside][:, None]
    cv2.ellipse(
        img, _pt(cx, cy, h, 0, -0.72), (round(fw * 0.95), round(h * 0.35)), 0, 180, 360, hair, -1
    )  # fringe
    return np.clip(img, 0, 255).astype(np.uint8)


def draw_features(
    img: npt.NDArray[np.uint8], ident: FaceIdentity, expr: Expression, pose: Pose
) -> None:
    """Draw eyes, brows, nose and mouth of ``expr`` on ``img`` (in place)."""
    cx, cy, h = pose.cx, pose.cy, pose.half_height
    skin = np.array(ident.skin, np.float32)
    # Brows darker than the hair and the skin, as real brows read against the face.
    brow_colour = tuple(float(c) for c in np.minimum(ident.hair, skin * 0.45) * 0.7)
    ey = ident.eye_y
    for s in (-1, 1):
        ex = s * ident.eye_dx
        cv2.ellipse(
            img,
            _pt(cx, cy, h, ex, ey),
            (round(h * ident.eye_size * 1.6), round(h * 0.12)),
            0,
            0,
            360,
            tuple((skin * 0.74).tolist()),
            -1,
        )  # socket
        lid = max(0.0, min(1.6, expr.eye_open))
        cv2.ellipse(
            img,
            _pt(cx, cy, h, ex, ey),
            (round(h * ident.eye_size), max(1, round(h * 0.065 * lid))),
            0,
            0,
            360,
            (235, 235, 232),
            -1,
        )
        if lid > 0.25:
            cv2.circle(img, _pt(cx, cy, h, ex, ey), max(1, round(h * 0.045)), (45, 38, 35), -1)
        by = ey - ident.brow_gap - 0.13 * expr.brow_raise
        inner = by + 0.1 * (-expr.brow_tilt)  # inner end down for anger, up for sadness
        brow = [
            _pt(cx, cy, h, s * (ident.eye_dx - 0.17), inner),
            _pt(cx, cy, h, s * ident.eye_dx, by - 0.03),
            _pt(cx, cy, h, s * (ident.eye_dx + 0.18), by + 0.02),
        ]
        cv2.polylines(
            img, [np.array(brow, np.int32)], False, brow_colour, max(2, round(h * ident.brow_thick))
        )
    ny = 0.22
    cv2.line(
        img,
        _pt(cx, cy, h, 0.05, ey + 0.06),
        _pt(cx, cy, h, 0.08, ny - 0.03),
        tuple((skin * 0.7).tolist()),
        max(1, round(h * 0.025)),
    )
    cv2.ellipse(
        img,
        _pt(cx, cy, h, 0, ny),
        (round(h * 0.13), round(h * 0.05)),
        0,
        0,
        180,
        tuple((skin * 0.55).tolist()),
        -1,
    )
    my, mw = ident.mouth_y, ident.mouth_w * (1.0 + 0.3 * expr.mouth_width)
    corner = my - 0.13 * expr.smile
    jaw = 0.16 * max(0.0, expr.mouth_open)
    upper = [(-mw, corner), (-0.4 * mw, my - 0.03), (0.4 * mw, my - 0.03), (mw, corner)]
    lower = [
        (mw, corner),
        (0.4 * mw, my + 0.05 + jaw + 0.03 * max(0.0, expr.smile)),
        (-0.4 * mw, my + 0.05 + jaw + 0.03 * max(0.0, expr.smile)),
    ]
    poly = np.array([_pt(cx, cy, h, x, y) for x, y in upper + lower], np.int32)
    cv2.fillPoly(img, [poly], tuple(float(c) for c in ident.lip))
    if jaw > 0.015:
        cv2.ellipse(
            img,
            _pt(cx, cy, h, 0, my + 0.01 + jaw / 2),
            (round(h * mw * 0.75), max(1, round(h * jaw * 0.55))),
            0,
            0,
            360,
            (40, 22, 25),
            -1,
        )


def finish(img: npt.NDArray[np.uint8], pose: Pose, dx: float, dy: float) -> npt.NDArray[np.uint8]:
    """Roll the head by ``pose.roll_deg`` about its centre, shift it by (dx, dy), blur."""
    h, w = img.shape[:2]
    out = img
    if pose.roll_deg or dx or dy:
        m = np.asarray(cv2.getRotationMatrix2D((pose.cx, pose.cy), pose.roll_deg, 1.0))
        m[:, 2] += np.array([dx, dy])
        # uint8 warps and blurs are several times faster than float ones
        out = np.asarray(
            cv2.warpAffine(img, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT),
            np.uint8,
        )
    return np.asarray(cv2.GaussianBlur(out, (0, 0), max(0.8, pose.half_height / 70.0)), np.uint8)


@functools.lru_cache(maxsize=4)
def _grid(height: int, width: int) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    yy.setflags(write=False)
    xx.setflags(write=False)
    return yy, xx
