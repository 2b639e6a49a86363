"""ExpressionDisplay: anything that shows an expression code, simulated or real.

The simulated head (:class:`nicosim.head.NicoHead`) and NICO's physical face
(:class:`nicosim.robot.face.NicoFace`) both take the same 16 numbers and light the same LEDs,
so the replay, training and the command line take either, or both.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy.typing as npt

__all__ = ["ExpressionDisplay"]


@runtime_checkable
class ExpressionDisplay(Protocol):
    """Shows 16-parameter expression codes (see :mod:`affect.expression.layout`)."""

    def set_expression(self, code: npt.ArrayLike, *, clip: bool = False) -> bool:
        """Show ``code``; True when any LED changed. A bad code raises
        :class:`~nicosim.errors.InvalidInput` naming the parameter (``clip`` clips values into
        [-1, 1] instead)."""
        ...

    def close(self) -> None:
        """Release what the display holds (GL contexts, the serial port)."""
        ...


if TYPE_CHECKING:  # mypy checks here that both faces satisfy the protocol
    from nicosim.head import NicoHead
    from nicosim.robot.face import NicoFace

    def _both_are_displays(head: NicoHead, face: NicoFace) -> list[ExpressionDisplay]:
        return [head, face]
