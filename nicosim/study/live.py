"""A live participant: a person tells NICO each dialogue in front of their camera and microphone.

``nicosim replay --live`` is the browser study's participant page (:mod:`nicosim.study.participant`)
with one more step per dialogue: the page shows the dialogue's text and records the person
telling it (``getUserMedia`` + ``MediaRecorder``: WebM, VP8 video and Opus audio), then uploads
the recording. The replay's own session (:mod:`nicosim.replay.session`) asks its
:class:`~nicosim.replay.users.Recordings` for each dialogue's clip; :class:`LiveRecordings`
answers with the person's upload, so everything after that is the replay's real chain: the
perception (MCCNN), the Perception GWR, the affective memory and the mood, the DDPG actor,
MuJoCo's face, the rating on the page and the online update, with the replay's storage,
``--resume`` and summary.

An upload is checked before anything is kept or advanced: it must have the length its
``Content-Length`` announced (and the SHA-256 the page computed, when sent), decode with PyAV,
last at least :data:`MIN_SECONDS`, have sound, and show a face to the perception. The
perception runs here, on the upload (so a recording without a face is refused with a message
and the person records again), and the session takes that encoding (:meth:`LiveRecordings.encode`)
instead of perceiving the file once more. Only then is the recording kept, atomically, as
``OUT/<pid>/recordings/<phase>-<NN>.webm`` (exactly the bytes the browser recorded), and handed
to the session. A recording whose dialogue a kill interrupted is found there by ``--resume``
and not asked for again.

A camera delivers frames at whatever times it manages (Chromium's recordings give no frame
rate, only millisecond timestamps, and a busy machine's fake camera gave 6 frames a second),
while the perception's windows are 12 frames at 25 fps with the audio aligned to them. So the
video is resampled here by the frames' own timestamps to :data:`FPS` (the latest frame at
each tick), and the front-end's own pieces (:func:`affect.perception.faces.face_windows`,
:func:`affect.perception.audio.audio_mels`) are applied to it as
:func:`affect.perception.clip.clip_inputs` applies them to a file.

While the person speaks, the page sends the recording so far every 0.5 s
(``POST /p/T/recording/STEP/preview``); nothing of it is kept, but its face detections are
remembered (:class:`_KnownFaces`), so most of the perception is done when the upload ends,
with exactly the result it would have without them.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import os
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, cast

import numpy as np
import numpy.typing as npt

from affect.io import atomic_write
from affect.media import MediaError, read_audio
from affect.perception.audio import audio_mels, prepare
from affect.perception.clip import ClipInputs
from affect.perception.encoder import Encoding, Perception
from affect.perception.faces import Box, FaceDetector, NoFaceError, face_windows
from nicosim.replay.users import Recording, SyntheticUser
from nicosim.study.participant import Desk

__all__ = [
    "FPS",
    "MAX_BYTES",
    "MIN_SECONDS",
    "RECORDINGS_DIR",
    "LiveDesk",
    "LiveRecordings",
    "RecordingRefused",
    "decode_recording",
    "perceive_recording",
]

FPS: Final = 25
"""The perception's frame rate (12 frames = one 0.48 s window)."""
MIN_SECONDS: Final = 1.0
"""The shortest recording perceived: two face windows."""
MAX_BYTES: Final = 64 * 1024 * 1024
"""The largest upload (a minute of webcam WebM is about 5 MB)."""
RECORDINGS_DIR: Final = "recordings"
"""Per participant: the person's recordings, one WebM per dialogue."""
UPLOAD_WAIT_S: Final = 60.0
"""How long an upload's request waits for NICO's face before it says "look again"."""


class RecordingRefused(MediaError):
    """An upload that is not kept; the message is shown to the person on the page (a
    :class:`~affect.media.MediaError`, so a session meeting one skips the dialogue)."""


@dataclass(frozen=True)
class Decoded:
    """A recording decoded: frames at :data:`FPS` and mono audio at the perception's rate."""

    frames: list[npt.NDArray[np.uint8]]
    audio: npt.NDArray[np.float32]
    seconds: float
    """The recording's duration (its last frame held until its sound ends)."""
    source_frames: int
    """Frames the camera delivered."""
    shown: dict[int, float]
    """``id`` of each frame array -> its time in the stream (which frame it is)."""


def decode_recording(
    path: Path,
    sample_rate: int = 16000,
    label: str = "",
    partial: bool = False,
    stop: threading.Event | None = None,
) -> Decoded:
    """Decode a recording (any container PyAV reads; the browser's WebM) at :data:`FPS`;
    ``label`` names it in messages (default: the file's name).

    With ``partial`` the file is the beginning of a recording still being made (the page's
    preview): its frames up to the last complete one, no sound, no length check; decoding
    ends early once ``stop`` is set.

    Raises:
        RecordingRefused: not decodable, no picture or no sound, or shorter than
            :data:`MIN_SECONDS`.
    """
    import av

    label = label or path.name
    timed: list[tuple[float, npt.NDArray[np.uint8]]] = []
    try:
        with av.open(str(path)) as c:
            if not c.streams.video:
                raise RecordingRefused(f"{label}: the recording has no picture (no camera?)")
            stream = c.streams.video[0]
            stream.thread_type = "AUTO"
            for frame in c.decode(stream):
                if stop is not None and stop.is_set():
                    break
                if frame.pts is None or frame.time_base is None:
                    continue
                rgb = np.asarray(frame.to_ndarray(format="rgb24"), np.uint8)
                timed.append((float(frame.pts * frame.time_base), rgb))
    except av.FFmpegError as exc:
        if not partial:
            raise RecordingRefused(f"{label}: not a recording NICO can read ({exc})") from None
    if partial:
        timed = timed[:-1]  # the last frame may be cut: only whole ones are certain
    if not timed:
        raise RecordingRefused(f"{label}: the recording holds no picture")
    timed.sort(key=lambda tf: tf[0])
    audio = np.zeros(0, np.float32)
    if not partial:
        try:
            audio = read_audio(path, sample_rate)
        except MediaError as exc:
            why = str(exc).removeprefix(f"{path}: ")  # a scratch file's name means nothing
            raise RecordingRefused(
                f"{label}: the recording has no usable sound, no microphone? ({why})"
            ) from None
    start = timed[0][0]
    times = np.array([t - start for t, _ in timed])
    step = 1.0 / FPS
    # A camera that stalls (a busy machine) still showed its last frame until the end.
    seconds = max(float(times[-1]) + step, len(audio) / sample_rate)
    if seconds < MIN_SECONDS and not partial:
        raise RecordingRefused(
            f"{label}: the recording is {seconds:.1f} s long; tell the whole dialogue "
            f"(at least {MIN_SECONDS:g} s)"
        )
    ticks = np.arange(int(np.floor(seconds * FPS))) * step
    # The frame on screen at each tick: the latest one shown at or before it.
    index = np.searchsorted(times, ticks + 1e-6, side="right") - 1
    frames = [timed[max(0, int(i))][1] for i in index]
    shown = {id(rgb): t for t, rgb in timed}
    return Decoded(frames, audio, seconds, len(timed), shown)


class _KnownFaces:
    """The perception's face detector, remembering each answer by (frame, previous box).

    A detection is a pure function of the frame and of the box it tracks from; within one
    take a frame is known by its time in the stream, and a take by its bytes: a preview (the
    recording so far, which the page sends while the person speaks) is the beginning of the
    recording that follows, byte for byte, or another take. So the previews let the detector
    do most of its work before the upload ends, and the upload's perception gives exactly
    what it would have computed from scratch.
    """

    def __init__(self, detector: FaceDetector) -> None:
        self.detector = detector
        self.known: dict[tuple[float, Box | None], Box | None] = {}
        self.shown: dict[int, float] = {}
        self.prefix = b""
        """The bytes the remembered detections were made from."""

    def same_take(self, body: bytes) -> bool:
        """Whether ``body`` continues the bytes the detections were made from."""
        return body.startswith(self.prefix)

    def detect(self, frame: npt.NDArray[np.uint8], previous: Box | None = None) -> Box | None:
        """As :meth:`FaceDetector.detect`."""
        at = self.shown.get(id(frame))
        if at is None:
            return self.detector.detect(frame, previous)
        key = (at, previous)
        if key not in self.known:
            self.known[key] = self.detector.detect(frame, previous)
        return self.known[key]


def perceive_recording(
    perception: Perception,
    path: Path,
    detector: FaceDetector | _KnownFaces | None = None,
    label: str = "",
    seconds: dict[str, float] | None = None,
) -> Encoding:
    """The perception's encoding of a recording, windows aligned as for a clip file
    (``label``: its name in messages; ``seconds``, if given, receives the time of each stage:
    ``decode``, ``faces``, ``network``).

    Raises:
        RecordingRefused: see :func:`decode_recording`; also no face in it.
    """
    fcfg, acfg = perception.face_config, perception.checkpoint.audio_config
    label = label or path.name
    clock = {"start": time.perf_counter()}
    d = decode_recording(path, acfg.sample_rate, label)
    clock["decode"] = time.perf_counter()
    det: Any = detector or FaceDetector(fcfg)
    if isinstance(det, _KnownFaces):
        det.shown = d.shown
    n = fcfg.frames_per_mean
    prepare(acfg)
    try:
        fw = face_windows(d.frames, fcfg, label, det)
        clock["faces"] = time.perf_counter()
        mels = audio_mels(d.audio, label, acfg, FPS, n, fw.n_frames // n)
    except (NoFaceError, MediaError) as exc:
        raise RecordingRefused(
            f"NICO could not see your face in the recording ({exc}): sit facing the camera, "
            "in good light, and record again"
        ) from None
    keep = fw.window_index < len(mels)
    if not np.any(keep):
        raise RecordingRefused(f"{label}: the sound ends before the first face window")
    idx = fw.window_index[keep]
    ci = ClipInputs(
        faces=fw.means[keep],
        mels=mels[idx],
        times=idx * n / FPS,
        n_frames=fw.n_frames,
        frames_without_face=fw.frames_without_face,
        windows_dropped=fw.windows_dropped + int(np.sum(~keep)),
    )
    encoding = perception.encode_inputs(ci)
    clock["network"] = time.perf_counter()
    if seconds is not None:
        stages = list(clock.items())
        seconds |= {k: t - stages[i][1] for i, (k, t) in enumerate(stages[1:])}
    return encoding


class LiveDesk(Desk):
    """The participant's :class:`~nicosim.study.participant.Desk` with a recording step: the
    session asks for a dialogue's recording and waits; the page's upload hands it over."""

    def __init__(self, plan: list[tuple[str, int, str, str]], total: int) -> None:
        super().__init__(plan, total)
        self.recording: int | None = None
        """The step whose recording is asked for, or None."""
        self._delivered: dict[int, Path] = {}
        self._digests: dict[int, str] = {}

    # -- the session's side ---------------------------------------------------------------
    def want(self, step: int) -> Path:
        """Ask the page for step ``step``'s recording; wait for it (Ctrl-C still interrupts)."""
        with self._cond:
            self.recording, self.question = step, None
            self._cond.notify_all()
            while step not in self._delivered:
                self._cond.wait(0.25)
            return self._delivered[step]

    # -- the server's side ----------------------------------------------------------------
    def open_step(self) -> int | None:
        """The step whose recording is asked for now."""
        with self._cond:
            return self.recording

    def deliver(self, step: int, path: Path, digest: str) -> None:
        """Hand the kept recording of ``step`` to the session."""
        with self._cond:
            self._delivered[step], self._digests[step] = path, digest
            self.recording = None
            self._cond.notify_all()

    def delivered_digest(self, step: int) -> str | None:
        """The SHA-256 of the recording delivered for ``step`` (None: none was)."""
        with self._cond:
            return self._digests.get(step)

    def wait_for_face(self, step: int, timeout: float = UPLOAD_WAIT_S) -> bool:
        """Wait until the session has moved past ``step``'s recording: a face to rate, the
        next recording (a dialogue it skipped), or the end."""

        def moved() -> bool:
            asked = self.recording is not None and self.recording != step
            return self.question is not None or self.finished or asked

        with self._cond:
            return self._cond.wait_for(moved, timeout)

    def snapshot(self) -> dict[str, Any]:
        """What the page shows now (``record``: the dialogue to tell, then upload)."""
        with self._cond:
            step = self.recording
            if step is None or self.finished or step >= len(self.plan):
                return super().snapshot()
            phase, index, text, emotion = self.plan[step]
            wanted = {"step": step, "phase": phase, "dialogue": index + 1, "text": text}
            wanted |= {"emotion": emotion, "min_seconds": MIN_SECONDS, "max_bytes": MAX_BYTES}
            return {"done": self.done, "total": self.total, "status": "record", "record": wanted}


class LiveRecordings:
    """The person's recordings, as the session's :class:`~nicosim.replay.users.Recordings`
    and as its clip encoder (the perception ran on the upload).

    Args:
        folder: the participant's folder (``OUT/<pid>``); recordings go to ``recordings/``.
        desk: where the session's request meets the page's upload.
        perception: the replay's perception (the same checkpoint as the session's).
    """

    def __init__(self, folder: Path, desk: LiveDesk, perception: Perception) -> None:
        self.folder = Path(folder)
        self.desk = desk
        self.perception = perception
        self._detector = FaceDetector(perception.face_config)
        self._known: dict[int, _KnownFaces] = {}
        """Per step: the detections the page's previews made."""
        self._encodings: dict[Path, Encoding] = {}
        self._lock = threading.Lock()  # one upload perceived at a time
        self._upload = threading.Event()  # set: an upload waits, a preview gives way
        for stale in (self.folder / RECORDINGS_DIR).glob(".*.webm.part"):  # a kill mid-check
            stale.unlink(missing_ok=True)
        self._warm_up()

    @property
    def source(self) -> str:
        """``live:`` and the recordings' folder (a resume never mixes in other clips)."""
        return f"live:{(self.folder / RECORDINGS_DIR).resolve()}"

    def path(self, phase: str, index: int) -> Path:
        """Where a dialogue's recording is kept."""
        return self.folder / RECORDINGS_DIR / f"{phase}-{index + 1:02d}.webm"

    def clip(
        self, user: SyntheticUser, phase: str, index: int, dialogue: Any, expressed: str
    ) -> Recording:
        """The dialogue's recording: kept already (a resumed dialogue), else asked of the page."""
        target = self.path(phase, index)
        if target.is_file():
            return Recording(target)
        step = next(k for k, (p, i, _, _) in enumerate(self.desk.plan) if (p, i) == (phase, index))
        return Recording(self.desk.want(step))

    def encode(self, video: Path, audio: Path | None = None) -> Encoding:
        """The recording's encoding: the upload's, or (after a resume) perceived now.

        Raises:
            MediaError: the recording cannot be used (the session skips the dialogue).
        """
        with self._lock:
            kept = self._encodings.pop(Path(video), None)
            if kept is not None:
                return kept
            return perceive_recording(self.perception, Path(video), self._detector)

    def accept(
        self, step: int, body: bytes, digest: str, seconds: dict[str, float] | None = None
    ) -> Path:
        """Check an upload for ``step``; keep it and hand it to the session (``seconds``:
        see :func:`perceive_recording`).

        Raises:
            RecordingRefused: the recording cannot be used (nothing is kept or advanced).
        """
        phase, index, _, _ = self.desk.plan[step]
        target = self.path(phase, index)
        target.parent.mkdir(parents=True, exist_ok=True)
        self._upload.set()
        with self._lock, _scratch(target) as scratch:  # perceived before it is kept
            self._upload.clear()
            scratch.write_bytes(body)
            known = self._known.pop(step, None)  # used once, whatever the outcome
            if known is None or not known.same_take(body):
                known = _KnownFaces(self._detector)
            encoding = perceive_recording(self.perception, scratch, known, target.name, seconds)
        with atomic_write(target, "wb") as fh:  # whole, or not there at all
            fh.write(body)
        with self._lock:
            self._encodings[target] = encoding
        self.desk.deliver(step, target, digest)
        return target

    def preview(self, step: int, body: bytes) -> None:
        """Detect the faces of the recording so far (the page sends it while the person
        speaks), so the upload's perception finds them done; nothing is kept or advanced."""
        phase, index, _, _ = self.desk.plan[step]
        target = self.path(phase, index)
        target.parent.mkdir(parents=True, exist_ok=True)
        with self._lock, _scratch(target) as scratch:
            if self._upload.is_set() or self.desk.open_step() != step:
                return  # an upload waits, or this dialogue's was kept meanwhile
            scratch.write_bytes(body)
            known = self._known.get(step)
            if known is None or not known.same_take(body):  # a new take
                known = self._known[step] = _KnownFaces(self._detector)
            known.prefix = body
            with contextlib.suppress(RecordingRefused):
                d = decode_recording(scratch, label=target.name, partial=True, stop=self._upload)
                known.shown = d.shown
                # Frames until an upload arrives: it never waits for more than one frame.
                frames = (f for f in d.frames if not self._upload.is_set())
                with contextlib.suppress(NoFaceError):
                    fcfg = self.perception.face_config
                    face_windows(frames, fcfg, target.name, cast(FaceDetector, known))

    def _warm_up(self) -> None:
        """Pay the one-off costs (audio filters, the detector's first pass, the network's first
        call) before the first upload, so they do not count in NICO's response time."""
        prepare(self.perception.checkpoint.audio_config)
        self._detector.detect(np.zeros((240, 320, 3), np.uint8))
        ci = self.perception.face_config
        n = 1
        with contextlib.suppress(Exception):
            cfg = self.perception.checkpoint.audio_config
            mels = audio_mels(np.zeros(cfg.sample_rate, np.float32), "warm-up", cfg, FPS, 12, n)
            faces = np.zeros((n, 3, ci.crop_size, ci.crop_size), np.float32)
            zero = np.zeros(n, np.float64)
            self.perception.encode_inputs(ClipInputs(faces, mels[:n], zero, 12, 0, 0))


@contextlib.contextmanager
def _scratch(target: Path) -> Iterator[Path]:
    """A temporary file beside ``target`` (same file system), removed unless renamed."""
    fd, name = tempfile.mkstemp(prefix=f".{target.stem}-", suffix=".webm.part", dir=target.parent)
    os.close(fd)
    path = Path(name)
    try:
        yield path
    finally:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def _step(request: Any) -> int:
    """The dialogue of an upload's or a preview's path (``/.../<step>``); 404 for another."""
    from nicosim.study.guard import BadRequest

    raw = request.path_params["step"]
    if not raw.isdigit():
        raise BadRequest(404, "not found")
    return int(raw)


def upload_route(desk: LiveDesk, check: Any, recordings: Any) -> Any:
    """The endpoint ``POST /p/T/recording/STEP`` (body: the WebM as recorded).

    ``recordings`` is a zero-argument callable giving the :class:`LiveRecordings` (None while
    the models load). Answers 200 with the page's new state (NICO's face to rate) once the
    face is up; 4xx with ``{"error": message}`` and nothing kept otherwise.
    """
    from starlette.requests import ClientDisconnect, Request
    from starlette.responses import JSONResponse, Response

    from nicosim.study.guard import BadRequest, error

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


def preview_route(desk: LiveDesk, check: Any, recordings: Any) -> Any:
    """The endpoint ``POST /p/T/recording/STEP/preview`` (body: the recording so far): a head
    start for the perception, never kept; 204, or 409 when NICO asks for another dialogue."""
    from starlette.requests import ClientDisconnect, Request
    from starlette.responses import Response

    from nicosim.study.guard import BadRequest, error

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
