"""The study's statistics: per-participant means, bootstrap intervals, paired tests.

The unit of analysis is the participant: a run's measure (the fraction of evaluation dialogues
rated appropriate) is averaged over the participant's seeds first, so seeds sharpen each
participant's estimate without counting as more people. Intervals are percentile bootstrap
intervals over participants (10 000 resamples, seeded: the same study gives the same
intervals). A condition is compared with ``full`` on the same participants: the paired
difference per participant, its bootstrap interval, and the Wilcoxon signed-rank test
(two-sided; p = 1 when every difference is zero); with the spread of the differences, the
participants an interval of ``± HALF_WIDTH`` would need (:func:`power`).

The figures are stored rounded (:func:`nicosim.replay.output.summary.stored_figures`: 6 decimals,
p-values 6 significant digits). A study of fewer than :data:`FEW_PARTICIPANTS` participants
says that its intervals and tests mean little (``warning``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from nicosim.replay.log import DialogueRow
from nicosim.replay.output.summary import (
    cohen_kappa,
    mean_annotator_votes,
    mood_summary,
    stored_figures,
)

__all__ = [
    "FEW_PARTICIPANTS",
    "MEASURES",
    "MOOD_L1",
    "bootstrap_ci",
    "face_statistics",
    "few_participants",
    "mood_statistics",
    "paired_test",
    "power",
    "run_measures",
    "study_statistics",
]

MEASURES = ("appropriateness", "annotator_appropriateness")
"""Participant's and mean annotator's appropriateness on the evaluation story."""

RESAMPLES = 10_000
HALF_WIDTH = 0.03
"""The interval half-width a study is sized for (:func:`power`)."""
FEW_PARTICIPANTS = 6
"""Below this many participants no paired difference can reach p < 0.05: the smallest
two-sided Wilcoxon signed-rank p of n differences is 2 / 2**n (0.0625 for 5, 1 for 1), and a
bootstrap interval resamples only those few values (:func:`few_participants`)."""


def few_participants(participants: int) -> str | None:
    """The warning a study of fewer than :data:`FEW_PARTICIPANTS` participants carries
    (None for a larger one)."""
    if participants >= FEW_PARTICIPANTS:
        return None
    return (
        f"{participants} participant{'s' * (participants != 1)}: the intervals and p-values "
        f"mean little below {FEW_PARTICIPANTS} (the smallest Wilcoxon p of {participants} "
        f"paired difference{'s' * (participants != 1)} is {2 / 2**participants:.3g}, so none "
        "can reach 0.05): read this study as a check that it runs, not as a result"
    )


def bootstrap_ci(values: Sequence[float], level: float = 0.95, seed: int = 0) -> list[float]:
    """Percentile bootstrap interval of the mean of ``values`` (one value: [v, v])."""
    x = np.asarray(values, dtype=float)
    if len(x) == 0:
        return [float("nan"), float("nan")]
    rng = np.random.default_rng(seed)
    means = x[rng.integers(len(x), size=(RESAMPLES, len(x)))].mean(axis=1)
    lo, hi = np.percentile(means, [100 * (1 - level) / 2, 100 * (1 + level) / 2])
    return [float(lo), float(hi)]


def power(differences: Sequence[float], half_width: float = HALF_WIDTH) -> dict[str, Any]:
    """The paired differences' standard deviation and the participants a 95 % interval of
    their mean no wider than ``± half_width`` needs at that spread (normal approximation,
    ``n = (1.96 sd / half_width)^2``); None for fewer than two differences."""
    d = np.asarray(differences, dtype=float)
    if len(d) < 2:
        return {"sd": None, "participants_for_half_width": None}
    sd = float(np.std(d, ddof=1))
    return {
        "sd": sd,
        "participants_for_half_width": {
            str(half_width): int(np.ceil((1.96 * sd / half_width) ** 2))
        },
    }


def paired_test(differences: Sequence[float]) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired differences (1.0 when all are zero)."""
    from scipy.stats import wilcoxon

    d = np.asarray(differences, dtype=float)
    if len(d) == 0 or not np.any(d != 0):
        return 1.0
    return float(wilcoxon(d, zero_method="wilcox", alternative="two-sided").pvalue)


def _mean(values: Sequence[float | None]) -> float | None:
    known = [float(v) for v in values if v is not None]
    return float(np.mean(known)) if known else None


def run_measures(rows: Sequence[DialogueRow]) -> dict[str, Any]:
    """One run's measures: appropriateness (participant, annotators), kappa, training ratings,
    and how far online learning moved the actor: ``actor_shift``, the RMS difference of the 16
    parameters between its evaluation faces and the pre-trained actor's for the same moods, and
    ``shown_changed``, the fraction of those faces that read as another emotion."""
    ev = [r for r in rows if r["phase"] == "evaluation"]
    rated = [
        r
        for r in ev
        if r.get("participant_rating") is not None and r.get("annotator_mean") is not None
    ]
    train = [r for r in rows if r["phase"] == "training"]
    pairs = [(r, b) for r in ev if r["status"] == "ok" and (b := r.get("baseline")) is not None]
    return {
        "actor_shift": _mean(
            [float(np.sqrt(np.mean(np.subtract(r["code"], b["code"]) ** 2))) for r, b in pairs]
        ),
        "shown_changed": _mean([float(r.get("shown") != b.get("shown")) for r, b in pairs]),
        "appropriateness": _mean([r.get("participant_rating") for r in ev]),
        "annotator_appropriateness": _mean([r.get("annotator_mean") for r in ev]),
        "kappa": cohen_kappa(
            [bool(r["participant_rating"]) for r in rated], mean_annotator_votes(rated)
        ),
        "training_ratings": [
            None if (v := r.get("participant_rating")) is None else float(v) for r in train
        ],
    }


def study_statistics(
    rows: Mapping[tuple[str, int, str], Sequence[DialogueRow]],
    conditions: Sequence[str],
    reference: str = "full",
) -> dict[str, Any]:
    """Per condition: means and intervals of each measure, the paired comparison with
    ``reference``, kappa's distribution over runs, and the learning curve; as JSON types,
    rounded as ``summary.json`` stores them, with the :func:`few_participants` warning."""
    runs = {k: run_measures(v) for k, v in rows.items()}
    pids = sorted({k[2] for k in rows}, key=lambda p: int(p[1:]))
    seeds = sorted({k[1] for k in rows})

    def per_participant(cond: str, measure: str) -> dict[str, float]:
        out = {}
        for pid in pids:
            m = _mean([runs[(cond, s, pid)][measure] for s in seeds if (cond, s, pid) in runs])
            if m is not None:
                out[pid] = m
        return out

    result: dict[str, Any] = {
        "participants": len(pids),
        "seeds": seeds,
        "warning": few_participants(len(pids)),
        "conditions": {},
    }
    for cond in conditions:
        entry: dict[str, Any] = {}
        for measure in MEASURES:
            pp = per_participant(cond, measure)
            vals = list(pp.values())
            entry[measure] = {
                "mean": _mean(vals),
                "ci95": bootstrap_ci(vals),
                "per_participant": pp,
            }
            if cond != reference and reference in conditions:
                ref = per_participant(reference, measure)
                common = [p for p in pp if p in ref]
                diff = [pp[p] - ref[p] for p in common]
                entry[measure]["vs_" + reference] = {
                    "difference": _mean(diff),
                    "ci95": bootstrap_ci(diff),
                    "wilcoxon_p": paired_test(diff),
                    "participants": len(common),
                    **power(diff),
                }
        kappas = [runs[k]["kappa"] for k in runs if k[0] == cond]
        known = [k for k in kappas if k is not None]
        entry["kappa"] = {
            "runs": kappas,
            "median": float(np.median(known)) if known else None,
            "quartiles": [float(q) for q in np.percentile(known, [25, 75])] if known else None,
            "undefined": len(kappas) - len(known),
        }
        for measure in ("actor_shift", "shown_changed"):
            vals = [runs[k][measure] for k in runs if k[0] == cond and runs[k][measure] is not None]
            entry[measure] = {"mean": _mean(vals), "ci95": bootstrap_ci(vals)}
        curves = [runs[k]["training_ratings"] for k in runs if k[0] == cond]
        length = max((len(c) for c in curves), default=0)
        curve = []
        for i in range(length):
            # Per participant first (over seeds), then the interval over participants.
            by_pid = []
            for pid in pids:
                v = _mean(
                    [
                        runs[(cond, s, pid)]["training_ratings"][i]
                        for s in seeds
                        if (cond, s, pid) in runs
                    ]
                )
                if v is not None:
                    by_pid.append(v)
            curve.append({"mean": _mean(by_pid), "ci95": bootstrap_ci(by_pid, seed=i)})
        entry["learning_curve"] = curve
        entry["mood"] = mood_statistics(rows, cond, reference)
        entry["faces"] = face_statistics(rows, cond)
        result["conditions"][cond] = entry
    return stored_figures(result)


MOOD_L1 = 0.1
"""Two moods of one dialogue *differ* when their L1 distance exceeds this."""


def mood_statistics(
    rows: Mapping[tuple[str, int, str], Sequence[DialogueRow]], cond: str, reference: str
) -> dict[str, Any]:
    """A condition's moods: :func:`~nicosim.replay.output.summary.mood_summary` over its runs and,
    for every dialogue both ran (same seed, participant and step, both perceived), the fraction
    whose mood differs from ``reference``'s by an L1 distance above :data:`MOOD_L1`."""
    mine = {(s, p): r for (c, s, p), r in rows.items() if c == cond}
    out = mood_summary({f"{s}/{p}": r for (s, p), r in mine.items()})
    differs: list[bool] = []
    for (s, p), own in mine.items():
        ref = {r["step"]: r for r in rows.get((reference, s, p), ()) if r["status"] == "ok"}
        for r in own:
            other = ref.get(r["step"])
            if r["status"] == "ok" and other is not None:
                gap = np.abs(np.subtract(r["mood"], other["mood"])).sum()
                differs.append(bool(gap > MOOD_L1))
    out[f"differs_from_{reference}"] = _mean(differs) if cond != reference else None
    return out


def face_statistics(
    rows: Mapping[tuple[str, int, str], Sequence[DialogueRow]], cond: str
) -> dict[str, Any]:
    """A condition's evaluation faces per portrayed emotion (all its runs' rated dialogues):
    how many, the participant's appropriateness, and the share of them that read as each
    emotion (the oracle's reading of the face, ``shown``). Where a condition loses
    appropriateness, this says for which emotions the user portrayed, and what NICO's faces
    looked like to the participant instead."""
    by: dict[str, list[DialogueRow]] = {}
    for (c, _, _), run in rows.items():
        if c != cond:
            continue
        for r in run:
            if r["phase"] == "evaluation" and r.get("participant_rating") is not None:
                by.setdefault(str(r["portrayed"]), []).append(r)
    out: dict[str, Any] = {}
    for emotion in sorted(by):
        rated = by[emotion]
        shown = [str(r.get("shown")) for r in rated]
        out[emotion] = {
            "dialogues": len(rated),
            "appropriateness": _mean([float(bool(r["participant_rating"])) for r in rated]),
            "read_as": {e: shown.count(e) / len(shown) for e in sorted(set(shown))},
        }
    return out
