"""NicoFace: the driver of NICO's physical LED face, over its firmware's serial protocol.

``NicoFace(port).set_expression(code)`` takes the same 16 numbers as
:meth:`nicosim.head.NicoHead.set_expression` and lights the same LEDs: the code is drawn by
:mod:`nicosim.wavelet`, the viewer's matrices are routed to the firmware's displays by a
:class:`~nicosim.robot.routing.PanelMap`, and each display whose bitmap changed gets one ``raw``
command (:mod:`nicosim.robot.protocol`). Every reply is checked byte for byte.

As NICO's own software does, the driver opens the port (exclusively here, so that a second
process gets a clear error instead of a garbled line), waits for the board's reset, probes with
``neutral``, and tries a command three times, closing and reopening the port after a wrong or
missing reply. A reset may blank the displays, so after one the whole face is sent again.

Errors name the port: :class:`~nicosim.robot.errors.FaceConnectionError` for no such port, a
port held by another process, no face found, or the port vanishing mid-session;
:class:`~nicosim.robot.errors.FaceReplyError` for no or a wrong reply after the retries, or a
firmware that does not know the command. A driver is for one thread.
"""

from __future__ import annotations

import contextlib
import errno
import logging
import time
from collections.abc import Mapping
from typing import Any, Final

import numpy as np
import numpy.typing as npt
import serial
import serial.tools.list_ports

from affect.errors import InvalidInput
from affect.expression.layout import validate_code
from nicosim.robot import protocol
from nicosim.robot.errors import FaceConnectionError, FaceReplyError
from nicosim.robot.routing import DEFAULT_PANELS, PanelMap
from nicosim.wavelet import BROW_SHAPE, MOUTH_SHAPE, PANELS, LedFace, rasterize_valid

__all__ = ["MANUFACTURER", "NicoFace", "find_face_ports"]

MANUFACTURER: Final = "duino"
"""NICO's software takes a port whose USB manufacturer contains this (Arduino, Teensyduino)."""
TRIES: Final = 3

_log = logging.getLogger(__name__)
BoolArray = npt.NDArray[np.bool_]


def find_face_ports() -> list[str]:
    """Serial ports whose USB manufacturer contains :data:`MANUFACTURER`, as NICO's software
    looks for its face."""
    return sorted(
        p.device
        for p in serial.tools.list_ports.comports()
        if MANUFACTURER in (p.manufacturer or "")
    )


class NicoFace:
    """NICO's LED face on a serial port.

    Args:
        port: the serial port (e.g. ``/dev/ttyACM0``); None tries every port that
            :func:`find_face_ports` lists and keeps the first that answers the probe.
        panels: which display shows which panel (``nicosim face --calibrate`` finds it).
        baud: the line's rate (115200; an older firmware ran at 9600).
        boot_wait: seconds to wait after opening the port, while the board resets (2 s, as
            NICO's software waits; 0 for the emulator).
        reset_wait: seconds to wait after reopening the port to retry a command (1 s).
        reply_timeout: seconds to wait for a reply; default: three times the longest
            command's and reply's time on the line, and at least 0.5 s.

    Raises:
        FaceConnectionError: no such port, the port is in use, or no face was found.
        FaceReplyError: the probe got no reply or a wrong one after the retries.
    """

    def __init__(
        self,
        port: str | None = None,
        *,
        panels: PanelMap = DEFAULT_PANELS,
        baud: int = protocol.BAUD,
        boot_wait: float = 2.0,
        reset_wait: float = 1.0,
        reply_timeout: float | None = None,
    ) -> None:
        self.panels, self.baud = panels, baud
        self.boot_wait, self.reset_wait, self.reply_timeout = boot_wait, reset_wait, reply_timeout
        self._shown: dict[str, BoolArray | None] = dict.fromkeys(protocol.DISPLAYS)
        self._leds: LedFace | None = None
        self._serial: serial.Serial | None = None
        self.resets = 0
        """Times the port was reopened to retry a command."""
        if port is not None:
            self.port = port
            self._connect()
            return
        candidates = find_face_ports()
        problems = []
        for candidate in candidates:
            self.port = candidate
            try:
                self._connect()
                return
            except (FaceConnectionError, FaceReplyError) as exc:
                problems.append(str(exc))
                self._close_port()
        seen = "; ".join(problems) if problems else "no port has one"
        raise FaceConnectionError(
            None,
            f"no NICO face found: looked for a serial port whose USB manufacturer contains "
            f"{MANUFACTURER!r} ({seen}); name the port with --port",
        )

    # -- the public interface --------------------------------------------------------------
    @property
    def leds(self) -> LedFace | None:
        """The face last shown with :meth:`set_expression` or :meth:`show` (None before)."""
        return self._leds

    def set_expression(self, code: npt.ArrayLike, *, clip: bool = False) -> bool:
        """Show a 16-parameter expression code, drawn as the simulated head draws it.

        Returns:
            True when any display changed (and so was sent).

        Raises:
            InvalidInput: wrong length, NaN, or (without ``clip``) values outside [-1, 1].
            FaceConnectionError, FaceReplyError: see the class.
        """
        return self.show(rasterize_valid(validate_code(code, clip=clip)))

    def show(self, matrices: LedFace | Mapping[str, npt.ArrayLike]) -> bool:
        """Show LED matrices as a viewer sees them (a :class:`LedFace`, or a mapping of
        ``left_brow``, ``right_brow`` (8 x 8) and ``mouth`` (8 x 16)); only the displays whose
        bitmap changed are sent. Returns True when any was."""
        face = matrices if isinstance(matrices, LedFace) else _face(matrices)
        bitmaps = self.panels.to_device(face)
        sent = False
        while True:  # a reset mid-face may blank displays already sent: go round again
            resets = self.resets
            for display, bitmap in bitmaps.items():
                shown = self._shown[display]
                if shown is not None and np.array_equal(shown, bitmap):
                    continue
                command = protocol.raw_command(display, bitmap)
                self._command(command, protocol.raw_reply(display, bitmap))
                self._shown[display] = bitmap
                sent = True
            if self.resets == resets:
                break
        self._leds = face
        return sent

    def clear(self) -> None:
        """Switch every LED off."""
        self._command(protocol.CLEAR, protocol.CLEAR_REPLY)
        for display, shape in protocol.DISPLAY_SHAPES.items():
            self._shown[display] = np.zeros(shape, dtype=bool)
        self._leds = LedFace(*(np.zeros(s, bool) for s in (BROW_SHAPE, BROW_SHAPE, MOUTH_SHAPE)))

    def show_preset(self, name: str) -> None:
        """Show one of the firmware's own presets by name (its bitmaps, not nicosim's drawing)."""
        if name not in protocol.FIRMWARE_PRESETS:
            raise InvalidInput(
                f"unknown firmware preset {name!r}; valid: {', '.join(protocol.FIRMWARE_PRESETS)}"
            )
        self._command(name.encode(), protocol.preset_reply(name))
        self._forget()

    def close(self) -> None:
        """Close the port (the LEDs keep showing the last face)."""
        self._close_port()

    def __enter__(self) -> NicoFace:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "open" if self._serial is not None else "closed"
        return f"NicoFace({self.port!r}, {state})"

    # -- the line --------------------------------------------------------------------------
    def _connect(self) -> None:
        self._open()
        try:
            self._command(protocol.PROBE, protocol.PROBE_REPLY)
        except BaseException:
            self._close_port()  # a face that does not answer is not held open
            raise
        self._forget()

    def _open(self) -> None:
        try:
            self._serial = serial.Serial(
                self.port, self.baud, timeout=self._timeout(), exclusive=True
            )
        except serial.SerialException as exc:
            raise self._open_error(exc) from None
        except ValueError as exc:  # pyserial's word for a baud rate the port refuses
            raise FaceConnectionError(self.port, f"cannot open the port: {exc}") from None
        if self.boot_wait:
            time.sleep(self.boot_wait)  # opening the port resets the board
        self._serial.reset_input_buffer()

    def _open_error(self, exc: serial.SerialException) -> FaceConnectionError:
        code = exc.errno
        if "exclusively lock" in str(exc) or code in (errno.EAGAIN, errno.EBUSY):
            why = "the port is in use by another process (close it there, or name another port)"
        elif code == errno.ENOENT:
            why = "no such port (is the face plugged in? ports that look like NICO's face: "
            why += f"{', '.join(find_face_ports()) or 'none'})"
        elif code == errno.EACCES:
            why = "permission denied (add yourself to the port's group, e.g. dialout)"
        else:
            why = f"cannot open the port: {exc}"
        return FaceConnectionError(self.port, why)

    def _close_port(self) -> None:
        if self._serial is not None:
            with contextlib.suppress(serial.SerialException, OSError):  # gone already
                self._serial.close()
            self._serial = None

    def _forget(self) -> None:
        """The displays' contents are unknown now: the next face is sent whole."""
        self._shown = dict.fromkeys(protocol.DISPLAYS)

    def _timeout(self) -> float:
        """The read timeout: one for every command (changing it reconfigures the port)."""
        if self.reply_timeout is not None:
            return self.reply_timeout
        full = np.ones(protocol.DISPLAY_SHAPES["m"], dtype=bool)  # the longest exchange
        longest = protocol.command_seconds(
            protocol.raw_command("m", full), protocol.raw_reply("m", full), self.baud
        )
        return max(0.5, 3.0 * longest)

    def _command(self, command: bytes, expected: bytes) -> None:
        """Send one command and check its reply, trying :data:`TRIES` times."""
        if self._serial is None:
            raise FaceConnectionError(self.port, "the face is closed")
        reply = b""
        for attempt in range(1, TRIES + 1):
            reply = self._exchange(command, expected)
            if reply == expected:
                return
            if reply.startswith(protocol.UNKNOWN_REPLY):
                raise FaceReplyError(
                    self.port,
                    f"the firmware does not know the command {_show(command)} "
                    f"(reply {_show(reply)}); is this NICO's face firmware?",
                )
            _log.warning(
                "%s: %s to %s (try %d of %d); resetting the port",
                self.port,
                f"wrong reply {_show(reply)}" if reply else "no reply",
                _show(command),
                attempt,
                TRIES,
            )
            if attempt < TRIES:
                self._reset()
        what = f"a wrong reply {_show(reply)}" if reply else "no reply"
        raise FaceReplyError(
            self.port,
            f"{what} to {_show(command)} after {TRIES} tries (expected {_show(expected)})",
        )

    def _exchange(self, command: bytes, expected: bytes) -> bytes:
        ser = self._serial
        assert ser is not None
        try:
            ser.write(command)
            reply = self._read_line(ser, len(expected))
            if reply != expected:
                time.sleep(0.02)  # the rest of a longer wrong reply, for the message
                reply += bytes(ser.read(ser.in_waiting))
            return reply
        except (serial.SerialException, OSError) as exc:
            self._close_port()
            raise FaceConnectionError(
                self.port, f"the port went away mid-session (unplugged?): {exc}"
            ) from None

    def _read_line(self, ser: serial.Serial, size: int) -> bytes:
        """Read up to the first ``\\n`` (every reply ends with one), ``size`` bytes at most,
        within the reply timeout; a short wrong reply returns at once."""
        deadline = time.monotonic() + self._timeout()
        line = b""
        while len(line) < size and not line.endswith(b"\n") and time.monotonic() < deadline:
            want = max(1, min(ser.in_waiting, size - len(line)))
            line += bytes(ser.read(want))  # returns once ``want`` bytes came, or times out
        return line

    def _reset(self) -> None:
        """Close and reopen the port, as NICO's software does after a wrong reply."""
        self._close_port()
        self.resets += 1
        self._forget()
        try:
            self._serial = serial.Serial(
                self.port, self.baud, timeout=self._timeout(), exclusive=True
            )
        except serial.SerialException as exc:
            err = self._open_error(exc)
            if exc.errno == errno.ENOENT:
                err = FaceConnectionError(self.port, "the port went away mid-session (unplugged?)")
            raise err from None
        if self.reset_wait:
            time.sleep(self.reset_wait)
        self._serial.reset_input_buffer()


def _face(matrices: Mapping[str, npt.ArrayLike]) -> LedFace:
    missing = [p for p in PANELS if p not in matrices]
    if missing:
        raise InvalidInput(f"LED matrices: missing {', '.join(missing)}; expected {PANELS}")
    shapes = {"left_brow": BROW_SHAPE, "right_brow": BROW_SHAPE, "mouth": MOUTH_SHAPE}
    arrays: dict[str, Any] = {}
    for name, shape in shapes.items():
        arr = np.asarray(matrices[name])
        if arr.shape != shape:
            raise InvalidInput(f"LED matrix {name}: expected shape {shape}, got {arr.shape}")
        arrays[name] = arr.astype(bool)
    return LedFace(**arrays)


def _show(data: bytes, limit: int = 60) -> str:
    text = repr(data[:limit])
    return text + ("..." if len(data) > limit else "")
