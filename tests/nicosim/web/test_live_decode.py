"""A live recording decoded as the perception needs it: a camera's frames, which arrive at
irregular times, resampled by their timestamps to 25 fps (the frame on screen at each tick)."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from nicosim.web.take import FPS, RecordingRefused, decode_recording

# (time in ms, grey level) of each frame a stalling camera delivered
SHOWN = [(0, 20), (100, 60), (130, 100), (400, 140), (1100, 180)]


def _vfr_webm(path: Path, seconds_of_sound: float) -> Path:
    """A WebM whose frames carry the times of ``SHOWN``, with a tone of the given length."""
    import av

    with av.open(str(path), mode="w", format="webm") as out:
        vs = out.add_stream("libvpx", rate=1000)
        vs.width, vs.height, vs.pix_fmt = 64, 48, "yuv420p"
        vs.codec_context.time_base = Fraction(1, 1000)
        vs.options = {"deadline": "realtime", "cpu-used": "8", "crf": "4", "b": "2M"}
        aus = out.add_stream("libopus", rate=48000, layout="mono")
        for ms, level in SHOWN:
            frame = av.VideoFrame.from_ndarray(np.full((48, 64, 3), level, np.uint8), "rgb24")
            frame.pts, frame.time_base = ms, Fraction(1, 1000)
            out.mux(vs.encode(frame))
        out.mux(vs.encode(None))
        t = np.arange(round(seconds_of_sound * 48000)) / 48000
        tone = (0.3 * np.sin(2 * np.pi * 220 * t)).astype(np.float32)[None, :]
        sound = av.AudioFrame.from_ndarray(tone, format="flt", layout="mono")
        sound.sample_rate = 48000
        out.mux(aus.encode(sound))
        out.mux(aus.encode(None))
    return path


def test_frames_are_resampled_by_their_times(tmp_path: Path) -> None:
    d = decode_recording(_vfr_webm(tmp_path / "vfr.webm", 1.6))
    assert d.source_frames == len(SHOWN)
    # The sound lasts longer than the last frame: the camera showed it until the end.
    assert len(d.frames) == int(d.seconds * FPS) and 1.6 <= d.seconds < 1.7
    levels = [round(float(f.mean())) for f in d.frames]
    for k, level in enumerate(levels):
        shown = [g for ms, g in SHOWN if ms <= 1000 * k / FPS + 1e-3][-1]
        assert abs(level - shown) <= 3, (k, level, shown)


def test_a_recording_shorter_than_a_second_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "short.webm"
    import av

    with av.open(str(path), mode="w", format="webm") as out:
        vs = out.add_stream("libvpx", rate=25)
        vs.width, vs.height, vs.pix_fmt = 64, 48, "yuv420p"
        aus = out.add_stream("libopus", rate=48000, layout="mono")
        for _ in range(10):
            out.mux(vs.encode(av.VideoFrame.from_ndarray(np.zeros((48, 64, 3), np.uint8), "rgb24")))
        out.mux(vs.encode(None))
        sound = av.AudioFrame.from_ndarray(
            np.zeros((1, 9600), np.float32), format="flt", layout="mono"
        )
        sound.sample_rate = 48000
        out.mux(aus.encode(sound))
        out.mux(aus.encode(None))
    with pytest.raises(RecordingRefused, match=r"short.webm: the recording is 0\.\d s long"):
        decode_recording(path)


def test_read_frames_at_resamples_holds_and_reads_a_file_still_being_written(
    tmp_path: Path,
) -> None:
    from affect.media import MediaError, decoder_threads, read_frames_at

    path = _vfr_webm(tmp_path / "vfr.webm", 1.6)
    video = read_frames_at(path, 25)
    assert np.allclose(video.times, [ms / 1000 for ms, _ in SHOWN])
    assert len(video.frames) == 28 and video.seconds == pytest.approx(1.14)  # 1.1 s + a tick
    held = video.held_until(1.6)
    assert len(held.frames) == 40 and held.frames[-1] is video.decoded[-1]
    assert video.held_until(1.0) is video  # never shortened
    with decoder_threads(1):  # the setting holds; the frames are the same
        one = read_frames_at(path, 25)
    assert all(np.array_equal(a, b) for a, b in zip(one.frames, video.frames, strict=True))
    body = path.read_bytes()
    cut = tmp_path / "cut.webm"
    cut.write_bytes(body[: len(body) * 2 // 3])
    part = read_frames_at(cut, 25, partial=True)  # no error: the frames whole so far
    assert 0 < len(part.decoded) < len(SHOWN)
    with pytest.raises(MediaError, match=r"vfr\.webm: the video holds no frame"):
        read_frames_at(path, 25, stop=lambda: True)  # stopped before the first frame
