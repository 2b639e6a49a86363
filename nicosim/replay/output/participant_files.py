"""What one participant's folder gets once their stories are told: ``mood.png`` (the paper's
Fig. 7), and with videos ``story.mp4`` (the clip, NICO's face and a live mood chart) and, with
``eyes`` sensing, ``eyes.mp4`` (what the left eye saw). The names are :mod:`nicosim.replay.log`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from nicosim.eyes.config import SensingConfig
from nicosim.replay.log import EYES_MP4, LOG_JSONL, MOOD_PNG, VIDEO_MP4, DialogueRow
from nicosim.replay.output.eye_video import write_eye_video
from nicosim.replay.output.figures import plot_mood_evolution
from nicosim.replay.output.video import write_participant_video

__all__ = ["write_participant_outputs"]


def write_participant_outputs(
    folder: Path, rows: list[DialogueRow], *, video: bool, sensing: SensingConfig
) -> None:
    """The participant's mood figure and (``video``) story videos in ``folder``, each unless it
    is up to date (newer than the folder's ``log.jsonl``)."""
    writers: list[tuple[Path, Callable[[Path], object]]] = [
        (folder / MOOD_PNG, lambda p: plot_mood_evolution(rows, p))
    ]
    if video:
        writers.append(
            (folder / VIDEO_MP4, lambda p: write_participant_video(rows, p, progress=False))
        )
    if video and sensing.eyes:
        writers.append((folder / EYES_MP4, lambda p: write_eye_video(rows, folder, sensing, p)))
    log = folder / LOG_JSONL
    for path, write in writers:
        # A finished participant resumed again keeps what is already up to date.
        if not (path.is_file() and path.stat().st_mtime >= log.stat().st_mtime):
            write(path)
