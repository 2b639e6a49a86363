"""A live participant (``nicosim replay --live``) on the real server, on tiny models.

In Debian's headless Chromium with a fake camera fed by a real face (the astronaut moving on a
webcam frame, y4m) and a fake microphone fed by espeak-ng's speech: a person records each
dialogue, NICO perceives the WebM the page uploads and shows its face, the person rates it;
the browser closed and the server killed mid-story, then resumed. Then the error paths: the
camera refused (Chromium without the fake-ui flag denies it), and recordings that are empty,
too short, silent, faceless, damaged or cut off, sent with a plain HTTP client: each gets its
message and nothing is kept or advanced. A failing page leaves its screenshot in
``test-artifacts/``.
"""

from __future__ import annotations

import contextlib
import json
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.support import (
    TINY_MODEL_OPTIONS,
    chromium,
    request,
    screenshot_on_failure,
    speech,
    start_participant_page,
    write_story,
    write_webm,
    write_y4m,
)

pytestmark = pytest.mark.slow

TRAIN = [("happiness", "I won the garden prize!"), ("anger", "They cut down my tree!")]
EVAL = [("happiness", "We are going on holiday!")]


@pytest.fixture(scope="module")
def media(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """The fake camera's clip, the fake microphone's speech, and WebM recordings."""
    root = tmp_path_factory.mktemp("live-media")
    voice = speech(root / "speech.wav")
    return {
        "y4m": write_y4m(root / "clip.y4m"),
        "wav": voice,
        "good": write_webm(root / "good.webm", 2.0, sound=voice),
        "short": write_webm(root / "short.webm", 0.5, sound=voice),
        "silent": write_webm(root / "silent.webm", 2.0),
        "faceless": write_webm(root / "faceless.webm", 2.0, face=False, sound=voice),
    }


def _args(root: Path, cache: Path) -> list[str]:
    train = write_story(root / "train.toml", "Train", TRAIN)
    ev = write_story(root / "eval.toml", "Eval", EVAL)
    return [
        "--cache",
        str(cache),
        "--training-story",
        str(train),
        "--evaluation-story",
        str(ev),
        *TINY_MODEL_OPTIONS,
        "--updates-per-dialogue",
        "10",
        "--annotators",
        "4",
        "--quiet",
    ]


def _stop(proc: subprocess.Popen[str]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@contextlib.contextmanager
def _live(out: Path, root: Path, cache: Path, *more: str) -> Iterator[tuple[Any, str]]:
    cmd = [sys.executable, "-m", "nicosim.cli", "replay", "--live", "--out", str(out)]
    proc, url = start_participant_page([*cmd, "--port", "0", *_args(root, cache), *more])
    try:
        yield proc, url
    finally:
        _stop(proc)


def _fake_media(media: dict[str, Path]) -> list[str]:
    return [
        "--use-fake-ui-for-media-stream",
        "--use-fake-device-for-media-stream",
        f"--use-file-for-fake-video-capture={media['y4m']}",
        f"--use-file-for-fake-audio-capture={media['wav']}",
    ]


def _record(page: Any, seconds: float = 2.5) -> None:
    """Tell the dialogue to the camera: Record, speak, Stop; wait for NICO's face."""
    page.wait_for_selector("body[data-ready=record]", timeout=120000)
    page.click("#start")
    page.wait_for_selector("body[data-ready=recording]")
    page.wait_for_timeout(int(seconds * 1000))
    page.click("#stop")
    page.wait_for_selector("body[data-ready=question]", timeout=120000)
    assert page.evaluate("document.getElementById('face').naturalWidth") == 320


def _rate(page: Any, answer: str, done: int) -> int:
    page.wait_for_selector("body[data-ready=question]", timeout=120000)
    page.click(f"#{answer}")
    page.wait_for_selector(f"#progress[value='{done + 1}']", timeout=60000)
    return done + 1


def _state(url: str) -> dict[str, Any]:
    base, path = url.split("/p/", 1)
    status, _, body = request(base, "GET", f"/p/{path}/state")
    assert status == 200
    return dict(json.loads(body))


def test_a_person_tells_nico_the_story_through_the_camera(
    media: dict[str, Path], tiny_models: Path, tmp_path: Path
) -> None:
    cache = tmp_path / "cache"
    shutil.copytree(tiny_models, cache)
    out = tmp_path / "out"
    folder = out / "P1"
    with chromium(*_fake_media(media)) as browser:
        with _live(out, tmp_path, cache) as (proc, url):
            page = browser.new_page()
            with screenshot_on_failure(page, "live-participant"):
                page.goto(url)
                _record(page)
                assert "training story, dialogue 1" in (page.text_content("#q-header") or "")
                done = _rate(page, "yes", 0)
                page.close()  # the browser closed mid-story, then back
                page = browser.new_page()
                page.goto(url)
                _record(page)
                assert (folder / "recordings" / "training-02.webm").is_file()
                proc.send_signal(signal.SIGKILL)  # NICO killed before the face was rated
                proc.wait(10)
                assert json.loads((folder / "ratings.json").read_text()).keys() == {"0"}
        with _live(out, tmp_path, cache, "--resume") as (proc, again):
            assert again.rsplit("/", 1)[1] == url.rsplit("/", 1)[1]  # the same link
            page.goto(again)
            with screenshot_on_failure(page, "live-participant-resumed"):
                # The kept recording is not asked for again: straight to its face.
                page.wait_for_selector("body[data-ready=question]", timeout=120000)
                assert "dialogue 2" in (page.text_content("#q-header") or "")
                assert page.text_content("#progress-text") == "1 of 4 rated"
                done = _rate(page, "no", done)
                _record(page)  # the evaluation dialogue: two faces, blind
                assert "face 1 of 2" in (page.text_content("#q-header") or "")
                done = _rate(page, "yes", done)
                done = _rate(page, "skip", done)
                page.wait_for_selector("body[data-ready=done]", timeout=120000)
                assert page.is_visible("#summary")
    rows = [json.loads(x) for x in (folder / "log.jsonl").read_text().splitlines()]
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert [r["participant_answer"] for r in rows[:2]] == ["yes", "no"]
    assert [r["reward"] for r in rows[:2]] == [1.0, 0.0]
    assert sorted(json.loads((folder / "ratings.json").read_text())) == [
        "0",
        "1",
        "2",
        "2-baseline",
    ]
    import av

    for r in rows:  # each recording kept as the browser made it, and perceived
        clip = Path(r["clip"])
        assert clip.parent == folder / "recordings" and clip.suffix == ".webm"
        with av.open(str(clip)) as c:
            codecs = {s.type: s.codec_context.name for s in c.streams}
            assert codecs == {"video": "vp8", "audio": "opus"}
        assert r["windows"] >= 2 and len(r["perceived"]) == r["windows"]
    assert not list((folder / "recordings").glob(".*"))  # no scratch left behind
    assert "a person at the camera" in (out / "summary.json").read_text()
    assert (out / "index.html").is_file()


@pytest.fixture(scope="module")
def asking(
    tiny_models: Path, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[tuple[str, Path]]:
    """A live replay waiting for its first recording: its link and its participant folder."""
    root = tmp_path_factory.mktemp("live-asking")
    shutil.copytree(tiny_models, root / "cache")
    with _live(root / "out", root, root / "cache") as (_, url):
        deadline = time.monotonic() + 120
        while _state(url)["status"] != "record":
            assert time.monotonic() < deadline, "the live replay never asked for a recording"
            time.sleep(0.3)
        yield url, root / "out" / "P1"


def _unchanged(url: str, folder: Path) -> None:
    """Still asking for the first dialogue, nothing kept, nothing rated."""
    state = _state(url)
    assert state["status"] == "record" and state["record"]["step"] == 0 and state["done"] == 0
    assert not list((folder / "recordings").glob("*"))  # not even a scratch file
    assert not (folder / "ratings.json").exists() and not (folder / "log.jsonl").exists()


def test_a_refused_camera_is_explained_on_the_page(
    media: dict[str, Path], asking: tuple[str, Path]
) -> None:
    url, folder = asking
    # Without --use-fake-ui-for-media-stream, headless Chromium denies the camera request.
    with chromium("--use-fake-device-for-media-stream") as browser:
        page = browser.new_page()
        with screenshot_on_failure(page, "live-camera-refused"):
            page.goto(url)
            page.wait_for_selector("body[data-ready=camera-refused]", timeout=60000)
            message = page.text_content("#camera-error") or ""
            assert "refused" in message and "allow them" in message
            assert page.is_visible("#camera-retry") and page.is_disabled("#start")
    _unchanged(url, folder)


def _post(url: str, body: bytes, **headers: str) -> tuple[int, dict[str, Any]]:
    base, path = url.split("/p/", 1)
    hdrs = {"Content-Type": "video/webm", **headers}
    status, _, answer = request(base, "POST", f"/p/{path}/recording/0", body, hdrs)
    return status, json.loads(answer) if answer else {}


def _cut_off(url: str, body: bytes) -> None:
    """Announce the whole recording, send half of it, and hang up."""
    base, path = url.split("/p/", 1)
    host, port = base.removeprefix("http://").rsplit(":", 1)
    with socket.create_connection((host, int(port)), timeout=30) as sock:
        head = (
            f"POST /p/{path}/recording/0 HTTP/1.1\r\nHost: {host}:{port}\r\n"
            f"Content-Type: video/webm\r\nContent-Length: {len(body)}\r\n\r\n"
        )
        sock.sendall(head.encode() + body[: len(body) // 2])
        sock.shutdown(socket.SHUT_WR)
        with contextlib.suppress(OSError):
            sock.recv(4096)


def test_bad_uploads_are_refused_and_lose_nothing(
    media: dict[str, Path], asking: tuple[str, Path]
) -> None:
    url, folder = asking
    good = media["good"].read_bytes()
    refused = [
        (b"", 422, "empty"),
        (media["short"].read_bytes(), 422, "0.5 s long"),
        (media["silent"].read_bytes(), 422, "no usable sound"),
        (media["faceless"].read_bytes(), 422, "could not see your face"),
        (b"not a webm" * 100, 422, "not a recording NICO can read"),
    ]
    for body, status, says in refused:
        got, answer = _post(url, body)
        assert (got, says in answer.get("error", "")) == (status, True), answer
        _unchanged(url, folder)
    got, answer = _post(url, good, **{"X-Recording-SHA256": "0" * 64})
    assert got == 400 and "damaged" in answer["error"]
    _unchanged(url, folder)
    _cut_off(url, good)
    _unchanged(url, folder)
    base, path = url.split("/p/", 1)
    status, _, _ = request(base, "POST", f"/p/{path}/recording/1", good)
    assert status == 409  # not the dialogue asked for
    _unchanged(url, folder)
    # A whole recording is kept, perceived, and answered with NICO's face; sent again (its
    # answer lost), it is recognised and kept once.
    import hashlib

    digest = hashlib.sha256(good).hexdigest()
    got, answer = _post(url, good, **{"X-Recording-SHA256": digest})
    assert (got, answer["outcome"], answer["status"]) == (200, "stored", "question"), answer
    got, again = _post(url, good, **{"X-Recording-SHA256": digest})
    assert (got, again["outcome"], again["question"]) == (200, "duplicate", answer["question"])
    assert (folder / "recordings" / "training-01.webm").read_bytes() == good
    assert [p.name for p in (folder / "recordings").iterdir()] == ["training-01.webm"]


def test_previews_leave_the_perception_exactly_as_without(
    media: dict[str, Path], tiny_models: Path, tmp_path: Path
) -> None:
    """The faces found in the page's previews (the recording so far, cut anywhere) are reused
    by the upload's perception, which then gives exactly what it gives from scratch."""
    import numpy as np

    from affect.perception.encoder import Perception
    from nicosim.web.desk import LiveDesk
    from nicosim.web.take import RecordingRefused, perceive_recording
    from nicosim.web.uploads import LiveRecordings

    (checkpoint,) = tiny_models.glob("perception-*/mccnn.pt")
    perception = Perception.load(checkpoint)
    body = media["good"].read_bytes()
    desk = LiveDesk([("training", 0, "I won!", "happiness")], 1)
    live = LiveRecordings(tmp_path / "P1", desk, perception)
    cold = perceive_recording(perception, media["good"])
    desk.recording = 0
    faceless = media["faceless"].read_bytes()  # a first take, refused: its frames have the
    live.preview(0, faceless[: len(faceless) // 2])  # same times as the next take's
    with pytest.raises(RecordingRefused):
        live.accept(0, faceless, "digest")
    live.preview(0, faceless[: len(faceless) // 2])  # and a preview of another take
    for cut in (0.3, 0.55, 0.8):  # not on frame boundaries: the last frame is cut
        live.preview(0, body[: int(len(body) * cut)])
    assert any(box is not None for box in live._known[0].known.values())  # faces found
    seconds: dict[str, float] = {}
    kept = live.accept(0, body, "digest", seconds)
    warm = live.encode(kept)
    assert set(seconds) == {"decode", "faces", "network"}
    assert np.array_equal(warm.inputs.faces, cold.inputs.faces)
    assert np.array_equal(warm.features, cold.features)
    assert list((tmp_path / "P1" / "recordings").iterdir()) == [kept]  # no preview kept
