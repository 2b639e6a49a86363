"""What every nicosim web page and endpoint gets: security headers, host check, bounded bodies.

- Every response says ``Content-Security-Policy: default-src 'self'`` (a page can fetch,
  play or run nothing from outside the server), ``Referrer-Policy: no-referrer`` (tokens are
  in the URLs), ``X-Content-Type-Options: nosniff`` and ``X-Frame-Options: DENY``; answers of
  the API are never cached.
- The ``Host`` header must name the address the server was started on (a page of another
  site that rebinds its name to 127.0.0.1 reaches nothing).
- A request body is read up to a limit (413 beyond), must be ``application/json`` (415
  otherwise; so no other site's form can post it) and a JSON object (400 otherwise).
"""

from __future__ import annotations

import ipaddress
import json
from collections.abc import Awaitable, Callable
from typing import Any, Final

from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import JSONResponse, Response
from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = [
    "BadRequest",
    "Endpoint",
    "allowed_hosts",
    "answering",
    "error",
    "is_loopback",
    "read_json_object",
    "secure",
]

Endpoint = Callable[[Request], Awaitable[Response]]
"""A route's handler."""

CSP: Final = (
    "default-src 'self'; img-src 'self'; media-src 'self'; script-src 'self'; "
    "style-src 'self' 'unsafe-inline'; connect-src 'self'; frame-ancestors 'none'; "
    "base-uri 'none'; form-action 'none'"
)
"""Inline styles are allowed for the summary page, which must also read well from a file."""


class BadRequest(Exception):
    """A request the server refuses; ``status`` is the 4xx to answer."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def answering(handler: Endpoint) -> Endpoint:
    """An endpoint that answers :class:`BadRequest` with its 4xx (``{"error": ...}``)."""

    async def endpoint(request: Request) -> Response:
        try:
            return await handler(request)
        except BadRequest as exc:
            return error(exc.status, str(exc))

    return endpoint


def error(status: int, message: str) -> JSONResponse:
    """A JSON error answer ``{"error": message}``."""
    return JSONResponse({"error": message}, status, headers={"Cache-Control": "no-store"})


def is_loopback(host: str) -> bool:
    """Whether ``host`` only reaches this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def allowed_hosts(host: str) -> list[str]:
    """The Host header values accepted for a server bound to ``host``."""
    if host in ("0.0.0.0", "::", ""):
        return ["*"]  # every address of the machine: any name may reach it
    return sorted({"127.0.0.1", "localhost", "[::1]", host if ":" not in host else f"[{host}]"})


class _Headers:
    """Pure ASGI middleware adding the security headers (cheaper than BaseHTTPMiddleware)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app
        self.extra = [
            (b"content-security-policy", CSP.encode()),
            (b"referrer-policy", b"no-referrer"),
            (b"x-content-type-options", b"nosniff"),
            (b"x-frame-options", b"DENY"),
            (b"cross-origin-resource-policy", b"same-origin"),
        ]

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message["headers"] = [*message.get("headers", []), *self.extra]
            await send(message)

        await self.app(scope, receive, send_with_headers)


def secure(app: ASGIApp, host: str) -> ASGIApp:
    """``app`` behind the host check and the security headers."""
    checked = TrustedHostMiddleware(app, allowed_hosts=allowed_hosts(host))
    return _Headers(checked)


async def read_json_object(request: Request, limit: int = 2048) -> dict[str, Any]:
    """The request's JSON object body.

    Raises:
        BadRequest: 415 not JSON, 413 larger than ``limit`` bytes, 400 not a JSON object.
    """
    kind = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if kind != "application/json":
        raise BadRequest(415, "expected Content-Type: application/json")
    length = request.headers.get("content-length")
    if length is not None and (not length.isdigit() or int(length) > limit):
        raise BadRequest(413, f"expected a body of at most {limit} bytes")
    body = b""
    async for chunk in request.stream():
        body += chunk
        if len(body) > limit:
            raise BadRequest(413, f"expected a body of at most {limit} bytes")
    try:
        data = json.loads(body)
    except (ValueError, UnicodeDecodeError):
        raise BadRequest(400, "expected a JSON object") from None
    if not isinstance(data, dict):
        raise BadRequest(400, "expected a JSON object")
    return data
