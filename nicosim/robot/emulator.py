"""An emulator of NICO's face firmware on a pseudo-terminal: try the driver without a robot.

:class:`FirmwareEmulator` opens a pseudo-terminal, serves the protocol of
:mod:`nicosim.robot.protocol` on its master side from a thread, and gives the slave's path
(:attr:`~FirmwareEmulator.port`) to any serial client: :class:`~nicosim.robot.face.NicoFace`,
NICO's own software, or ``nicosim face --port``.

A pseudo-terminal moves bytes at memory speed, so the emulator paces both directions at the
configured baud rate, as the USB serial line would: a byte counts as received one byte time
(ten bits) after the previous one, a command is complete once nothing has arrived for the
firmware's 4 ms after its last byte, and the reply is written one byte time per byte. It holds
the three displays' bitmaps and turns them back into the matrices a viewer sees
(:meth:`~FirmwareEmulator.view`). Fault switches (:meth:`~FirmwareEmulator.inject`) make it
answer wrongly or stay silent, for tests of what a driver does then.

Where the firmware's behaviour is not public, the emulator decides: the seven preset names
show nicosim's drawing of the five trained presets (``disgust`` and ``fear``, which have no
trained code, clear the displays); hex digits may be of either case; a ``raw`` command of the
wrong length is unknown. The emulator keeps a descriptor of the slave open itself, so a client
may close and reopen the port (as drivers do to reset the board) without the pseudo-terminal
going away; :meth:`~FirmwareEmulator.close` takes it away, as unplugging the robot would.
"""

from __future__ import annotations

import contextlib
import os
import select
import threading
import time
import tty
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from affect.expression.layout import PRESETS
from nicosim.robot import protocol
from nicosim.robot.routing import DEFAULT_PANELS, PanelMap
from nicosim.wavelet import LedFace, rasterize

__all__ = ["FirmwareEmulator", "PanelUpdate"]

BoolArray = npt.NDArray[np.bool_]
_POLL_S: Final = 0.1
_RIGHT: Final = object()  # a fault slot that leaves the reply as it is


@dataclass(frozen=True)
class PanelUpdate:
    """One display changed by a command, at ``time`` (``time.monotonic()``)."""

    time: float
    display: str
    command: bytes


class FirmwareEmulator:
    """NICO's face firmware on a pseudo-terminal, served from a thread.

    Args:
        baud: the line's rate in bits per second (ten bits a byte); 0 turns pacing off.
        idle_gap: seconds of silence that end a command (the firmware's 4 ms).
        panels: the routes used to draw the presets and to turn bitmaps into a viewer's view.

    Use it as a context manager, or call :meth:`start` and :meth:`close`.
    """

    def __init__(
        self,
        *,
        baud: int = protocol.BAUD,
        idle_gap: float = protocol.IDLE_GAP_S,
        panels: PanelMap = DEFAULT_PANELS,
    ) -> None:
        if baud < 0 or idle_gap < 0:
            raise ValueError(f"baud ({baud}) and idle_gap ({idle_gap}) must not be negative")
        self.baud, self.idle_gap, self.panels = baud, idle_gap, panels
        self._byte_s = protocol.BITS_PER_BYTE / baud if baud else 0.0
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)  # no echo, no line editing, bytes as they are
        self.port: str = os.ttyname(self._slave)
        """The path a serial client opens (``/dev/pts/N``)."""
        blank = {d: np.zeros(s, dtype=bool) for d, s in protocol.DISPLAY_SHAPES.items()}
        self._presets = {
            name: panels.to_device(rasterize(PRESETS[name])) if name in PRESETS else blank
            for name in protocol.FIRMWARE_PRESETS
        }
        self._wake_r, self._wake_w = os.pipe()
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)
        self._bitmaps = {d: np.zeros(s, dtype=bool) for d, s in protocol.DISPLAY_SHAPES.items()}
        self._faults: deque[bytes | object | None] = deque()
        self.updates: deque[PanelUpdate] = deque(maxlen=100_000)
        """Every display change, oldest first."""
        self.commands = 0
        """Commands received."""
        self.version = 0
        """Counts changes of the displays."""
        self._thread: threading.Thread | None = None
        self._running = False
        self._closed = False

    # -- life ------------------------------------------------------------------------------
    def start(self) -> FirmwareEmulator:
        """Serve the protocol from a daemon thread."""
        if self._closed:
            raise RuntimeError("the emulator is closed")
        if self._thread is None:
            self._running = True
            self._thread = threading.Thread(target=self._serve, name="nico-face-emulator")
            self._thread.daemon = True
            self._thread.start()
        return self

    def close(self) -> None:
        """Stop serving and remove the pseudo-terminal (a client's next I/O fails)."""
        if self._closed:
            return
        self._running = False
        with contextlib.suppress(OSError):
            os.write(self._wake_w, b"x")
        if self._thread is not None:
            self._thread.join()
        self._closed = True
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)

    def __enter__(self) -> FirmwareEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- state -----------------------------------------------------------------------------
    def bitmaps(self) -> dict[str, BoolArray]:
        """Copies of the displays' bitmaps, by display (``m``: 16 x 8, ``l``, ``r``: 8 x 8)."""
        with self._lock:
            return {d: b.copy() for d, b in self._bitmaps.items()}

    def view(self, panels: PanelMap | None = None) -> LedFace:
        """The face a viewer sees, through ``panels`` (default: the emulator's)."""
        return (panels or self.panels).to_view(self.bitmaps())

    def wait_for_change(self, version: int, timeout: float) -> int:
        """Wait until :attr:`version` differs from ``version`` (or ``timeout``); return it."""
        with self._changed:
            self._changed.wait_for(lambda: self.version != version, timeout)
            return self.version

    def inject(self, reply: bytes | None, times: int = 1, *, after: int = 0) -> None:
        """Answer ``times`` commands with ``reply`` instead (None: stay silent), once ``after``
        more commands have been answered rightly.

        The command is still carried out; only its reply is replaced.
        """
        with self._lock:
            self._faults.extend([_RIGHT] * after + [reply] * times)

    # -- the firmware ----------------------------------------------------------------------
    def _serve(self) -> None:
        buf = bytearray()
        done_at = 0.0  # when the last byte received so far is through the (paced) line
        while self._running:
            now = time.monotonic()
            wait = max(0.0, done_at + self.idle_gap - now) if buf else _POLL_S
            ready, _, _ = select.select([self._master, self._wake_r], [], [], wait)
            if self._wake_r in ready:
                break
            if self._master in ready:
                try:
                    data = os.read(self._master, 4096)
                except OSError:
                    time.sleep(0.01)  # no client at the moment
                    continue
                done_at = max(time.monotonic(), done_at) + len(data) * self._byte_s
                buf += data
            elif buf and time.monotonic() >= done_at + self.idle_gap:
                command = bytes(buf)
                buf.clear()
                self._reply(self._execute(command))

    def _execute(self, command: bytes) -> bytes | None:
        raw = protocol.parse_raw(command)
        if raw is not None:
            display, bitmap = raw
            self._show({display: bitmap}, command)
            reply = protocol.raw_reply(display, bitmap)
        elif command == protocol.CLEAR:
            self._show({d: np.zeros(s, bool) for d, s in protocol.DISPLAY_SHAPES.items()}, command)
            reply = protocol.CLEAR_REPLY
        elif command.decode("latin-1") in self._presets:
            name = command.decode()
            self._show(self._presets[name], command)
            reply = protocol.preset_reply(name)
        else:
            reply = protocol.UNKNOWN_REPLY + command + b"\r\n"
        with self._lock:
            self.commands += 1
            fault = self._faults.popleft() if self._faults else _RIGHT
        return reply if fault is _RIGHT else fault  # type: ignore[return-value]

    def _show(self, bitmaps: Mapping[str, BoolArray], command: bytes) -> None:
        now = time.monotonic()
        with self._changed:
            for display, bitmap in bitmaps.items():
                if not np.array_equal(self._bitmaps[display], bitmap):
                    self._bitmaps[display] = bitmap.copy()
                    self.updates.append(PanelUpdate(now, display, command))
                    self.version += 1
            self._changed.notify_all()

    def _reply(self, reply: bytes | None) -> None:
        """Write ``reply`` at the line's pace: byte i leaves once (i + 1) byte times passed."""
        if not reply:
            return
        start, sent, n = time.monotonic(), 0, len(reply)
        while sent < n and self._running:
            elapsed = time.monotonic() - start
            due = n if not self._byte_s else min(n, int(elapsed / self._byte_s))
            if due > sent:
                try:
                    sent += os.write(self._master, reply[sent:due])
                except OSError:
                    return  # the client went away
                continue
            # Sleep to the next millisecond's worth of bytes, or exactly to the last byte.
            end = start + n * self._byte_s
            time.sleep(max(0.0, min(end, time.monotonic() + 0.001) - time.monotonic()))
