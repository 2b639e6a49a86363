"""Errors of NICO's physical face: each names the port and says what went wrong."""

from __future__ import annotations

from affect.errors import NicosimError

__all__ = ["FaceConnectionError", "FaceError", "FaceReplyError"]


class FaceError(NicosimError):
    """Something went wrong talking to NICO's face.

    Attributes:
        port: the serial port (None when no port was found).
    """

    def __init__(self, port: str | None, message: str) -> None:
        super().__init__(f"{port}: {message}" if port else message)
        self.port = port


class FaceConnectionError(FaceError):
    """No such port, a port held by another process, no face found, or the port vanished."""


class FaceReplyError(FaceError):
    """The face gave no reply, or a wrong one, after the retries (or refused a command)."""
