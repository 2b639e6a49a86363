"""Where participants' clips come from: a data set's takes (with separate audio), or the cache."""

from __future__ import annotations

from pathlib import Path

import pytest

from affect.data.savee import read_savee
from affect.data.synthetic import SyntheticConfig
from affect.media import write_wav
from affect.perception.clip import clip_inputs
from affect.perception.face_crops import FaceConfig
from nicosim.participants.profile import default_participants
from nicosim.participants.recordings import DatasetRecordings, Recording, SyntheticRecordings
from nicosim.participants.story import Dialogue
from tests.support import face_frames, tone, write_avi

LINE = Dialogue("I won the garden prize!", "happiness", 5.0)


@pytest.fixture
def savee(tmp_path: Path) -> Path:
    """Speaker DC: two happiness takes and a sadness take, each video with its own wav."""
    for name, seed in (("h01", 0), ("h02", 1), ("sa01", 2)):
        write_avi(tmp_path / "AudioVisualClip" / "DC" / f"{name}.avi", face_frames(24, seed=seed))
        path = tmp_path / "AudioData" / "DC" / f"{name}.wav"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_wav(path, tone(1.0), 48000)
    return tmp_path


def test_a_data_set_take_comes_with_its_separate_audio(savee: Path) -> None:
    recordings = DatasetRecordings(read_savee(savee))
    (user,) = default_participants(1, actors=["DC"])
    take = recordings.clip(user, "training", 0, LINE, "happiness")
    assert take == Recording(
        savee / "AudioVisualClip" / "DC" / "h01.avi", savee / "AudioData" / "DC" / "h01.wav"
    )
    # The video has no sound track of its own: the perception hears the wav.
    inputs = clip_inputs(take.video, take.audio, FaceConfig(detector="none"))
    assert inputs.mels.shape == (2, 64, 65)
    # Takes of an emotion are used in turn; the evaluation story starts at another one.
    assert recordings.clip(user, "training", 1, LINE, "happiness").video.name == "h02.avi"
    assert recordings.clip(user, "evaluation", 0, LINE, "happiness").video.name == "h02.avi"
    # An emotion the actor never recorded: a path that does not exist (the replay skips it).
    missing = recordings.clip(user, "training", 0, LINE, "anger")
    assert not missing.video.exists() and "no anger clip of actor DC" in missing.video.name
    assert recordings.source == f"savee:{savee.resolve()}"


def test_synthetic_recordings_are_rendered_once_and_cached(tmp_path: Path) -> None:
    recordings = SyntheticRecordings(tmp_path / "rec", SyntheticConfig(seed=3))
    (user,) = default_participants(1)
    take = recordings.clip(user, "training", 0, LINE, "surprise")
    assert take.audio is None and take.video.parent.name == "P1"
    assert "training-01-surprise" in take.video.name
    first = take.video.stat().st_mtime_ns
    assert recordings.clip(user, "training", 0, LINE, "surprise") == take
    assert take.video.stat().st_mtime_ns == first  # not written again
    assert not list(take.video.parent.glob(".*"))  # nothing half-written beside it
    assert recordings.source == str((tmp_path / "rec").resolve())


def test_a_dialogue_of_another_length_gets_its_own_clip(tmp_path: Path) -> None:
    """A story file with the built-in story's emotions but other durations must not be told
    with the built-in story's cached clips (their length and sound would be wrong)."""
    from affect.media import probe

    recordings = SyntheticRecordings(tmp_path / "rec", SyntheticConfig(seed=3))
    (user,) = default_participants(1)
    short = recordings.clip(user, "training", 0, Dialogue(LINE.text, "happiness", 1.0), "happiness")
    long = recordings.clip(user, "training", 0, Dialogue(LINE.text, "happiness", 2.0), "happiness")
    assert short.video != long.video
    assert probe(short.video).duration_s == pytest.approx(1.0, abs=0.1)
    assert probe(long.video).duration_s == pytest.approx(2.0, abs=0.1)
