"""What the tests share: tiny replays, small real media, NICO's reference drawing, the browser
and the servers. Tests import it by name (``from tests.support import tiny_args``); the
fixtures are in ``conftest.py``."""

from __future__ import annotations

import contextlib
import http.client
import json
import queue
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image, ImageDraw

from affect.data.synthetic import SyntheticConfig, render_clip
from affect.emotions import EMOTIONS
from affect.expression.layout import preset, wavelet_slice
from affect.media import write_mp4, write_wav

ROOT = Path(__file__).resolve().parents[1]
"""The repository's root."""

# --- The tiny models of the ``tiny_models`` fixture

TINY_MODEL_OPTIONS = [
    "--actors",
    "2",
    "--statements",
    "1",
    "--epochs-vision",
    "1",
    "--epochs-audio",
    "1",
    "--epochs-joint",
    "1",
    "--gwr-epochs",
    "3",
    "--expression-episodes",
    "40",
]
"""``nicosim replay`` options whose models are :func:`tiny_models`'s."""


def tiny_models_config() -> Any:
    """The :class:`~nicosim.cache.models.ModelsConfig` of :func:`tiny_models`."""
    from nicosim.cache.models import ModelsConfig

    return ModelsConfig(
        actors=2,
        statements=1,
        epochs_vision=1,
        epochs_audio=1,
        epochs_joint=1,
        gwr_epochs=3,
        expression_episodes=40,
    )


# --- The smallest real replay: tiny models, two participants, a 4-dialogue training story and a

TRAIN = [
    ("happiness", "I won the garden prize!"),
    ("anger", "They cut down my tree!"),
    ("sadness", "My old dog is very ill."),
    ("anger", "Nobody listens to us!"),
]
EVAL = [("sadness", "I miss my grandmother."), ("happiness", "We are going on holiday!")]


def write_story(path: Path, title: str, items: list[tuple[str, str]]) -> Path:
    """A story file of (emotion, text) dialogues of 5 s."""
    text = f'format = 1\ntitle = "{title}"\n'
    for emotion, line in items:
        text += f'\n[[dialogue]]\ntext = "{line}"\nemotion = "{emotion}"\nduration = 5.0\n'
    path.write_text(text)
    return path


def tiny_args(root: Path, cache: Path) -> list[str]:
    """``nicosim replay`` options for the tiny replay (stories written into ``root``)."""
    return [
        "--cache",
        str(cache),
        "--training-story",
        str(write_story(root / "train.toml", "Train", TRAIN)),
        "--evaluation-story",
        str(write_story(root / "eval.toml", "Eval", EVAL)),
        "--participants",
        "2",
        *TINY_MODEL_OPTIONS,
        "--updates-per-dialogue",
        "10",
        "--annotators",
        "4",
        "--quiet",
    ]


def kill_after(cmd: list[str], progress: Path, done: int) -> int:
    """Run the replay ``cmd`` in a process of its own, SIGKILL it (no chance to clean up:
    mid-dialogue, mid-write) once ``progress`` says ``done`` dialogues are saved; return how
    many were saved when it died."""
    import json
    import os
    import signal
    import subprocess
    import time

    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env=os.environ | {"PYTHONUNBUFFERED": "1"},
    )
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if progress.is_file() and json.loads(progress.read_text())["done"] >= done:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    saved: int = json.loads(progress.read_text())["done"]
    return saved


# --- Small real files for the perception tests, made by code (nothing is downloaded)

SMALL = SyntheticConfig(n_actors=2, duration_s=1.6, seed=7)
"""A tiny synthetic config: 1.6 s clips (40 frames, 3 windows)."""


def tone(seconds: float, rate: int = 48000, freq: float = 220.0, channels: int = 1) -> np.ndarray:
    """A sine tone, (samples,) or (samples, channels)."""
    t = np.arange(round(seconds * rate)) / rate
    y = (0.3 * np.sin(2 * np.pi * freq * t)).astype(np.float32)
    return y if channels == 1 else np.stack([y] * channels, axis=1)


def write_synthetic_clip(
    path: Path,
    emotion: str = "happiness",
    actor: int = 1,
    config: SyntheticConfig = SMALL,
    with_audio: bool = True,
) -> Path:
    """Render one synthetic actor clip to ``path`` (mp4 with or without its audio track)."""
    import soxr

    frames, audio16 = render_clip(config, actor, emotion, 2, 1, 1)
    audio = soxr.resample(audio16, 16000, 48000).astype(np.float32) if with_audio else None
    path.parent.mkdir(parents=True, exist_ok=True)
    write_mp4(path, frames, config.fps, audio, 48000)
    return path


def write_tone_wav(path: Path, seconds: float, rate: int = 48000, channels: int = 1) -> Path:
    """A wav of a tone."""
    write_wav(path, tone(seconds, rate, channels=channels), rate)
    return path


def write_avi(path: Path, frames: list[np.ndarray], fps: int = 25) -> Path:
    """A real AVI (MPEG-4 part 2 video, no audio), as SAVEE's video clips are."""
    import av

    path.parent.mkdir(parents=True, exist_ok=True)
    with av.open(str(path), mode="w", format="avi") as out:
        vs = out.add_stream("mpeg4", rate=fps)
        vs.width, vs.height, vs.pix_fmt = frames[0].shape[1], frames[0].shape[0], "yuv420p"
        for img in frames:
            out.mux(vs.encode(av.VideoFrame.from_ndarray(img, format="rgb24")))
        out.mux(vs.encode(None))
    return path


def face_frames(n: int = 24, size: int = 64, seed: int = 0) -> list[np.ndarray]:
    """``n`` framed noise frames (for ``detector=none``)."""
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, (size, size, 3), dtype=np.uint8) for _ in range(n)]


# --- NICO's face drawing done the documented way, with PIL itself: the reference of the tests


def draw_wavelet(image: Image.Image, ys: float, yo: float, xs: float, xo: float) -> None:
    """One wavelet into ``image`` as NICO's ``draw_wavelet(2, ys, yo, xs, xo, image)`` does."""
    length, (w, h) = 2, image.size
    dt = float(length) / w
    t = np.linspace(-length / 2 * xs + xo, (length - dt) / 2 * xs + xo, int(length / dt))
    f = 0.2
    y = (1.0 - 2.0 * (np.pi**2) * (f**2) * (t**2)) * np.exp(-(np.pi**2) * (f**2) * (t**2))
    y = y * ys + yo
    y = (y + 1) / 2 * h
    ImageDraw.Draw(image).line(list(zip(range(len(t)), y, strict=True)), fill=255)


def _wavelet(code: np.ndarray, name: str) -> tuple[float, float, float, float]:
    ys, yo, xs, xo = (float(v) for v in code[wavelet_slice(name)])
    return ys, yo, xs, xo


def device_images(code: np.ndarray) -> dict[str, Image.Image]:
    """The three bitmaps NICO's software sends: ``{"m": 8x16, "l": 8x8, "r": 8x8}`` images."""
    mouth = Image.new("L", (16, 8))
    draw_wavelet(mouth, *_wavelet(code, "upper_lip"))
    draw_wavelet(mouth, *_wavelet(code, "lower_lip"))
    left = Image.new("L", (8, 8))
    draw_wavelet(left, *_wavelet(code, "left_brow"))
    ys, yo, xs, xo = _wavelet(code, "right_brow")
    right = Image.new("L", (8, 8))
    draw_wavelet(right, -ys, -yo, xs, xo)
    return {"m": mouth.rotate(90, expand=1), "l": left.rotate(270), "r": right.rotate(90)}


def face_view(code: np.ndarray) -> dict[str, np.ndarray]:
    """The viewer's matrices, cut from NICO's ``sim_show_face`` image (18 x 24 pixels)."""
    images = device_images(code)
    face = Image.new("L", (24, 18))
    draw = ImageDraw.Draw(face)
    draw.ellipse((9, 2, 13, 6), fill=255)
    draw.ellipse((9, 11, 13, 15), fill=255)
    face.paste(images["l"], (0, 10))
    face.paste(images["r"], (0, 0))
    face = face.rotate(180)
    face.paste(images["m"], (0, 1))
    view = np.asarray(face.rotate(90, expand=1)) > 0
    assert view.shape == (24, 18)
    return {"left_brow": view[0:8, 0:8], "right_brow": view[0:8, 10:18], "mouth": view[16:24, 1:17]}


def raw_commands(code: np.ndarray) -> dict[str, tuple[str, str]]:
    """(command, reply) per display, as NICO's ``send_PIL`` builds them."""
    out = {}
    verbose = {"m": "mouth:", "l": "eyebrow l ", "r": "eyebrow r "}
    for disp, image in device_images(code).items():
        packed = np.packbits(np.asarray(image))
        hexes = "".join(f"{b:02X}" for b in packed)
        entries = "".join(
            f"{i} {hexes[2 * i : 2 * i + 2].lstrip('0') or '0'}" for i in range(len(packed))
        )
        out[disp] = (f"raw{disp}{hexes}", f"Displaying on {verbose[disp]}{entries} \r\n")
    return out


# --- Real media for the live participant's tests: a camera clip of a real face (scikit-image's

SIZE = (640, 480)
"""A webcam's frame (width, height)."""


def astronaut_frames(n: int, face: bool = True) -> list[np.ndarray]:
    """``n`` RGB frames of the astronaut's head and shoulders (face about 115 px), moving on a
    grey background along a small ellipse (a person never sits still); grey only without
    ``face``."""
    import cv2
    import skimage.data

    w, h = SIZE
    crop = skimage.data.astronaut()[0:300, 80:380]  # the head and shoulders
    crop = cv2.resize(crop, (400, 400), interpolation=cv2.INTER_AREA)
    frames = []
    for k in range(n):
        frame = np.full((h, w, 3), 96, np.uint8)
        if face:
            x = int(120 + 30 * np.sin(2 * np.pi * k / 25))
            y = int(40 + 10 * np.cos(2 * np.pi * k / 25))
            frame[y : y + 400, x : x + 400] = crop
        frames.append(frame)
    return frames


def write_y4m(path: Path, seconds: float = 1.0, fps: int = 25) -> Path:
    """The clip as a YUV4MPEG2 file (4:2:0), Chromium's ``--use-file-for-fake-video-capture``
    (it loops the file)."""
    import cv2

    w, h = SIZE
    with path.open("wb") as fh:
        fh.write(f"YUV4MPEG2 W{w} H{h} F{fps}:1 Ip A1:1 C420jpeg\n".encode())
        for frame in astronaut_frames(round(seconds * fps)):
            fh.write(b"FRAME\n" + cv2.cvtColor(frame, cv2.COLOR_RGB2YUV_I420).tobytes())
    return path


def speech(path: Path, text: str = "I won the garden prize, and I am so happy about it!") -> Path:
    """A wav of ``text`` spoken by espeak-ng (22.05 kHz mono)."""
    exe = shutil.which("espeak-ng")
    if exe is None:
        pytest.skip("no espeak-ng (scripts/setup.sh installs Debian's espeak-ng)")
    subprocess.run([exe, "-w", str(path), text], check=True, capture_output=True)
    return path


def write_webm(
    path: Path, seconds: float, *, face: bool = True, sound: Path | None = None, fps: int = 25
) -> Path:
    """A WebM recording (VP8 video, Opus audio from ``sound`` if given, else none)."""
    import av

    from affect.media import read_audio

    with av.open(str(path), mode="w", format="webm") as out:
        vs = out.add_stream("libvpx", rate=fps)
        vs.width, vs.height, vs.pix_fmt = *SIZE, "yuv420p"
        vs.bit_rate = 1_000_000
        vs.options = {"deadline": "realtime", "cpu-used": "8"}  # as a browser encodes live
        streams = [vs]
        if sound is not None:
            voice = read_audio(sound, 48000)
            n = round(seconds * 48000)
            voice = np.resize(voice, n).astype(np.float32)  # looped, as the fake microphone does
            aus = out.add_stream("libopus", rate=48000, layout="mono")
            streams.append(aus)
        for img in astronaut_frames(max(1, round(seconds * fps)), face):
            out.mux(vs.encode(av.VideoFrame.from_ndarray(img, format="rgb24")))
        out.mux(vs.encode(None))
        if sound is not None:
            frame = av.AudioFrame.from_ndarray(voice[None, :], format="flt", layout="mono")
            frame.sample_rate = 48000
            out.mux(aus.encode(frame))
            out.mux(aus.encode(None))
    return path


# --- Debian's Chromium, headless, driven by Playwright (no browser is downloaded)

CHROMIUM = Path("/usr/lib/chromium/chromium")
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ARTIFACTS = ROOT / "test-artifacts"


@contextlib.contextmanager
def chromium(*extra: str) -> Iterator[Any]:
    """A headless Chromium (Playwright's ``Browser``), with ``extra`` command-line flags."""
    if not CHROMIUM.is_file():
        pytest.skip(f"no Chromium at {CHROMIUM} (scripts/setup.sh installs Debian's chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=[*ARGS, *extra])
        try:
            yield browser
        finally:
            browser.close()


@contextlib.contextmanager
def screenshot_on_failure(page: Any, name: str) -> Iterator[None]:
    """Keep a screenshot of ``page`` in ``test-artifacts/NAME.png`` if the block fails."""
    try:
        yield
    except BaseException:
        ARTIFACTS.mkdir(exist_ok=True)
        with contextlib.suppress(Exception):
            page.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
        raise


# --- A real ``nicosim annotate`` server in its own process, on 127.0.0.1 and a free port


@dataclass
class Server:
    """A running server: its process, base URL, admin URL and the links it printed."""

    proc: subprocess.Popen[str]
    base: str
    admin: str
    links: dict[str, str] = field(default_factory=dict)
    """Annotator label -> token."""
    output: list[str] = field(default_factory=list)

    @property
    def port(self) -> int:
        return int(self.base.rsplit(":", 1)[1])

    def kill(self) -> None:
        """SIGKILL: no chance to clean up."""
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(10)


def _lines(proc: subprocess.Popen[str], into: queue.Queue[str]) -> None:
    assert proc.stdout is not None
    for line in proc.stdout:
        into.put(line.rstrip("\n"))


@contextlib.contextmanager
def annotate_server(out: Path, *args: str, timeout: float = 120.0) -> Iterator[Server]:
    """Start ``nicosim annotate OUT --port 0 ARGS``; stop it (SIGTERM) at the end."""
    cmd = [sys.executable, "-m", "nicosim.cli", "annotate", str(out), "--port", "0", "--quiet"]
    proc = subprocess.Popen(
        [*cmd, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=_lines, args=(proc, lines), daemon=True).start()
    server = None
    try:
        links, seen, admin = {}, [], ""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = lines.get(timeout=0.2)
            except queue.Empty:
                if proc.poll() is not None:
                    break
                continue
            seen.append(line)
            if m := re.fullmatch(r"(A\d+) (http://\S+)/a/(\S+)", line):
                links[m[1]] = m[3]
            elif line.startswith("admin"):
                admin = line.rsplit(" ", 1)[1]
            elif m := re.match(r"serving the study of .* on (http://\S+)", line):
                server = Server(proc, m[1], admin, links, seen)
                break
        if server is None:
            proc.kill()
            err = proc.stderr.read() if proc.stderr else ""
            raise AssertionError(f"the server did not start: {seen} {err}")
        yield server
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def start_participant_page(
    cmd: list[str], *, timeout: float = 120.0
) -> tuple[subprocess.Popen[str], str]:
    """Start ``cmd``, a replay that serves the participant's page (``--reward web`` or
    ``--live``); return its process and the page's link once it has printed it.

    Its error output goes to a temporary file (a pipe nobody reads could fill and block it).

    Raises:
        AssertionError: it stopped, or printed no link within ``timeout`` seconds (with what
            it said on its error output).
    """
    # The child keeps its own descriptor of the (unlinked) file once this one is closed.
    with tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err, text=True)
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=_lines, args=(proc, lines), daemon=True).start()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                line = lines.get(timeout=0.5)
            except queue.Empty:
                continue
            if m := re.match(r"the participant's page: (\S+)", line):
                return proc, m[1]
        stopped = proc.poll() is not None
        proc.kill()
        proc.wait()
        err.seek(0)
        said = err.read()[-2000:]
    what = "stopped before serving its page" if stopped else f"printed no link in {timeout:g} s"
    raise AssertionError(f"{' '.join(cmd[:6])} ...: {what}; its error output ends:\n{said}")


def request(
    base: str,
    method: str,
    path: str,
    body: bytes | str | dict[str, Any] | None = None,
    headers: dict[str, str] | None = None,
) -> tuple[int, dict[str, str], bytes]:
    """One raw HTTP request (``path`` sent as given, ``..`` and ``%2F`` included)."""
    host, port = base.removeprefix("http://").rsplit(":", 1)
    conn = http.client.HTTPConnection(host, int(port), timeout=30)
    hdrs = dict(headers or {})
    if isinstance(body, dict):
        body = json.dumps(body)
        hdrs.setdefault("Content-Type", "application/json")
    try:
        conn.request(method, path, body=body, headers=hdrs)
        r = conn.getresponse()
        return r.status, {k.lower(): v for k, v in r.getheaders()}, r.read()
    finally:
        conn.close()


# --- Hand-made log rows for the report and study tests


def log_row(
    pid: str, step: int, phase: str, clip: str = "/no/clip.mp4", **kw: Any
) -> dict[str, Any]:
    """One plausible ``log.jsonl`` row (a dict) for the report tests; keyword arguments override
    fields."""
    index = step if phase == "training" else step - 3
    emotion = EMOTIONS[step % len(EMOTIONS)]
    mood = np.random.default_rng(step).dirichlet(np.ones(len(EMOTIONS))).tolist()
    row: dict[str, Any] = {
        "participant": pid,
        "phase": phase,
        "index": index,
        "step": step,
        "text": f"Dialogue {step}: something {emotion} happened | today.",
        "portrayed": emotion,
        "expressed": emotion,
        "clip": clip,
        "duration_s": 1.0,
        "status": "ok",
        "error": None,
        "windows": 2,
        "perceived": [emotion, emotion],
        "memory": mood,
        "mood": mood,
        "valence": 0,
        "code": preset(emotion).tolist(),
        "shown": emotion,
        "face": f"faces/{step:03d}.png",
        "reward": 1.0 if phase == "training" else None,
        "participant_rating": True,
        "annotator_ratings": [True] * 7 + [False] * 3,
        "annotator_mean": 0.7,
        "baseline": None,
        "seconds": dict.fromkeys(
            ("perception", "affect", "actor", "render", "reward", "learn"), 0.01
        ),
        "face_latency_s": 0.05,
    }
    if phase == "evaluation":
        row["baseline"] = {
            "code": preset("neutral").tolist(),
            "shown": "neutral",
            "participant_rating": False,
            "annotator_mean": 0.2,
        }
    row.update(kw)
    return row


def log_story(pid: str) -> list[dict[str, Any]]:
    """3 training and 2 evaluation dialogues."""
    return [log_row(pid, s, "training" if s < 3 else "evaluation") for s in range(5)]
