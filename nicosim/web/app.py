"""The annotators' web application (Starlette): personal pages, ratings, the admin's views.

Routes (``T`` an annotator's token, ``A`` the study's admin token):

- ``GET /a/T``: the annotator's page (plain HTML and JS from ``static/``);
  ``GET /a/T/state``: their progress and next trial; ``GET /a/T/media/N``: the video of their
  N-th trial; ``POST /a/T/rating``: ``{"position": N, "response": "appropriate" |
  "inappropriate", "emotion": one of the five, "rt_ms": ms}``, answered once the rating is
  committed (``outcome`` ``stored`` or ``duplicate``; 409 when position N holds other answers).
- ``GET /admin/A/``: progress per annotator and the results; ``/admin/A/export.csv`` and
  ``/admin/A/export.jsonl``: the ratings; ``/admin/A/out/PATH``: the replay's own files
  (``index.html`` and what it links to; never the study's database or tokens).

An unknown token is a 404 like any unknown page. An annotator reaches only their own trials,
by position; a video's file name is never shown. Malformed, oversized and out-of-range
submissions get a 4xx and change nothing.
"""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator
from importlib import resources
from pathlib import Path
from typing import Any, Final

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import (
    FileResponse,
    HTMLResponse,
    JSONResponse,
    PlainTextResponse,
    Response,
)
from starlette.routing import Route
from starlette.types import ASGIApp

from affect.emotions import EMOTIONS
from nicosim.templating import render
from nicosim.web.files import Refused, media_type, safe_file
from nicosim.web.guard import BadRequest, answering, error, read_json_object, secure
from nicosim.web.results import annotator_status
from nicosim.web.store import RESPONSES, Annotator, RatingWriter, Submission
from nicosim.web.study import DB, Study, instruction
from nicosim.web.tokens import TOKEN_RE, same_token, token_hash

__all__ = ["MAX_RT_MS", "annotation_app", "plain_routes", "static_file"]

MAX_RT_MS: Final = 3_600_000
"""Longest response time accepted (an hour)."""
_STATIC: Final = {
    "annotate.js": "text/javascript; charset=utf-8",
    "study.css": "text/css; charset=utf-8",
    "participant.js": "text/javascript; charset=utf-8",
    "live.js": "text/javascript; charset=utf-8",
    "answer.js": "text/javascript; charset=utf-8",
}
_FIELDS: Final = {"position", "response", "emotion", "rt_ms"}


def static_file(name: str) -> bytes:
    """A file of the package's ``static/`` folder."""
    return resources.files("nicosim.web").joinpath("static", name).read_bytes()


def plain_routes(home: str) -> list[Route]:
    """What every server has: ``/`` (a line of text), ``/favicon.ico`` (none) and
    ``/static/NAME`` (the package's scripts and style sheet, a fixed list)."""
    cache = {name: static_file(name) for name in _STATIC}

    async def static(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in cache:
            return error(404, "not found")
        return Response(cache[name], media_type=_STATIC[name])

    async def home_route(request: Request) -> Response:
        return PlainTextResponse(home + "\n")

    async def no_icon(request: Request) -> Response:
        return Response(status_code=204)

    return [
        Route("/", home_route),
        Route("/favicon.ico", no_icon),
        Route("/static/{name}", static),
    ]


class _Server:
    """What the routes share: the study (opened in the server's thread) and its writer."""

    def __init__(self, out: Path) -> None:
        self.out = out
        self.study: Study | None = None
        self.writer: RatingWriter | None = None
        self.known: dict[str, Annotator] = {}
        self.page = static_file("annotate.html")

    @contextlib.asynccontextmanager
    async def lifespan(self, app: Starlette) -> AsyncIterator[None]:
        self.study = Study.open(self.out)
        self.writer = RatingWriter(self.study.folder / DB)
        try:
            yield
        finally:
            self.writer.close()  # every queued rating is committed first
            self.study.close()

    # -- annotators ----------------------------------------------------------------------
    def annotator(self, request: Request) -> Annotator:
        token = request.path_params["token"]
        if not TOKEN_RE.fullmatch(token):
            raise BadRequest(404, "not found")
        h = token_hash(token)
        found = self.known.get(h)
        if found is None:
            assert self.study is not None
            found = self.study.store.annotator(h)  # invited while the server runs, say
            if found is None:
                raise BadRequest(404, "not found")
            self.known[h] = found
        return found

    def state(self, a: Annotator) -> dict[str, Any]:
        assert self.study is not None
        order = self.study.order(a)
        rated = self.study.store.rated(a.id)
        position = next((p for p in range(1, len(order) + 1) if p not in rated), None)
        trial = None
        if position is not None:
            trial = {"position": position, "instruction": instruction(order[position - 1])}
        return {"label": a.label, "total": len(order), "done": len(rated), "trial": trial}

    async def page_route(self, request: Request) -> Response:
        self.annotator(request)
        return HTMLResponse(self.page, headers={"Cache-Control": "no-store"})

    async def state_route(self, request: Request) -> Response:
        a = self.annotator(request)
        return JSONResponse(self.state(a), headers={"Cache-Control": "no-store"})

    async def media_route(self, request: Request) -> Response:
        assert self.study is not None
        a = self.annotator(request)
        order = self.study.order(a)
        position = request.path_params["position"]
        if not 1 <= position <= len(order):
            return error(404, "not found")
        path = self.study.folder / order[position - 1].file
        return FileResponse(path, media_type="video/mp4", headers={"Cache-Control": "no-store"})

    async def rating_route(self, request: Request) -> Response:
        assert self.study is not None and self.writer is not None
        a = self.annotator(request)
        data = await read_json_object(request)
        order = self.study.order(a)
        submission = _validate(data, a, order)
        outcome = await self.writer.store(submission)
        if outcome == "failed":
            return error(503, "the rating could not be stored; please send it again")
        if outcome == "conflict":
            return JSONResponse(
                {"error": "this trial was already rated with other answers", **self.state(a)}, 409
            )
        return JSONResponse({"outcome": outcome, **self.state(a)})

    # -- the admin ------------------------------------------------------------------------
    def admin(self, request: Request) -> Study:
        assert self.study is not None
        if not same_token(request.path_params["token"], self.study.admin_hash):
            raise BadRequest(404, "not found")
        return self.study

    async def admin_route(self, request: Request) -> Response:
        study = self.admin(request)
        return HTMLResponse(_admin_page(study), headers={"Cache-Control": "no-store"})

    async def export_route(self, request: Request) -> Response:
        study = self.admin(request)
        kind = request.path_params["kind"]
        if kind not in ("csv", "jsonl"):
            return error(404, "not found")
        text = study.export_csv() if kind == "csv" else study.export_jsonl()
        return PlainTextResponse(
            text,
            media_type="text/csv" if kind == "csv" else "application/x-ndjson",
            headers={
                "Cache-Control": "no-store",
                "Content-Disposition": f'attachment; filename="ratings.{kind}"',
            },
        )

    async def out_route(self, request: Request) -> Response:
        study = self.admin(request)
        relative = request.path_params["path"]
        first = relative.split("/", 1)[0]
        if first == "study" and not relative.startswith("study/stimuli/"):
            return error(404, "not found")  # the database and the tokens stay private
        try:
            path = safe_file(study.out, relative, request.scope.get("raw_path", b""))
        except Refused as exc:
            return error(exc.status, str(exc))
        return FileResponse(path, media_type=media_type(path))


def _validate(data: dict[str, Any], a: Annotator, order: list[Any]) -> Submission:
    """The submission, or :class:`BadRequest` (422) naming the field and what was expected."""
    if set(data) != _FIELDS:
        raise BadRequest(422, f"expected exactly the fields {sorted(_FIELDS)}")
    position, rt = data["position"], data["rt_ms"]
    if type(position) is not int or not 1 <= position <= len(order):
        raise BadRequest(422, f"position: expected an integer from 1 to {len(order)}")
    if data["response"] not in RESPONSES:
        raise BadRequest(422, f"response: expected one of {', '.join(RESPONSES)}")
    if data["emotion"] not in EMOTIONS:
        raise BadRequest(422, f"emotion: expected one of {', '.join(EMOTIONS)}")
    if type(rt) is not int or not 0 <= rt <= MAX_RT_MS:
        raise BadRequest(422, f"rt_ms: expected an integer from 0 to {MAX_RT_MS}")
    trial = order[position - 1]
    return Submission(a.id, position, trial.id, data["response"], data["emotion"], rt)


def _admin_page(study: Study) -> str:
    rows = [
        [
            s.label,
            f"{s.done} / {s.total}",
            f"{s.checks_failed} of {s.checks_done}",
            s.exclusion or "included",
        ]
        for s in annotator_status(study)
    ]
    return render(
        "admin.html",
        invited=len(study.store.annotators()),
        trials=len(study.trials),
        summary=(study.out / "index.html").is_file(),
        rows=rows,
    )


def annotation_app(out: str | Path, host: str = "127.0.0.1") -> ASGIApp:
    """The ASGI application serving the study of the replay in ``out``.

    Args:
        out: the replay's folder (with ``study/``).
        host: the address the server binds to (for the Host check).
    """
    server = _Server(Path(out))
    guarded = answering
    routes = [
        *plain_routes("nicosim annotation study: open your personal link."),
        Route("/a/{token}", guarded(server.page_route)),
        Route("/a/{token}/state", guarded(server.state_route)),
        Route("/a/{token}/media/{position:int}", guarded(server.media_route)),
        Route("/a/{token}/rating", guarded(server.rating_route), methods=["POST"]),
        Route("/admin/{token}/", guarded(server.admin_route)),
        Route("/admin/{token}/export.{kind}", guarded(server.export_route)),
        Route("/admin/{token}/out/{path:path}", guarded(server.out_route)),
    ]
    return secure(Starlette(routes=routes, lifespan=server.lifespan), host)
