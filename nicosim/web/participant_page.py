"""The participant's page: a person rates NICO's responses in the browser (``--reward web``).

The replay runs in the main thread and asks :class:`WebParticipant` for each rating, as it
asks the terminal's :class:`~nicosim.replay.raters.HumanParticipant`; the page, served from a
background thread by :func:`serve_participant`, shows the person the dialogue to tell, then
NICO's response (the rendered face, and its transition from neutral as a short video), and
asks: appropriate, not appropriate, or skip. The two threads meet at a
:class:`~nicosim.web.desk.Desk`: the replay puts a question there and waits; the page's
answer is handed to the replay, which journals it (:mod:`nicosim.replay.rating`) and only then
calls :meth:`WebParticipant.kept`, which releases the page's request with ``stored``. So the
page never hears "received" for an answer that a kill could still lose, and a resumed replay
never asks a journaled question again. Closing the browser loses nothing: the question waits
for the next visit. A live participant (``--live``) records each dialogue first
(:mod:`nicosim.web.live`).

The evaluation story's two faces come as "face 1 of 2" and "face 2 of 2" (the request's
``blind`` position), from the blind copies (:mod:`nicosim.replay.rating`); a question's id is
the shown image's name, which does not say which actor made it.

Routes (``T`` the page's token, kept in ``OUT/page-token.txt``, readable by its owner only):
``GET /p/T`` the page, ``GET /p/T/state``, ``GET /p/T/face/ID`` and ``/p/T/video/ID`` (the
current question's face and transition), ``POST /p/T/answer`` ``{"question": ID, "answer":
"yes" | "no" | "skip"}``, and once the replay is finished ``GET /p/T/out/PATH`` (the summary
page and what it links to).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Final

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, HTMLResponse, JSONResponse, Response
from starlette.routing import Route
from starlette.types import ASGIApp

from affect.io import atomic_write
from affect.perception.encoder import Perception
from nicosim.participants.story import Story
from nicosim.replay.log import PHASES
from nicosim.replay.raters import Rating, RatingRequest
from nicosim.replay.state import ParticipantState
from nicosim.web.app import plain_routes, static_file
from nicosim.web.desk import Desk, LiveDesk, Plan, Question
from nicosim.web.files import Refused, media_type, safe_file
from nicosim.web.guard import (
    BadRequest,
    Endpoint,
    answering,
    error,
    read_json_object,
    secure,
)
from nicosim.web.live import preview_route, upload_route
from nicosim.web.serve import bind, start_in_thread
from nicosim.web.stimuli import write_response_video
from nicosim.web.tokens import TOKEN_RE, new_token, same_token, token_hash
from nicosim.web.uploads import LiveRecordings

if TYPE_CHECKING:
    from nicosim.head import NicoHead

__all__ = ["ANSWER_REWARDS", "ParticipantPage", "WebParticipant", "serve_participant"]

ANSWER_REWARDS: Final = {"yes": 1.0, "no": 0.0, "skip": None}
"""The page's answers and their rewards (skip: not learnt from)."""
RESPONSES_DIR: Final = "responses"
"""Per participant: the transition videos the page shows."""
TOKEN_FILE: Final = "page-token.txt"


class WebParticipant:
    """The person in the browser, as the replay's participant rater (name ``web``, a person).

    Args:
        folder: the participant's output folder (``OUT/<pid>``).
        desk: where questions and answers meet the page.
        videos: show each response's transition video before the face can be rated (a live
            participant sees the face at once: the video would make them wait).
    """

    name = "web"
    is_person = True

    def __init__(self, folder: Path, desk: Desk, videos: bool = True) -> None:
        self.folder = folder
        self.desk = desk
        self.videos = videos
        self._head: NicoHead | None = None
        self._pending_step: int | None = None

    def rate(self, request: RatingRequest) -> Rating:
        """Show the dialogue and NICO's face on the page; wait for the person's answer."""
        face = request.image
        qid = face.stem
        video = self.folder / RESPONSES_DIR / f"{qid}.mp4" if self.videos else face
        if not video.is_file():
            if self._head is None:
                from nicosim.head import NicoHead

                self._head = NicoHead()
            video.parent.mkdir(parents=True, exist_ok=True)
            write_response_video(request.face(), video, self._head)
        step = request.take.step
        # The evaluation's first blind face is followed by the second of the same dialogue.
        self._pending_step = step if request.blind == "first" else step + 1
        done = len(ParticipantState.of(self.folder, "").ratings())
        question = Question(qid, request.header, request.take.text, request.intended, face, video)
        answer = self.desk.ask(question, done)
        reward = ANSWER_REWARDS[answer]
        return Rating(None if reward is None else reward == 1.0, reward, answer)

    def kept(self) -> None:
        """Called by the replay once the answer is journaled."""
        self.desk.kept(self._pending_step)

    def close(self) -> None:
        """Release the renderer."""
        if self._head is not None:
            self._head.close()
            self._head = None


def plan_of(stories: tuple[Story, Story]) -> Plan:
    """(phase, index, text, emotion) of every dialogue of the two stories, in order."""
    pairs = zip(PHASES, stories, strict=True)
    return [(p, i, d.text, d.emotion) for p, s in pairs for i, d in enumerate(s.dialogues)]


def _token(out: Path) -> str:
    """The page's token, kept across a kill and ``--resume`` (the same link keeps working)."""
    path = out / TOKEN_FILE
    with contextlib.suppress(OSError):
        token = path.read_text().strip()
        if TOKEN_RE.fullmatch(token):
            return token
    token = new_token()
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "w") as fh:
        os.fchmod(fh.fileno(), 0o600)
        fh.write(token + "\n")
    return token


@dataclass
class ParticipantPage:
    """A served participant's page: the rater to give the replay, the link, and a stop."""

    rater: WebParticipant
    url: str
    stop: Callable[[], None]
    live: LiveRecordings | None = None
    """For a live participant: its recordings, once made by :meth:`recordings` (the page
    refuses uploads until then)."""

    def finish(self, summary: bool) -> None:
        """Tell the page the replay is over."""
        self.rater.desk.finish(summary)

    def recordings(self, perception: Perception) -> LiveRecordings:
        """The live participant's recordings, perceived by ``perception`` (the replay's).

        Raises:
            ValueError: the page was not served with ``live``.
        """
        desk = self.rater.desk
        if not isinstance(desk, LiveDesk):
            raise ValueError("recordings: the participant's page was not served as live")
        self.live = LiveRecordings(self.rater.folder, desk, perception)
        return self.live


@contextlib.contextmanager
def serve_participant(
    out: Path, pid: str, stories: tuple[Story, Story], host: str, port: int, live: bool = False
) -> Iterator[ParticipantPage]:
    """Serve the page of participant ``pid`` of the replay into ``out`` while the block runs
    (``live``: the person records each dialogue first, :mod:`nicosim.web.live`).

    Raises:
        InvalidInput: the address cannot be used.
    """
    bound = bind(host, port)
    token = _token(out)
    total = len(stories[0]) + 2 * len(stories[1])
    desk = (LiveDesk if live else Desk)(plan_of(stories), total)
    rater = WebParticipant(out / pid, desk, videos=not live)
    holder: list[ParticipantPage] = []
    recordings = (lambda: holder[0].live) if live else None
    app = participant_app(out, desk, token_hash(token), host, recordings)
    stop = start_in_thread(app, bound)
    holder.append(ParticipantPage(rater, f"{bound.url}/p/{token}", stop))
    try:
        yield holder[0]
    finally:
        stop()
        rater.close()


def participant_app(
    out: Path,
    desk: Desk,
    token_digest: str,
    host: str,
    recordings: Callable[[], LiveRecordings | None] | None = None,
) -> ASGIApp:
    """The ASGI application of the participant's page (``recordings``: a live participant's,
    see :func:`nicosim.web.live.upload_route`; ``desk`` is then a
    :class:`~nicosim.web.desk.LiveDesk`)."""
    page = static_file("live.html" if recordings is not None else "participant.html")
    no_store = {"Cache-Control": "no-store"}

    def check(request: Request) -> None:
        if not same_token(request.path_params["token"], token_digest):
            raise BadRequest(404, "not found")

    async def page_route(request: Request) -> Response:
        check(request)
        return HTMLResponse(page, headers=no_store)

    async def state_route(request: Request) -> Response:
        check(request)
        return JSONResponse(desk.snapshot(), headers=no_store)

    def media(kind: str) -> Endpoint:
        async def media_route(request: Request) -> Response:
            check(request)
            q = desk.current(request.path_params["qid"])
            if q is None:
                return error(404, "not found")
            path = q.face if kind == "face" else q.video
            return FileResponse(path, media_type=media_type(path), headers=no_store)

        return media_route

    async def answer_route(request: Request) -> Response:
        check(request)
        data = await read_json_object(request, limit=512)
        if set(data) != {"question", "answer"} or not isinstance(data["question"], str):
            raise BadRequest(422, 'expected {"question": id, "answer": "yes" | "no" | "skip"}')
        if data["answer"] not in ANSWER_REWARDS:
            raise BadRequest(422, "answer: expected yes, no or skip")
        outcome = await asyncio.to_thread(desk.answer, data["question"], data["answer"])
        if outcome == "conflict":
            return JSONResponse({"error": "not the open question", **desk.snapshot()}, 409)
        if outcome == "timeout":
            return error(503, "the answer is not stored yet; please send it again")
        return JSONResponse({"outcome": outcome, **desk.snapshot()}, headers=no_store)

    async def out_route(request: Request) -> Response:
        check(request)
        if not desk.finished:  # the replay's files would unblind the faces
            return error(404, "not found")
        try:
            path = safe_file(out, request.path_params["path"], request.scope.get("raw_path", b""))
        except Refused as exc:
            return error(exc.status, str(exc))
        return FileResponse(path, media_type=media_type(path))

    guarded = answering
    routes = [
        *plain_routes("nicosim: the participant's page; open the link the replay printed."),
        Route("/p/{token}", guarded(page_route)),
        Route("/p/{token}/state", guarded(state_route)),
        Route("/p/{token}/face/{qid}", guarded(media("face"))),
        Route("/p/{token}/video/{qid}", guarded(media("video"))),
        Route("/p/{token}/answer", guarded(answer_route), methods=["POST"]),
        Route("/p/{token}/out/{path:path}", guarded(out_route)),
    ]
    if recordings is not None:
        assert isinstance(desk, LiveDesk)
        upload = upload_route(desk, check, recordings)
        preview = preview_route(desk, check, recordings)
        routes.append(Route("/p/{token}/recording/{step}", guarded(upload), methods=["POST"]))
        routes.append(
            Route("/p/{token}/recording/{step}/preview", guarded(preview), methods=["POST"])
        )
    return secure(Starlette(routes=routes), host)
