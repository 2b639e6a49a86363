"""The serial protocol of NICO's face firmware (Teensy LC, three HT16K33 LED matrices).

Facts from NICO's public face software and firmware description (issue 13), shared by the
driver (:mod:`nicosim.robot.face`) and the emulator (:mod:`nicosim.robot.emulator`):

- USB serial at 115200 baud, 8N1: ten bits on the wire per byte. Opening the port resets the
  board; the host waits about 2 s before it probes.
- A command has no terminator: the firmware reads until the line has been idle for 4 ms. One
  command at a time; the host waits for the reply before the next.
- ``raw`` + display (``m`` mouth, ``l`` / ``r`` brows) + the display's bitmap in upper-case hex,
  two digits per byte, the bitmap's rows packed most-significant bit first (``np.packbits``).
  The mouth bitmap is 8 wide and 16 tall (16 bytes), a brow 8 x 8 (8 bytes). Reply:
  ``Displaying on mouth:`` (or ``Displaying on eyebrow l `` / ``r ``), then for each byte
  ``i``, a space and the byte in upper-case hex without leading zeros, then `` \\r\\n``.
- A preset name replies ``Showing <name>\\r\\n``; ``clear`` replies ``Clearing LCDs\\r\\n``;
  anything else replies ``Unknown command. Will not show anything\\r\\n`` and echoes it (the
  echo is one more line; only the first line is part of what NICO's software checks).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Final

import numpy as np
import numpy.typing as npt

__all__ = [
    "BAUD",
    "BITS_PER_BYTE",
    "CLEAR",
    "CLEAR_REPLY",
    "DISPLAYS",
    "DISPLAY_SHAPES",
    "FIRMWARE_PRESETS",
    "IDLE_GAP_S",
    "PROBE",
    "PROBE_REPLY",
    "UNKNOWN_REPLY",
    "command_seconds",
    "parse_raw",
    "preset_reply",
    "raw_command",
    "raw_reply",
]

BAUD: Final = 115200
BITS_PER_BYTE: Final = 10
"""8N1: a start bit, eight data bits and a stop bit."""
IDLE_GAP_S: Final = 0.004
"""The firmware takes a command as complete once the line has been idle this long."""
DISPLAYS: Final = ("m", "l", "r")
"""The firmware's displays, in the order NICO's software sends a whole face."""
DISPLAY_SHAPES: Final[Mapping[str, tuple[int, int]]] = {"m": (16, 8), "l": (8, 8), "r": (8, 8)}
"""(rows, columns) of each display's bitmap: the mouth is drawn 8 wide and 16 tall."""
FIRMWARE_PRESETS: Final = (
    "happiness",
    "sadness",
    "anger",
    "disgust",
    "surprise",
    "fear",
    "neutral",
)
"""Expressions the firmware shows by name."""
CLEAR: Final = b"clear"
CLEAR_REPLY: Final = b"Clearing LCDs\r\n"
UNKNOWN_REPLY: Final = b"Unknown command. Will not show anything\r\n"
PROBE: Final = b"neutral"
PROBE_REPLY: Final = b"Showing neutral\r\n"
_VERBOSE: Final = {
    "m": b"Displaying on mouth:",
    "l": b"Displaying on eyebrow l ",
    "r": b"Displaying on eyebrow r ",
}
_RAW: Final = re.compile(rb"raw([mlr])([0-9A-Fa-f]*)")

BoolArray = npt.NDArray[np.bool_]


def _check(display: str, bitmap: npt.ArrayLike) -> BoolArray:
    if display not in DISPLAY_SHAPES:
        raise ValueError(f"unknown display {display!r}; valid displays: m, l, r")
    arr = np.asarray(bitmap, dtype=bool)
    if arr.shape != DISPLAY_SHAPES[display]:
        raise ValueError(
            f"display {display!r} takes a {DISPLAY_SHAPES[display]} bitmap, got {arr.shape}"
        )
    return arr


def raw_command(display: str, bitmap: npt.ArrayLike) -> bytes:
    """The ``raw`` command that shows ``bitmap`` (rows x columns, device orientation)."""
    packed = np.packbits(_check(display, bitmap))
    return b"raw" + display.encode() + packed.tobytes().hex().upper().encode()


def raw_reply(display: str, bitmap: npt.ArrayLike) -> bytes:
    """The firmware's reply to :func:`raw_command` for the same bitmap."""
    packed = np.packbits(_check(display, bitmap))
    entries = "".join(f"{i} {b:X}" for i, b in enumerate(packed.tolist()))
    return _VERBOSE[display] + entries.encode() + b" \r\n"


def parse_raw(command: bytes) -> tuple[str, BoolArray] | None:
    """(display, bitmap) of a well-formed ``raw`` command, else None."""
    m = _RAW.fullmatch(command)
    if m is None:
        return None
    display = m.group(1).decode()
    rows, cols = DISPLAY_SHAPES[display]
    digits = m.group(2)
    if len(digits) != rows * cols // 4:
        return None
    packed = np.frombuffer(bytes.fromhex(digits.decode()), dtype=np.uint8)
    return display, np.unpackbits(packed).astype(bool).reshape(rows, cols)


def preset_reply(name: str) -> bytes:
    """The reply to a preset name."""
    return f"Showing {name}\r\n".encode()


def command_seconds(command: bytes, reply: bytes, baud: int = BAUD) -> float:
    """Least time from the first byte of ``command`` to the last byte of ``reply``: both on
    the wire at ``baud`` plus the firmware's idle gap (its processing time is not counted)."""
    return (len(command) + len(reply)) * BITS_PER_BYTE / baud + IDLE_GAP_S
