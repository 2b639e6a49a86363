"""A camera-format clip of a real smiling face: the one labelled real face available offline.

scikit-image's ``astronaut.png`` (``skimage.data.astronaut()``: Eileen Collins' NASA portrait,
public domain) is the only photograph of a real person with a clear expression (a smile) that
this machine holds without a download. :func:`astronaut_clip` puts it in front of a camera:
the portrait on a plain wall of a 1280x720 frame, at 25 fps, drifting and breathing gently
(a few pixels of translation and a few per cent of scale, smooth, as a seated person in front
of NICO's camera moves), with a speech track said by espeak-ng (a neutral synthetic voice:
the face, not the voice, carries the smile), written as H.264/AAC by
:func:`affect.media.write_mp4`. Everything is deterministic: same settings, same frames.

It is one face, not a population: a figure measured on it says that the perception reads
this real smile, not how well it reads real people (for that, train and validate on RAVDESS).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from affect.errors import InvalidInput
from affect.types import UInt8Array

__all__ = ["ASTRONAUT_EMOTION", "AstronautClip", "astronaut_clip", "astronaut_frames"]

ASTRONAUT_EMOTION = "happiness"
"""What the astronaut's face shows (a broad smile with raised cheeks)."""


@dataclass(frozen=True)
class AstronautClip:
    """How the clip is made (defaults: a 5 s camera clip)."""

    seconds: float = 5.0
    """Duration (125 frames at 25 fps: ten 12-frame windows)."""
    fps: float = 25.0
    """Frame rate (NICO's camera's)."""
    width: int = 1280
    """Frame width."""
    height: int = 720
    """Frame height."""
    portrait: int = 560
    """Side of the 512-pixel portrait in the frame, in pixels (its face is then about 170
    pixels wide, a person about a metre from a 720p camera)."""
    drift: float = 40.0
    """Amplitude of the slow sideways drift, in pixels (vertical: half of it)."""
    zoom: float = 0.04
    """Amplitude of the slow change of scale (0.04: +-4 %)."""
    speech: str = "I finally passed my exam today. I am so happy, everything went well!"
    """What the voice says (espeak-ng, English); empty: a silent track."""

    def __post_init__(self) -> None:
        if not (self.seconds > 0 and self.fps > 0):
            raise InvalidInput(f"astronaut clip: seconds and fps must be > 0 ({self})")
        if self.width % 2 or self.height % 2 or self.portrait > min(self.width, self.height):
            raise InvalidInput(
                f"astronaut clip: even frame sides holding the portrait expected ({self})"
            )


def astronaut_frames(cfg: AstronautClip | None = None) -> Iterator[UInt8Array]:
    """The clip's RGB frames, one by one."""
    import cv2
    import skimage.data

    c = cfg or AstronautClip()
    img = np.ascontiguousarray(skimage.data.astronaut()[..., :3])
    n = round(c.seconds * c.fps)
    # A plain, slightly graded wall behind the person (a camera never sees a flat colour).
    ramp = np.linspace(0.0, 1.0, c.height, dtype=np.float32)[:, None, None]
    wall = (np.array([196, 192, 184], np.float32) - 24 * ramp) * np.ones((1, c.width, 1))
    wall_u8 = np.clip(wall, 0, 255).astype(np.uint8)
    mask = np.ones(img.shape[:2], np.float32)
    for i in range(n):
        t = i / c.fps
        s = c.portrait / img.shape[0] * (1.0 + c.zoom * np.sin(2 * np.pi * t / 3.7))
        cx = c.width / 2 + c.drift * np.sin(2 * np.pi * t / 4.3)
        cy = c.height / 2 + 0.5 * c.drift * np.sin(2 * np.pi * t / 2.9 + 1.0)
        m = np.array(
            [[s, 0.0, cx - s * img.shape[1] / 2], [0.0, s, cy - s * img.shape[0] / 2]], np.float64
        )
        size = (c.width, c.height)
        fg = cv2.warpAffine(img, m, size, flags=cv2.INTER_LINEAR)
        alpha = cv2.warpAffine(mask, m, size, flags=cv2.INTER_LINEAR)[..., None]
        yield np.asarray(fg * alpha + wall_u8 * (1.0 - alpha), np.float32).round().astype(np.uint8)


def _speech(text: str, seconds: float, sample_rate: int) -> np.ndarray:
    """espeak-ng saying ``text``, at ``sample_rate``, padded or cut to ``seconds``."""
    from affect.media import read_audio

    n = round(seconds * sample_rate)
    if not text:
        return np.zeros(n, np.float32)
    exe = shutil.which("espeak-ng")
    if exe is None:
        raise InvalidInput(
            "espeak-ng is not installed: it speaks the astronaut clip's sound track "
            "(scripts/setup.sh installs the Debian package espeak-ng)"
        )
    with tempfile.TemporaryDirectory(prefix="nicosim-speech-") as tmp:
        wav = Path(tmp) / "speech.wav"
        subprocess.run(
            [exe, "-v", "en", "-s", "150", "-w", str(wav), text],
            check=True,
            capture_output=True,
        )
        y = read_audio(wav, sample_rate)
    # Half a second of silence first (a person starts talking after the camera starts).
    lead = np.zeros(sample_rate // 2, np.float32)
    y = np.concatenate([lead, 0.8 * y / max(float(np.abs(y).max()), 1e-6)]).astype(np.float32)
    return np.pad(y, (0, max(0, n - len(y))))[:n]


def astronaut_clip(
    path: str | os.PathLike[str], cfg: AstronautClip | None = None, *, sample_rate: int = 48000
) -> Path:
    """Write the clip (H.264/AAC mp4, atomically) to ``path`` and return it.

    Raises:
        InvalidInput: espeak-ng is missing (for a speech track), or a bad ``path``.
    """
    from affect.media import write_mp4

    c = cfg or AstronautClip()
    audio = _speech(c.speech, c.seconds, sample_rate)
    return write_mp4(
        path,
        astronaut_frames(c),
        c.fps,
        audio,
        sample_rate,
        preset="ultrafast",  # bit-reproducible (see write_mp4)
        total=round(c.seconds * c.fps),
    )
