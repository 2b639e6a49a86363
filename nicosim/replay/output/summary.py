"""The numbers of a story replay: the paper's measures and the loop's timing.

:func:`evaluation_summary` turns the participants' logs into the paper's measures: the
appropriateness of the faces on the evaluation story (participant and mean annotator),
before online training (the pre-trained actor, logged as ``baseline``) and after, and
Cohen's kappa between participant and mean annotator. :func:`mood_summary` measures how the
mood carries the user's history (mixed moods, the previous dialogue's share in the next).
:func:`timing_summary` gives, from the
per-stage seconds every row carries, the processing seconds per second of dialogue for each
stage and in total (``realtime_factor`` is dialogue seconds over processing seconds), and the
face latency (memory, mood, actor and render: everything after the clip's last window).

The figures go into ``summary.json`` through :func:`stored_figures`: rounded to
:data:`DIGITS` decimals, far finer than any difference a replay or a study resolves (one
rating in a thousand is 0.001), which drops the binary float's noise: ``0.6099999999999999``
is stored as ``0.61``, a difference of ``5.551115123125783e-17`` as ``0.0``. P-values keep
:data:`DIGITS` significant digits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from affect.emotions import EMOTIONS
from nicosim.replay.log import Baseline, DialogueRow

__all__ = [
    "DIGITS",
    "MIXED_AT",
    "STAGES",
    "cohen_kappa",
    "dominant_perceived",
    "evaluation_summary",
    "mean_annotator_votes",
    "mood_summary",
    "stored_figures",
    "timing_summary",
]

DIGITS = 6
"""Decimals of the figures ``summary.json`` stores (significant digits for p-values)."""

MIXED_AT = 0.9
"""A mood is *mixed* when no emotion holds more than this fraction of it."""


def stored_figures(value: Any, key: str = "") -> Any:
    """``value`` with every float rounded as ``summary.json`` stores it (see the module):
    :data:`DIGITS` decimals (``-0.0`` as ``0.0``), or :data:`DIGITS` significant digits under
    a key that ends in ``_p`` (a p-value); NaN, integers, strings and None unchanged."""
    if isinstance(value, Mapping):
        return {k: stored_figures(v, str(k)) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [stored_figures(v, key) for v in value]
    if isinstance(value, float) and math.isfinite(value):
        if key.endswith("_p"):
            return float(f"{value:.{DIGITS}g}")
        return round(value, DIGITS) + 0.0
    return value


def cohen_kappa(a: Sequence[bool], b: Sequence[bool]) -> float | None:
    """Cohen's kappa of two raters' yes/no votes on the same items.

    kappa = (p_o - p_e) / (1 - p_e), p_o the observed agreement, p_e the agreement expected
    by chance from each rater's own rate of "yes".

    Returns:
        kappa in [-1, 1], or None when it is undefined: no items, or chance agreement is 1
        (both raters gave one and the same answer to everything).

    Raises:
        ValueError: the sequences differ in length.
    """
    if len(a) != len(b):
        raise ValueError(f"kappa needs equal-length ratings, got {len(a)} and {len(b)}")
    n = len(a)
    # Integer counts keep "chance agreement is exactly 1" exact.
    agree = sum(bool(x) == bool(y) for x, y in zip(a, b, strict=True))
    ya, yb = sum(map(bool, a)), sum(map(bool, b))
    chance = ya * yb + (n - ya) * (n - yb)  # p_e * n^2
    if n == 0 or chance == n * n:
        return None
    return (agree * n - chance) / (n * n - chance)


def mean_annotator_votes(rows: Sequence[DialogueRow]) -> list[bool]:
    """The mean annotator's vote per row: appropriate when at least half the annotators say so.

    Rows without annotator ratings are left out.
    """
    means = (r.get("annotator_mean") for r in rows)
    return [float(m) >= 0.5 for m in means if m is not None]


def _rated(rows: Sequence[DialogueRow]) -> list[DialogueRow]:
    """Rows that both the participant and the annotators rated."""
    return [
        r
        for r in rows
        if r.get("participant_rating") is not None and r.get("annotator_mean") is not None
    ]


def _kappa(rows: Sequence[DialogueRow]) -> float | None:
    rated = _rated(rows)
    return cohen_kappa([bool(r["participant_rating"]) for r in rated], mean_annotator_votes(rated))


def _mean(values: Sequence[float | bool | None]) -> float | None:
    known = [float(v) for v in values if v is not None]
    return sum(known) / len(known) if known else None


def _participant(rows: Sequence[DialogueRow]) -> dict[str, Any]:
    ev = [r for r in rows if r["phase"] == "evaluation"]
    base: list[Baseline | dict[str, Any]] = [r.get("baseline") or {} for r in ev]
    train = [r for r in rows if r["phase"] == "training"]
    return {
        "evaluation_dialogues": len(ev),
        "skipped": sum(r["status"] != "ok" for r in rows),
        "appropriateness": _mean([r.get("participant_rating") for r in ev]),
        "annotator_appropriateness": _mean([r.get("annotator_mean") for r in ev]),
        "baseline_appropriateness": _mean([b.get("participant_rating") for b in base]),
        "baseline_annotator_appropriateness": _mean([b.get("annotator_mean") for b in base]),
        "kappa": _kappa(ev),
        "training_mean_reward": _mean([r.get("reward") for r in train]),
    }


def evaluation_summary(rows_by_participant: Mapping[str, Sequence[DialogueRow]]) -> dict[str, Any]:
    """The paper's measures per participant and overall, as plain JSON types.

    Appropriateness is the fraction of evaluation dialogues rated appropriate (participant
    ratings; ``annotator_*`` the mean annotator fraction); ``baseline_*`` the same for the
    pre-trained actor's face for the same mood. ``overall`` averages the participants (as
    the paper does), except ``kappa``, which pools every rated evaluation dialogue. A
    value is None where nothing was rated.

    Returns:
        ``{"participants": {pid: {...}}, "overall": {..., "participants": n,
        "improvement": trained - baseline}}``.
    """
    per = {pid: _participant(rows) for pid, rows in rows_by_participant.items()}
    keys = [k for k in next(iter(per.values()), {}) if k not in ("kappa", "skipped")]
    overall: dict[str, Any] = {k: _mean([p[k] for p in per.values()]) for k in keys}
    overall["evaluation_dialogues"] = sum(p["evaluation_dialogues"] for p in per.values())
    overall["skipped"] = sum(p["skipped"] for p in per.values())
    pooled = [r for rows in rows_by_participant.values() for r in rows]
    overall["kappa"] = _kappa([r for r in pooled if r["phase"] == "evaluation"])
    overall["participants"] = len(per)
    after, before = overall.get("appropriateness"), overall.get("baseline_appropriateness")
    overall["improvement"] = None if after is None or before is None else after - before
    return {"participants": per, "overall": overall}


def dominant_perceived(row: DialogueRow) -> int | None:
    """Index of the emotion most of a dialogue's windows were perceived as (ties: the first in
    :data:`~affect.emotions.EMOTIONS`), or None for a skipped dialogue."""
    if row["status"] != "ok" or not row["perceived"]:
        return None
    idx = [EMOTIONS.index(e) for e in row["perceived"]]
    return int(np.bincount(idx, minlength=len(EMOTIONS)).argmax())


def mood_summary(rows_by_participant: Mapping[str, Sequence[DialogueRow]]) -> dict[str, Any]:
    """How the mood carries the user's history, as plain JSON types (None: nothing to count).

    ``mixed_share``: the fraction of each participant's dialogues after their first whose mood
    is mixed (no emotion above :data:`MIXED_AT`). ``carry``: over consecutive dialogues whose
    perceived emotion (:func:`dominant_perceived`) changes, the mean share the previous
    dialogue's emotion keeps in the next dialogue's mood (``carry_pairs`` of them).
    ``largest_share_median``: the median of each mood's largest fraction.
    """
    mixed: list[bool] = []
    carry: list[float] = []
    largest: list[float] = []
    for rows in rows_by_participant.values():
        ok = [r for r in rows if r["status"] == "ok"]
        moods = [np.asarray(r["mood"], dtype=float) for r in ok]
        largest += [float(m.max()) for m in moods]
        mixed += [bool(m.max() <= MIXED_AT) for m in moods[1:]]
        for prev, nxt, mood in zip(ok, ok[1:], moods[1:], strict=False):
            a, b = dominant_perceived(prev), dominant_perceived(nxt)
            if a is not None and b is not None and a != b:
                carry.append(float(mood[a]))
    return {
        "mixed_share": _mean(mixed),
        "carry": _mean(carry),
        "carry_pairs": len(carry),
        "largest_share_median": float(np.median(largest)) if largest else None,
    }


STAGES = ("perception", "affect", "actor", "render", "reward", "learn")


def timing_summary(rows_by: Mapping[str, Sequence[DialogueRow]]) -> dict[str, Any]:
    """Per-stage processing seconds per dialogue second, the realtime factor, face latency."""
    rows = [r for rs in rows_by.values() for r in rs if r["status"] == "ok"]
    if not rows:
        return {"dialogues": 0}
    dialogue_s = float(sum(r["duration_s"] for r in rows))
    per_stage = {s: float(sum(r["seconds"].get(s, 0.0) for r in rows)) for s in STAGES}
    total = sum(per_stage.values())
    latency = np.array([r.get("face_latency_s") for r in rows], dtype=float)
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
