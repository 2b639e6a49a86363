"""What a synthetic actor's face is: identity, expression and head pose (drawn by
:mod:`affect.data.synthetic.face`).

An identity fixes face shape, skin, hair and where the features sit, with a real face's
proportions (eyes at mid-height of the head, the nose base and the mouth in the lower
third). An :class:`Expression` is a small set of facial action units (FACS, Ekman and
Friesen): inner and outer brow raiser (AU1, AU2), brow lowerer (AU4: brows down and drawn
together, vertical furrows between them), upper-lid raiser (AU5), cheek raiser and lid
tightener (AU6, AU7), lip-corner puller and depressor (AU12, AU15), chin raiser (AU17), lip
press (AU23/24), lips apart showing the teeth (AU25, with AU10 baring them) and jaw drop
(AU26). The five emotions are the prototypes of :data:`EMOTION_EXPRESSIONS`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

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
IRIS_COLOURS = np.array([(62, 40, 28), (95, 65, 40), (70, 95, 120), (80, 100, 70)], np.float32)
HAIR_STYLES = 4
"""Short, side-parted, long (hair down the sides of the face), receding."""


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
    jaw: float = 0.18
    """How much the face narrows towards the chin (0: an ellipse)."""
    nose_w: float = 0.12
    """Half-width of the nose at the wings."""
    nose_y: float = 0.3
    """Height of the nose base below the centre."""
    lip_full: float = 1.0
    """Lip thickness factor."""
    iris: tuple[float, float, float] = (62.0, 40.0, 28.0)
    """Iris RGB."""
    hair_style: int = 0
    """One of :data:`HAIR_STYLES` styles."""
    brow_arch: float = 0.03
    """Height of the brow's arch."""
    eye_tilt: float = 0.0
    """Outer eye corner above (+) or below (-) the inner one."""


@dataclass(frozen=True)
class Expression:
    """Face action, 0 everywhere for a neutral face (``eye_open`` 1): action-unit strengths,
    about 1 at a strong expression."""

    brow_raise: float = 0.0
    """Brows up (+, AU1+2) or down (-, AU4)."""
    brow_tilt: float = 0.0
    """Inner brow ends up (+, AU1: sadness) or down (-, AU4: anger)."""
    eye_open: float = 1.0
    """Lid opening: 1 normal, 0 closed, 1.5 wide (AU5, sclera above the iris)."""
    smile: float = 0.0
    """Lip corners up and back (+, AU12) or down (-, AU15)."""
    mouth_open: float = 0.0
    """Jaw drop (AU26/27), 0 closed, 1 wide open."""
    mouth_width: float = 0.0
    """Lips stretched (+) or pressed narrow (-)."""
    brow_knit: float = 0.0
    """Brows drawn together, vertical furrows between them (AU4)."""
    cheek_raise: float = 0.0
    """Cheeks up, lower lids pushed up, deep nasolabial folds (AU6)."""
    lid_tighten: float = 0.0
    """Lids narrowed, the lower one raised and straight (AU7)."""
    lip_press: float = 0.0
    """Lips pressed thin (AU23/24)."""
    teeth: float = 0.0
    """Lips apart over the teeth, the upper lip raised (AU25 with AU10)."""
    chin_raise: float = 0.0
    """Lower lip pushed up, chin bunched (AU17)."""
    gaze_down: float = 0.0
    """Eyes looking down, the upper lids following them (AU64)."""

    def scaled_add(self, other: Expression, k: float) -> Expression:
        """self + k * (other - neutral)."""
        rest = Expression()
        return Expression(
            **{
                f.name: getattr(self, f.name) + k * (getattr(other, f.name) - getattr(rest, f.name))
                for f in fields(Expression)
            }
        )


EMOTION_EXPRESSIONS: dict[str, Expression] = {
    # AU4 + AU7 + AU10 + AU25/26: lowered, knitted brows, a hard stare, a shouting mouth
    # baring both rows of teeth, its corners pulled down.
    "anger": Expression(
        brow_raise=-1.0,
        brow_tilt=-1.1,
        brow_knit=1.2,
        lid_tighten=0.3,
        teeth=1.0,
        mouth_open=0.7,
        smile=-1.0,
        mouth_width=0.3,
        lip_press=0.2,
    ),
    # AU6 + AU12 + AU25: the Duchenne smile, wide, corners up, upper teeth showing.
    "happiness": Expression(
        cheek_raise=1.0, smile=1.2, mouth_width=0.6, teeth=1.0, mouth_open=0.15, eye_open=0.85
    ),
    # AU1 + AU4 + AU15 + AU17 + AU24 + AU64: inner brows up, lids low over a lowered gaze,
    # lips pressed with the corners down and the chin raised.
    "sadness": Expression(
        brow_raise=-0.3,
        brow_tilt=1.2,
        brow_knit=0.5,
        eye_open=0.4,
        gaze_down=1.0,
        smile=-0.8,
        chin_raise=0.6,
        lip_press=1.0,
        mouth_width=-0.5,
    ),
    # AU1 + AU2 + AU5 + AU26: brows high and arched, eyes wide, jaw dropped.
    "surprise": Expression(
        brow_raise=1.0, brow_tilt=0.1, eye_open=1.5, mouth_open=0.9, mouth_width=-0.3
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


def random_identity(
    rng: np.random.Generator, spread: float = 1.0, traits: np.random.Generator | None = None
) -> FaceIdentity:
    """A random face; ``spread`` scales how far identities differ from the average face.

    Args:
        rng: draws the face's first eleven fields (as many draws as always, so that an
            actor's later draws from the same generator, e.g. the voice, stay the same).
        spread: how far identities differ from the average face.
        traits: draws the rest (jaw, nose, lips, iris, hair style, brow arch, eye tilt);
            ``rng`` when not given.
    """

    def u(mid: float, half: float, g: np.random.Generator = rng) -> float:
        return float(mid + spread * g.uniform(-half, half))

    skin = SKIN_TONES[rng.integers(len(SKIN_TONES))] * rng.uniform(0.93, 1.05)
    base = dict(
        width=u(0.76, 0.06),
        skin=tuple(np.clip(skin, 0, 255).tolist()),
        hair=tuple(HAIR_COLOURS[rng.integers(len(HAIR_COLOURS))].tolist()),
        eye_dx=u(0.3, 0.03),
        eye_y=u(-0.1, 0.03),
        eye_size=u(0.14, 0.015),
        brow_gap=u(0.14, 0.025),
        brow_thick=u(0.05, 0.012),
        mouth_y=u(0.56, 0.04),
        mouth_w=u(0.23, 0.035),
        # Lips are redder than the skin but, in grey, only a little darker.
        lip=tuple((np.clip(skin, 0, 255) * [0.9, 0.66, 0.68] * rng.uniform(0.85, 1.0)).tolist()),
    )
    t = traits if traits is not None else rng
    return FaceIdentity(
        **base,  # type: ignore[arg-type]
        jaw=u(0.2, 0.08, t),
        nose_w=u(0.115, 0.02, t),
        nose_y=u(0.3, 0.03, t),
        lip_full=u(1.0, 0.2, t),
        iris=tuple(IRIS_COLOURS[t.integers(len(IRIS_COLOURS))].tolist()),
        hair_style=int(t.integers(HAIR_STYLES)),
        brow_arch=u(0.03, 0.015, t),
        eye_tilt=u(0.0, 0.015, t),
    )
