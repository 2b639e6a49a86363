"""Synthetic audio-visual actors, written as a RAVDESS-layout data set of real mp4 files.

Each actor has a face (:mod:`affect.data.synthetic.face`) and a voice
(:mod:`affect.data.synthetic.voice`) of their own and acts the five emotions in RAVDESS's
design: two statements, normal and strong intensity (neutral only normal), written as
``Actor_XX/01-01-EE-II-SS-RR-XX.mp4`` (H.264 video at 25 fps, AAC audio at 48 kHz), so the
RAVDESS reader and the whole front-end (dlib included) run on them as on the real corpus.

The face moves over the clip: onset from the actor's resting face to the apex, blinks, small
head motion and roll, lips moving with the syllables. ``difficulty`` (default 1) scales how
hard the set is: lower and more varied expression intensity, actor idiosyncrasies (a resting
smile, a low brow), identity spread of faces and voices, pixel and background noise, side
lighting. At the default neither channel alone is near perfect and the fusion helps.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from affect.data.synthetic.face import (
    EMOTION_EXPRESSIONS,
    Expression,
    Pose,
    draw_features,
    exposure,
    finish,
    random_identity,
    render_head,
)
from affect.data.synthetic.voice import PROSODY, random_voice, synthesize
from affect.emotions import EMOTIONS
from affect.io import read_json, write_json
from affect.media import write_mp4

__all__ = ["DRAWING", "RAVDESS_CODES", "SyntheticConfig", "generate", "render_clip"]

RAVDESS_CODES = {"neutral": 1, "happiness": 3, "sadness": 4, "anger": 5, "surprise": 8}
"""RAVDESS emotion code of each of the five emotions."""
_SENTENCES = (np.array([0, 2, 1, 3, 4, 1, 5, 3]), np.array([4, 2, 0, 1, 3, 5, 1, 3]))
MANIFEST = "synthetic.json"

DRAWING = 2
"""Version of the actors' drawing, bumped whenever the same config and seed draw other clips
(1: the first faces; 2: faces drawn from action units, shaded, that FER2013 reads). A data
set's manifest and every cache of rendered clips or of models trained on them is named by it,
so clips of two drawings are never mixed and a redrawing is never served from an old cache."""


@dataclass(frozen=True)
class SyntheticConfig:
    """A synthetic data set."""

    n_actors: int = 16
    """Actors (RAVDESS has 24)."""
    statements: int = 2
    """Statements acted (RAVDESS has 2)."""
    repetitions: int = 1
    """Repetitions of each statement (RAVDESS has 2)."""
    duration_s: float = 2.0
    """Clip length in seconds."""
    fps: float = 25.0
    """Video frame rate."""
    width: int = 320
    """Frame width."""
    height: int = 240
    """Frame height."""
    sample_rate: int = 48000
    """Audio rate written (RAVDESS's)."""
    difficulty: float = 1.0
    """0 = easy and clean; 1 = default; higher is harder."""
    seed: int = 0
    """Everything follows from this."""

    def __post_init__(self) -> None:
        # RAVDESS names have two digits per field and statements 01/02 only.
        if not 1 <= self.n_actors <= 99:
            raise ValueError(f"n_actors must be in 1..99, got {self.n_actors}")
        if not 1 <= self.statements <= 2:
            raise ValueError(f"statements must be 1 or 2, got {self.statements}")
        if not 1 <= self.repetitions <= 99:
            raise ValueError(f"repetitions must be in 1..99, got {self.repetitions}")
        if self.duration_s < 0.5 or self.width % 2 or self.height % 2 or self.difficulty < 0:
            raise ValueError("need duration_s >= 0.5, even width and height, difficulty >= 0")


def _clip_rng(cfg: SyntheticConfig, *key: int) -> np.random.Generator:
    return np.random.default_rng([cfg.seed, *key])


def render_clip(
    cfg: SyntheticConfig, actor: int, emotion: str, intensity: int, statement: int, repetition: int
) -> tuple[list[np.ndarray], np.ndarray]:
    """Frames (RGB uint8) and 16 kHz audio of one clip (intensity 1 normal, 2 strong)."""
    d = cfg.difficulty
    arng = _clip_rng(cfg, actor)
    face_id = random_identity(arng, 0.3 + 0.5 * d, traits=_clip_rng(cfg, actor, 100))
    voice = random_voice(arng, spread=0.3 + 0.5 * d)
    expressivity = arng.uniform(1.0 - 0.3 * min(d, 2.0), 1.0)
    quirk = 0.12 * d * arng.standard_normal(6)  # the actor's resting face
    rest = Expression(quirk[0], quirk[1], 1.0 + 0.3 * quirk[2], quirk[3], 0.0, quirk[4])
    half_h = arng.uniform(0.26, 0.31) * cfg.height
    code = EMOTIONS.index(emotion)
    rng = _clip_rng(cfg, actor, code, intensity, statement, repetition)
    base = (0.8 if intensity == 1 else 1.0) * expressivity
    k_face = base * rng.uniform(1.0 - 0.25 * d, 1.0 + 0.1 * d)
    k_voice = base * rng.uniform(1.0 - 0.25 * d, 1.0 + 0.1 * d)
    if emotion == "neutral":
        k_face = k_voice = 0.0
    speech = synthesize(
        voice,
        PROSODY[emotion],
        k_voice,
        cfg.duration_s,
        rng,
        vowels=_SENTENCES[(statement - 1) % 2],
    )
    audio = speech.audio + (0.004 * d) * rng.standard_normal(len(speech.audio)).astype(np.float32)
    n_frames = round(cfg.duration_s * cfg.fps)
    onset, rise = rng.uniform(0.0, 0.25), rng.uniform(0.2, 0.45)
    blinks = rng.uniform(0, cfg.duration_s, rng.poisson(0.4 * cfg.duration_s))
    walk = np.cumsum(rng.normal(0, 1, (n_frames, 3)), axis=0)
    walk = walk - walk.mean(axis=0)
    walk /= np.abs(walk).max(axis=0) + 1e-9
    light = rng.uniform(-0.7, 0.7) * min(d, 1.0)
    proto = EMOTION_EXPRESSIONS[emotion]
    frames: list[np.ndarray] = []
    noise = np.empty((cfg.height, cfg.width, 3), np.int16)
    centre = Pose(cfg.width / 2, cfg.height / 2, half_h)
    head = render_head(face_id, centre, (cfg.width, cfg.height), light=light)
    gain = exposure(face_id)
    cv2.setRNGSeed(int(rng.integers(2**31)))
    for f in range(n_frames):
        t = f / cfg.fps
        x = np.clip((t - onset) / rise, 0.0, 1.0)
        ramp = x * x * (3 - 2 * x) * (1.0 - 0.15 * max(0.0, t - cfg.duration_s + 0.4))
        e = rest.scaled_add(proto, _activation(k_face * ramp))
        s = int(t * 16000)
        jaw = float(speech.envelope[s : s + 640].mean()) if s < len(speech.envelope) else 0.0
        e = e.scaled_add(Expression(mouth_open=1.0), 0.25 * jaw)
        if np.any(np.abs(blinks - t) < 0.06):
            e = replace(e, eye_open=0.1)
        droop = 0.03 * half_h * k_face * ramp if emotion == "sadness" else 0.0
        pose = Pose(centre.cx, centre.cy, half_h, 2.0 * walk[f, 2])
        img = head.copy()
        draw_features(img, face_id, e, pose)
        img = finish(img, pose, 4 * walk[f, 0], 3 * walk[f, 1] + droop, gain)
        # OpenCV's generator: 4x faster than NumPy's; seeded per clip above.
        sigma = 2.0 + 3.0 * d
        cv2.randn(noise, (0.0, 0.0, 0.0), (sigma, sigma, sigma))  # type: ignore[call-overload]
        frames.append(cv2.add(img, noise, dtype=cv2.CV_8U))
    return frames, audio


def _activation(x: float) -> float:
    """Action-unit strength of a drive ``x`` (1 at the strong apex): muscles saturate, so a
    half-hearted expression already shows most of the apex's shape (0.5 -> 0.74)."""
    return float(np.sign(x) * (1.0 - np.exp(-2.2 * abs(x))) / (1.0 - np.exp(-2.2)))


def clip_name(emotion: str, intensity: int, statement: int, repetition: int, actor: int) -> str:
    """RAVDESS file name: modality 01 (audio-visual), vocal channel 01 (speech)."""
    return (
        f"01-01-{RAVDESS_CODES[emotion]:02d}-{intensity:02d}-{statement:02d}-"
        f"{repetition:02d}-{actor:02d}.mp4"
    )


def clip_plan(cfg: SyntheticConfig) -> list[tuple[int, str, int, int, int]]:
    """(actor, emotion, intensity, statement, repetition) of every clip, RAVDESS's design."""
    plan = []
    for actor in range(1, cfg.n_actors + 1):
        for emotion in EMOTIONS:
            for intensity in (1,) if emotion == "neutral" else (1, 2):
                for statement in range(1, cfg.statements + 1):
                    for rep in range(1, cfg.repetitions + 1):
                        plan.append((actor, emotion, intensity, statement, rep))
    return plan


def generate(
    root: str | os.PathLike[str],
    config: SyntheticConfig | None = None,
    progress: bool = True,
    workers: int = 2,
) -> list[Path]:
    """Write the data set under ``root`` (created); clips already there are kept.

    A ``synthetic.json`` manifest records the config: a folder made with another config is
    refused rather than mixed.

    Args:
        root: the data folder.
        config: what to generate.
        progress: show a progress bar.
        workers: threads writing clips (every clip is seeded on its own, so the files do
            not depend on this).

    Raises:
        ValueError: ``root`` holds a synthetic set of another config.
    """
    from tqdm import tqdm

    cfg = config or SyntheticConfig()
    out = Path(root)
    out.mkdir(parents=True, exist_ok=True)
    manifest = out / MANIFEST
    if manifest.exists():
        old = read_json(manifest)
        if old.get("config") != asdict(cfg):
            raise ValueError(
                f"{out}: holds a synthetic set of another config ({manifest}); use an empty folder"
            )
        if old.get("drawing", 1) != DRAWING:
            raise ValueError(
                f"{out}: holds clips of the actors' drawing {old.get('drawing', 1)} "
                f"({manifest}), this version draws {DRAWING}; use an empty folder"
            )
    else:
        write_json(
            manifest,
            {
                "format": "nicosim.synthetic_actors",
                "version": 1,
                "drawing": DRAWING,
                "config": asdict(cfg),
            },
        )
    todo, paths = [], []
    for actor, emotion, intensity, statement, rep in clip_plan(cfg):
        path = out / f"Actor_{actor:02d}" / clip_name(emotion, intensity, statement, rep, actor)
        paths.append(path)
        if not path.exists():
            todo.append((cfg, path, actor, emotion, intensity, statement, rep))
    bar = tqdm(total=len(todo), desc="synthetic clips", unit="clip", disable=not progress)
    if workers > 1 and len(todo) > 1:
        # Threads: OpenCV, NumPy and x264 release the GIL, and unlike processes they need no
        # __main__ guard in the caller's script. OpenCV's generator is per thread, seeded per
        # clip, so the files do not depend on the thread that wrote them.
        with ThreadPoolExecutor(workers) as pool:
            for _ in pool.map(_write_clip, todo):
                bar.update(1)
    else:
        for job in todo:
            _write_clip(job)
            bar.update(1)
    bar.close()
    return paths


def _write_clip(job: tuple[SyntheticConfig, Path, int, str, int, int, int]) -> None:
    import soxr  # ships with librosa

    cfg, path, actor, emotion, intensity, statement, rep = job
    path.parent.mkdir(parents=True, exist_ok=True)
    frames, audio16 = render_clip(cfg, actor, emotion, intensity, statement, rep)
    audio = soxr.resample(audio16, 16000, cfg.sample_rate).astype(np.float32)
    write_mp4(path, frames, cfg.fps, audio, cfg.sample_rate, preset="ultrafast")
