"""A live participant's routes: the page's uploads and previews of the person's recordings.

``nicosim replay --live`` is the browser study's participant page
(:mod:`nicosim.web.participant_page`) with one more step per dialogue: the page shows the dialogue's
text and records the person telling it (``getUserMedia`` + ``MediaRecorder``: WebM, VP8 video and
Opus audio), then uploads the recording (``POST /p/T/recording/STEP``). The replay's session asks
its :class:`~nicosim.web.uploads.LiveRecordings` for each dialogue's clip, which waits at the
:class:`~nicosim.web.desk.LiveDesk` for the upload; so everything after that is the replay's real
chain: the perception (MCCNN), the Perception GWR, the affective memory and the mood, the DDPG
actor, MuJoCo's face, the rating on the page and the online update, with the replay's storage,
``--resume`` and summary.

An upload is checked before anything is kept or advanced: it must have the length its
``Content-Length`` announced (and the SHA-256 the page computed, when sent), and meet the
rules of a recording (:mod:`nicosim.web.take`). While the person speaks, the page sends
the recording so far every 0.5 s (``POST /p/T/recording/STEP/preview``): a head start for the
perception, never kept.
"""

from __future__ import annotations

import asyncio
import hashlib
import time
from collections.abc import Callable

from starlette.requests import ClientDisconnect, Request
from starlette.responses import JSONResponse, Response

from nicosim.web.desk import LiveDesk
from nicosim.web.guard import BadRequest, Endpoint, error
from nicosim.web.take import MAX_BYTES, RecordingRefused
from nicosim.web.uploads import LiveRecordings

__all__ = ["preview_route", "upload_route"]

Check = Callable[[Request], None]
"""Refuses a request whose token is not the page's (:class:`~nicosim.web.guard.BadRequest`)."""
Found = Callable[[], LiveRecordings | None]
"""The live recordings, or None while the models load."""


def _step(request: Request) -> int:
    """The dialogue of an upload's or a preview's path (``/.../<step>``); 404 for another."""
    raw = request.path_params["step"]
    if not raw.isdigit():
        raise BadRequest(404, "not found")
    return int(raw)


def upload_route(desk: LiveDesk, check: Check, recordings: Found) -> Endpoint:
    """The endpoint ``POST /p/T/recording/STEP`` (body: the WebM as recorded).

    ``recordings`` gives the :class:`~nicosim.web.uploads.LiveRecordings` (None while the
    models load). Answers 200 with the page's new state (NICO's face to rate) once the
    face is up; 4xx with ``{"error": message}`` and nothing kept otherwise.
    """

    async def route(request: Request) -> Response:
        check(request)
        step = _step(request)
        length = request.headers.get("content-length")
        if length is None or not length.isdigit():
            raise BadRequest(411, "the upload must say its length (Content-Length)")
        declared = int(length)
        if declared == 0:
            raise BadRequest(422, "the recording is empty (0 bytes): the camera sent nothing")
        if declared > MAX_BYTES:
            raise BadRequest(413, f"the recording is larger than {MAX_BYTES // 2**20} MB")
        sent_digest = request.headers.get("x-recording-sha256", "").strip().lower()
        seconds: dict[str, float] = {}
        body = bytearray()
        try:
            async for chunk in request.stream():
                body += chunk
                if len(body) > declared:
                    raise BadRequest(400, "the upload is longer than its Content-Length")
        except ClientDisconnect:
            return Response(status_code=400)  # nobody is left to read an answer
        if len(body) != declared:
            raise BadRequest(400, f"the upload was cut off ({len(body)} of {declared} bytes)")
        digest = hashlib.sha256(body).hexdigest()
        if sent_digest and sent_digest != digest:
            raise BadRequest(400, "the upload arrived damaged (its SHA-256 differs): send again")
        live = recordings()
        if live is None:
            return error(503, "NICO is getting ready; send it again in a moment")
        if desk.delivered_digest(step) == digest:  # the answer to an earlier send was lost
            outcome = "duplicate"
        elif desk.open_step() != step:
            return JSONResponse({"error": "not the dialogue NICO asks for", **desk.snapshot()}, 409)
        else:
            try:
                await asyncio.to_thread(live.accept, step, bytes(body), digest, seconds)
            except RecordingRefused as exc:
                raise BadRequest(422, str(exc)) from None
            outcome = "stored"
        t = time.perf_counter()
        await asyncio.to_thread(desk.wait_for_face, step)
        seconds["nico"] = time.perf_counter() - t
        # Where the time went, as a browser's developer tools show it (and the benchmark reads).
        timing = ", ".join(f"{k};dur={1000 * v:.1f}" for k, v in seconds.items())
        headers = {"Cache-Control": "no-store", "Server-Timing": timing}
        return JSONResponse({"outcome": outcome, **desk.snapshot()}, headers=headers)

    return route


def preview_route(desk: LiveDesk, check: Check, recordings: Found) -> Endpoint:
    """The endpoint ``POST /p/T/recording/STEP/preview`` (body: the recording so far): a head
    start for the perception, never kept; 204, or 409 when NICO asks for another dialogue."""

    async def route(request: Request) -> Response:
        check(request)
        step = _step(request)
        body = bytearray()
        try:
            async for chunk in request.stream():
                body += chunk
                if len(body) > MAX_BYTES:
                    raise BadRequest(413, f"the recording is larger than {MAX_BYTES // 2**20} MB")
        except ClientDisconnect:
            return Response(status_code=400)
        live = recordings()
        if live is None:
            return error(503, "NICO is getting ready")
        if desk.open_step() != step:
            return error(409, "not the dialogue NICO asks for")
        if body:
            await asyncio.to_thread(live.preview, step, bytes(body))
        return Response(status_code=204)

    return route
