"""What NICO saw: a participant's dialogues through the left eye, with the face box it found.

:func:`write_eye_video` replays each dialogue's record of the eye (the neck's angles and the
face boxes of every frame, saved by the replay in ``P*/sights/``) in a scene of its own: the
stand-in seated as in the replay, the clip on its screen, the head turned frame by frame as it
turned then, rendered at the video's size, with the detected face box drawn over it (green;
red while no face was found) and a caption. It is a re-rendering, not a recording: the view is
the same scene from the same poses, at a lower resolution.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path

import cv2
import numpy as np
import numpy.typing as npt

from affect.io import load_npz
from affect.media import iter_frames, probe, write_mp4
from nicosim.errors import InvalidInput
from nicosim.eyes.config import SensingConfig
from nicosim.eyes.sensing import CAMERA, SIGHT_FORMAT, SIGHT_VERSION, box_of
from nicosim.eyes.stand_in import SeatedScene
from nicosim.head import NicoHead
from nicosim.replay.log import DialogueRow
from nicosim.replay.output.video import SOUND_RATE, SoundTrack

__all__ = ["write_eye_video"]
_HEIGHT = 360  # the video's height; its width follows the eye camera's aspect


def write_eye_video(
    rows: Sequence[DialogueRow],
    folder: str | os.PathLike[str],
    sensing: SensingConfig,
    out_path: str | os.PathLike[str],
    *,
    crf: int = 30,
) -> Path:
    """Write the left eye's view of a participant's dialogues (their log rows) as an MP4.

    Args:
        rows: the participant's log rows, in order (rows without an eye record are left out).
        folder: the participant's folder (the rows' ``eyes.sight`` files are relative to it).
        sensing: the replay's sensing settings (where the participant sat, the resolution).
        out_path: the ``.mp4`` to write (atomically).
        crf: x264 quality (lower is better).

    Raises:
        InvalidInput: no dialogue with an eye record.
    """
    seen = [r for r in rows if r.get("status") == "ok" and "eyes" in r]
    if not seen:
        raise InvalidInput(f"no dialogue seen through the eye to write to {out_path}")
    ew, eh = sensing.resolution
    width = 2 * round(_HEIGHT * ew / eh / 2)
    fps = probe(seen[0]["clip"]).fps or 25.0
    head = NicoHead()
    sound = SoundTrack(fps, SOUND_RATE)
    try:
        frames = _frames(seen, Path(folder), sensing, head, (width, _HEIGHT), fps, sound)
        return write_mp4(
            out_path, frames, fps, audio=sound, sample_rate=SOUND_RATE, crf=crf, preset="ultrafast"
        )
    finally:
        head.close()


def _frames(
    rows: Sequence[DialogueRow],
    folder: Path,
    sensing: SensingConfig,
    head: NicoHead,
    size: tuple[int, int],
    fps: float,
    sound: SoundTrack,
) -> Iterator[npt.NDArray[np.uint8]]:
    scene = SeatedScene(head, sensing, size)
    scale = size[0] / sensing.resolution[0]
    for row in rows:
        eyes = row["eyes"]
        sight = load_npz(folder / eyes["sight"], SIGHT_FORMAT, SIGHT_VERSION)
        pan, tilt, boxes = sight["pan"], sight["tilt"], sight["boxes"]
        caption = f"{row['participant']} {row['phase']} {row['index'] + 1}: {row['expressed']}"
        n = 0
        for i, frame in enumerate(iter_frames(row["clip"], max_frames=len(pan))):
            if i == 0:
                scene.screen.frame_on(frame.shape, box_of(sight["framing"]))
            scene.show(frame, i / fps)
            head.set_neck(float(pan[i]), float(tilt[i]))  # and places the stand-in
            image = head.render(CAMERA, *size)
            yield _annotate(image, boxes[i], scale, caption, float(pan[i]), float(tilt[i]))
            n += 1
        sound.clip(str(row["audio"] or row["clip"]), n)


def _annotate(
    image: npt.NDArray[np.uint8],
    box: npt.NDArray[np.int32],
    scale: float,
    caption: str,
    pan: float,
    tilt: float,
) -> npt.NDArray[np.uint8]:
    """The face box (green; a red frame when none was found) and the caption."""
    out = np.ascontiguousarray(image)
    if box[0] >= 0:
        p0 = (round(box[0] * scale), round(box[1] * scale))
        p1 = (round(box[2] * scale), round(box[3] * scale))
        cv2.rectangle(out, p0, p1, (40, 220, 60), 2)
    else:
        cv2.rectangle(out, (1, 1), (out.shape[1] - 2, out.shape[0] - 2), (220, 40, 40), 3)
    text = f"{caption}   pan {np.degrees(pan):+.1f}  tilt {np.degrees(tilt):+.1f} deg"
    cv2.putText(out, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return out
