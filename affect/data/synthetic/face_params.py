"""What a synthetic actor's face is: identity, expression and pose (drawn by
:mod:`affect.data.synthetic.face`).

An identity fixes face shape, skin and hair colour and where the features sit; an
:class:`Expression` moves brows, lids, lip corners and jaw (the action units that carry the
five emotions: brow lowerer for anger, lip-corner puller for happiness, inner-brow raiser
and lip-corner depressor for sadness, brow raiser and jaw drop for surprise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "EMOTION_EXPRESSIONS",
    "HAIR_COLOURS",
    "SKIN_TONES",
    "Expression",
    "FaceIdentity",
    "Pose",
    "random_identity",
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
