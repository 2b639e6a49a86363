"""Story replay benchmark: the default ``nicosim replay`` on a fresh cache, then cached.

Prints ONE JSON line with

* ``first_run_s``: wall time of ``nicosim replay --out A --cache CACHE`` as a user's first run
  (on an empty cache: generating the synthetic actors, training the perception, the
  Perception GWR and the expression actor, rendering the participants' clips, then the
  replay); ``--cache DIR`` uses (and fills) that cache, and ``cache_was_empty`` says whether
  the first run started from nothing;
* ``cached_run_s``: wall time of the same command into a new output folder, models and the
  participants' recordings cached;
* ``realtime_factor``: seconds of dialogue over seconds of processing of the loop (perception,
  memory and mood, actor, render, rating, online learning), from the cached run's log rows;
  ``seconds_per_dialogue_second``: the same per stage and in total;
* ``face_latency_s``: mean, p95 and max time from the end of a dialogue's last window to the
  robot's new face (memory, mood, actor, render);
* ``appropriateness_before`` / ``appropriateness_after``: the evaluation story's
  appropriateness (participants' ratings, averaged over participants) of the pre-trained actor
  and of the actor after the 21 training dialogues; ``annotators_after``; ``kappa``.

Both runs are subprocesses with the project's defaults (6 participants, 2 workers).

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_replay.py [--cache DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def replay(out: Path, cache: Path, extra: list[str]) -> float:
    """Run the default replay; return its wall time."""
    cmd = [sys.executable, "-m", "nicosim.cli", "replay", "--out", str(out), "--cache", str(cache)]
    t = time.perf_counter()
    subprocess.run([*cmd, *extra], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", type=Path, help="the models cache (default: a fresh one)")
    parser.add_argument("--extra", nargs=argparse.REMAINDER, default=[], help="replay options")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    with tempfile.TemporaryDirectory(prefix="bench_replay_") as tmp:
        root = Path(tmp)
        cache = args.cache or root / "cache"
        empty = not cache.is_dir() or not any(cache.glob("perception-*"))
        first = replay(root / "first", cache, ["--quiet", *args.extra])
        cached = replay(root / "cached", cache, ["--quiet", *args.extra])
        summary: dict[str, Any] = json.loads((root / "cached" / "summary.json").read_text())
    timing, overall = summary["timing"], summary["evaluation"]["overall"]
    print(
        json.dumps(
            {
                "first_run_s": round(first, 1),
                "cache_was_empty": empty,
                "cached_run_s": round(cached, 1),
                "realtime_factor": timing["realtime_factor"],
                "seconds_per_dialogue_second": timing["seconds_per_dialogue_second"],
                "face_latency_s": timing["face_latency_s"],
                "dialogues": timing["dialogues"],
                "dialogue_seconds": timing["dialogue_seconds"],
                "appropriateness_before": overall["baseline_appropriateness"],
                "appropriateness_after": overall["appropriateness"],
                "annotators_after": overall["annotator_appropriateness"],
                "kappa": overall["kappa"],
                "load_average": os.getloadavg()[0],
                "cpus": os.cpu_count(),
                "machine": platform.machine(),
            }
        )
    )


if __name__ == "__main__":
    main()
