"""Raters benchmark: real people's load on ``nicosim annotate``, with the raters beside it.

The server is the real command (``nicosim annotate COPY --port 0``, its own process, on
127.0.0.1); the raters are async HTTP clients (aiohttp, one connection each, as browsers have)
in this process, on the same machine. Prints ONE JSON line with

* ``pace_p50_ms`` / ``pace_p99_ms``: latency of a rating (from sending it to the answer, which
  comes after its commit) with 50 raters each rating at a person's pace, one rating every 2 s,
  for ``--pace-seconds`` (default 60); ``pace_ratings``: how many;
* ``peak_ratings_per_s``: ratings stored per second with 50 raters submitting back to back
  for ``--peak-seconds`` (default 10); ``peak_p99_ms`` their latency;
* ``page_render_ms``: ``p50`` and ``max`` over ``--pages`` (default 10) loads, each in a fresh
  Chromium context (nothing cached), of an annotator's page, from the navigation until the
  trial is on screen with its recording's first frame (``body[data-ready=trial]``);
* ``lost`` / ``duplicated``: acknowledged ratings missing from the database, and ratings
  stored twice, after both runs (both must be 0);
* ``load_average``, ``cpus``: the machine while it ran (others may share it).

The study is made from ``--replay OUT`` (a finished replay, copied first), else from a tiny
replay made here (1 participant, the built-in stories, tiny models in ``--cache``).

    .venv/bin/python benchmarks/bench_raters.py [--replay OUT] [--cache DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks.loadgen

import numpy as np

from benchmarks.loadgen import Acked, run_raters
from nicosim.web.study import Study
from nicosim.web.tokens import token_hash

CHROMIUM = "/usr/lib/chromium/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
TINY = [
    "--participants",
    "1",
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
    "--updates-per-dialogue",
    "10",
    "--no-video",
    "--quiet",
]


def tiny_replay(out: Path, cache: Path) -> None:
    cmd = [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(out), "--cache", str(cache)]
    subprocess.run([*cmd, *TINY], check=True, stdout=subprocess.DEVNULL)


def start_server(out: Path) -> tuple[subprocess.Popen[str], str]:
    cmd = [sys.executable, "-m", "nicosim.cli", "annotate", str(out), "--port", "0", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert proc.stdout is not None
    for line in proc.stdout:
        if m := re.match(r"serving the study of .* on (http://\S+)", line):
            return proc, m[1]
    raise RuntimeError("nicosim annotate did not start")


def check_database(out: Path, acked: list[Acked]) -> tuple[int, int]:
    """(acknowledged ratings missing, ratings stored more than once)."""
    study = Study.open(out)
    ids = {a.token_hash: a.id for a in study.store.annotators()}
    stored = {(r.annotator, r.position): r for r in study.store.ratings()}
    lost = sum(
        (ids[token_hash(a.token)], a.position) not in stored
        or stored[(ids[token_hash(a.token)], a.position)].response != a.response
        for a in acked
    )
    study.close()
    with sqlite3.connect(out / "study" / "study.sqlite") as conn:
        twice = conn.execute(
            "SELECT COUNT(*) FROM (SELECT annotator, trial FROM ratings "
            "GROUP BY annotator, trial HAVING COUNT(*) > 1)"
        ).fetchone()[0]
    return lost, int(twice)


def rate_first(base: str, token: str) -> None:
    body = {"position": 1, "response": "appropriate", "emotion": "neutral", "rt_ms": 1000}
    request = urllib.request.Request(
        f"{base}/a/{token}/rating",
        json.dumps(body).encode(),
        {"Content-Type": "application/json"},
    )
    with urllib.request.urlopen(request, timeout=30) as r:
        assert json.loads(r.read())["outcome"] == "stored"


def page_render_ms(base: str, token: str, loads: int) -> dict[str, float]:
    from playwright.sync_api import sync_playwright

    url = f"{base}/a/{token}"
    times = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            for _ in range(loads):
                context = browser.new_context()
                page = context.new_page()
                t = time.perf_counter()
                page.goto(url)
                page.wait_for_selector("body[data-ready=trial]", timeout=30000)
                times.append((time.perf_counter() - t) * 1000)
                context.close()
        finally:
            browser.close()
    return {"p50": round(statistics.median(times), 1), "max": round(max(times), 1)}


def percentile_ms(latencies: list[float], q: float) -> float | None:
    return round(float(np.percentile(np.array(latencies) * 1000, q)), 1) if latencies else None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replay", type=Path, help="a finished replay (default: a tiny one)")
    parser.add_argument("--cache", type=Path, help="models cache for the tiny replay")
    parser.add_argument("--raters", type=int, default=50)
    parser.add_argument("--pace-seconds", type=float, default=60.0)
    parser.add_argument("--peak-seconds", type=float, default=10.0)
    parser.add_argument("--pages", type=int, default=10)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    with tempfile.TemporaryDirectory(prefix="bench_raters_") as tmp:
        root = Path(tmp)
        out = root / "out"
        if args.replay is not None:
            shutil.copytree(args.replay, out, ignore=shutil.ignore_patterns("study", ".study*"))
        else:
            tiny_replay(out, args.cache or root / "cache")
        study, _ = Study.open_or_create(out, progress=False)
        per = len(study.trials)
        pace_n = args.raters * (int(args.pace_seconds / 2.0) // per + 2)
        tokens = [t for _, t in study.invite(pace_n + 2000 + 1)]
        study.close()
        pace, peak, page_token = tokens[:pace_n], tokens[pace_n:-1], tokens[-1]
        proc, base = start_server(out)
        try:
            paced = run_raters(
                base, pace, raters=args.raters, pace_s=2.0, seconds=args.pace_seconds
            )
            fast = run_raters(base, peak, raters=args.raters, seconds=args.peak_seconds)
            rate_first(base, page_token)  # a started annotator's page shows the next trial
            pages = page_render_ms(base, page_token, args.pages)
        finally:
            proc.terminate()
            proc.wait(30)
        lost, twice = check_database(out, paced.acked + fast.acked)
    peak_stored = fast.statuses.get("200 stored", 0)
    result: dict[str, Any] = {
        "raters": args.raters,
        "pace_p50_ms": percentile_ms(paced.latencies_s, 50),
        "pace_p99_ms": percentile_ms(paced.latencies_s, 99),
        "pace_ratings": len(paced.latencies_s),
        "pace_statuses": paced.statuses,
        "peak_ratings_per_s": round(peak_stored / fast.seconds, 1),
        "peak_p99_ms": percentile_ms(fast.latencies_s, 99),
        "peak_statuses": fast.statuses,
        "page_render_ms": pages,
        "lost": lost,
        "duplicated": twice,
        "trials_per_annotator": per,
        "load_average": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
