"""H.264 videos of NICO's face: eased transitions between key expressions.

The frames are encoded by :func:`affect.media.write_mp4` (atomic, yuv420p) with OpenCV's
cheap YUV conversion (a face video is watched, never read back as data) and
:data:`VIDEO_THREADS` x264 threads, as the replay's videos are.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from affect.media import write_mp4
from nicosim.errors import InvalidInput

if TYPE_CHECKING:
    from nicosim.head import NicoHead

__all__ = ["VIDEO_THREADS", "expression_sequence", "render_expression_video"]

VIDEO_THREADS = 2
"""x264 threads of the face videos, fixed so their bytes do not depend on the machine (x264's
automatic choice follows the cores; on the two-core machine these videos were first made on it
gave the same bytes as 2; one thread would encode them about 1.6 times slower)."""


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

    return write_mp4(
        path,
        frames(),
        fps,
        total=len(codes),
        progress=progress,
        fast_yuv=True,
        threads=VIDEO_THREADS,
    )
