"""The annotators' stimuli: each evaluation interaction of a replay as one short MP4.

A stimulus shows what an annotator of the paper saw in a recording of the interaction: the
participant's clip (with their voice) beside NICO's face, which stays neutral while the
participant speaks, then eases into NICO's response and holds it. Every evaluation dialogue
gives two stimuli, one with the online-trained actor's face and one with the pre-trained
actor's face for the same mood (the replay rated both). Nothing on screen says who the
participant is or which actor made the face; the stimulus's name in the export does.

:func:`evaluation_interactions` reads what a finished replay logged; :func:`write_stimulus`
renders one MP4 (atomically) with the real head.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from affect.errors import InvalidInput
from nicosim.replay.log import LOG_JSONL, SUMMARY_JSON, read_log

__all__ = [
    "ACTORS",
    "Interaction",
    "easing",
    "evaluation_interactions",
    "replay_participants",
    "stimuli_plan",
    "stimulus_name",
    "write_response_video",
    "write_stimulus",
]

ACTORS: Final = ("online", "pretrained")
"""Who made the face: the actor trained online from the participant, or the pre-trained one."""
PANEL: Final = (400, 300)
"""Width and height of the clip panel and of the face panel (side by side)."""
FPS: Final = 25
EASE_S: Final = 0.4
"""Seconds the face takes to ease from neutral into the response."""
HOLD_S: Final = 2.0
"""Seconds the response is held after that."""
SOUND_RATE: Final = 16000


@dataclass(frozen=True)
class Interaction:
    """One evaluation dialogue of a finished replay, as the study needs it."""

    participant: str
    index: int
    """The dialogue's 0-based index in the evaluation story."""
    text: str
    intended: str
    """The emotion the story asked the participant to portray."""
    expressed: str
    """The emotion the participant's clip shows."""
    clip: str
    audio: str | None
    """A separate audio file of the clip, or None (the clip's own sound)."""
    codes: dict[str, list[float]]
    """NICO's face per actor (:data:`ACTORS`)."""
    participant_ratings: dict[str, bool | None]
    """The participant's rating of each actor's face (None: skipped)."""


def stimulus_name(participant: str, index: int, actor: str) -> str:
    """A stimulus's name in the export, e.g. ``P1-e01-online``."""
    return f"{participant}-e{index + 1:02d}-{actor}"


def replay_participants(out: Path) -> list[str]:
    """The participants of the finished replay in ``out`` (from its ``summary.json``).

    Raises:
        InvalidInput: no finished replay there.
    """
    summary = out / SUMMARY_JSON
    try:
        doc = json.loads(summary.read_text())
        pids = list(doc["evaluation"]["participants"])
    except FileNotFoundError:
        raise InvalidInput(
            f"{out}: no finished replay here ({summary.name} is missing): run "
            f"`nicosim replay --out {out}` to the end first"
        ) from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InvalidInput(f"{summary}: unreadable replay summary ({exc!r})") from None
    if not pids or not all(isinstance(p, str) and p.isidentifier() for p in pids):
        raise InvalidInput(f"{summary}: evaluation.participants: expected participant ids")
    return pids


def evaluation_interactions(out: Path) -> list[Interaction]:
    """Every evaluation dialogue that was played (not skipped), by participant and index.

    Raises:
        InvalidInput: no finished replay in ``out``, or a log row lacking a field.
    """
    found: list[Interaction] = []
    for pid in replay_participants(out):
        log = out / pid / LOG_JSONL
        for n, r in enumerate(read_log(log), 1):
            if r.get("phase") != "evaluation" or r.get("status") != "ok":
                continue
            try:
                base = r["baseline"]
                assert base is not None, "baseline"
                found.append(
                    Interaction(
                        participant=pid,
                        index=int(r["index"]),
                        text=str(r["text"]),
                        intended=str(r["portrayed"]),
                        expressed=str(r["expressed"]),
                        clip=str(r["clip"]),
                        audio=None if r.get("audio") is None else str(r["audio"]),
                        codes={"online": list(r["code"]), "pretrained": list(base["code"])},
                        participant_ratings={
                            "online": r.get("participant_rating"),
                            "pretrained": base.get("participant_rating"),
                        },
                    )
                )
            except (KeyError, TypeError, ValueError, AssertionError) as exc:
                raise InvalidInput(f"{log}: line {n}: evaluation row lacks {exc}") from None
    if not found:
        raise InvalidInput(f"{out}: the replay has no played evaluation dialogue to rate")
    return found


def _letterbox(w: int, h: int, pw: int, ph: int) -> tuple[int, int]:
    s = min(pw / max(1, w), ph / max(1, h))
    return max(2, 2 * int(w * s / 2)), max(2, 2 * int(h * s / 2))


def _clip(path: str, panel: npt.NDArray[np.uint8]) -> Iterator[None]:
    """Write the clip's frames into ``panel`` (letterboxed), one yield per output frame at
    :data:`FPS` (resampled by time, so a 29.97 fps clip lasts as long)."""
    from affect.media import MediaError, frame_rate_fraction, iter_frames, probe

    info = probe(path)
    ph, pw = panel.shape[:2]
    w, h = _letterbox(info.width, info.height, pw, ph)
    x0, y0 = (pw - w) // 2, (ph - h) // 2
    ratio = Fraction(FPS) / frame_rate_fraction(info.fps or FPS)
    emitted = 0
    native = (w, h) == (info.width, info.height)
    for k, frame in enumerate(iter_frames(path, size=None if native else (w, h))):
        panel[y0 : y0 + h, x0 : x0 + w] = frame
        while emitted < math.floor((k + 1) * ratio):
            emitted += 1
            yield None
    if emitted == 0:
        raise MediaError(f"{path}: the video stream has no decodable frame")


def easing(code: npt.ArrayLike, frames: int) -> list[npt.NDArray[np.float32]]:
    """The face's codes from neutral to ``code`` over ``frames`` frames (smoothstep: the face
    starts and stops gently), ``code`` last."""
    from affect.expression.layout import preset

    neutral, end = preset("neutral"), np.asarray(code, np.float32)
    out = []
    for i in range(frames):
        u = (i + 1) / frames
        w = u * u * (3.0 - 2.0 * u)
        out.append(((1 - w) * neutral + w * end).astype(np.float32))
    return out


def write_response_video(
    code: npt.ArrayLike,
    path: str | os.PathLike[str],
    head: Any,
    size: tuple[int, int] = (320, 240),
    hold_s: float = 1.0,
) -> Path:
    """NICO's face alone, easing from neutral into ``code``, then held (an MP4, atomically)."""
    from affect.media import write_mp4

    w, h = size

    def frames() -> Iterator[npt.NDArray[np.uint8]]:
        for c in easing(code, round(EASE_S * FPS)):
            head.set_expression(c, clip=True)
            image = np.asarray(head.render("front", w, h), np.uint8)
            yield image
        for _ in range(round(hold_s * FPS)):
            yield image

    return write_mp4(path, frames(), FPS, crf=26, preset="ultrafast", faststart=True)


def write_stimulus(
    interaction: Interaction, actor: str, path: str | os.PathLike[str], head: Any
) -> Path:
    """Render one stimulus MP4: the clip beside NICO's neutral face, then the response.

    Args:
        interaction: the evaluation dialogue.
        actor: whose face (:data:`ACTORS`).
        path: the ``.mp4`` to write (atomically).
        head: a :class:`~nicosim.head.NicoHead` to render the face with.

    Raises:
        InvalidInput: the clip cannot be read (the message names it).
    """
    from affect.expression.layout import preset
    from affect.media import MediaError, read_audio, write_mp4

    pw, ph = PANEL
    canvas = np.zeros((ph, 2 * pw, 3), np.uint8)
    clip_panel, face_panel = canvas[:, :pw], canvas[:, pw:]
    neutral = preset("neutral")
    code = np.asarray(interaction.codes[actor], np.float32)

    def face(c: npt.NDArray[np.float32]) -> npt.NDArray[np.uint8]:
        head.set_expression(c, clip=True)
        return np.asarray(head.render("front", pw, ph), np.uint8)

    played = [0]

    def frames() -> Iterator[npt.NDArray[np.uint8]]:
        face_panel[:] = face(neutral)
        for _ in _clip(interaction.clip, clip_panel):
            played[0] += 1
            yield canvas
        for c in easing(code, round(EASE_S * FPS)):
            face_panel[:] = face(c)
            yield canvas
        for _ in range(round(HOLD_S * FPS)):
            yield canvas

    def sound() -> npt.NDArray[np.float32]:
        n = round(played[0] * SOUND_RATE / FPS)
        total = round((played[0] + round(EASE_S * FPS) + round(HOLD_S * FPS)) * SOUND_RATE / FPS)
        try:
            voice = read_audio(interaction.audio or interaction.clip, SOUND_RATE)[:n]
        except MediaError:  # a clip without sound: silence
            voice = np.zeros(0, np.float32)
        return np.pad(voice, (0, total - len(voice)))

    try:
        return write_mp4(
            path, frames(), FPS, sound, SOUND_RATE, crf=28, preset="ultrafast", faststart=True
        )
    except MediaError as exc:
        raise InvalidInput(
            f"{interaction.participant}, evaluation dialogue {interaction.index + 1}: {exc}"
        ) from None


def stimuli_plan(interactions: Sequence[Interaction]) -> list[tuple[Interaction, str, str]]:
    """(interaction, actor, stimulus name) of every stimulus, in a fixed order."""
    return [(i, a, stimulus_name(i.participant, i.index, a)) for i in interactions for a in ACTORS]
