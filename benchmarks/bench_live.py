"""Live participant benchmark: from the end of an upload to NICO's new face, on the real server.

The server is the real command (``nicosim replay --live --port 0``, its own process, on
127.0.0.1). The recording is a 5 s WebM (VP8 video at 25 fps, 640x480, Opus audio), as a
browser's MediaRecorder writes it: the astronaut's face moving on a webcam frame
(scikit-image's public-domain NASA portrait) telling a sentence spoken by espeak-ng. For each
training dialogue this process uploads it (a plain HTTP client, as the page's ``fetch``), and
times from the moment the last byte of the body is sent until NICO's face (the PNG the page
shows) has arrived: the answer to the upload comes once the recording is decoded, perceived
(MCCNN), fed to the Perception GWR, the memory and the mood, and the actor's face is rendered
by MuJoCo; then one more request fetches the image, as the page does. Then it rates the face
(appropriate) and NICO learns before asking for the next dialogue.

Prints ONE JSON line: ``median_s``, ``p90_s``, ``first_s``, ``max_s`` over ``--uploads``
dialogues (default 8); ``server_median_s``, the median of each stage the server reports in
its ``Server-Timing`` header (``decode``, ``faces``: detection, crops and the sound's
windows, ``network``: the MCCNN, ``nico``: memory, mood, actor, MuJoCo's render until the face
is ready); the recording's length, the models (``--cache`` and the options that
built them: by default the tiny test models, which have the default networks' architecture
and size but are trained on 2 actors for one epoch, so their Perception GWR has few nodes),
the machine's load average and cpus.

    PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_live.py [--cache DIR] [--uploads N]
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import signal
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.support's makers

import numpy as np

from nicosim.cache import cache_root
from tests.support import speech, start_participant_page, write_webm

TINY = [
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
SECONDS = 5.0


def _story(path: Path, title: str, n: int) -> Path:
    text = f'format = 1\ntitle = "{title}"\n'
    for k in range(n):
        emotion = ("happiness", "sadness", "anger", "surprise")[k % 4]
        text += (
            f'\n[[dialogue]]\ntext = "Dialogue {k + 1}."\nemotion = "{emotion}"\nduration = 5.0\n'
        )
    path.write_text(text)
    return path


class Client:
    """One keep-alive connection to the page's server, as a browser holds."""

    def __init__(self, url: str) -> None:
        base, token = url.split("/p/", 1)
        host, port = base.removeprefix("http://").rsplit(":", 1)
        self.conn = http.client.HTTPConnection(host, int(port), timeout=600)
        self.prefix = f"/p/{token}"

    def get(self, path: str) -> bytes:
        self.conn.request("GET", self.prefix + path)
        r = self.conn.getresponse()
        body = r.read()
        if r.status != 200:
            raise SystemExit(f"GET {path}: {r.status} {body[:200]!r}")
        return body

    def state(self) -> dict[str, Any]:
        return dict(json.loads(self.get("/state")))

    def upload(self, step: int, body: bytes) -> tuple[float, dict[str, Any], dict[str, float]]:
        """Send the recording; the time its last byte left, the answer, and the server's
        ``Server-Timing`` (seconds by stage)."""
        self.conn.close()  # idle while the person spoke: the server closed it (keep-alive 5 s)
        self.conn.putrequest("POST", f"{self.prefix}/recording/{step}")
        self.conn.putheader("Content-Type", "video/webm")
        self.conn.putheader("Content-Length", str(len(body)))
        self.conn.endheaders()
        self.conn.send(body)
        sent = time.perf_counter()
        r = self.conn.getresponse()
        answer = json.loads(r.read())
        if r.status != 200:
            raise SystemExit(f"upload {step}: {r.status} {answer}")
        stages = {}
        for part in (r.getheader("Server-Timing") or "").split(","):
            name, _, dur = part.strip().partition(";dur=")
            if dur:
                stages[name] = float(dur) / 1000
        return sent, dict(answer), stages

    def preview(self, step: int, body: bytes) -> None:
        """Send the recording so far, as the page does while the person speaks."""
        self.conn.request(
            "POST", f"{self.prefix}/recording/{step}/preview", body, {"Content-Type": "video/webm"}
        )
        r = self.conn.getresponse()
        r.read()
        if r.status != 204:
            raise SystemExit(f"preview {step}: {r.status}")

    def answer(self, qid: str, given: str) -> None:
        payload = json.dumps({"question": qid, "answer": given})
        self.conn.request(
            "POST", self.prefix + "/answer", payload, {"Content-Type": "application/json"}
        )
        r = self.conn.getresponse()
        r.read()
        if r.status != 200:
            raise SystemExit(f"answer: {r.status}")


def _speak(side: Client, step: int, body: bytes) -> None:
    """The recording's 5 s, with the page's previews: every 0.5 s the recording so far is
    sent on another connection, unless the previous preview is still being answered."""
    ticks = int(SECONDS / 0.5)
    busy = threading.Event()

    def send(prefix: bytes) -> None:
        try:
            side.preview(step, prefix)
        finally:
            busy.clear()

    started = time.perf_counter()
    for k in range(1, ticks):
        time.sleep(max(0.0, started + 0.5 * k - time.perf_counter()))
        if not busy.is_set():
            busy.set()
            threading.Thread(target=send, args=(body[: len(body) * k // ticks],)).start()
    time.sleep(max(0.0, started + SECONDS - time.perf_counter()))


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--cache", type=Path, help="models cache (default $NICOSIM_CACHE, else ~/.cache/nicosim)"
    )
    p.add_argument("--uploads", type=int, default=8, help="timed dialogues (default 8)")
    p.add_argument(
        "--default-models", action="store_true", help="the default models, not the tiny ones"
    )
    p.add_argument(
        "--no-previews", action="store_true", help="upload only at the end (no page previews)"
    )
    args = p.parse_args()
    cache = args.cache or cache_root()
    with tempfile.TemporaryDirectory(prefix="bench-live-") as tmp:
        root = Path(tmp)
        voice = speech(root / "speech.wav")
        body = write_webm(root / "take.webm", SECONDS, sound=voice).read_bytes()
        models = [] if args.default_models else TINY
        cmd = [
            sys.executable,
            "-m",
            "nicosim.cli",
            "replay",
            "--live",
            "--out",
            str(root / "out"),
            "--port",
            "0",
            "--cache",
            str(cache),
            "--quiet",
            *models,
            "--training-story",
            str(_story(root / "t.toml", "Bench", args.uploads)),
            "--evaluation-story",
            str(_story(root / "e.toml", "Bench eval", 1)),
        ]
        proc, url = start_participant_page(cmd, timeout=1800)  # models may be built first
        try:
            client, side = Client(url), Client(url)
            latencies: list[float] = []
            stages: dict[str, list[float]] = {}
            for step in range(args.uploads):
                while (state := client.state())["status"] != "record":
                    time.sleep(0.05)
                assert state["record"]["step"] == step
                if not args.no_previews:
                    _speak(side, step, body)
                sent, answer, timing = client.upload(step, body)
                for name, value in timing.items():
                    stages.setdefault(name, []).append(value)
                question = answer["question"]["id"]
                face = client.get(f"/face/{question}")
                latencies.append(time.perf_counter() - sent)
                assert face.startswith(b"\x89PNG")
                client.answer(question, "yes")
            rows = [
                json.loads(x) for x in (root / "out" / "P1" / "log.jsonl").read_text().splitlines()
            ]
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait(30)
    windows = [r["windows"] for r in rows]
    result = {
        "benchmark": "live",
        "recording_s": SECONDS,
        "recording_bytes": len(body),
        "uploads": len(latencies),
        "previews": not args.no_previews,
        "median_s": round(statistics.median(latencies), 3),
        "p90_s": round(float(np.percentile(latencies, 90)), 3),
        "first_s": round(latencies[0], 3),
        "max_s": round(max(latencies), 3),
        "latencies_s": [round(x, 3) for x in latencies],
        "windows_per_recording": windows,
        "server_median_s": {k: round(statistics.median(v), 3) for k, v in stages.items()},
        "models": "default" if args.default_models else "tiny (" + " ".join(TINY) + ")",
        "cache": str(cache),
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "cpus": os.cpu_count(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
