"""Eye sensing: the participant in the scene, the left eye's view, the neck that tracks the face,
and replays that perceive through the eye (deterministic and resumable)."""

from __future__ import annotations

import json
import math
import shutil
import sys
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from affect.data.synthetic import SyntheticConfig
from affect.data.synthetic.actors import render_clip
from affect.media import write_mp4
from affect.perception.encoder import Perception
from affect.perception.face_crops import FaceConfig, FaceDetector
from nicosim.cache.perception import PerceptionCache
from nicosim.errors import InvalidInput, InvalidSetting
from nicosim.eyes.camera import EyeView
from nicosim.eyes.config import SensingConfig, parse_resolution
from nicosim.eyes.neck import NeckConfig
from nicosim.eyes.sensing import EyeSensing, box_of
from nicosim.eyes.stand_in import SeatedScene, seat_still
from nicosim.head import NicoHead
from nicosim.replay.config import ReplayConfig, flag
from tests.support import TINY_MODEL_OPTIONS, kill_after, write_story

CENTRED_WITHIN_FRAMES = 20
"""docs/eyes.md: a participant seated 15 degrees off-centre is centred within 20 frames."""
FOLLOWED_WITHIN_DEG = 3.5
"""docs/eyes.md: a participant who moves 0.1 m stays within 3.5 degrees of the centre."""


def _clip_frames(seconds: float = 2.0) -> tuple[list[np.ndarray], np.ndarray]:
    cfg = SyntheticConfig(n_actors=1, statements=1, duration_s=seconds)
    return render_clip(cfg, 1, "happiness", 2, 1, 1)


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 2 s synthetic actor's clip (happiness), as a participant's recording."""
    frames, audio = _clip_frames()
    path = tmp_path_factory.mktemp("eyes") / "happy.mp4"
    return write_mp4(path, frames, 25.0, audio, 16000, preset="ultrafast")


@pytest.fixture(scope="module")
def perception(tiny_models: Path) -> Perception:
    return Perception.load(next(tiny_models.glob("perception-*/mccnn.pt")))


def test_a_bad_scene_parameter_is_refused_by_name() -> None:
    """By its field for a Python caller, by its option at the command line (:func:`flag`)."""
    with pytest.raises(InvalidSetting, match=r"^distance_m -0.5 \(a distance behind"):
        SensingConfig(sensing="eyes", distance_m=-0.5)
    with pytest.raises(InvalidSetting, match=r"resolution 0x0: expected WIDTHxHEIGHT"):
        SensingConfig(resolution=(0, 0))
    with pytest.raises(InvalidInput, match="--eye-resolution 'wide'"):
        parse_resolution("wide")
    with pytest.raises(InvalidSetting, match="sway_m nan"):
        SensingConfig(sway_m=float("nan"))
    with pytest.raises(InvalidSetting, match="sensing 'ears'"):
        SensingConfig(sensing="ears")  # type: ignore[arg-type]
    assert parse_resolution("1280x720") == (1280, 720)
    # On the replay's configuration, from its options and from a settings file alike.
    with pytest.raises(InvalidSetting) as caught:
        ReplayConfig.from_options({"sensing": "eyes", "participant_distance": 9.0})
    assert caught.value.named(flag).startswith("--participant-distance 9.0")
    with pytest.raises(InvalidSetting) as caught:
        ReplayConfig.from_json({"sensing": {"resolution": [16, 5]}})
    assert caught.value.named(flag).startswith("config: --eye-resolution 16x5")
    with pytest.raises(InvalidSetting) as caught:
        ReplayConfig.from_options({"live": True, "sensing": "eyes"})
    assert caught.value.named(flag).startswith("--live: a live participant")


def test_the_eye_cameras_resolution_is_a_property_of_the_model() -> None:
    """NICO's 2 MP eye cameras: ``nico_head.xml`` says 1920x1080, and so does the default."""
    with NicoHead() as head:
        for camera in ("left_eye", "right_eye"):
            resolution = tuple(head.model.cam_resolution[head.model.camera(camera).id])
            assert resolution == SensingConfig().resolution == (1920, 1080)


def test_the_eye_sees_the_participants_face_and_dlib_finds_it() -> None:
    """The stand-in's screen shows a clip frame; the left eye's 1920x1080 render of the scene
    contains the face, which dlib (the perception's own detector) finds where the seat is."""
    frames, _ = _clip_frames(0.5)
    with NicoHead() as head:
        detector = FaceDetector(FaceConfig())
        seat = seat_still(head, frames[0], (1920, 1080)).seat
        image = head.render("left_eye", 1920, 1080)
        box = detector.detect(image)
        assert box is not None
        cx, cy = (box.left + box.right) / 2, (box.top + box.bottom) / 2
        assert abs(cx - 960) < 40 and abs(cy - 540) < 40  # seated straight ahead, at eye height
        assert 100 <= box.bottom - box.top <= 180  # a life-size face 1 m away
        # The viewing cameras do not see the participant: the front view is the face's.
        assert seat.centre[0] > 1.0
        front = head.render("front", 320, 240)
        option = head.scene_option("front")
        assert not option.geomgroup[4] and head.scene_option("left_eye").geomgroup[4]
        assert front.shape == (240, 320, 3)


def test_a_region_render_is_the_whole_render_there() -> None:
    """The eye view renders only the screen while the eye stands still: the image equals a
    whole render of the same scene (to the rasteriser's rounding at a few edge pixels)."""
    frames, _ = _clip_frames(0.5)
    with NicoHead() as head:
        scene = SeatedScene(head, SensingConfig(sensing="eyes", sway_m=0.05), (640, 480))
        view = EyeView(head, "left_eye", (640, 480), scene.seat.changing)
        for i, frame in enumerate(frames[:6]):
            scene.show(frame, i / 25.0)
            mujoco.mj_forward(head.model, head.data)  # the stand-in moves
            image = view.frame().copy()
        assert view.whole == 1 and view.partial == 5
        whole = head.render("left_eye", 640, 480)
        differ = np.any(image != whole, axis=2)
        assert differ.mean() < 1e-3 and np.abs(image.astype(int) - whole).max() <= 2


def test_a_participant_seated_15_degrees_off_centre_is_centred(
    clip: Path, perception: Perception
) -> None:
    """The head starts at rest, finds the face, turns until it is centred (within the
    neck's dead band) in the documented number of frames, and keeps it there."""
    offset = math.tan(math.radians(15.0)) * 1.0
    eyes = EyeSensing(perception, SensingConfig(sensing="eyes", offset_m=offset))
    try:
        assert eyes.seat.bearing_deg == pytest.approx(15.0)
        sight = eyes.perceive(clip)
        assert sight.pan[0] == 0.0 and sight.tilt[0] == 0.0  # at rest
        assert sight.faces_found == len(sight.pan) == 48  # 4 windows of the 50 frames
        band = NeckConfig().deadband_deg
        errors = [abs(eyes.tracker.error_deg(box_of(b))[0]) for b in sight.boxes]  # type: ignore[arg-type]
        assert errors[0] > 14.0
        assert max(errors[CENTRED_WITHIN_FRAMES:]) < band
        assert 13.0 < math.degrees(sight.final.pan) < 16.0
        assert abs(math.degrees(sight.final.tilt)) < band
        # The same clip seen again: the same pixels, angles and encoding.
        again = eyes.perceive(clip)
        np.testing.assert_array_equal(again.pan, sight.pan)
        np.testing.assert_array_equal(again.boxes, sight.boxes)
        np.testing.assert_array_equal(again.encoding.features, sight.encoding.features)
    finally:
        eyes.close()


def test_the_neck_follows_a_participant_who_moves(clip: Path, perception: Perception) -> None:
    """A participant swaying 0.1 m about their seat: the neck turns with them and the face
    stays within :data:`FOLLOWED_WITHIN_DEG` of the image's centre once found."""
    eyes = EyeSensing(perception, SensingConfig(sensing="eyes", sway_m=0.1, resolution=(1280, 720)))
    try:
        sight = eyes.perceive(clip)
        assert sight.faces_found == len(sight.pan)
        errors = [math.hypot(*eyes.tracker.error_deg(box_of(b))) for b in sight.boxes]  # type: ignore[arg-type]
        assert max(errors[CENTRED_WITHIN_FRAMES:]) < FOLLOWED_WITHIN_DEG
        assert np.ptp(np.degrees(sight.pan)) > 3.0  # it moved to follow, not only to find
    finally:
        eyes.close()


def test_the_perception_cache_keys_on_the_sensing_and_keeps_the_sight(
    clip: Path, perception: Perception, tiny_models: Path, tmp_path: Path
) -> None:
    checkpoint = next(tiny_models.glob("perception-*/mccnn.pt"))
    direct = PerceptionCache(tmp_path, perception, checkpoint)
    near = SensingConfig(sensing="eyes", resolution=(1280, 720))
    far = SensingConfig(sensing="eyes", resolution=(1280, 720), distance_m=1.2)
    keys = {
        c.key(clip, None)
        for c in (
            direct,
            *(PerceptionCache(tmp_path, perception, checkpoint, s) for s in (near, far)),
        )
    }
    assert len(keys) == 3
    cache = PerceptionCache(tmp_path, perception, checkpoint, near)
    eyes = EyeSensing(perception, near)
    try:
        seen = cache.sight(clip, None, eyes)
        again = cache.sight(clip, None, eyes)
        assert (cache.misses, cache.hits) == (1, 1)
        for name in ("pan", "tilt", "boxes", "framing"):
            np.testing.assert_array_equal(getattr(again, name), getattr(seen, name))
        np.testing.assert_array_equal(again.encoding.features, seen.encoding.features)
        with pytest.raises(ValueError, match="eyes see another scene"):
            PerceptionCache(tmp_path, perception, checkpoint, far).sight(clip, None, eyes)
    finally:
        eyes.close()


# -- replays through the eye -----------------------------------------------------------------

VOLATILE = ("seconds", "face_latency_s")


@pytest.fixture(scope="module")
def eye_args(tmp_path_factory: pytest.TempPathFactory, tiny_models: Path) -> list[str]:
    root = tmp_path_factory.mktemp("eye-replay")
    shutil.copytree(tiny_models, root / "cache")
    train = [
        ("happiness", "I won the garden prize!"),
        ("sadness", "My old dog is very ill."),
        ("anger", "They cut down my tree!"),
    ]
    return [
        "--cache",
        str(root / "cache"),
        "--training-story",
        str(write_story(root / "train.toml", "Train", train)),
        "--evaluation-story",
        str(write_story(root / "eval.toml", "Eval", train[:1])),
        "--participants",
        "1",
        *TINY_MODEL_OPTIONS,
        "--updates-per-dialogue",
        "5",
        "--annotators",
        "3",
        "--quiet",
        "--sensing",
        "eyes",
        "--eye-resolution",
        "1280x720",
        "--participant-distance",
        "0.8",
        "--participant-offset",
        "0.1",
        "--participant-sway",
        "0.02",
        "--workers",
        "1",
    ]


def _rows(out: Path) -> list[dict[str, Any]]:
    rows = [json.loads(line) for line in (out / "P1" / "log.jsonl").read_text().splitlines()]
    return [{k: v for k, v in r.items() if k not in VOLATILE} for r in rows]


@pytest.fixture(scope="module")
def eye_replay(eye_args: list[str], tmp_path_factory: pytest.TempPathFactory) -> Path:
    from nicosim.cli import main

    out = tmp_path_factory.mktemp("eye-out") / "out"
    assert main(["replay", "--out", str(out), *eye_args]) == 0
    return out


@pytest.mark.slow
def test_an_eye_replay_logs_the_neck_and_shows_what_nico_saw(eye_replay: Path) -> None:
    rows = _rows(eye_replay)
    assert [r["status"] for r in rows] == ["ok"] * 4
    for r in rows:
        eyes = r["eyes"]
        assert eyes["faces_found"] == eyes["frames"] == 120  # 10 windows of the 125 frames
        assert len(eyes["pan_deg"]) == r["windows"] == 10
        assert eyes["final"][0] > 3.0  # turned toward a participant seated to its left
        assert (eye_replay / "P1" / eyes["sight"]).is_file()
    settings = json.loads((eye_replay / "settings.json").read_text())["config"]["sensing"]
    assert settings["sensing"] == "eyes" and settings["resolution"] == [1280, 720]
    import av

    assert (
        '<video controls preload="metadata" src="P1/eyes.mp4">'
        in (eye_replay / "index.html").read_text()
    )
    with av.open(str(eye_replay / "P1" / "eyes.mp4")) as video:
        stream = video.streams.video[0]
        assert (stream.width, stream.height) == (640, 360) and stream.frames == 4 * 120


@pytest.mark.slow
def test_an_eye_replay_is_deterministic_and_resumes_after_a_kill(
    eye_args: list[str], eye_replay: Path, tmp_path: Path
) -> None:
    from nicosim.cli import main

    out = tmp_path / "killed"
    cmd = [
        sys.executable,
        "-m",
        "nicosim.cli",
        "replay",
        "--out",
        str(out),
        "--no-video",
        *eye_args,
    ]
    assert 2 <= kill_after(cmd, out / "P1" / "state" / "progress.json", 2) < 4
    assert main(["replay", "--out", str(out), "--resume", "--no-video", *eye_args]) == 0
    assert _rows(out) == _rows(eye_replay)
    for step in range(4):
        name = f"sights/step-{step:04d}.npz"
        a, b = np.load(out / "P1" / name), np.load(eye_replay / "P1" / name)
        for key in ("pan", "tilt", "boxes", "framing"):
            np.testing.assert_array_equal(a[key], b[key])


def test_a_study_sees_through_the_eyes_from_its_file(tmp_path: Path) -> None:
    from nicosim.study.config import StudyError, load_study

    good = tmp_path / "s.toml"
    good.write_text('[sensing]\nsensing = "eyes"\ndistance_m = 1.2\nresolution = [1280, 720]\n')
    study = load_study(good)
    assert study.run("full", 0).sensing == SensingConfig("eyes", 1.2, resolution=(1280, 720))
    bad = tmp_path / "bad.toml"
    bad.write_text('[sensing]\nsensing = "eyes"\ndistance_m = -1.0\n')
    with pytest.raises(StudyError, match=r"bad.toml: \[sensing\] distance_m -1.0 \(a distance"):
        load_study(bad)
    bad.write_text("[sensing]\nears = 2\n")
    with pytest.raises(StudyError, match=r"\[sensing\] ears: unknown key"):
        load_study(bad)
