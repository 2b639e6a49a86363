"""What a finished replay writes across participants: figures, ``summary.json``, ``index.md``.

Also the timing figures of the loop, from the per-stage seconds every log row carries:
processing seconds per second of dialogue for each stage and in total (``realtime_factor`` is
dialogue seconds over processing seconds), and the face latency (memory, mood, actor and render,
everything after the clip's last window).
"""

from __future__ import annotations

import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from affect.expression.appropriateness import AppropriatenessOracle
from affect.io import write_json
from nicosim.replay import ReplayConfig
from nicosim.replay_models import Models
from nicosim.story import Story
from nicosim.users import SyntheticUser

__all__ = ["STAGES", "timing_summary", "write_outputs"]

STAGES = ("perception", "affect", "actor", "render", "reward", "learn")


def timing_summary(rows_by: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """Per-stage processing seconds per dialogue second, the realtime factor, face latency."""
    rows = [r for rs in rows_by.values() for r in rs if r["status"] == "ok"]
    if not rows:
        return {"dialogues": 0}
    dialogue_s = float(sum(r["duration_s"] for r in rows))
    per_stage = {s: float(sum(r["seconds"].get(s, 0.0) for r in rows)) for s in STAGES}
    total = sum(per_stage.values())
    latency = np.array([r["face_latency_s"] for r in rows])
    return {
        "dialogues": len(rows),
        "dialogue_seconds": round(dialogue_s, 1),
        "processing_seconds": round(total, 2),
        "seconds_per_dialogue_second": {s: round(v / dialogue_s, 4) for s, v in per_stage.items()}
        | {"total": round(total / dialogue_s, 4)},
        "realtime_factor": round(dialogue_s / total, 2) if total else None,
        "face_latency_s": {
            "mean": round(float(latency.mean()), 4),
            "p95": round(float(np.percentile(latency, 95)), 4),
            "max": round(float(latency.max()), 4),
        },
    }


def write_outputs(
    out: Path,
    rows_by: dict[str, list[dict[str, Any]]],
    users: list[SyntheticUser],
    stories: tuple[Story, Story],
    models: Models,
    cfg: ReplayConfig,
    oracle: AppropriatenessOracle,
    seconds: dict[str, float],
) -> Path:
    """Write the figures, ``summary.json`` and ``index.md``; print the headline; return the page."""
    from nicosim.replay_report import (
        evaluation_summary,
        plot_appropriateness,
        plot_mood_grid,
        write_summary_page,
    )

    summary = evaluation_summary(rows_by)
    timing = timing_summary(rows_by)
    kappa = summary.get("overall", {}).get("kappa")
    plot_appropriateness(rows_by, out / "appropriateness.png", kappa)
    plot_mood_grid(rows_by, out / "moods.png")
    extra = {
        "participants": {u.pid: f"actor {u.actor}: {u.profile.description}" for u in users},
        "stories": {s.title: f"{len(s)} dialogues, {s.seconds:.1f} s" for s in stories},
        "reward": cfg.reward,
        "seed": cfg.seed,
        "online learning": asdict(cfg.learner),
        "annotators": cfg.annotators,
        "models": {
            "perception": str(models.perception),
            "perception accuracy (held-out)": models.metrics,
            "perception GWR": str(models.perception_gwr),
            "pre-trained actor": str(models.agent),
        },
        "seconds": seconds,
        "timing": timing,
    }
    write_json(
        out / "summary.json",
        {
            "evaluation": summary,
            "timing": timing,
            "seconds": seconds,
            "oracle": oracle.to_json(),
            "config": asdict(cfg),
            "models": {k: str(v) for k, v in asdict(models).items()},
        },
    )
    page = write_summary_page(out, rows_by, summary, extra)
    overall = summary.get("overall", {})
    print(
        "evaluation appropriateness (participants): pre-trained "
        f"{overall.get('baseline_appropriateness')}, after online training "
        f"{overall.get('appropriateness')}; kappa {kappa}; realtime factor "
        f"{timing.get('realtime_factor')}",
        file=sys.stderr,
    )
    return page
