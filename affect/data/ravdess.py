"""Reader of RAVDESS (Livingstone & Russo 2018) and of folders in its layout.

File names are seven two-digit fields, ``MM-VV-EE-II-SS-RR-AA.ext``: modality (01 audio-video,
02 video-only, 03 audio-only), vocal channel (01 speech, 02 song), emotion (01 neutral,
02 calm, 03 happy, 04 sad, 05 angry, 06 fearful, 07 disgust, 08 surprised), intensity
(01 normal, 02 strong), statement (01, 02), repetition (01, 02), actor (01-24). Files live in
``Actor_AA/`` folders (any depth is accepted).

Kept: audio-visual clips (modality 01, with their audio track) of the five emotions; a
video-only clip (02) is kept with the audio-only wav (03) of the same recording when that
exists. Calm, fearful and disgust, song or speech alike, are left out and counted, as are
audio-only files without a video, and names that do not fit the convention.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from affect.data.base import ClipItem, DatasetIndex
from affect.emotions import Emotion

__all__ = ["RavdessName", "parse_name", "read_ravdess"]

EMOTION_CODES: dict[int, Emotion | None] = {
    1: Emotion.NEUTRAL,
    2: None,
    3: Emotion.HAPPINESS,
    4: Emotion.SADNESS,
    5: Emotion.ANGER,
    6: None,
    7: None,
    8: Emotion.SURPRISE,
}
"""RAVDESS emotion code -> one of the five emotions, or None (left out)."""
_OTHER = {2: "calm", 6: "fearful", 7: "disgust"}
_NAME = re.compile(r"^(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})-(\d{2})$")
_MEDIA = {".mp4", ".wav", ".avi", ".mov", ".mkv"}


@dataclass(frozen=True)
class RavdessName:
    """The fields of a RAVDESS file name."""

    modality: int
    vocal_channel: int
    emotion_code: int
    intensity: int
    statement: int
    repetition: int
    actor: int

    def with_modality(self, modality: int) -> str:
        """The stem of the same recording in another modality."""
        return "-".join(
            f"{v:02d}"
            for v in (
                modality,
                self.vocal_channel,
                self.emotion_code,
                self.intensity,
                self.statement,
                self.repetition,
                self.actor,
            )
        )


def parse_name(path: str | os.PathLike[str]) -> RavdessName | None:
    """The fields of a RAVDESS name, or None when the name does not fit the convention."""
    m = _NAME.match(Path(path).stem)
    if not m:
        return None
    f = [int(g) for g in m.groups()]
    ok = (
        f[0] in (1, 2, 3)
        and f[1] in (1, 2)
        and f[2] in EMOTION_CODES
        and f[3] in (1, 2)
        and f[4] in (1, 2)
        and f[5] >= 1
        and f[6] >= 1
    )
    return RavdessName(*f) if ok else None


def read_ravdess(root: str | os.PathLike[str]) -> DatasetIndex:
    """Index a RAVDESS-layout folder (see the module docstring for what is kept).

    Raises:
        FileNotFoundError: ``root`` is not a folder (a plain file is said to be one).
    """
    base = Path(root)
    if base.is_file():
        raise FileNotFoundError(
            f"{base}: a file, not a data folder (expected a folder of RAVDESS-named clips, "
            "e.g. Actor_01/01-01-03-01-01-01-01.mp4, or a .csv manifest of your own clips)"
        )
    if not base.is_dir():
        raise FileNotFoundError(f"{base}: no such data folder")
    index = DatasetIndex("ravdess", base)
    files = sorted(
        p
        for p in base.rglob("*")
        if p.suffix.lower() in _MEDIA and p.is_file() and not p.name.startswith(".")
    )
    by_stem = {p.stem: p for p in files}
    for path in files:
        name = parse_name(path)
        if name is None:
            index.skipped["names not in the RAVDESS convention"] += 1
            index.unparsed.append(path)
            continue
        emotion = EMOTION_CODES[name.emotion_code]
        if emotion is None:
            index.skipped[f"{_OTHER[name.emotion_code]} (not one of the five emotions)"] += 1
            continue
        actor = f"{name.actor:02d}"
        if name.modality == 1:
            index.items.append(ClipItem(path, None, emotion, actor))
        elif name.modality == 2:
            wav = by_stem.get(name.with_modality(3))
            if wav is None or by_stem.get(name.with_modality(1)) is not None:
                # Without audio it is unusable; with an AV twin it would be a duplicate.
                index.skipped["video-only (no audio, or an audio-visual twin)"] += 1
            else:
                index.items.append(ClipItem(path, wav, emotion, actor))
        else:
            twin = by_stem.get(name.with_modality(2))
            if twin is None or by_stem.get(name.with_modality(1)) is not None:
                index.skipped["audio-only (no video)"] += 1
    return index
