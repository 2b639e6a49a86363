"""Real media for the live participant's tests: a camera clip of a real face (scikit-image's
astronaut, a public-domain NASA portrait, moving on a 640x480 frame) as Chromium's fake camera
reads it (y4m), speech from Debian's espeak-ng as its fake microphone reads it (wav), and the
same as a WebM (VP8 + Opus, as a browser's MediaRecorder writes it) made with PyAV."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

__all__ = ["SIZE", "face_frames", "speech", "write_webm", "write_y4m"]

SIZE = (640, 480)
"""A webcam's frame (width, height)."""


def face_frames(n: int, face: bool = True) -> list[np.ndarray]:
    """``n`` RGB frames of the astronaut's head and shoulders (face about 115 px), moving on a
    grey background along a small ellipse (a person never sits still); grey only without
    ``face``."""
    import cv2
    import skimage.data

    w, h = SIZE
    crop = skimage.data.astronaut()[0:300, 80:380]  # the head and shoulders
    crop = cv2.resize(crop, (400, 400), interpolation=cv2.INTER_AREA)
    frames = []
    for k in range(n):
        frame = np.full((h, w, 3), 96, np.uint8)
        if face:
            x = int(120 + 30 * np.sin(2 * np.pi * k / 25))
            y = int(40 + 10 * np.cos(2 * np.pi * k / 25))
            frame[y : y + 400, x : x + 400] = crop
        frames.append(frame)
    return frames


def write_y4m(path: Path, seconds: float = 1.0, fps: int = 25) -> Path:
    """The clip as a YUV4MPEG2 file (4:2:0), Chromium's ``--use-file-for-fake-video-capture``
    (it loops the file)."""
    import cv2

    w, h = SIZE
    with path.open("wb") as fh:
        fh.write(f"YUV4MPEG2 W{w} H{h} F{fps}:1 Ip A1:1 C420jpeg\n".encode())
        for frame in face_frames(round(seconds * fps)):
            fh.write(b"FRAME\n" + cv2.cvtColor(frame, cv2.COLOR_RGB2YUV_I420).tobytes())
    return path


def speech(path: Path, text: str = "I won the garden prize, and I am so happy about it!") -> Path:
    """A wav of ``text`` spoken by espeak-ng (22.05 kHz mono)."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        pytest.skip("no espeak-ng (scripts/setup.sh installs Debian's espeak-ng)")
    subprocess.run([exe, "-w", str(path), text], check=True, capture_output=True)
    return path


def write_webm(
    path: Path, seconds: float, *, face: bool = True, sound: Path | None = None, fps: int = 25
) -> Path:
    """A WebM recording (VP8 video, Opus audio from ``sound`` if given, else none)."""
    import av

    from affect.media import read_audio

    with av.open(str(path), mode="w", format="webm") as out:
        vs = out.add_stream("libvpx", rate=fps)
        vs.width, vs.height, vs.pix_fmt = *SIZE, "yuv420p"
        vs.bit_rate = 1_000_000
        vs.options = {"deadline": "realtime", "cpu-used": "8"}  # as a browser encodes live
        streams = [vs]
        if sound is not None:
            voice = read_audio(sound, 48000)
            n = round(seconds * 48000)
            voice = np.resize(voice, n).astype(np.float32)  # looped, as the fake microphone does
            aus = out.add_stream("libopus", rate=48000, layout="mono")
            streams.append(aus)
        for img in face_frames(max(1, round(seconds * fps)), face):
            out.mux(vs.encode(av.VideoFrame.from_ndarray(img, format="rgb24")))
        out.mux(vs.encode(None))
        if sound is not None:
            frame = av.AudioFrame.from_ndarray(voice[None, :], format="flt", layout="mono")
            frame.sample_rate = 48000
            out.mux(aus.encode(frame))
            out.mux(aus.encode(None))
    return path
