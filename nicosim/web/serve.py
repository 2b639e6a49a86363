"""Serving an application on uvicorn, on 127.0.0.1 unless the user says otherwise.

The socket is bound here, before uvicorn starts, so the address (with the port the system
chose for ``--port 0``) is known in time to print the links. A server bound to another
address than loopback says on stderr who can then reach it.
"""

from __future__ import annotations

import signal
import socket
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

from affect.errors import InvalidInput
from nicosim.web.guard import is_loopback

__all__ = ["DEFAULT_PORT", "Bound", "bind", "exposure_warning", "run", "start_in_thread"]

DEFAULT_PORT: Final = 8765
"""The port of every page nicosim serves unless ``--port`` says otherwise (``replay --reward
web``'s participant page, ``annotate``'s study); two at once: give one ``--port 0``."""


@dataclass
class Bound:
    """A listening socket and the base URL that reaches it."""

    sock: socket.socket
    host: str
    port: int

    @property
    def url(self) -> str:
        """``http://HOST:PORT`` (loopback for a server on every address)."""
        h = self.host.strip("[]")
        h = {"0.0.0.0": "127.0.0.1", "": "127.0.0.1", "::": "::1"}.get(h, h)
        return f"http://[{h}]:{self.port}" if ":" in h else f"http://{h}:{self.port}"


def exposure_warning(host: str) -> str | None:
    """The warning for a server bound to ``host``, or None on loopback."""
    if is_loopback(host):
        return None
    who = (
        "every machine that can reach this one"
        if host in ("0.0.0.0", "::")
        else (f"every machine that can reach {host}")
    )
    return (
        f"warning: listening on {host}: {who} can connect (anyone with a link rates as that "
        "annotator; traffic is not encrypted). Use the default 127.0.0.1 unless the raters "
        "are on other machines of a network you trust."
    )


def bind(host: str, port: int) -> Bound:
    """Listen on ``host:port`` (``port`` 0: a free one).

    Raises:
        InvalidInput: the address cannot be used (in use, not this machine's, bad port).
    """
    if not 0 <= port <= 65535:
        raise InvalidInput(f"--port: expected 0 to 65535, got {port}")
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        sock = socket.socket(family, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((host.strip("[]"), port))
        sock.listen(2048)
    except (OSError, UnicodeError) as exc:
        raise InvalidInput(f"--host {host} --port {port}: cannot listen there ({exc})") from None
    sock.set_inheritable(True)
    return Bound(sock, host, int(sock.getsockname()[1]))


def _server(app: Any, bound: Bound) -> Any:
    import uvicorn

    config = uvicorn.Config(
        app,
        log_level="warning",
        access_log=False,
        proxy_headers=False,  # no client may claim another address
        server_header=False,
        lifespan="on",
        timeout_graceful_shutdown=3,
    )
    return uvicorn.Server(config)


def run(app: Any, bound: Bound) -> None:
    """Serve ``app`` on ``bound`` until Ctrl-C or SIGTERM, then return (from the main thread).

    uvicorn shuts down gracefully on either signal and then raises it again for the handler
    that was there before; that handler is a no-op here, so the caller can finish its work
    (``nicosim annotate`` rewrites the replay's summary) and exit normally.
    """
    warning = exposure_warning(bound.host)
    if warning:
        print(warning, file=sys.stderr)
    before = {sig: signal.signal(sig, _ignore) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        _server(app, bound).run(sockets=[bound.sock])
    finally:
        for sig, handler in before.items():
            signal.signal(sig, handler)


def _ignore(signum: int, frame: Any) -> None:
    """The signal stopped the server already."""


def start_in_thread(app: Any, bound: Bound) -> Callable[[], None]:
    """Serve ``app`` from a background thread; returns the function that stops it."""
    warning = exposure_warning(bound.host)
    if warning:
        print(warning, file=sys.stderr)
    server = _server(app, bound)
    # uvicorn installs its signal handlers only in the main thread, which keeps Ctrl-C.
    thread = threading.Thread(target=server.run, kwargs={"sockets": [bound.sock]}, daemon=True)
    thread.start()

    def stop() -> None:
        server.should_exit = True
        thread.join(timeout=10)

    return stop
