"""Procedural faces for the synthetic actors: a shaded head with hair, eyes, brows, nose and
lips, drawn with OpenCV so that dlib's real HOG face detector finds it.

An identity fixes face shape, skin and hair colour and where the features sit; an
:class:`Expression` moves brows, lids, lip corners and jaw (the action units that carry the
five emotions: brow lowerer for anger, lip-corner puller for happiness, inner-brow raiser
and lip-corner depressor for sadness, brow raiser and jaw drop for surprise).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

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

SKIN_TONES = np.array(
    [
        (250, 220, 195),
        (238, 196, 165),
        (222, 172, 135),
        (196, 138, 104),
        (160, 108, 78),
        (120, 80, 56),
    ],
    np.float32,
)
HAIR_COLOURS = np.array(
    [(28, 22, 20), (70, 45, 28), (120, 80, 45), (60, 60, 62), (110, 50, 25)], np.float32
)


@dataclass(frozen=True)
class FaceIdentity:
    """What makes one synthetic actor's face theirs (lengths in face half-heights)."""

    width: float
    """Half-width of the face oval over its half-height."""
    skin: tuple[float, float, float]
    """Skin RGB."""
    hair: tuple[float, float, float]
    """Hair and brow RGB."""
    eye_dx: float
    """Eye distance from the midline."""
    eye_y: float
    """Eye height (negative is above the centre)."""
    eye_size: float
    """Eye half-width."""
    brow_gap: float
    """Brow height above the eye."""
    brow_thick: float
    """Brow stroke thickness."""
    mouth_y: float
    """Mouth height below the centre."""
    mouth_w: float
    """Mouth half-width."""
    lip: tuple[float, float, float]
    """Lip RGB."""


@dataclass(frozen=True)
class Expression:
    """Face action, 0 everywhere for a neutral face (eye_open 1)."""

    brow_raise: float = 0.0
    """Brows up (+) or down (-)."""
    brow_tilt: float = 0.0
    """Inner brow ends up (+, sadness) or down (-, anger)."""
    eye_open: float = 1.0
    """Lid opening: 1 normal, 0 closed, 1.5 wide."""
    smile: float = 0.0
    """Lip corners up (+) or down (-)."""
    mouth_open: float = 0.0
    """Jaw drop, 0 closed, 1 wide open."""
    mouth_width: float = 0.0
    """Lips stretched (+) or pressed narrow (-)."""

    def scaled_add(self, other: Expression, k: float) -> Expression:
        """self + k * (other - neutral)."""
        return Expression(
            self.brow_raise + k * other.brow_raise,
            self.brow_tilt + k * other.brow_tilt,
            self.eye_open + k * (other.eye_open - 1.0),
            self.smile + k * other.smile,
            self.mouth_open + k * other.mouth_open,
            self.mouth_width + k * other.mouth_width,
        )


EMOTION_EXPRESSIONS: dict[str, Expression] = {
    "anger": Expression(
        brow_raise=-0.8, brow_tilt=-1.0, eye_open=0.75, smile=-0.2, mouth_width=-0.3
    ),
    "happiness": Expression(
        brow_raise=0.15, eye_open=0.7, smile=1.2, mouth_open=0.3, mouth_width=0.5
    ),
    "sadness": Expression(
        brow_raise=0.1, brow_tilt=1.0, eye_open=0.7, smile=-0.9, mouth_width=-0.1
    ),
    "surprise": Expression(
        brow_raise=1.0, brow_tilt=0.2, eye_open=1.45, mouth_open=0.9, mouth_width=-0.25
    ),
    "neutral": Expression(),
}
"""Apex displacement of each emotion from the actor's resting face, at intensity 1."""


@dataclass(frozen=True)
class Pose:
    """Head placement in the frame."""

    cx: float
    """Face centre x in pixels."""
    cy: float
    """Face centre y in pixels."""
    half_height: float
    """Face half-height in pixels."""
    roll_deg: float = 0.0
    """In-plane rotation."""


def random_identity(rng: np.random.Generator, spread: float = 1.0) -> FaceIdentity:
    """A random face; ``spread`` scales how far identities differ from the average face."""

    def u(mid: float, half: float) -> float:
        return float(mid + spread * rng.uniform(-half, half))

    skin = SKIN_TONES[rng.integers(len(SKIN_TONES))] * rng.uniform(0.93, 1.05)
    return FaceIdentity(
        width=u(0.78, 0.08),
        skin=tuple(np.clip(skin, 0, 255).tolist()),
        hair=tuple(HAIR_COLOURS[rng.integers(len(HAIR_COLOURS))].tolist()),
        eye_dx=u(0.33, 0.04),
        eye_y=u(-0.12, 0.04),
        eye_size=u(0.13, 0.02),
        brow_gap=u(0.17, 0.03),
        brow_thick=u(0.055, 0.015),
        mouth_y=u(0.5, 0.05),
        mouth_w=u(0.3, 0.05),
        lip=tuple((np.array([170.0, 80.0, 80.0]) * rng.uniform(0.75, 1.0)).tolist()),
    )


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
