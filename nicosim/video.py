"""H.264 videos of NICO's face: eased transitions between key expressions, atomic MP4 files.

Frames are encoded with x264 through PyAV (yuv420p, so every player opens them), with an
optional mono AAC sound track; the file appears only once it is complete.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from nicosim.errors import InvalidInput
from nicosim.render import atomic_output

if TYPE_CHECKING:
    from nicosim.head import NicoHead

__all__ = ["expression_sequence", "render_expression_video", "write_mp4"]


def _smoothstep(u: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """C1 ease-in-out on [0, 1]: zero velocity at both key expressions."""
    return u * u * (3.0 - 2.0 * u)


def expression_sequence(
    keys: Sequence[npt.ArrayLike], seconds_per: float, fps: float, hold: float = 0.4
) -> npt.NDArray[np.float32]:
    """Frames of 16-parameter codes: each key is held, then eased into the next one.

    Args:
        keys: key expression codes (each 16 numbers in [-1, 1]).
        seconds_per: seconds per key (hold plus the transition to the next key).
        fps: frames per second.
        hold: fraction of ``seconds_per`` spent holding the key before moving on.

    Returns:
        (frames, 16) float32 codes; the last key is held for its whole slot.
    """
    from affect.expression.layout import validate_code

    codes = np.stack([validate_code(k, what=f"key expression #{i}") for i, k in enumerate(keys)])
    if len(codes) == 0:
        raise InvalidInput("a video needs at least one key expression")
    if not (seconds_per > 0 and fps > 0 and 0.0 <= hold <= 1.0):
        raise InvalidInput(f"seconds per key ({seconds_per}) and fps ({fps}) must be positive")
    per = max(1, round(seconds_per * fps))
    hold_n = round(per * hold)
    frames = []
    for i, code in enumerate(codes):
        nxt = codes[min(i + 1, len(codes) - 1)]
        u = np.clip((np.arange(per) - hold_n) / max(1, per - hold_n), 0.0, 1.0)
        w = _smoothstep(u)[:, None]
        frames.append((1.0 - w) * code[None, :] + w * nxt[None, :])
    return np.concatenate(frames).astype(np.float32)


def write_mp4(
    path: str | os.PathLike[str],
    frames: Iterable[npt.NDArray[np.uint8]],
    fps: float,
    *,
    total: int | None = None,
    progress: bool = True,
    crf: int = 20,
    preset: str = "veryfast",
    audio: Callable[[], npt.NDArray[np.float32]] | None = None,
    sample_rate: int = 16000,
) -> Path:
    """Atomically encode RGB frames to an H.264 MP4 (yuv420p, plays everywhere).

    Args:
        path: output ``.mp4`` file.
        frames: RGB uint8 frames, all of one even-sized shape.
        fps: frames per second.
        total: number of frames, for the progress bar.
        progress: show a progress bar on stderr.
        crf: x264 constant rate factor (lower is better quality).
        preset: x264 speed preset (``ultrafast`` ... ``veryslow``: faster is larger).
        audio: gives the mono sound track (floats in [-1, 1]) as AAC; it is called after the
            last frame, so a frame generator can build the track as it goes.
        sample_rate: the sound track's sample rate.
    """
    import av
    import cv2
    from tqdm import tqdm

    target = Path(path)
    if target.suffix.lower() != ".mp4":
        raise InvalidInput(f"video path {target} must end in .mp4")
    with atomic_output(target) as tmp, av.open(str(tmp), mode="w", format="mp4") as container:
        stream = sound = None
        for frame in tqdm(
            frames,
            total=total,
            desc=f"video {target.name}",
            unit="frame",
            disable=None if progress else True,  # None: off when stderr is not a terminal
            leave=False,
        ):
            if stream is None:
                h, w = frame.shape[:2]
                if h % 2 or w % 2:
                    raise InvalidInput(f"video frames must have even width and height, got {w}x{h}")
                stream = container.add_stream("libx264", rate=round(fps))
                stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
                stream.options = {"crf": str(crf), "preset": preset}
                # Streams must exist before the first packet is written: the sound track's
                # stream is added now, its samples encoded after the last frame.
                if audio is not None:
                    sound = container.add_stream("aac", rate=sample_rate, layout="mono")
            # OpenCV's BT.601 limited-range conversion gives swscale's exact YUV values at a
            # tenth of the cost of letting the encoder convert RGB.
            rgb = np.ascontiguousarray(frame)
            yuv = np.asarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2YUV_I420), dtype=np.uint8)
            video_frame = av.VideoFrame.from_ndarray(yuv, format="yuv420p")
            container.mux(stream.encode(video_frame))
        if stream is None:
            raise InvalidInput(f"no frames to write to {target}")
        container.mux(stream.encode(None))
        if sound is not None and audio is not None:
            pcm = np.clip(np.asarray(audio(), np.float32).reshape(1, -1), -1.0, 1.0)
            if pcm.size:
                af = av.AudioFrame.from_ndarray(np.ascontiguousarray(pcm), "fltp", "mono")
                af.sample_rate = sample_rate
                container.mux(sound.encode(af))
            container.mux(sound.encode(None))
    return target


def render_expression_video(
    head: NicoHead,
    path: str | os.PathLike[str],
    keys: Sequence[npt.ArrayLike],
    *,
    seconds_per: float = 1.5,
    fps: float = 25.0,
    camera: str = "front",
    size: tuple[int, int] = (640, 480),
    progress: bool = True,
) -> Path:
    """Render a video of the head moving smoothly through key expressions."""
    codes = expression_sequence(keys, seconds_per, fps)
    width, height = size
    head.check_camera(camera)
    head.check_size(width, height)

    def frames() -> Iterator[npt.NDArray[np.uint8]]:
        for code in codes:
            head.set_expression(code)
            yield head.render(camera, width, height)

    return write_mp4(path, frames(), fps, total=len(codes), progress=progress)
