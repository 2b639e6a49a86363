"""The face commands end to end: render, video, demo, golden; user errors are one line."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import av
import cv2
import numpy as np
import pytest

from affect.expression.layout import preset
from nicosim.cli import main
from nicosim.head import NicoHead

pytestmark = pytest.mark.render


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out, err = capsys.readouterr()
    return code, out, err


def _library_render(
    code: Sequence[float | str] | np.ndarray,
    camera: str = "front",
    neck: tuple[float, float] = (0.0, 0.0),
    size: tuple[int, int] = (320, 240),
) -> np.ndarray:
    """What the library renders for these settings (neck in radians), as RGB."""
    with NicoHead() as head:
        head.set_expression(np.asarray(code, dtype=np.float32))
        head.set_neck(*neck)
        return head.render(camera, *size)


def test_help_explains_the_face(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    out = capsys.readouterr().out
    assert exc.value.code == 0
    for word in ("LED", "wavelet", "render", "video", "demo", "examples"):
        assert word in out


def test_render_emotion_to_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "face.png"
    code, stdout, _ = run(
        ["render", "--emotion", "Happiness", "--size", "320x240", "--out", str(out)], capsys
    )
    assert code == 0 and "wrote" in stdout
    img = cv2.imread(str(out))
    assert img.shape == (240, 320, 3)
    # The picture is the happiness preset on the default view, not some other face.
    happy, neutral = _library_render(preset("happiness")), _library_render(preset("neutral"))
    np.testing.assert_array_equal(img[:, :, ::-1], happy)
    assert not np.array_equal(happy, neutral)


def test_render_code_camera_and_neck(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c.png"
    code16 = ["1", "0", "1", "0", "1", "0", "1", "0", "-1", "-.5", "1", "0", "-1", "-.5", "1", "0"]
    code, _, _ = run(
        [
            "render",
            "--code",
            *code16,
            "--camera",
            "three_quarter",
            "--neck",
            "20",
            "-10",
            "--size",
            "160x120",
            "--out",
            str(out),
        ],
        capsys,
    )
    img = cv2.imread(str(out))
    assert code == 0 and img.shape == (120, 160, 3)
    # Each option is the one the library was given: the code, the camera, pan and tilt in
    # degrees, in that order. Dropping any one of them gives another picture.
    pose = (math.radians(20), math.radians(-10))
    want = _library_render(code16, "three_quarter", pose, (160, 120))
    np.testing.assert_array_equal(img[:, :, ::-1], want)
    for other in (
        _library_render(preset("neutral"), "three_quarter", pose, (160, 120)),
        _library_render(code16, "front", pose, (160, 120)),
        _library_render(code16, "three_quarter", (0.0, 0.0), (160, 120)),
        _library_render(code16, "three_quarter", pose[::-1], (160, 120)),
    ):
        assert not np.array_equal(other, want)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--emotion", "joy"], "unknown emotion 'joy'; valid emotions: anger, happiness"),
        (["--code", *["0"] * 15, "nan"], "--code has non-finite values at lower_lip.x_offset"),
        (["--code", "2", *["0"] * 15], "--code: left_brow.y_stretch = 2 is outside [-1, 1]"),
        (["--camera", "nose"], "unknown camera 'nose'; valid cameras: front"),
        (["--size", "100000x480"], "image width 100000 must be an integer in [16, 4096]"),
        (["--size", "8x8"], "image width 8 must be an integer"),
        (["--neck", "0", "95"], "head_tilt"),
    ],
)
def test_render_user_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    out = tmp_path / "face.png"
    code, _, err = run(["render", *args, "--out", str(out)], capsys)
    assert code == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == [], "no partial output"


def test_unwritable_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    code, _, err = run(["render", "--out", str(blocker / "face.png")], capsys)
    assert code == 2 and "does not exist" in err and "Traceback" not in err
    code, _, err = run(["render", "--out", str(tmp_path)], capsys)
    assert code == 2 and "is a folder" in err


def test_wrong_code_length_is_argparse_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["render", "--code", "1", "2", "3", "--out", "x.png"])
    assert exc.value.code == 2
    assert "expected 16 arguments" in capsys.readouterr().err


def test_video_is_h264_with_the_right_length(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "faces.mp4"
    code, _, err = run(
        [
            "video",
            "--emotions",
            "anger,happiness",
            "--seconds-per",
            "0.4",
            "--fps",
            "25",
            "--size",
            "160x120",
            "--out",
            str(out),
        ],
        capsys,
    )
    assert code == 0, err
    with av.open(str(out)) as container:
        stream = container.streams.video[0]
        assert stream.codec_context.name == "h264"
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
    assert len(frames) == 20 and frames[0].shape == (120, 160, 3)
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 0.5, "the face changed"
    assert [p.name for p in tmp_path.iterdir()] == ["faces.mp4"], "no temporary files left"


def test_video_user_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "faces.mp4"
    for args, message in [
        (["--emotions", "anger,rage"], "unknown emotion 'rage'"),
        (["--emotions", ","], "at least one"),
        (["--size", "161x120"], "needs even frame sizes"),
        (["--seconds-per", "0"], "must be positive"),
    ]:
        code, _, err = run(["video", *args, "--out", str(out)], capsys)
        assert code == 2 and message in err, (args, err)
    code, _, err = run(["video", "--out", str(tmp_path / "faces.avi")], capsys)
    assert code == 2 and "must end in .mp4" in err
    assert list(tmp_path.iterdir()) == []


def test_demo_writes_gallery_video_and_index(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "demo"
    code, _stdout, err = run(
        ["demo", "--out", str(out), "--size", "160x120", "--seconds-per", "0.2"], capsys
    )
    assert code == 0, err
    index = (out / "index.md").read_text()
    for name in ("anger", "happiness", "sadness", "surprise", "neutral", "happiness_surprise"):
        assert (out / "faces" / f"{name}_front.png").is_file()
        assert (out / "faces" / f"{name}_leds.txt").read_text().count("#") > 10
        assert f"faces/{name}_front.png" in index
    assert cv2.imread(str(out / "gallery.png")).shape == (240, 480, 3)
    assert (out / "faces.mp4").stat().st_size > 1000


def test_golden_check_passes_and_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, _ = run(["golden"], capsys)
    assert code == 0 and stdout.count(" ok") == 7  # the gallery and the eye view
    refs = tmp_path / "refs"
    assert run(["golden", "--update", "--folder", str(refs)], capsys)[0] == 0
    img = cv2.imread(str(refs / "anger.png"))
    cv2.imwrite(str(refs / "anger.png"), 255 - img)
    code, stdout, _ = run(
        ["golden", "--folder", str(refs), "--diff-dir", str(tmp_path / "d")], capsys
    )
    assert code == 1 and "DIFFERS" in stdout
    assert (tmp_path / "d" / "anger_expected_actual_diff.png").is_file()


def test_console_script_runs_without_traceback(tmp_path: Path) -> None:
    exe = Path(sys.executable).with_name("nicosim")
    proc = subprocess.run(
        [str(exe), "render", "--emotion", "nope", "--out", str(tmp_path / "x.png")],
        capture_output=True,
        text=True,
        env={**os.environ},
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == (
        "nicosim render: error: unknown emotion 'nope'; valid emotions: "
        "anger, happiness, sadness, surprise, neutral"
    )
