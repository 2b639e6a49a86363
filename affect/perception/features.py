"""Front-end inputs of a whole data set, extracted once and cached per clip.

Each clip's face means and log-mels are cached as an ``.npz`` keyed by the clip's path, size,
modification time and the front-end configs, so a second training run (or one with other
network settings) skips the front-end. A clip that cannot be used is reported by name with
the reason and counted; it never stops the batch.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from affect.data.base import ClipItem, DatasetIndex
from affect.errors import InvalidInput
from affect.io import SaveFileError, load_npz, save_npz
from affect.media import MediaError
from affect.perception.audio import AudioConfig, prepare
from affect.perception.clip import clip_inputs
from affect.perception.face_crops import FaceConfig, FaceDetector, NoFaceError

__all__ = ["FeatureSet", "NoUsableDataError", "extract_dataset"]

_FORMAT, _VERSION = "nicosim.clip_inputs", 1


class NoUsableDataError(InvalidInput):
    """No clip of a data set could be used."""


@dataclass
class FeatureSet:
    """Network inputs of many clips, one row per 0.5 s window."""

    faces: npt.NDArray[np.float32]
    """(N, 3, 64, 64) mean faces."""
    mels: npt.NDArray[np.float32]
    """(N, 64, 65) log-mels."""
    labels: npt.NDArray[np.int64]
    """(N,) emotion index."""
    actors: list[str]
    """Actor of each window."""
    clips: npt.NDArray[np.int64]
    """(N,) index of the clip each window came from (into ``clip_names``)."""
    clip_names: list[str] = field(default_factory=list)
    """Video file names of the clips used."""
    failures: list[tuple[str, str]] = field(default_factory=list)
    """(file, reason) of every clip left out."""


def _key(item: ClipItem, fcfg: FaceConfig, acfg: AudioConfig) -> str:
    parts = []
    for p in (item.video, item.audio):
        if p is not None:
            st = p.stat()
            parts.append([str(p.resolve()), st.st_size, st.st_mtime_ns])
    blob = json.dumps([parts, asdict(fcfg), asdict(acfg)], sort_keys=True)
    return hashlib.sha1(blob.encode()).hexdigest()[:20]


def extract_dataset(
    index: DatasetIndex,
    face_config: FaceConfig,
    audio_config: AudioConfig,
    cache_dir: str | os.PathLike[str] | None = None,
    workers: int = 2,
    progress: bool = True,
) -> FeatureSet:
    """Front-end inputs of every clip of ``index`` (cached under ``cache_dir``).

    Args:
        index: the clips.
        face_config: face front-end.
        audio_config: audio front-end.
        cache_dir: where per-clip inputs are cached (None: no cache).
        workers: threads (dlib, FFmpeg and the FFTs release the GIL).
        progress: show a progress bar.

    Raises:
        NoUsableDataError: the index has no clip, or none could be used (the message gives
            the first reasons).
    """
    from tqdm import tqdm

    if not index.items:
        raise NoUsableDataError(f"{index.root}: no usable {index.name} clip ({index.summary()})")
    cache = Path(cache_dir) if cache_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    local = threading.local()

    def one(item: ClipItem) -> tuple[np.ndarray, np.ndarray] | str:
        try:
            path = cache / f"{_key(item, face_config, audio_config)}.npz" if cache else None
            if path is not None and path.exists():
                try:
                    z = load_npz(path, _FORMAT, _VERSION)
                    return z["faces"], z["mels"]
                except SaveFileError:
                    pass  # a damaged cache entry is simply recomputed
            if not hasattr(local, "detector"):
                local.detector = FaceDetector(face_config)
            ci = clip_inputs(item.video, item.audio, face_config, audio_config, local.detector)
            if path is not None:
                save_npz(path, _FORMAT, _VERSION, {"faces": ci.faces, "mels": ci.mels})
            return ci.faces, ci.mels
        except (MediaError, NoFaceError, OSError) as exc:
            return str(exc)
        except Exception as exc:  # a bug, not bad data: stop, but say which clip
            raise RuntimeError(f"{item.video}: unexpected error in the front-end: {exc!r}") from exc

    faces: list[np.ndarray] = []
    mels: list[np.ndarray] = []
    labels: list[int] = []
    actors: list[str] = []
    clips: list[int] = []
    names: list[str] = []
    failures: list[tuple[str, str]] = []
    # See audio.prepare: no first import (librosa, soxr, dlib) inside the worker threads.
    prepare(audio_config)
    FaceDetector(face_config)
    with ThreadPoolExecutor(max(1, workers)) as pool:
        results = pool.map(one, index.items)
        bar = tqdm(
            zip(index.items, results, strict=True),
            total=len(index.items),
            desc="front-end",
            unit="clip",
            disable=not progress,
        )
        for item, res in bar:
            if isinstance(res, str):
                failures.append((str(item.video), res))
                bar.write(f"skipped {item.video}: {res}")
                continue
            f, m = res
            clips.extend([len(names)] * len(f))
            names.append(item.name)
            faces.append(f)
            mels.append(m)
            labels.extend([int(item.emotion)] * len(f))
            actors.extend([item.actor] * len(f))
    if not faces:
        reasons = "; ".join(r for _, r in failures[:3])
        raise NoUsableDataError(
            f"{index.root}: none of {len(index.items)} clips could be used ({reasons})"
        )
    return FeatureSet(
        np.concatenate(faces),
        np.concatenate(mels),
        np.asarray(labels, np.int64),
        actors,
        np.asarray(clips, np.int64),
        names,
        failures,
    )
