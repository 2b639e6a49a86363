"""NICO's physical face: the driver against the firmware emulator on a real pseudo-terminal."""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import serial

from affect.expression.layout import PRESETS, preset
from nicosim.cli import main
from nicosim.display import ExpressionDisplay
from nicosim.robot import protocol
from nicosim.robot.emulator import FirmwareEmulator
from nicosim.robot.errors import FaceConnectionError, FaceReplyError
from nicosim.robot.face import NicoFace
from nicosim.robot.routing import (
    CALIBRATION,
    DEFAULT_PANELS,
    PanelMap,
    PanelRoute,
    calibration_variants,
    load_panels,
)
from nicosim.wavelet import LedFace, rasterize, rasterize_batch
from tests import support
from tests.support import ROOT

# The commands of the five presets, written from the protocol's rules (issue 13): the viewer's
# mouth turned 90 degrees clockwise into the 8-wide, 16-tall bitmap, each brow 90 degrees
# counter-clockwise, rows packed most-significant bit first, upper-case hex; order m, l, r.
PRESET_COMMANDS = {
    "anger": (
        "rawm28244442828181818181818282442828",
        "rawl100C020101010106",
        "rawr0402010101020408",
    ),
    "happiness": (
        "rawm10204040808080808080804040202010",
        "rawl1020408080804020",
        "rawr2040808080402010",
    ),
    "sadness": (
        "rawm40402010100808080808101020204080",
        "rawl1020408080804020",
        "rawr2040808080402010",
    ),
    "surprise": (
        "rawm28244442828181818181818282442828",
        "rawl1020408080804020",
        "rawr2040808080402010",
    ),
    "neutral": (
        "rawm40404040404040404040404040404040",
        "rawl1010101010101010",
        "rawr1010101010101010",
    ),
}
NEUTRAL_MOUTH_REPLY = (
    b"Displaying on mouth:0 401 402 403 404 405 406 407 408 409 4010 4011 4012 4013 4014 4015 40"
    b" \r\n"
)


@pytest.fixture
def emulator() -> Iterator[FirmwareEmulator]:
    with FirmwareEmulator() as emu:
        yield emu


def _face(emu: FirmwareEmulator, **kwargs: Any) -> NicoFace:
    """A driver for the emulator: no reset waits; a reply timeout that a busy machine's
    scheduling cannot reach (the tests of a silent board set their own)."""
    return NicoFace(emu.port, **{"boot_wait": 0, "reset_wait": 0, "reply_timeout": 5.0, **kwargs})


# -- the protocol's bytes ----------------------------------------------------------------------


def test_preset_commands_are_the_table() -> None:
    """The table agrees with NICO's own procedure (PIL drawing, rotations, packbits) and with
    the driver's bytes; the replies too."""
    for name, commands in PRESET_COMMANDS.items():
        bitmaps = DEFAULT_PANELS.to_device(rasterize(PRESETS[name]))
        reference = support.raw_commands(PRESETS[name])
        for display, command in zip("mlr", commands, strict=True):
            assert protocol.raw_command(display, bitmaps[display]).decode() == command
            assert reference[display][0] == command
            assert protocol.raw_reply(display, bitmaps[display]).decode() == reference[display][1]
    neutral = DEFAULT_PANELS.to_device(rasterize(preset("neutral")))["m"]
    assert protocol.raw_reply("m", neutral) == NEUTRAL_MOUTH_REPLY


def test_brow_reply_format() -> None:
    bitmap = np.zeros((8, 8), bool)
    bitmap[0, 0] = bitmap[7, 7] = True
    assert protocol.raw_command("r", bitmap) == b"rawr8000000000000001"
    assert (
        protocol.raw_reply("r", bitmap) == b"Displaying on eyebrow r 0 801 02 03 04 05 06 07 1 \r\n"
    )


def test_bytes_round_trip_for_random_codes() -> None:
    """code -> simulator matrices -> device bitmaps -> command bytes -> bitmaps -> matrices."""
    codes = np.random.default_rng(7).uniform(-1, 1, size=(1000, 16)).astype(np.float32)
    for i, (left, right, mouth) in enumerate(zip(*rasterize_batch(codes), strict=True)):
        face = LedFace(left, right, mouth)
        parsed = {}
        for display, bitmap in DEFAULT_PANELS.to_device(face).items():
            back = protocol.parse_raw(protocol.raw_command(display, bitmap))
            assert back is not None and back[0] == display
            parsed[display] = back[1]
        assert DEFAULT_PANELS.to_view(parsed) == face, i


# -- the round trip through the emulator ---------------------------------------------------


def test_presets_round_trip_at_115200_baud(emulator: FirmwareEmulator) -> None:
    """Paced at 115200 baud with the 4 ms framing: every preset arrives as the simulator's
    matrices, with the table's commands in the order m, l, r."""
    with _face(emulator) as face:
        for name, code in PRESETS.items():
            face.clear()
            start = len(emulator.updates)
            assert face.set_expression(code)
            assert emulator.view() == rasterize(code), name
            sent = tuple(u.command.decode() for u in list(emulator.updates)[start:])
            assert sent == PRESET_COMMANDS[name], name


def test_random_codes_round_trip() -> None:
    """1,000 random codes (an unpaced emulator with a 1 ms gap, to keep the test short)."""
    codes = np.random.default_rng(11).uniform(-1, 1, size=(1000, 16)).astype(np.float32)
    with FirmwareEmulator(baud=0, idle_gap=0.001) as emu, _face(emu) as face:
        for i, code in enumerate(codes):
            face.set_expression(code)
            assert emu.view() == rasterize(code), i


def test_only_changed_displays_are_sent(emulator: FirmwareEmulator) -> None:
    with _face(emulator) as face:
        code = preset("happiness")
        face.set_expression(code)
        before = emulator.commands
        assert not face.set_expression(code)
        assert emulator.commands == before, "an unchanged face sends nothing"
        code[8:16] = preset("sadness")[8:16]  # the lips only
        assert face.set_expression(code)
        assert emulator.commands == before + 1
        assert emulator.updates[-1].display == "m"
        assert face.leds == rasterize(code) == emulator.view()


def test_show_takes_matrices(emulator: FirmwareEmulator) -> None:
    with _face(emulator) as face:
        face.show(CALIBRATION.panels())
        assert emulator.view() == CALIBRATION
        with pytest.raises(ValueError, match=r"mouth: expected shape \(8, 16\)"):
            face.show({**CALIBRATION.panels(), "mouth": np.zeros((16, 8))})
        with pytest.raises(ValueError, match=r"lower_lip\.x_offset"):
            face.set_expression(np.r_[np.zeros(15), np.nan])


def test_emulator_shows_presets_by_name_and_clears(emulator: FirmwareEmulator) -> None:
    with _face(emulator) as face:  # the probe itself asks for "neutral"
        assert emulator.view() == rasterize(preset("neutral"))
        face.show_preset("anger")
        assert emulator.view() == rasterize(preset("anger"))
        face.clear()
        assert not any(m.any() for m in emulator.view().arrays())
        face.set_expression(preset("anger"))  # after a preset by name, the whole face is sent
        assert emulator.view() == rasterize(preset("anger"))


def test_both_faces_are_expression_displays(emulator: FirmwareEmulator) -> None:
    from nicosim.head import NicoHead

    with _face(emulator) as face, NicoHead() as head:
        for display in (head, face):
            assert isinstance(display, ExpressionDisplay)
            display.set_expression(preset("surprise"))
        assert head.leds == emulator.view()


# -- the emulator's line -----------------------------------------------------------------------


def test_emulator_frames_by_idle_gap_and_paces_the_line() -> None:
    """Bytes that arrive closer together than the idle gap are one command; the reply does
    not come before command and reply could have crossed the line."""
    with (
        FirmwareEmulator(idle_gap=0.2) as emu,
        serial.Serial(emu.port, 115200, timeout=2.0) as ser,
    ):
        start = time.monotonic()
        ser.write(b"neut")
        ser.write(b"ral")
        assert ser.read(len(protocol.PROBE_REPLY)) == protocol.PROBE_REPLY
        least = (7 + len(protocol.PROBE_REPLY)) * 10 / 115200 + 0.2
        assert time.monotonic() - start >= least
        ser.write(b"hello")
        assert ser.read_until(b"hello\r\n") == protocol.UNKNOWN_REPLY + b"hello\r\n"
    with FirmwareEmulator(idle_gap=0.0) as emu:
        full = np.ones((16, 8), bool)
        command, reply = protocol.raw_command("m", full), protocol.raw_reply("m", full)
        with serial.Serial(emu.port, 115200, timeout=2.0) as ser:
            start = time.monotonic()
            ser.write(command)
            assert ser.read(len(reply)) == reply
            assert time.monotonic() - start >= (len(command) + len(reply)) * 10 / 115200
        assert np.array_equal(emu.bitmaps()["m"], full)


def test_malformed_raw_commands_are_unknown(emulator: FirmwareEmulator) -> None:
    with serial.Serial(emulator.port, 115200, timeout=2.0) as ser:
        for bad in (b"rawm" + b"0" * 30, b"rawx" + b"0" * 16, b"rawl" + b"G" * 16):
            ser.write(bad)
            assert ser.read_until(bad + b"\r\n") == protocol.UNKNOWN_REPLY + bad + b"\r\n"
    assert not any(m.any() for m in emulator.bitmaps().values())


# -- failures and their outcomes ---------------------------------------------------------------


def test_a_wrong_reply_is_retried_after_a_reset(
    emulator: FirmwareEmulator, caplog: pytest.LogCaptureFixture
) -> None:
    with _face(emulator) as face:
        emulator.inject(b"Displaying on mouth:garbled\r\n")
        with caplog.at_level(logging.WARNING):
            face.set_expression(preset("happiness"))
        assert face.resets == 1
        assert emulator.view() == rasterize(preset("happiness"))
        assert "wrong reply" in caplog.text and emulator.port in caplog.text


def test_a_reset_mid_face_sends_the_whole_face_again(emulator: FirmwareEmulator) -> None:
    """A reset may blank the board: after one, displays sent before it are sent again."""
    with _face(emulator) as face:
        face.set_expression(preset("neutral"))
        emulator.inject(b"Displaying on eyebrow l garbled\r\n", after=1)  # m right, l wrong
        before = emulator.commands
        face.set_expression(preset("anger"))
        assert face.resets == 1
        assert emulator.commands - before == 5, "m, l (wrong reply), l, r, then m again"
        assert emulator.view() == rasterize(preset("anger"))


def test_wrong_replies_after_three_tries_name_the_port(emulator: FirmwareEmulator) -> None:
    with _face(emulator) as face:
        emulator.inject(b"nonsense\r\n", times=3)
        with pytest.raises(
            FaceReplyError, match=r"wrong reply b'nonsense\\r\\n'.*after 3 tries"
        ) as e:
            face.set_expression(preset("anger"))
        assert e.value.port == emulator.port and str(e.value).startswith(emulator.port)
        assert face.resets == 2


def test_a_silent_board(emulator: FirmwareEmulator) -> None:
    emulator.inject(None, times=3)
    with pytest.raises(FaceReplyError, match=r"no reply to b'neutral' after 3 tries"):
        _face(emulator, reply_timeout=0.2)
    with _face(emulator):  # the port was let go: the board answers again now
        assert emulator.view() == rasterize(preset("neutral"))


def test_a_firmware_that_does_not_know_the_command(emulator: FirmwareEmulator) -> None:
    with _face(emulator) as face:
        emulator.inject(protocol.UNKNOWN_REPLY + b"rawm...\r\n")
        with pytest.raises(FaceReplyError, match="does not know the command"):
            face.set_expression(preset("anger"))


def test_a_busy_port(emulator: FirmwareEmulator) -> None:
    with _face(emulator), pytest.raises(FaceConnectionError, match="in use by another process"):
        _face(emulator)


def test_no_such_port(tmp_path: Path) -> None:
    port = str(tmp_path / "ttyACM9")
    with pytest.raises(FaceConnectionError, match="no such port") as e:
        NicoFace(port, boot_wait=0)
    assert e.value.port == port


def test_no_face_found(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("nicosim.robot.face.find_face_ports", list)
    with pytest.raises(FaceConnectionError, match=r"no NICO face found.*'duino'"):
        NicoFace(boot_wait=0)


def test_the_port_vanishing_mid_session(emulator: FirmwareEmulator) -> None:
    face = _face(emulator)
    face.set_expression(preset("happiness"))
    emulator.close()  # the robot is unplugged
    with pytest.raises(FaceConnectionError, match="went away mid-session") as e:
        face.set_expression(preset("anger"))
    assert e.value.port == emulator.port
    with pytest.raises(FaceConnectionError, match="closed"):
        face.clear()
    face.close()


# -- panel files and calibration ---------------------------------------------------------------


def test_panel_file_swaps_the_brows(tmp_path: Path) -> None:
    path = tmp_path / "panels.toml"
    path.write_text('[left_brow]\ndisplay = "r"\n[right_brow]\ndisplay = "l"\n')
    panels = load_panels(path)
    assert panels.left_brow == PanelRoute("r", 90) and panels.mouth == DEFAULT_PANELS.mouth
    with FirmwareEmulator(panels=panels) as emu, _face(emu, panels=panels) as face:
        face.set_expression(preset("anger"))
        expected = rasterize(preset("anger"))
        assert emu.view() == expected
        assert np.array_equal(emu.bitmaps()["r"], np.rot90(expected.left_brow))
    again = tmp_path / "default.toml"
    again.write_text(DEFAULT_PANELS.to_toml())
    assert load_panels(again) == DEFAULT_PANELS


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[mouth]\ndisplay = "x"\n', r'\[mouth\] display = \'x\': expected "m", "l" or "r"'),
        ("[mouth]\nrotate = 45\n", r"\[mouth\] rotate = 45: expected 0, 90, 180 or 270"),
        ("[mouth]\nrotate = 0\n", r'\[mouth\] turns .* display "m"'),
        ('[left_brow]\ndisplay = "r"\n', r"\[right_brow\] display = 'r': \[left_brow\] shows"),
        ("[left_brow]\nmirror = 1\n", r"\[left_brow\] mirror = 1: expected true or false"),
        ("[left_brow]\nflip = true\n", r"\[left_brow\]: unknown key flip"),
        ("[nose]\n", r"unknown panel 'nose'"),
        ("[mouth\n", "is not valid TOML"),
    ],
)
def test_bad_panel_files_name_file_and_field(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "panels.toml"
    path.write_text(text)
    with pytest.raises(ValueError, match=message) as e:
        load_panels(path)
    assert str(path) in str(e.value)


def _dihedral(m: np.ndarray) -> list[np.ndarray]:
    return [np.rot90(x, k) for x in (m, m[:, ::-1]) for k in range(4)]


@pytest.mark.parametrize("name", ["left_brow", "right_brow", "mouth"])
def test_calibration_fixes_every_wrong_orientation(name: str) -> None:
    """For a robot whose display turns or mirrors bitmaps in any way, the variant that matches
    what the person sees gives the route that shows the panel right."""
    route = DEFAULT_PANELS.routes()[name]
    pattern = CALIBRATION.panels()[name]
    index = np.arange(pattern.size).reshape(pattern.shape)
    variants = calibration_variants(DEFAULT_PANELS)[name]
    robots = 0
    for k in range(4):  # the robot turns bitmap B into the view robot(B)
        for mirror in (False, True):

            def robot(b: np.ndarray, k: int = k, mirror: bool = mirror) -> np.ndarray:
                return np.rot90(b[:, ::-1] if mirror else b, k)

            seen = robot(route.to_device(pattern))
            if seen.shape != pattern.shape:
                continue
            robots += 1
            matches = [fix for image, fix in variants if np.array_equal(image, seen)]
            assert len(matches) == 1
            assert np.array_equal(robot(matches[0].apply(index)), index)
    assert robots == len(variants) == (8 if name != "mouth" else 4)
    assert len({v.tobytes() for v in _dihedral(pattern) if v.shape == pattern.shape}) == robots


def test_calibrate_on_the_emulator(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["face", "--emulate", "--calibrate"]) == 0
    out = capsys.readouterr().out
    assert "the robot's left brow (on your right as you face NICO): L" in out
    assert '(a) [mouth] display = "m", rotate = 270, mirror = false (right as it is)' in out
    assert PanelMap(**DEFAULT_PANELS.routes()).to_toml().strip() in out


# -- the command line --------------------------------------------------------------------------


def test_cli_shows_an_emotion_on_the_emulator(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["face", "--emulate", "--emotion", "happiness"]) == 0
    out = capsys.readouterr().out
    leds = rasterize(preset("happiness"))
    mouth = ["   " + "".join("#" if v else "." for v in row) for row in leds.mouth]
    assert out.count("\n".join(mouth)) == 2, "shown by the driver and held by the emulator"


def test_cli_errors_are_one_line(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["face", "--port", str(tmp_path / "nope"), "--emotion", "anger"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("nicosim face: error: ") and "no such port" in err
    assert "\n" not in err
    assert main(["face", "--port", str(tmp_path / "nope")]) == 2
    assert "say what to show" in capsys.readouterr().err


def test_cli_emulator_serves_until_interrupted() -> None:
    """``nicosim face --emulate`` prints its port; a driver in another process lights it and
    the emulator prints the face it holds."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "nicosim.cli", "face", "--emulate"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    lines: queue.Queue[str] = queue.Queue()
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()
        port = first.split()[4]
        assert port.startswith("/dev/pts/"), first
        threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()
        with NicoFace(port, boot_wait=0) as face:
            face.set_expression(preset("sadness"))
        mouth = "\n".join(
            "   " + "".join("#" if v else "." for v in row)
            for row in rasterize(preset("sadness")).mouth
        )
        text, deadline = "", time.monotonic() + 30
        while mouth not in text and time.monotonic() < deadline:
            with contextlib.suppress(queue.Empty):
                text += lines.get(timeout=1.0)
        assert mouth in text
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
