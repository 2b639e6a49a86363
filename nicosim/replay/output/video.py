"""One participant's story as a video, laid out in the spirit of the paper's Fig. 10.

Top: the participant's clip beside NICO's face; below: the robot's mood as bars and a caption
(participant, phase, dialogue, text, portrayed vs expressed emotion, ratings). Each clip plays
while the face still shows the previous response; a response segment then holds the last clip
frame, eases the face into the new code and shows the new mood and the ratings. A skipped
dialogue shows a grey panel with the reason, the face unchanged. For speed one canvas serves
every frame and only changed panels are written; the face is rendered only while it moves.
The sound track carries each clip's sound while the clip plays, and silence otherwise.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from fractions import Fraction
from pathlib import Path

import numpy as np
import numpy.typing as npt

from affect.expression.layout import preset
from affect.media import MediaError, frame_rate_fraction, iter_frames, probe, read_audio, write_mp4
from nicosim.errors import InvalidInput
from nicosim.head import NicoHead
from nicosim.replay.log import DialogueRow, code_of
from nicosim.replay.output.drawing import (
    Image,
    Layout,
    draw_caption,
    draw_mood,
    fit_size,
    grey_panel,
)
from nicosim.video import VIDEO_THREADS

__all__ = [
    "EASE_S",
    "RESPONSE_S",
    "SKIPPED_S",
    "SOUND_RATE",
    "SoundTrack",
    "write_participant_video",
]


RESPONSE_S = 1.0
"""Seconds of the response segment after each clip."""
EASE_S = 0.36
"""Seconds the face takes to ease from the previous response into the new one."""
SKIPPED_S = 1.5
"""Seconds the grey panel of a skipped dialogue is shown (before its response segment)."""
SOUND_RATE = 16000
"""Sample rate of the video's sound track (the rate the perception hears)."""


class _Face:
    """NICO's face panel, rendered only when the code or the neck's pose changes."""

    def __init__(self, head: NicoHead, width: int, height: int) -> None:
        self.head, self.width, self.height = head, width, height
        self.code = np.full(16, np.nan, np.float32)
        self.pose = (0.0, 0.0)
        self.image: Image = np.zeros((height, width, 3), np.uint8)

    def show(self, code: npt.ArrayLike, pose: tuple[float, float]) -> Image:
        c = np.asarray(code, np.float32)
        if not np.array_equal(c, self.code) or pose != self.pose:
            self.head.set_expression(c, clip=True)
            self.head.set_neck(*pose)
            self.image = self.head.render("front", self.width, self.height)
            self.code, self.pose = c, pose
        return self.image


def _pose(row: DialogueRow, before: tuple[float, float]) -> tuple[float, float]:
    """The neck's pose (radians) after the dialogue: where the eye left it (eye sensing), or
    the pose before (the head at rest)."""
    eyes = row.get("eyes")
    if eyes is None:
        return before
    pan, tilt = eyes["final"]
    return math.radians(pan), math.radians(tilt)


def _clip_frames(path: str, panel: Image, fps: int) -> Iterator[None]:
    """Write the clip's frames into ``panel`` (letterboxed), one yield per output frame.

    Frames are resampled to ``fps`` by their time, so a 29.97 fps clip lasts as long here.

    Raises:
        MediaError: the clip cannot be opened or decoded (possibly after some frames).
    """
    info = probe(path)
    ph, pw = panel.shape[:2]
    w, h = fit_size(info.width, info.height, pw, ph)
    x0, y0 = (pw - w) // 2, (ph - h) // 2
    panel[:] = 0
    # Output frames per input frame; each input frame covers up to floor((k+1)*ratio).
    ratio = Fraction(fps) / frame_rate_fraction(info.fps or fps)
    emitted = 0
    native = (w, h) == (info.width, info.height)  # no rescale: plain conversion is cheaper
    for k, frame in enumerate(iter_frames(path, size=None if native else (w, h))):
        panel[y0 : y0 + h, x0 : x0 + w] = frame
        target = math.floor((k + 1) * ratio)
        while emitted < target:
            emitted += 1
            yield None
    if emitted == 0:
        raise MediaError(f"{path}: the video stream has no decodable frame")


class SoundTrack:
    """The video's sound, built segment by segment as the frames are yielded: each clip's own
    audio (or its separate audio file) for as many frames as the clip played, silence for the
    grey panels and the response segments."""

    def __init__(self, fps: float, sample_rate: int) -> None:
        self.fps, self.sample_rate = fps, sample_rate
        self.frames = 0
        self.chunks: list[npt.NDArray[np.float32]] = []

    def _at(self, frames: int) -> int:
        return round(frames * self.sample_rate / self.fps)

    def _samples(self, frames: int) -> int:
        """Samples from the current end to ``frames`` more frames (no drift for any rate)."""
        return self._at(self.frames + frames) - self._at(self.frames)

    def silence(self, frames: int) -> None:
        self.chunks.append(np.zeros(self._samples(frames), np.float32))
        self.frames += frames

    def clip(self, path: str, frames: int) -> None:
        """``frames`` frames of the clip's sound: cut or padded to them; silence if unreadable
        (the clip's picture was already shown, so the video goes on)."""
        n = self._samples(frames)
        try:
            y = read_audio(path, self.sample_rate)[:n]
        except MediaError:
            y = np.zeros(0, np.float32)
        self.chunks.append(np.pad(y, (0, n - len(y))))
        self.frames += frames

    def __call__(self) -> npt.NDArray[np.float32]:
        return np.concatenate(self.chunks) if self.chunks else np.zeros(0, np.float32)


def _frames(
    rows: Sequence[DialogueRow], layout: Layout, head: NicoHead, fps: int, sound: SoundTrack
) -> Iterator[Image]:
    """Yield the video's frames; every one is the same canvas, valid until the next."""
    canvas = np.zeros((layout.height, layout.width, 3), np.uint8)
    clip, face_panel = layout.view(canvas, "clip"), layout.view(canvas, "face")
    mood_panel, caption_panel = layout.view(canvas, "mood"), layout.view(canvas, "caption")
    face = _Face(head, face_panel.shape[1], face_panel.shape[0])
    totals: dict[str, int] = {}
    for r in rows:  # dialogues per phase, for "training 3/21"
        totals[r["phase"]] = max(totals.get(r["phase"], 0), int(r["index"]) + 1)
    code: npt.NDArray[np.float32] = preset("neutral")
    pose = (0.0, 0.0)
    mood: Sequence[float] | None = None
    n_resp, n_ease = round(RESPONSE_S * fps), max(1, round(EASE_S * fps))
    for row in rows:
        total = totals.get(row["phase"], 0)
        face_panel[:] = face.show(code, pose)
        draw_mood(mood_panel, mood, layout.scale)
        draw_caption(caption_panel, row, total, responded=False, scale=layout.scale)
        error = row.get("error") or "clip not played"
        played = 0
        if row["status"] == "ok":
            try:
                for _ in _clip_frames(str(row["clip"]), clip, fps):
                    played += 1
                    yield canvas
            except MediaError as exc:
                error = str(exc)
        if played:
            sound.clip(str(row.get("audio") or row["clip"]), played)
        else:
            grey_panel(clip, f"skipped: {error}", layout.scale)
            for _ in range(round(SKIPPED_S * fps)):
                yield canvas
            sound.silence(round(SKIPPED_S * fps))
        # The response: new mood and ratings; the face eases in unless the dialogue was
        # skipped (NICO then keeps the face it had).
        new_code = code_of(row) if row["status"] == "ok" else code
        pose = _pose(row, pose)  # the head turned while it looked at the participant
        mood = row["mood"]
        draw_mood(mood_panel, mood, layout.scale)
        draw_caption(caption_panel, row, total, responded=True, scale=layout.scale)
        still = np.array_equal(new_code, code)  # an unchanged face is never re-rendered
        for i in range(n_resp):
            u = 1.0 if still else min(1.0, (i + 1) / n_ease)
            w = u * u * (3.0 - 2.0 * u)  # smoothstep: the face starts and stops gently
            shown = new_code if w >= 1.0 else (1 - w) * code + w * new_code
            face_panel[:] = face.show(shown, pose)
            yield canvas
        sound.silence(n_resp)
        code = new_code


def write_participant_video(
    rows: Sequence[DialogueRow],
    out_path: str | os.PathLike[str],
    *,
    size: tuple[int, int] = (640, 360),
    fps: int = 25,
    progress: bool = True,
    crf: int = 30,
    preset: str = "ultrafast",
    head: NicoHead | None = None,
) -> Path:
    """Write one participant's story (their log rows, in order) as an H.264/AAC MP4.

    Args:
        rows: the participant's log rows (the replay log's schema), in order.
        out_path: the ``.mp4`` to write (atomically).
        size: (width, height) of the video, both even, at least 320x180.
        fps: frames per second; clips of another rate are resampled by time.
        progress: show a progress bar on stderr.
        crf: x264 quality (lower is better).
        preset: x264 speed preset (see :func:`affect.media.write_mp4`). The default pair,
            ``ultrafast`` at 30, encodes at about 1.2 ms a frame here (``veryfast`` at 26:
            2.9 ms, the biggest cost of a cached replay) into about 2.5 MB per participant;
            the text and the LEDs stay sharp.
        head: a head to render the face with (reused across participants saves a GL
            context); by default one is made and closed here.

    Returns:
        The path written.

    Raises:
        InvalidInput: no rows, or a bad size.
    """
    if not rows:
        raise InvalidInput(f"no dialogues to write to {out_path}")
    layout = Layout.of(*size)
    n_resp = round(RESPONSE_S * fps)
    # For the progress bar only: a clip's real length is known once it is decoded.
    estimate = sum(round(float(r.get("duration_s") or SKIPPED_S) * fps) + n_resp for r in rows)
    own = head is None
    nico = NicoHead() if head is None else head
    try:
        sound = SoundTrack(fps, SOUND_RATE)
        frames = _frames(rows, layout, nico, fps, sound)
        return write_mp4(
            out_path,
            frames,
            fps,
            total=estimate,
            progress=progress,
            crf=crf,
            preset=preset,
            audio=sound,
            sample_rate=SOUND_RATE,
            fast_yuv=True,
            threads=VIDEO_THREADS,
        )
    finally:
        if own:
            nico.close()
