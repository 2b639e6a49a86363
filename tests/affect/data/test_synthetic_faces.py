"""The synthetic actors are faces: a network trained on real photographs (FER2013) reads what
they act, dlib finds them, the same seed draws the same clip, and the action units move."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from affect.data.synthetic import SyntheticConfig, render_clip
from affect.data.synthetic.face import (
    EMOTION_EXPRESSIONS,
    Expression,
    Pose,
    exposure,
    random_identity,
    render_face,
)
from affect.emotions import EMOTIONS
from affect.perception.face_crops import FaceConfig, FaceDetector, face_windows
from affect.perception.fer2013 import (
    FER2013_CLASSES,
    FER2013_TO_NICO,
    default_weights,
    load_fer2013,
    preprocess_faces,
)

# The default perception trains on actors 1..16 of seed 0; 17, 18, ... are held out.
HELD_OUT = SyntheticConfig(seed=0)
NICO_TO_FER = {v: k for k, v in FER2013_TO_NICO.items()}


@pytest.fixture(scope="module")
def readings() -> dict[str, list[np.ndarray]]:
    """FER2013's class per window of the first two held-out actors' strong clips, from the
    front-end's own 12-frame mean crops (dlib, default settings)."""
    assert default_weights().is_file(), "FER2013 weights missing: scripts/setup.sh fetches them"
    net = load_fer2013()
    det = FaceDetector(FaceConfig())
    out: dict[str, list[np.ndarray]] = {e: [] for e in EMOTIONS}
    for actor in (17, 18):
        for emotion in EMOTIONS:
            frames, _ = render_clip(
                HELD_OUT, actor, emotion, 1 if emotion == "neutral" else 2, 1, 1
            )
            fw = face_windows(frames, FaceConfig(), f"actor {actor} {emotion}", det)
            assert fw.frames_without_face == 0, (actor, emotion)
            with torch.no_grad():
                p = net.probabilities(preprocess_faces(fw.means.transpose(0, 2, 3, 1)))
            out[emotion].append(p.argmax(dim=1).numpy())
    return out


def test_a_real_face_network_reads_what_the_actors_act(readings: dict) -> None:
    agree = {
        e: float(np.mean(np.concatenate(r) == FER2013_CLASSES.index(NICO_TO_FER[e])))
        for e, r in readings.items()
    }
    # Measured: anger 0.75, happiness 0.88, neutral 1, sadness 0, surprise 0.75 (mean 0.68).
    # A clip's first window is the onset, still near the resting face; sadness is the weak
    # emotion (FER2013 confuses it with neutral; bench_actors: 0.54 over six actors).
    assert np.mean(list(agree.values())) >= 0.6, agree
    assert min(v for e, v in agree.items() if e != "sadness") >= 0.5, agree


def test_same_seed_same_clip_and_actors_differ() -> None:
    cfg = SyntheticConfig(n_actors=2, duration_s=0.6, seed=4)
    a, audio_a = render_clip(cfg, 1, "sadness", 2, 1, 1)
    b, audio_b = render_clip(cfg, 1, "sadness", 2, 1, 1)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert np.array_equal(audio_a, audio_b)
    other, _ = render_clip(cfg, 2, "sadness", 2, 1, 1)
    assert np.abs(other[0].astype(float) - a[0]).mean() > 5


def test_the_face_traits_do_not_move_the_voice() -> None:
    # The new traits draw from their own generator: an actor's voice (drawn after the face
    # from the same generator) is what it was before the faces had them.
    r1, r2 = np.random.default_rng(3), np.random.default_rng(3)
    random_identity(r1, 0.8, traits=np.random.default_rng(9))
    random_identity(r2, 0.8, traits=np.random.default_rng(10))
    assert r1.uniform() == r2.uniform()


def test_action_units_move_the_face_where_they_should() -> None:
    ident = random_identity(np.random.default_rng(1), 0.5)
    pose = Pose(100, 110, 80)

    def frame(e: Expression) -> np.ndarray:
        return render_face(ident, e, pose, (200, 220)).astype(float).mean(axis=2)

    rest = frame(Expression())
    brows = slice(int(110 + 80 * (ident.eye_y - 0.45)), int(110 + 80 * (ident.eye_y - 0.05)))
    mouth = slice(int(110 + 80 * (ident.mouth_y - 0.15)), int(110 + 80 * (ident.mouth_y + 0.3)))
    change = {}
    for name, e in EMOTION_EXPRESSIONS.items():
        diff = np.abs(frame(e) - rest)
        change[name] = (diff[brows].mean(), diff[mouth].mean())
    assert change["neutral"] == (0.0, 0.0)
    for name in ("anger", "sadness", "surprise"):
        assert change[name][0] > 1.0, (name, change[name])  # brows moved
    for name in ("anger", "happiness", "sadness", "surprise"):
        assert change[name][1] > 1.0, (name, change[name])  # mouth moved
    assert (
        Expression().scaled_add(EMOTION_EXPRESSIONS["anger"], 1.0) == EMOTION_EXPRESSIONS["anger"]
    )


def test_the_camera_meters_on_the_face() -> None:
    fair = replace(random_identity(np.random.default_rng(0), 0.0), skin=(250.0, 220.0, 195.0))
    dark = replace(fair, skin=(113.0, 75.0, 53.0))
    assert exposure(dark) > 1.0 > exposure(fair)
    # The order of skin tones survives the exposure.
    f = render_face(fair, Expression(), Pose(80, 90, 60), (160, 180))[90, 80].mean()
    d = render_face(dark, Expression(), Pose(80, 90, 60), (160, 180))[90, 80].mean()
    assert f > d + 20
