"""The paper's measures from real annotators' ratings, beside the simulated ones.

Only annotators who rated every trial and passed the attention checks (the exclusion rule of
:mod:`nicosim.web.study`) count; the others are listed with the reason. From them:
appropriateness per participant (the fraction of annotators who found NICO's face
appropriate, averaged over the participant's evaluation dialogues; for the online-trained
and for the pre-trained actor), Cohen's kappa between each participant's own ratings and the
mean real annotator (appropriate when at least half say so; on the online-trained faces, as
the paper's figure and the simulated kappa), Fleiss' kappa among the annotators (every
interaction trial), and how often the annotators' reading of the person's emotion agrees with
the emotion the participant meant to show (and with the one their clip shows).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nicosim.replay.output.summary import cohen_kappa
from nicosim.web.stimuli import ACTORS, evaluation_interactions, stimulus_name
from nicosim.web.store import StoredRating
from nicosim.web.study import Study, check_passed

__all__ = ["AnnotatorStatus", "annotator_status", "fleiss_kappa", "real_ratings", "results_of"]

EXCLUSION_RULE = (
    "an annotator counts when they rated every trial and answered at most {max_failed} of "
    "the {checks} attention checks otherwise than instructed (response and emotion)"
)


@dataclass(frozen=True)
class AnnotatorStatus:
    """Where one annotator stands."""

    label: str
    done: int
    total: int
    checks_done: int
    checks_failed: int
    exclusion: str | None
    """Why they are left out of the results, or None when they count."""


def annotator_status(study: Study) -> list[AnnotatorStatus]:
    """Progress, attention checks and inclusion of every invited annotator."""
    checks = [t for t in study.trials.values() if t.kind == "attention"]
    out = []
    by = _by_annotator(study.store.ratings())
    for a in study.store.annotators():
        mine = by.get(a.id, {})
        answered = [(t, mine[t.id]) for t in checks if t.id in mine]
        failed = sum(not check_passed(t, r) for t, r in answered)
        total = len(study.trials)
        reason = None
        if failed > study.config.max_failed_checks:
            reason = f"failed {failed} of {len(checks)} attention checks"
        elif len(mine) < total:
            reason = f"incomplete: {len(mine)} of {total} trials"
        out.append(AnnotatorStatus(a.label, len(mine), total, len(answered), failed, reason))
    return out


def _by_annotator(ratings: Sequence[StoredRating]) -> dict[int, dict[int, StoredRating]]:
    by: dict[int, dict[int, StoredRating]] = {}
    for r in ratings:
        by.setdefault(r.annotator, {})[r.trial] = r
    return by


def fleiss_kappa(counts: Sequence[Sequence[int]]) -> float | None:
    """Fleiss' kappa of items rated by the same number of raters into categories.

    Args:
        counts: per item, how many raters chose each category.

    Returns:
        kappa, or None when undefined (no items, fewer than two raters, or every rating in
        one category).

    Raises:
        ValueError: items rated by different numbers of raters.
    """
    if not counts:
        return None
    n = sum(counts[0])
    if any(sum(c) != n for c in counts):
        raise ValueError("Fleiss' kappa needs the same number of raters for every item")
    if n < 2:
        return None
    items = len(counts)
    p_bar = sum((sum(x * x for x in c) - n) / (n * (n - 1)) for c in counts) / items
    share = [sum(c[j] for c in counts) / (items * n) for j in range(len(counts[0]))]
    p_e = sum(p * p for p in share)
    if p_e >= 1.0:
        return None
    return (p_bar - p_e) / (1.0 - p_e)


def _mean(values: Sequence[float | None]) -> float | None:
    known = [float(v) for v in values if v is not None]
    return sum(known) / len(known) if known else None


def real_ratings(study: Study) -> dict[str, Any]:
    """The measures from the stored ratings (JSON types; None where nothing is known)."""
    status = annotator_status(study)
    labels = {a.id: a.label for a in study.store.annotators()}
    included = {i for i, label in labels.items() if _included(status, label)}
    by = _by_annotator([r for r in study.store.ratings() if r.annotator in included])
    trials = {t.stimulus: t for t in study.trials.values() if t.kind == "interaction"}
    votes: dict[str, list[bool]] = {}
    agree_intended, agree_expressed = [], []
    for name, t in trials.items():
        mine = [by[a][t.id] for a in sorted(by) if t.id in by[a]]
        votes[name] = [r.response == "appropriate" for r in mine]
        agree_intended += [r.emotion == t.info["intended"] for r in mine]
        agree_expressed += [r.emotion == t.info["expressed"] for r in mine]
    fraction = {k: (sum(v) / len(v) if v else None) for k, v in votes.items()}
    per: dict[str, Any] = {}
    pooled: tuple[list[bool], list[bool]] = ([], [])
    for inter in evaluation_interactions(study.out):
        p = per.setdefault(inter.participant, {"_online": [], "_pretrained": [], "_pairs": []})
        for actor in ACTORS:
            f = fraction.get(stimulus_name(inter.participant, inter.index, actor))
            p[f"_{actor}"].append(f)
        own = inter.participant_ratings["online"]
        f = fraction.get(stimulus_name(inter.participant, inter.index, "online"))
        if own is not None and f is not None:
            p["_pairs"].append((bool(own), f >= 0.5))
    participants = {}
    for pid, p in per.items():
        pairs = p["_pairs"]
        pooled[0].extend(a for a, _ in pairs)
        pooled[1].extend(b for _, b in pairs)
        participants[pid] = {
            "appropriateness": _mean(p["_online"]),
            "baseline_appropriateness": _mean(p["_pretrained"]),
            "kappa": cohen_kappa([a for a, _ in pairs], [b for _, b in pairs]),
        }
    complete = [v for v in votes.values() if v]
    counts = [[sum(v), len(v) - sum(v)] for v in complete]
    fleiss = fleiss_kappa(counts) if counts and len({len(v) for v in complete}) == 1 else None
    checks = sum(t.kind == "attention" for t in study.trials.values())
    return {
        "annotators": {
            "invited": len(status),
            "included": sorted(labels[i] for i in included),
            "excluded": {s.label: s.exclusion for s in status if s.exclusion is not None},
        },
        "exclusion_rule": EXCLUSION_RULE.format(
            max_failed=study.config.max_failed_checks, checks=checks
        ),
        "attention_checks": {
            s.label: {"answered": s.checks_done, "failed": s.checks_failed} for s in status
        },
        "participants": participants,
        "overall": {
            "appropriateness": _mean([v["appropriateness"] for v in participants.values()]),
            "baseline_appropriateness": _mean(
                [v["baseline_appropriateness"] for v in participants.values()]
            ),
            "kappa": cohen_kappa(*pooled),
            "fleiss_kappa": fleiss,
            "emotion_agreement_intended": _mean(list(map(float, agree_intended))),
            "emotion_agreement_expressed": _mean(list(map(float, agree_expressed))),
        },
        "trials": {k: {"appropriate": fraction[k], "votes": len(v)} for k, v in votes.items()},
    }


def _included(status: Sequence[AnnotatorStatus], label: str) -> bool:
    return any(s.label == label and s.exclusion is None for s in status)


def results_of(out: Path) -> dict[str, Any] | None:
    """The real annotators' measures of the replay in ``out``, or None without ratings.

    A study made from another replay of ``out`` (resumed or redone since) gives only a note,
    since its ratings are of other faces.
    """
    from nicosim.web.store import StoreError
    from nicosim.web.study import DB, STUDY_DIR, AnnotationStudyError

    if not (out / STUDY_DIR / DB).is_file():
        return None
    try:
        study = Study.open(out)
    except (AnnotationStudyError, StoreError) as exc:
        return {"note": f"real ratings left out: {exc}"}
    try:
        if not study.store.ratings():
            return None
        return real_ratings(study)
    finally:
        study.close()
