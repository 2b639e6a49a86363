"""A live participant's recordings (:class:`LiveRecordings`): the session's clips, uploaded
by the page, checked and perceived before they are kept.

The replay's session (:mod:`nicosim.replay.session`) asks its
:class:`~nicosim.participants.recordings.Recordings` for each dialogue's clip;
:class:`LiveRecordings` asks the page for it through the :class:`~nicosim.web.desk.LiveDesk` and
waits. An upload is perceived here (:func:`~nicosim.web.take.perceive_recording`: a recording
without a face is refused with a message and the person records again), and the session takes that
encoding (:meth:`LiveRecordings.encode`) instead of perceiving the file once more. Only then is the
recording kept, atomically, as ``OUT/<pid>/recordings/<phase>-<NN>.webm`` (exactly the bytes the
browser recorded), and handed to the session. A recording whose dialogue a kill interrupted is found
there by ``--resume`` and not asked for again.

The previews of the recording so far (the page sends one every 0.5 s while the person speaks)
fill the detector's memo (:class:`~nicosim.web.take.KnownFaces`) and are never kept.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Final

import numpy as np

from affect.io import atomic_write
from affect.perception.audio import audio_mels, prepare
from affect.perception.clip import ClipInputs
from affect.perception.encoder import Encoding, Perception
from affect.perception.face_crops import FaceDetector, NoFaceError, face_windows
from nicosim.participants.profile import SyntheticUser
from nicosim.participants.recordings import Recording
from nicosim.participants.story import Dialogue
from nicosim.web.desk import LiveDesk
from nicosim.web.take import (
    FPS,
    KnownFaces,
    RecordingRefused,
    decode_recording,
    perceive_recording,
)

__all__ = ["RECORDINGS_DIR", "LiveRecordings"]

RECORDINGS_DIR: Final = "recordings"
"""Per participant: the person's recordings, one WebM per dialogue."""


class LiveRecordings:
    """The person's recordings, as the session's
    :class:`~nicosim.participants.recordings.Recordings` and as its clip encoder (the perception ran
    on the upload).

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
        self._known: dict[int, KnownFaces] = {}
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
        self, user: SyntheticUser, phase: str, index: int, dialogue: Dialogue, expressed: str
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
        see :func:`~nicosim.web.take.perceive_recording`).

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
                known = KnownFaces(self._detector)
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
                known = self._known[step] = KnownFaces(self._detector)
            known.prefix = body
            with contextlib.suppress(RecordingRefused):
                d = decode_recording(scratch, label=target.name, partial=True, stop=self._upload)
                known.shown = d.shown
                # Frames until an upload arrives: it never waits for more than one frame.
                frames = (f for f in d.frames if not self._upload.is_set())
                with contextlib.suppress(NoFaceError):
                    face_windows(frames, self.perception.face_config, target.name, known)

    def _warm_up(self) -> None:
        """Pay the one-off costs (audio filters, the detector's first pass, the network's first
        call) before the first upload, so they do not count in NICO's response time."""
        acfg, fcfg = self.perception.checkpoint.audio_config, self.perception.face_config
        prepare(acfg)
        self._detector.detect(np.zeros((240, 320, 3), np.uint8))
        with contextlib.suppress(Exception):
            mels = audio_mels(np.zeros(acfg.sample_rate, np.float32), "warm-up", acfg, FPS, 12, 1)
            faces = np.zeros((1, 3, fcfg.crop_size, fcfg.crop_size), np.float32)
            zero = np.zeros(1, np.float64)
            self.perception.encode_inputs(ClipInputs(faces, mels[:1], zero, 12, 0, 0))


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
