"""One participant's story as a video, laid out in the spirit of the paper's Fig. 10.

Top: the participant's clip beside NICO's face; below: the robot's mood as bars and a caption
(participant, phase, dialogue, text, portrayed vs expressed emotion, ratings). Each clip plays
while the face still shows the previous response; a response segment then holds the last clip
frame, eases the face into the new code and shows the new mood and the ratings. A skipped
dialogue shows a grey panel with the reason, the face unchanged. For speed one canvas serves
every frame and only changed panels are written; the face is rendered only while it moves.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS
from affect.expression.layout import preset
from affect.perception.media import MediaError, frame_rate_fraction, iter_frames, probe
from nicosim.errors import UserError
from nicosim.head import NicoHead
from nicosim.render import write_mp4
from nicosim.replay_figures import emotion_rgb

__all__ = ["EASE_S", "RESPONSE_S", "SKIPPED_S", "write_participant_video"]

Row = Mapping[str, Any]
Image = npt.NDArray[np.uint8]

RESPONSE_S = 1.0
"""Seconds of the response segment after each clip."""
EASE_S = 0.36
"""Seconds the face takes to ease from the previous response into the new one."""
SKIPPED_S = 1.5
"""Seconds the grey panel of a skipped dialogue is shown (before its response segment)."""

_FONT = 0  # cv2.FONT_HERSHEY_SIMPLEX
_WHITE, _DIM, _BG = (240, 240, 240), (170, 170, 170), (28, 28, 34)


@dataclass(frozen=True)
class Layout:
    """Panel rectangles (x, y, w, h) of a ``width`` x ``height`` frame."""

    width: int
    height: int
    panels: dict[str, tuple[int, int, int, int]]
    scale: float

    @classmethod
    def of(cls, width: int, height: int) -> Layout:
        """Clip and face side by side on top (2/3 of the height), mood and caption below."""
        if width % 2 or height % 2 or width < 320 or height < 180:
            raise UserError(f"video size must be even and at least 320x180, got {width}x{height}")
        top = 2 * round(height / 3)
        half = 2 * (width // 4)
        bars = 2 * round(width * 0.2)
        panels = {"clip": (0, 0, half, top), "face": (half, 0, width - half, top)}
        panels["mood"] = (0, top, bars, height - top)
        panels["caption"] = (bars, top, width - bars, height - top)
        return cls(width, height, panels, height / 360)

    def view(self, canvas: Image, name: str) -> Image:
        """The panel ``name`` as a view into ``canvas`` (writes go straight to the frame)."""
        x, y, w, h = self.panels[name]
        return canvas[y : y + h, x : x + w]


def _fit_size(w: int, h: int, pw: int, ph: int) -> tuple[int, int]:
    """Even size of a ``w`` x ``h`` image scaled to fit a ``pw`` x ``ph`` panel, aspect kept."""
    s = min(pw / max(1, w), ph / max(1, h))
    return max(2, 2 * int(w * s / 2)), max(2, 2 * int(h * s / 2))


def _ascii(text: object) -> str:
    return str(text).encode("ascii", "replace").decode("ascii")  # Hershey fonts: ASCII only


def _text(img: Image, text: str, x: int, y: int, s: float, colour: tuple[int, ...]) -> None:
    import cv2

    cv2.putText(img, _ascii(text), (x, y), _FONT, s, colour, 1, cv2.LINE_AA)


def _wrap(text: str, width_px: int, s: float, lines: int) -> list[str]:
    """Greedy word wrap to ``lines`` lines of at most ``width_px``; "..." marks a cut."""
    import cv2

    def fits(t: str) -> bool:
        return cv2.getTextSize(t, _FONT, s, 1)[0][0] <= width_px

    out: list[str] = []
    words = _ascii(text).split()
    while words and len(out) < lines:
        line = words.pop(0)
        while words and fits(f"{line} {words[0]}"):
            line = f"{line} {words.pop(0)}"
        out.append(line)
    if words and out:
        while out[-1] and not fits(out[-1] + "..."):
            out[-1] = out[-1][:-1]
        out[-1] += "..."
    return out


def _draw_mood(panel: Image, mood: Sequence[float] | None, scale: float) -> None:
    """Horizontal bars of the mood fractions, one labelled row per emotion."""
    import cv2

    h, w = panel.shape[:2]
    panel[:] = _BG
    s = 0.4 * scale
    _text(panel, "robot mood", int(6 * scale), int(14 * scale), s, _WHITE)
    row_h = (h - 20 * scale) / len(EMOTIONS)
    x0, x1 = int(72 * scale), w - int(36 * scale)
    for i, emotion in enumerate(EMOTIONS):
        y = int(20 * scale + i * row_h)
        value = 0.0 if mood is None else float(np.clip(mood[i], 0.0, 1.0))
        _text(panel, emotion, int(6 * scale), y + int(row_h * 0.7), 0.36 * scale, _DIM)
        cv2.rectangle(panel, (x0, y + 3), (x1, y + int(row_h) - 3), (60, 60, 66), -1)
        end = x0 + round(value * (x1 - x0))
        if end > x0:
            cv2.rectangle(panel, (x0, y + 3), (end, y + int(row_h) - 3), emotion_rgb(emotion), -1)
        label = "-" if mood is None else f"{value:.0%}"
        _text(panel, label, x1 + 3, y + int(row_h * 0.7), 0.34 * scale, _WHITE)


def _draw_caption(panel: Image, row: Row, total: int, *, responded: bool, scale: float) -> None:
    """Who, which dialogue and its text, portrayed vs expressed, then the response."""
    panel[:] = _BG
    s, dy = 0.4 * scale, int(18 * scale)
    x, y = int(8 * scale), int(16 * scale)
    lines: list[tuple[str, tuple[int, ...]]] = [
        (f"{row['participant']}  {row['phase']} {int(row['index']) + 1}/{total}", _WHITE)
    ]
    for line in _wrap(f'"{row["text"]}"', panel.shape[1] - 2 * x, s, 2):
        lines.append((line, _DIM))
    lines.append((f"portrayed: {row['portrayed']}   expressed: {row['expressed']}", _WHITE))
    if not responded:
        lines.append(("NICO is listening...", _DIM))
    else:
        pr, votes = row.get("participant_rating"), row.get("annotator_ratings")
        rating = "-" if pr is None else ("yes" if pr else "no")
        annot = "-" if votes is None else f"{sum(bool(v) for v in votes)}/{len(votes)}"
        lines.append((f"NICO: {row['shown']}  appropriate? participant {rating}", _WHITE))
        tail = f"annotators {annot}"
        base = row.get("baseline")
        if base:
            b = "yes" if base.get("participant_rating") else "no"
            tail += f"   pre-trained: {base.get('shown')} ({b})"
        lines.append((tail, _WHITE))
    for i, (text, colour) in enumerate(lines):
        _text(panel, text, x, y + i * dy, s, colour)


def _grey_panel(panel: Image, reason: str, scale: float) -> None:
    """A grey panel with ``reason`` wrapped on it (a dialogue whose clip is unusable)."""
    panel[:] = 96
    s = 0.42 * scale
    for i, line in enumerate(_wrap(reason, panel.shape[1] - 16, s, 5)):
        _text(panel, line, 8, int(panel.shape[0] / 3) + i * int(20 * scale), s, _WHITE)


class _Face:
    """NICO's face panel, rendered only when the code changes."""

    def __init__(self, head: NicoHead, width: int, height: int) -> None:
        self.head, self.width, self.height = head, width, height
        self.code = np.full(16, np.nan, np.float32)
        self.image: Image = np.zeros((height, width, 3), np.uint8)

    def show(self, code: npt.ArrayLike) -> Image:
        c = np.asarray(code, np.float32)
        if not np.array_equal(c, self.code):
            self.head.set_expression(c, clip=True)
            self.image = self.head.render("front", self.width, self.height)
            self.code = c
        return self.image


def _clip_frames(path: str, panel: Image, fps: int) -> Iterator[None]:
    """Write the clip's frames into ``panel`` (letterboxed), one yield per output frame.

    Frames are resampled to ``fps`` by their time, so a 29.97 fps clip lasts as long here.

    Raises:
        MediaError: the clip cannot be opened or decoded (possibly after some frames).
    """
    info = probe(path)
    ph, pw = panel.shape[:2]
    w, h = _fit_size(info.width, info.height, pw, ph)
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


def _frames(rows: Sequence[Row], layout: Layout, head: NicoHead, fps: int) -> Iterator[Image]:
    """Yield the video's frames; every one is the same canvas, valid until the next."""
    canvas = np.zeros((layout.height, layout.width, 3), np.uint8)
    clip, face_panel = layout.view(canvas, "clip"), layout.view(canvas, "face")
    mood_panel, caption_panel = layout.view(canvas, "mood"), layout.view(canvas, "caption")
    face = _Face(head, face_panel.shape[1], face_panel.shape[0])
    totals: dict[str, int] = {}
    for r in rows:  # dialogues per phase, for "training 3/21"
        totals[r["phase"]] = max(totals.get(r["phase"], 0), int(r["index"]) + 1)
    code: npt.NDArray[np.float32] = preset("neutral")
    mood: Sequence[float] | None = None
    n_resp, n_ease = round(RESPONSE_S * fps), max(1, round(EASE_S * fps))
    for row in rows:
        total = totals.get(row["phase"], 0)
        face_panel[:] = face.show(code)
        _draw_mood(mood_panel, mood, layout.scale)
        _draw_caption(caption_panel, row, total, responded=False, scale=layout.scale)
        error = row.get("error") or "clip not played"
        played = False
        if row["status"] == "ok":
            try:
                for _ in _clip_frames(str(row["clip"]), clip, fps):
                    played = True
                    yield canvas
            except MediaError as exc:
                error = str(exc)
        if not played:
            _grey_panel(clip, f"skipped: {error}", layout.scale)
            for _ in range(round(SKIPPED_S * fps)):
                yield canvas
        # The response: new mood and ratings; the face eases in unless the dialogue was
        # skipped (NICO then keeps the face it had).
        new_code = np.asarray(row["code"], np.float32) if row["status"] == "ok" else code
        mood = row["mood"]
        _draw_mood(mood_panel, mood, layout.scale)
        _draw_caption(caption_panel, row, total, responded=True, scale=layout.scale)
        still = np.array_equal(new_code, code)  # an unchanged face is never re-rendered
        for i in range(n_resp):
            u = 1.0 if still else min(1.0, (i + 1) / n_ease)
            w = u * u * (3.0 - 2.0 * u)  # smoothstep: the face starts and stops gently
            face_panel[:] = face.show(new_code if w >= 1.0 else (1 - w) * code + w * new_code)
            yield canvas
        code = new_code


def write_participant_video(
    rows: Sequence[Row],
    out_path: str | os.PathLike[str],
    *,
    size: tuple[int, int] = (640, 360),
    fps: int = 25,
    progress: bool = True,
    crf: int = 30,
    preset: str = "ultrafast",
    head: NicoHead | None = None,
) -> Path:
    """Write one participant's story (their log rows, in order) as an H.264 MP4.

    Args:
        rows: the participant's log rows (the replay log's schema), in order.
        out_path: the ``.mp4`` to write (atomically).
        size: (width, height) of the video, both even, at least 320x180.
        fps: frames per second; clips of another rate are resampled by time.
        progress: show a progress bar on stderr.
        crf: x264 quality (lower is better).
        preset: x264 speed preset (see :func:`nicosim.render.write_mp4`). The default pair,
            ``ultrafast`` at 30, encodes at about 1.2 ms a frame here (``veryfast`` at 26:
            2.9 ms, the biggest cost of a cached replay) into about 2.5 MB per participant;
            the text and the LEDs stay sharp.
        head: a head to render the face with (reused across participants saves a GL
            context); by default one is made and closed here.

    Returns:
        The path written.

    Raises:
        UserError: no rows, or a bad size.
    """
    if not rows:
        raise UserError(f"no dialogues to write to {out_path}")
    layout = Layout.of(*size)
    n_resp = round(RESPONSE_S * fps)
    # For the progress bar only: a clip's real length is known once it is decoded.
    estimate = sum(round(float(r.get("duration_s") or SKIPPED_S) * fps) + n_resp for r in rows)
    own = head is None
    nico = NicoHead() if head is None else head
    try:
        frames = _frames(rows, layout, nico, fps)
        return write_mp4(
            out_path, frames, fps, total=estimate, progress=progress, crf=crf, preset=preset
        )
    finally:
        if own:
            nico.close()
