"""Where NICO's perception gets its pixels, and where the participant sits: :class:`SensingConfig`.

``direct`` sensing feeds the perception the clip's own frames (the paper's recordings, as they
were made); ``eyes`` sensing seats the participant across the table in the scene, plays their
clip on the stand-in's face screen, and feeds the perception what NICO's left eye camera
renders (:mod:`nicosim.eyes.sensing`). The audio comes from the clip in both: NICO's
microphones are not simulated.
"""

from __future__ import annotations

import argparse
import math
import re
from dataclasses import dataclass
from typing import Final, Literal, get_args

from nicosim.errors import InvalidInput, InvalidSetting

__all__ = [
    "DEFAULT_DISTANCE_M",
    "EYE_RESOLUTION",
    "SENSINGS",
    "Sensing",
    "SensingConfig",
    "parse_resolution",
]

Sensing = Literal["direct", "eyes"]
SENSINGS: Final[tuple[Sensing, ...]] = get_args(Sensing)
EYE_RESOLUTION: Final = (1920, 1080)
"""NICO's eye cameras are 2 MP units; the model's default (``nico_head.xml``)."""
DEFAULT_DISTANCE_M: Final = 1.0
"""From the left eye to the participant's face: the middle of the paper's 0.8-1.2 m."""
MIN_DISTANCE_M: Final = 0.4
"""Closer, the face screen would reach over the table into the robot."""
MAX_DISTANCE_M: Final = 3.5
"""Further, the participant would stand in the room's far wall."""
MAX_OFFSET_M: Final = 1.5
MAX_HEIGHT_M: Final = 0.6
MAX_SWAY_M: Final = 0.1
MAX_PIXELS: Final = 4096


@dataclass(frozen=True)
class SensingConfig:
    """How the participant is perceived (``--sensing`` and the scene's options)."""

    sensing: Sensing = "direct"
    """``direct``: the clip's frames; ``eyes``: the left eye camera's renders of the scene."""
    distance_m: float = DEFAULT_DISTANCE_M
    """Metres from NICO's left eye (the head at rest) to the participant's face, ahead."""
    offset_m: float = 0.0
    """Metres to the side, positive to the robot's left (the viewer's right)."""
    height_m: float = 0.0
    """Metres above the left eye's height (negative: below)."""
    sway_m: float = 0.0
    """How far the participant moves about their seat during a dialogue (0: still)."""
    resolution: tuple[int, int] = EYE_RESOLUTION
    """The eye camera's image, (width, height) in pixels."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "resolution", tuple(self.resolution))
        if self.sensing not in SENSINGS:
            raise InvalidSetting(
                f"{{sensing}} {self.sensing!r}: expected one of {', '.join(SENSINGS)}"
            )
        for name, value, lo, hi in (
            ("distance_m", self.distance_m, MIN_DISTANCE_M, MAX_DISTANCE_M),
            ("offset_m", self.offset_m, -MAX_OFFSET_M, MAX_OFFSET_M),
            ("height_m", self.height_m, -MAX_HEIGHT_M, MAX_HEIGHT_M),
            ("sway_m", self.sway_m, 0.0, MAX_SWAY_M),
        ):
            number = isinstance(value, int | float) and math.isfinite(value)
            if not number or not lo <= value <= hi:
                where = " (a distance behind the robot's eyes)" if value < 0 and lo > 0 else ""
                raise InvalidSetting(
                    f"{{{name}}} {value!r}{where}: expected metres in [{lo:g}, {hi:g}]"
                )
        w, h = self.resolution if len(self.resolution) == 2 else (0, 0)
        if len(self.resolution) != 2 or not all(
            isinstance(v, int) and 16 <= v <= MAX_PIXELS for v in (w, h)
        ):
            raise InvalidSetting(
                f"{{resolution}} {'x'.join(map(str, self.resolution))}: expected WIDTHxHEIGHT, "
                f"each an integer in [16, {MAX_PIXELS}], e.g. 1920x1080"
            )

    @property
    def eyes(self) -> bool:
        """The perception sees through the eye camera."""
        return self.sensing == "eyes"

    def key(self) -> str:
        """What the perception of a clip depends on, for cache keys (empty for ``direct``)."""
        if not self.eyes:
            return ""
        return repr(self)


class _ResolutionError(InvalidInput, argparse.ArgumentTypeError):
    """A resolution that is no WIDTHxHEIGHT: the library's error, and one argparse shows as
    its message (not as "invalid parse_resolution value") where it parses an option."""


def parse_resolution(text: str) -> tuple[int, int]:
    """``1920x1080`` as (1920, 1080).

    Raises:
        InvalidInput: not WIDTHxHEIGHT with whole numbers (an ``argparse.ArgumentTypeError``
            too, so that the command line says what was expected).
    """
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(re.fullmatch(r"\s*[+-]?[0-9]+\s*", p) for p in parts):
        raise _ResolutionError(
            f"--eye-resolution {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 1920x1080"
        )
    w, h = (int(p) for p in parts)
    return w, h
