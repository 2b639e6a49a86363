"""RAVDESS and SAVEE readers on hand-named files in their layouts; CSV manifests of clips."""

from __future__ import annotations

from pathlib import Path

import pytest

from affect.data import read_dataset
from affect.data.ravdess import parse_name
from affect.data.savee import read_savee
from affect.emotions import Emotion
from affect.media import write_mp4, write_wav
from affect.perception.clip import clip_inputs
from affect.perception.face_crops import FaceConfig
from tests.support import face_frames, tone, write_avi

FRAMED = FaceConfig(detector="none")


def _mp4(path: Path, audio: bool = True) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_mp4(path, face_frames(24), 25.0, tone(1.0) if audio else None, 48000)


def _wav(path: Path, seconds: float = 1.0) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    write_wav(path, tone(seconds), 48000)


@pytest.fixture
def ravdess(tmp_path: Path) -> Path:
    a = tmp_path / "Actor_05"
    _mp4(a / "01-01-03-02-01-01-05.mp4")  # happy, audio-visual: kept
    _mp4(a / "02-01-03-02-01-01-05.mp4", audio=False)  # its video-only twin: left out
    _mp4(a / "02-01-04-01-02-01-05.mp4", audio=False)  # sad, video-only ...
    _wav(a / "03-01-04-01-02-01-05.wav")  # ... with its audio-only twin: kept as a pair
    _wav(a / "03-01-05-01-01-01-05.wav")  # angry audio-only, no video: left out
    _mp4(a / "01-01-02-01-01-01-05.mp4")  # calm: left out
    _mp4(a / "01-02-06-01-01-01-05.mp4")  # fearful song: left out
    _mp4(tmp_path / "Actor_06" / "01-01-08-01-01-02-06.mp4")  # surprised, actor 6: kept
    _mp4(a / "01-01-09-01-01-01-05.mp4")  # emotion 09 does not exist
    _mp4(a / "clip_final.mp4")  # not the convention
    (a / "notes.txt").write_text("not media")
    return tmp_path


def test_ravdess_name_fields() -> None:
    n = parse_name("03-01-05-02-01-02-24.wav")
    assert n is not None and (n.modality, n.emotion_code, n.intensity, n.actor) == (3, 5, 2, 24)
    assert parse_name("03-01-05-02-01-02.wav") is None
    assert parse_name("04-01-05-02-01-02-24.wav") is None  # no modality 04
    assert parse_name("01-01-05-03-01-02-24.mp4") is None  # no intensity 03


def test_ravdess_reader_keeps_the_five_emotions_and_counts_the_rest(ravdess: Path) -> None:
    index = read_dataset("ravdess", ravdess)
    got = {
        (i.video.name, i.audio.name if i.audio else None, i.emotion, i.actor) for i in index.items
    }
    assert got == {
        ("01-01-03-02-01-01-05.mp4", None, Emotion.HAPPINESS, "05"),
        ("02-01-04-01-02-01-05.mp4", "03-01-04-01-02-01-05.wav", Emotion.SADNESS, "05"),
        ("01-01-08-01-01-02-06.mp4", None, Emotion.SURPRISE, "06"),
    }
    assert index.skipped["calm (not one of the five emotions)"] == 1
    assert index.skipped["fearful (not one of the five emotions)"] == 1
    assert index.skipped["audio-only (no video)"] == 1
    assert index.skipped["video-only (no audio, or an audio-visual twin)"] == 1
    assert index.skipped["names not in the RAVDESS convention"] == 2
    assert {p.name for p in index.unparsed} == {"01-01-09-01-01-01-05.mp4", "clip_final.mp4"}
    assert index.actors == ["05", "06"]
    assert "3 clips of 2 actors" in index.summary()


def test_ravdess_video_only_clip_uses_its_separate_wav(ravdess: Path) -> None:
    index = read_dataset("ravdess", ravdess)
    item = next(i for i in index.items if i.audio is not None)
    ci = clip_inputs(item.video, item.audio, FRAMED)
    assert ci.faces.shape == (2, 3, 64, 64) and ci.mels.shape == (2, 64, 65)


@pytest.fixture
def savee(tmp_path: Path) -> Path:
    v, a = tmp_path / "AudioVisualClip", tmp_path / "AudioData"
    write_avi(v / "DC" / "h01.avi", face_frames(24))
    _wav(a / "DC" / "h01.wav")
    write_avi(v / "DC" / "sa12.avi", face_frames(24, seed=1))
    _wav(a / "DC" / "sa12.wav")
    write_avi(v / "JE" / "su03.avi", face_frames(24, seed=2))  # no wav: own (missing) track
    write_avi(v / "JE" / "d01.avi", face_frames(24))  # disgust: left out
    write_avi(v / "JE" / "f02.avi", face_frames(24))  # fear: left out
    write_avi(v / "JE" / "happy1.avi", face_frames(24))  # not the convention
    _wav(a / "JE" / "n05.wav")  # audio without a video
    return tmp_path


def test_savee_reader_pairs_video_and_audio(savee: Path) -> None:
    index = read_savee(savee)
    got = {
        (i.actor, i.video.name, i.audio.name if i.audio else None, i.emotion) for i in index.items
    }
    assert got == {
        ("DC", "h01.avi", "h01.wav", Emotion.HAPPINESS),
        ("DC", "sa12.avi", "sa12.wav", Emotion.SADNESS),
        ("JE", "su03.avi", None, Emotion.SURPRISE),
    }
    assert index.skipped["disgust (not one of the five emotions)"] == 1
    assert index.skipped["fear (not one of the five emotions)"] == 1
    assert index.skipped["names not in the SAVEE convention"] == 1
    assert index.skipped["audio without a video"] == 1


def test_savee_clips_run_through_the_front_end(savee: Path) -> None:
    from affect.media import MediaError

    items = {i.video.name: i for i in read_savee(savee).items}
    ci = clip_inputs(items["sa12.avi"].video, items["sa12.avi"].audio, FRAMED)
    assert ci.faces.shape == (2, 3, 64, 64) and ci.mels.shape == (2, 64, 65)
    with pytest.raises(MediaError, match=r"su03.avi: the video has no audio track"):
        clip_inputs(items["su03.avi"].video, None, FRAMED)


def test_missing_folders_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no such data folder"):
        read_dataset("ravdess", tmp_path / "nope")
    with pytest.raises(FileNotFoundError, match="no video folder"):
        read_dataset("savee", tmp_path)
    with pytest.raises(ValueError, match="unknown data set"):
        read_dataset("iemocap", tmp_path)


def test_actors_can_be_held_out(ravdess: Path) -> None:
    index = read_dataset("ravdess", ravdess)
    rest = index.without_actors(["06"])
    assert rest.actors == ["05"] and len(rest.items) == 2
    assert rest.skipped["excluded actor"] == 1
    assert rest.skipped["calm (not one of the five emotions)"] == 1  # the rest is kept
    assert "excluded actor" not in index.skipped  # the original is untouched
    with pytest.raises(ValueError, match=r"no actor 07 in ravdess \(its actors: 05, 06\)"):
        index.without_actors(["07"])


def _manifest(tmp_path: Path, text: str, files: tuple[str, ...] = ()) -> Path:
    for name in files:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_bytes(b"")
    path = tmp_path / "clips.csv"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_manifest_lists_your_own_clips(tmp_path: Path) -> None:
    """Issue 25: --data took only RAVDESS or SAVEE file names."""
    elsewhere = tmp_path / "elsewhere" / "sad.mp4"
    path = _manifest(
        tmp_path,
        "\ufeffClip, Emotion ,actor,audio\n"  # a spreadsheet's BOM, spaces and case
        "me/happy.mp4,happiness,me,\n"
        "\n"
        f'"me/angry, take 2.mp4",ANGER,me,me/angry.wav\n{elsewhere},sadness,anna,\n',
        ("me/happy.mp4", "me/angry, take 2.mp4", "me/angry.wav", "elsewhere/sad.mp4"),
    )
    index = read_dataset("manifest", path)
    assert index.actors == ["anna", "me"] and len(index.items) == 3
    by_name = {i.video.name: i for i in index.items}
    assert by_name["happy.mp4"].emotion is Emotion.HAPPINESS
    assert by_name["happy.mp4"].audio is None and by_name["happy.mp4"].actor == "me"
    assert by_name["angry, take 2.mp4"].audio == tmp_path / "me" / "angry.wav"
    assert by_name["sad.mp4"].video == elsewhere
    _mp4(tmp_path / "me" / "happy.mp4")  # a real clip: the front-end takes it as listed
    ci = clip_inputs(by_name["happy.mp4"].video, by_name["happy.mp4"].audio, FRAMED)
    assert ci.faces.shape[0] == ci.mels.shape[0] > 0


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty; expected a header row clip,emotion,actor,audio"),
        ("clip,emotion\n", "line 1: no column 'actor' in the header"),
        ("clip,emotion,actor,mood\n", "line 1: unknown column 'mood'"),
        ("clip,emotion,actor\n", "a header and no clips"),
        ("clip,emotion,actor\na.mp4,happiness\n", "line 2: 2 fields, expected 3"),
        ("clip,emotion,actor\n\na.mp4,joy,me\n", "line 3, emotion: 'joy' is not one of anger"),
        ("clip,emotion,actor\na.mp4,happiness,\n", "line 2, actor: empty"),
        ("clip,emotion,actor\nnone.mp4,happiness,me\n", "line 2, clip: no such file"),
        ("clip,emotion,actor,audio\na.mp4,anger,me,no.wav\n", "line 2, audio: no such file"),
        ("clip,emotion,actor\na.mp4,anger,me\na.mp4,sadness,me\n", "listed on line 2 too"),
    ],
)
def test_a_bad_manifest_names_the_file_the_line_and_the_field(
    tmp_path: Path, text: str, message: str
) -> None:
    path = _manifest(tmp_path, text, ("a.mp4",))
    with pytest.raises(ValueError) as info:
        read_dataset("manifest", path)
    assert str(path) in str(info.value) and message in str(info.value)


def test_replay_and_train_take_a_manifest_and_refuse_a_bad_one_before_anything(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from nicosim.cli import main
    from nicosim.replay.config import ReplayConfig
    from nicosim.replay.plan import plan_replay

    # Every emotion for every actor: a participant without one the stories need is refused.
    pairs = [(a, e.label) for a in ("a1", "a2", "a3") for e in Emotion]
    rows = "".join(f"{a}/{e}.mp4,{e},{a}\n" for a, e in pairs)
    files = tuple(r.split(",")[0] for r in rows.splitlines())
    path = _manifest(tmp_path, "clip,emotion,actor\n" + rows, files)
    config = ReplayConfig.from_options({"data": path, "participants": 1})
    assert config.dataset == "manifest"  # a .csv --data is a manifest
    assert [u.actor for u in plan_replay(config).users] == ["a3"]  # the last actor
    bad = _manifest(tmp_path / "bad", "clip,emotion,actor\nx.mp4,joy,me\n", ("x.mp4",))
    commands = (["replay", "--participants", "1"], ["train", "perception"], ["tune", "perception"])
    for command in commands:
        out = tmp_path / "out"
        assert main([*command, "--data", str(bad), "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert f"{bad}: line 2, emotion: 'joy' is not one of" in err, err
        assert "Traceback" not in err and not out.exists()
