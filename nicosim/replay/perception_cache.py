"""A content-addressed cache of the perception's output, shared by every run of a study.

The perception of a clip depends only on the clip's bytes (and its separate audio's) and on the
perception network, so a study that replays the same participant's recordings under several
conditions and seeds perceives each recording once: the first run that meets a clip encodes it
and stores the :class:`~affect.perception.encoder.Encoding` as ``<digest>.npz`` (written
atomically), the others load it. The digest covers the network's checkpoint bytes, its
front-end settings and the clip's files, so a changed model or a re-rendered clip is a new
entry, never a stale one. An exclusive ``flock`` on ``<digest>.lock`` while an entry is made
keeps two worker processes (on one machine or on a shared file system) from encoding the same
clip at once; the kernel releases it when a process dies, so a killed worker never blocks the
others.

Clips that fail (unreadable, no face) are not cached: the caller skips the dialogue each time.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
from pathlib import Path
from typing import Final, Protocol

import numpy as np

from affect.io import SaveFileError, load_npz, save_npz
from affect.perception.clip import ClipInputs
from affect.perception.encoder import Encoding, Perception

__all__ = ["FORMAT", "ClipEncoder", "PerceptionCache"]

FORMAT: Final = "nicosim.perception_cache"
_VERSION = 1


class ClipEncoder(Protocol):
    """What gives a session its clips' encodings instead of its own perception: this cache,
    or a live participant's recordings (:class:`nicosim.study.recordings.LiveRecordings`, perceived
    as they were uploaded)."""

    def encode(self, video: Path, audio: Path | None = None) -> Encoding:
        """The clip's encoding (raises as :meth:`Perception.encode`)."""
        ...


def _file_digest(path: Path, h: hashlib._Hash) -> None:
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)


class PerceptionCache:
    """Encodings of clips by content, in ``folder``.

    Args:
        folder: where the entries are kept (created on first use).
        perception: the network every entry of this cache instance is computed with.
        checkpoint: its checkpoint file (its bytes join every key).
    """

    def __init__(self, folder: Path, perception: Perception, checkpoint: Path) -> None:
        self.folder = Path(folder)
        self.perception = perception
        h = hashlib.sha256()
        _file_digest(Path(checkpoint), h)
        h.update(repr(perception.face_config).encode())
        h.update(repr(perception.checkpoint.audio_config).encode())
        self._model = h.hexdigest()
        self.hits = 0
        self.misses = 0

    def key(self, video: Path, audio: Path | None) -> str:
        """The entry's digest: the model, the video's bytes, the audio's bytes (if any)."""
        h = hashlib.sha256(self._model.encode())
        for part in (video, audio):
            h.update(b"\0" if part is None else b"\1")
            if part is not None:
                _file_digest(Path(part), h)
        return h.hexdigest()

    def encode(self, video: Path, audio: Path | None = None) -> Encoding:
        """The clip's encoding, from the cache or computed (and stored) now.

        Raises:
            MediaError, NoFaceError, OSError: as :meth:`Perception.encode` (nothing is stored).
        """
        key = self.key(Path(video), None if audio is None else Path(audio))
        entry = self.folder / key[:2] / f"{key}.npz"
        got = self._load(entry)
        if got is not None:
            self.hits += 1
            return got
        entry.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(entry.with_suffix(".lock"), os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)  # another process may be encoding this very clip
            got = self._load(entry)
            if got is not None:
                self.hits += 1
                return got
            enc = self.perception.encode(video, audio)
            self._store(entry, enc)
            self.misses += 1
            return enc
        finally:
            os.close(fd)  # releases the lock

    @staticmethod
    def _store(entry: Path, enc: Encoding) -> None:
        ci = enc.inputs
        counts = [ci.n_frames, ci.frames_without_face, ci.windows_dropped]
        save_npz(
            entry,
            FORMAT,
            _VERSION,
            {
                "features": enc.features,
                "probabilities": enc.probabilities,
                "times": enc.times,
                "faces": ci.faces,
                "mels": ci.mels,
                "input_times": ci.times,
                "counts": np.array(counts, dtype=np.int64),
            },
        )

    @staticmethod
    def _load(entry: Path) -> Encoding | None:
        if not entry.is_file():
            return None
        try:
            d = load_npz(entry, FORMAT, _VERSION)
            n_frames, no_face, dropped = (int(v) for v in d["counts"])
            ci = ClipInputs(d["faces"], d["mels"], d["input_times"], n_frames, no_face, dropped)
            return Encoding(d["features"], d["probabilities"], d["times"], ci)
        except (SaveFileError, KeyError, ValueError):
            return None  # a foreign or damaged entry is computed again (and replaced)
