"""Reader of SAVEE (Surrey Audio-Visual Expressed Emotion; Haq & Jackson 2009).

Layout: speaker folders (DC, JE, JK, KL) under ``AudioData/`` (wav) and ``AudioVisualClip/``
(avi, or mp4), files named by an emotion code and a sentence number: ``a`` anger, ``d``
disgust, ``f`` fear, ``h`` happiness, ``n`` neutral, ``sa`` sadness, ``su`` surprise, e.g.
``AudioVisualClip/DC/sa03.avi`` and ``AudioData/DC/sa03.wav``.

Audio and video are separate recordings of one take: each clip pairs the video with the wav
of the same speaker and name; a video without that wav uses its own audio track. Disgust and
fear are left out and counted, as are names that do not fit and wavs without a video.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from affect.data.base import ClipItem, DatasetIndex
from affect.emotions import Emotion

__all__ = ["parse_name", "read_savee"]

EMOTION_CODES: dict[str, Emotion | None] = {
    "a": Emotion.ANGER,
    "d": None,
    "f": None,
    "h": Emotion.HAPPINESS,
    "n": Emotion.NEUTRAL,
    "sa": Emotion.SADNESS,
    "su": Emotion.SURPRISE,
}
_OTHER = {"d": "disgust", "f": "fear"}
_NAME = re.compile(r"^(a|d|f|h|n|sa|su)(\d{2})$")
VIDEO_FOLDERS = ("AudioVisualClip", "AudioVisualClips", "VideoData")
AUDIO_FOLDER = "AudioData"


def parse_name(path: str | os.PathLike[str]) -> tuple[str, int] | None:
    """(emotion code, sentence number) of a SAVEE file, or None if the name does not fit."""
    m = _NAME.match(Path(path).stem)
    return (m.group(1), int(m.group(2))) if m else None


def read_savee(root: str | os.PathLike[str]) -> DatasetIndex:
    """Index a SAVEE folder (see the module docstring).

    Raises:
        FileNotFoundError: ``root`` is not a folder, or has no video folder.
    """
    base = Path(root)
    if base.is_file():
        raise FileNotFoundError(
            f"{base}: a file, not a data folder (expected the SAVEE folder, with its "
            f"{AUDIO_FOLDER} and video folders, or a .csv manifest of your own clips)"
        )
    if not base.is_dir():
        raise FileNotFoundError(f"{base}: no such data folder")
    vroot = next((base / v for v in VIDEO_FOLDERS if (base / v).is_dir()), None)
    if vroot is None:
        raise FileNotFoundError(f"{base}: no video folder ({' or '.join(VIDEO_FOLDERS)})")
    aroot = base / AUDIO_FOLDER
    index = DatasetIndex("savee", base)
    used_audio: set[Path] = set()
    for spk in sorted(p for p in vroot.iterdir() if p.is_dir()):
        for path in sorted(spk.iterdir()):
            if path.suffix.lower() not in (".avi", ".mp4") or path.name.startswith("."):
                continue
            parsed = parse_name(path)
            if parsed is None:
                index.skipped["names not in the SAVEE convention"] += 1
                index.unparsed.append(path)
                continue
            code, _ = parsed
            emotion = EMOTION_CODES[code]
            if emotion is None:
                index.skipped[f"{_OTHER[code]} (not one of the five emotions)"] += 1
                continue
            wav = aroot / spk.name / f"{path.stem}.wav"
            audio = wav if wav.is_file() else None
            if audio is not None:
                used_audio.add(audio)
            index.items.append(ClipItem(path, audio, emotion, spk.name))
    if aroot.is_dir():
        extra = [w for w in aroot.rglob("*.wav") if w not in used_audio]
        if extra:
            index.skipped["audio without a video"] += len(extra)
    return index
