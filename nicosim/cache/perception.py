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

With ``eyes`` sensing (:mod:`nicosim.eyes`), a clip's perception also depends on the scene: the
key then covers the sensing settings (where the participant sits, the eye camera's
resolution), the scene's files and the neck's controller, and the entry keeps what the eye saw
besides the encoding (the neck's angles and the face boxes of every frame, a
:class:`~nicosim.eyes.sensing.Sight`).

Clips that fail (unreadable, no face) are not cached: the caller skips the dialogue each time.

:func:`loaded_perception` keeps the perception network itself, loaded once per process and
thread, for every run a worker process makes.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Final, Protocol, TypeVar

import numpy as np

from affect.io import SaveFileError, load_npz, save_npz
from affect.perception.clip import ClipInputs
from affect.perception.encoder import Encoding, Perception
from nicosim import paths
from nicosim.eyes.config import SensingConfig

if TYPE_CHECKING:
    from nicosim.eyes.sensing import EyeSensing, Sight

__all__ = ["FORMAT", "ClipEncoder", "PerceptionCache", "loaded_perception"]

FORMAT: Final = "nicosim.perception_cache"
_VERSION = 1
_T = TypeVar("_T")


class ClipEncoder(Protocol):
    """What gives a session its clips' encodings instead of its own perception: this cache,
    or a live participant's recordings (:class:`nicosim.web.uploads.LiveRecordings`, perceived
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
        sensing: how the clips are seen (``eyes``: its settings and the scene join every key).
    """

    def __init__(
        self,
        folder: Path,
        perception: Perception,
        checkpoint: Path,
        sensing: SensingConfig | None = None,
    ) -> None:
        self.folder = Path(folder)
        self.perception = perception
        self.sensing = sensing or SensingConfig()
        h = hashlib.sha256()
        _file_digest(Path(checkpoint), h)
        h.update(repr(perception.face_config).encode())
        h.update(repr(perception.checkpoint.audio_config).encode())
        if self.sensing.eyes:  # direct keys stay as they were
            from nicosim.eyes.neck import NeckConfig

            h.update(self.sensing.key().encode() + repr(NeckConfig()).encode())
            for scene_file in (paths.scene_xml(), paths.robot_xml()):
                _file_digest(scene_file, h)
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
            ValueError: this cache is of ``eyes`` sensing (use :meth:`sight`).
        """
        if self.sensing.eyes:
            raise ValueError("an eyes-sensing cache gives sights: use PerceptionCache.sight")
        return self._entry(
            video, audio, lambda: self.perception.encode(video, audio), _arrays, _encoding
        )

    def sight(self, video: Path, audio: Path | None, eyes: EyeSensing) -> Sight:
        """What ``eyes`` see of the clip, from the cache or seen (and stored) now.

        Raises:
            MediaError, NoFaceError, OSError: as :meth:`EyeSensing.perceive` (nothing stored).
            ValueError: ``eyes`` sees another scene than this cache's.
        """
        from nicosim.eyes.sensing import Sight

        if eyes.config != self.sensing or not self.sensing.eyes:
            raise ValueError(
                f"the eyes see another scene ({eyes.config}) than the cache's ({self.sensing})"
            )

        def arrays(s: Sight) -> dict[str, np.ndarray]:
            return _arrays(s.encoding) | s.arrays()

        def sight(d: dict[str, np.ndarray]) -> Sight:
            return Sight(_encoding(d), d["pan"], d["tilt"], d["boxes"], d["framing"])

        return self._entry(video, audio, lambda: eyes.perceive(video, audio), arrays, sight)

    def _entry(
        self,
        video: Path,
        audio: Path | None,
        compute: Callable[[], _T],
        arrays: Callable[[_T], dict[str, np.ndarray]],
        load: Callable[[dict[str, np.ndarray]], _T],
    ) -> _T:
        key = self.key(Path(video), None if audio is None else Path(audio))
        entry = self.folder / key[:2] / f"{key}.npz"
        got = _load(entry, load)
        if got is not None:
            self.hits += 1
            return got
        entry.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(entry.with_suffix(".lock"), os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)  # another process may be encoding this very clip
            got = _load(entry, load)
            if got is not None:
                self.hits += 1
                return got
            value = compute()
            save_npz(entry, FORMAT, _VERSION, arrays(value))
            self.misses += 1
            return value
        finally:
            os.close(fd)  # releases the lock


def _arrays(enc: Encoding) -> dict[str, np.ndarray]:
    ci = enc.inputs
    counts = [ci.n_frames, ci.frames_without_face, ci.windows_dropped]
    return {
        "features": enc.features,
        "probabilities": enc.probabilities,
        "times": enc.times,
        "faces": ci.faces,
        "mels": ci.mels,
        "input_times": ci.times,
        "counts": np.array(counts, dtype=np.int64),
    }


def _encoding(d: dict[str, np.ndarray]) -> Encoding:
    n_frames, no_face, dropped = (int(v) for v in d["counts"])
    ci = ClipInputs(d["faces"], d["mels"], d["input_times"], n_frames, no_face, dropped)
    return Encoding(d["features"], d["probabilities"], d["times"], ci)


def _load(entry: Path, load: Callable[[dict[str, np.ndarray]], _T]) -> _T | None:
    if not entry.is_file():
        return None
    try:
        return load(load_npz(entry, FORMAT, _VERSION))
    except (SaveFileError, KeyError, ValueError):
        return None  # a foreign or damaged entry is computed again (and replaced)


_MEMO = threading.local()


def loaded_perception(path: Path) -> Perception:
    """The perception of checkpoint ``path``, loaded once per process and thread.

    Building it costs about a second (dlib's face detector is deserialised each time), which
    every run of a study or replay paid again in the same worker process. It is kept while the
    file's path, inode, size and modification time stay the same. A
    :class:`~affect.perception.encoder.Perception` keeps nothing from one clip to the next, so
    sharing it leaves the results unchanged; it is not shared between threads (a lab's Dask
    worker may run several tasks at once, and dlib's detector is not documented as safe to
    call concurrently).
    """
    st = Path(path).stat()
    key = (str(Path(path).resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    held: tuple[tuple[str, int, int, int], Perception] | None = getattr(_MEMO, "perception", None)
    if held is None or held[0] != key:
        held = (key, Perception.load(path))
        _MEMO.perception = held
    return held[1]
