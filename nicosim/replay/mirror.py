"""The replay's faces on a second display as well, NICO's physical face above all.

``nicosim replay --robot-face PORT`` shows every face NICO expresses in a dialogue (and, at the
start of each participant, the face it shows when the story begins or resumes) on the robot
as well as in the simulator. The simulator stays the record: the faces, ratings, learning and
saved state are the same with a robot or without one. When the robot goes away (unplugged, its
port gone, no answer), :class:`Mirror` logs it once and the replay goes on in simulation alone,
losing nothing; ``--resume`` with ``--robot-face`` later brings the robot back in.
"""

from __future__ import annotations

import logging
import time

import numpy.typing as npt

from nicosim.display import ExpressionDisplay
from nicosim.errors import NicosimError

__all__ = ["Mirror"]

_log = logging.getLogger(__name__)


class Mirror:
    """Shows codes on ``display``, and stops (logging why) at its first failure.

    Args:
        display: NICO's physical face (or any :class:`~nicosim.display.ExpressionDisplay`);
            None shows nothing.
    """

    def __init__(self, display: ExpressionDisplay | None) -> None:
        self.display = display
        self.lost: str | None = None
        """Why the display was given up, or None while it shows the faces."""

    @property
    def active(self) -> bool:
        """True while faces go to the display."""
        return self.display is not None and self.lost is None

    def show(self, code: npt.ArrayLike, where: str) -> float | None:
        """Show ``code`` (``where`` names the dialogue for the log); return the seconds it took,
        or None when nothing was shown."""
        if self.display is None or self.lost is not None:
            return None
        start = time.perf_counter()
        try:
            self.display.set_expression(code, clip=True)
        except NicosimError as exc:
            self.lost = str(exc)
            _log.warning(
                "%s: the robot's face is lost (%s); the replay goes on in simulation alone "
                "(nothing is lost; --resume with --robot-face brings the robot back)",
                where,
                exc,
            )
            return None
        return time.perf_counter() - start
