"""What the study's figures mean (nicosim.study.stats), on hand-made logs whose answers are
known: a condition built to be worse than ``full`` comes out negative against it, with its
interval below 0 and its test significant; one built to be better, positive; one the same,
zero. The participant is the unit (seeds averaged first), a difference pairs a participant's
own runs, an interval is the 95 % percentile bootstrap interval of the mean, and the Wilcoxon
test is two-sided (issue 33, item 12)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from nicosim.study.stats import (
    FEW_PARTICIPANTS,
    bootstrap_ci,
    few_participants,
    paired_test,
    power,
    study_statistics,
)
from tests.support import log_row

PIDS = [f"P{i}" for i in range(1, 9)]
SEEDS = (0, 1)
EVALUATION = 4
"""Evaluation dialogues per run: a run's appropriateness is its ratings' count / 4."""

FULL = {  # the appropriate evaluation dialogues of each participant's run, per seed
    "P1": (4, 4),
    "P2": (4, 3),
    "P3": (3, 3),
    "P4": (4, 2),
    "P5": (3, 4),
    "P6": (2, 3),
    "P7": (4, 4),
    "P8": (3, 2),
}
DROP = {"P1": 2, "P2": 1, "P3": 2, "P4": 1, "P5": 2, "P6": 1, "P7": 3, "P8": 1}
"""How many fewer of them the worse condition's run of that participant has (in each seed)."""
WORSE_DIFFS = [-DROP[p] / EVALUATION for p in PIDS]
"""Its paired differences (worse minus full), per participant, by hand."""


def _run(pid: str, appropriate: int, annotator: float, training: list[bool]) -> list[Any]:
    """3 training dialogues rated ``training``, then 4 evaluation dialogues of which the first
    ``appropriate`` are rated appropriate, every one with the annotators' mean ``annotator``."""
    rows = [
        log_row(pid, s, "training", participant_rating=training[s], annotator_mean=annotator)
        for s in range(3)
    ]
    rows += [
        log_row(pid, 3 + i, "evaluation", participant_rating=i < appropriate,
                annotator_mean=annotator)
        for i in range(EVALUATION)
    ]  # fmt: skip
    return rows


def _study(conditions: dict[str, tuple[dict[str, tuple[int, int]], float]]) -> dict[Any, Any]:
    """The logs of a study: per condition, each participant's appropriate count per seed and
    the annotators' mean of its every dialogue."""
    rows = {}
    for cond, (counts, annotator) in conditions.items():
        for pid in PIDS:
            for seed in SEEDS:
                training = [seed == 1, pid in ("P1", "P2"), True]
                rows[(cond, seed, pid)] = _run(pid, counts[pid][seed], annotator, training)
    return rows


def _worse() -> dict[str, tuple[int, int]]:
    return {p: (FULL[p][0] - DROP[p], FULL[p][1] - DROP[p]) for p in PIDS}


@pytest.fixture(scope="module")
def stats() -> dict[str, Any]:
    rows = _study({"full": (FULL, 0.8), "worse": (_worse(), 0.6), "same": (FULL, 0.8)})
    return study_statistics(rows, ("full", "worse", "same"))


def test_a_worse_condition_comes_out_negative_with_its_interval_below_zero(
    stats: dict[str, Any],
) -> None:
    vs = stats["conditions"]["worse"]["appropriateness"]["vs_full"]
    assert vs["difference"] == pytest.approx(np.mean(WORSE_DIFFS)) == -13 / 32
    lo, hi = vs["ci95"]
    # Every participant lost between 1/4 and 3/4: so does every resample's mean.
    assert -0.75 <= lo < vs["difference"] < hi <= -0.25, vs["ci95"]
    assert vs["participants"] == 8
    assert vs["wilcoxon_p"] < 0.05
    # The annotators' measure too: 0.6 against 0.8 in every dialogue.
    ann = stats["conditions"]["worse"]["annotator_appropriateness"]["vs_full"]
    assert ann["difference"] == pytest.approx(-0.2) and ann["ci95"] == pytest.approx([-0.2] * 2)


def test_the_difference_pairs_each_participants_own_runs(stats: dict[str, Any]) -> None:
    """The interval, the test and the spread are those of the hand-made per-participant
    differences: another pairing (or none) has the same mean but not their spread."""
    vs = stats["conditions"]["worse"]["appropriateness"]["vs_full"]
    assert vs["ci95"] == pytest.approx(bootstrap_ci(WORSE_DIFFS), abs=1e-6)
    assert vs["wilcoxon_p"] == pytest.approx(paired_test(WORSE_DIFFS), rel=1e-5)
    sd = float(np.std(WORSE_DIFFS, ddof=1))
    assert vs["sd"] == pytest.approx(sd, abs=1e-6)
    needed = int(np.ceil((1.96 * sd / 0.03) ** 2))
    assert vs["participants_for_half_width"] == {"0.03": needed}


def test_the_same_condition_differs_by_nothing(stats: dict[str, Any]) -> None:
    vs = stats["conditions"]["same"]["appropriateness"]["vs_full"]
    assert vs["difference"] == 0.0 and vs["ci95"] == [0.0, 0.0]
    assert vs["wilcoxon_p"] == 1.0 and vs["sd"] == 0.0
    assert "vs_full" not in stats["conditions"]["full"]["appropriateness"]


def test_a_better_condition_comes_out_positive() -> None:
    """The worse logs as ``full``, full's as another condition: the same figures, positive."""
    rows = _study({"full": (_worse(), 0.6), "better": (FULL, 0.8)})
    vs = study_statistics(rows, ("full", "better"))["conditions"]["better"]["appropriateness"]
    assert vs["vs_full"]["difference"] == pytest.approx(13 / 32)
    lo, hi = vs["vs_full"]["ci95"]
    assert 0.25 <= lo < 13 / 32 < hi <= 0.75


def test_the_participant_is_the_unit(stats: dict[str, Any]) -> None:
    """Each participant's figure is the mean of its seeds' runs; a condition's mean and
    interval are over the 8 participants, not the 16 runs."""
    full = stats["conditions"]["full"]["appropriateness"]
    per = {p: (FULL[p][0] + FULL[p][1]) / (2 * EVALUATION) for p in PIDS}
    assert full["per_participant"] == pytest.approx(per)
    assert full["mean"] == pytest.approx(np.mean(list(per.values())))
    assert full["ci95"] == pytest.approx(bootstrap_ci(list(per.values())), abs=1e-6)
    assert stats["participants"] == 8 and stats["seeds"] == [0, 1]
    worse = stats["conditions"]["worse"]["appropriateness"]["mean"]
    assert worse == pytest.approx(full["mean"] - 13 / 32)


def test_the_learning_curve_averages_seeds_then_participants(stats: dict[str, Any]) -> None:
    """Training dialogue 0 is rated in seed 1 only (1/2 per participant), 1 for P1 and P2
    only (2 of 8), 2 always."""
    curve = stats["conditions"]["full"]["learning_curve"]
    assert [c["mean"] for c in curve] == pytest.approx([0.5, 0.25, 1.0])
    assert curve[0]["ci95"] == [0.5, 0.5] and curve[2]["ci95"] == [1.0, 1.0]
    lo, hi = curve[1]["ci95"]
    assert 0.0 <= lo < 0.25 < hi <= 1.0


def test_the_interval_is_the_95_percent_one_of_the_mean() -> None:
    """For a large sample its width is about the normal interval's, 2 * 1.96 standard errors,
    around the mean (not a 90 % or 99 % one, nor quantiles read as percentiles)."""
    x = np.linspace(0.0, 1.0, 101).tolist()
    lo, hi = bootstrap_ci(x)
    se = float(np.std(x, ddof=1) / np.sqrt(len(x)))
    assert hi - lo == pytest.approx(2 * 1.96 * se, rel=0.08)
    assert (lo + hi) / 2 == pytest.approx(0.5, abs=0.1 * se)
    half = bootstrap_ci(x, level=0.5)
    assert lo < half[0] < 0.5 < half[1] < hi
    assert hi - lo == pytest.approx(
        bootstrap_ci(x, seed=3)[1] - bootstrap_ci(x, seed=3)[0], rel=0.05
    )


@pytest.mark.parametrize("where", range(8))
def test_the_interval_resamples_every_value(where: int) -> None:
    """A single 1 among zeros, wherever it is, can be drawn: the interval reaches above 0."""
    x = [0.0] * 8
    x[where] = 1.0
    lo, hi = bootstrap_ci(x)
    assert lo == 0.0 and hi > 0.0, (where, lo, hi)
    assert bootstrap_ci([0.3]) == [0.3, 0.3]
    assert all(np.isnan(bootstrap_ci([])))


def test_the_wilcoxon_test_is_two_sided() -> None:
    """8 differences of one sign, distinct sizes: the exact two-sided p is 2 / 2**8, for
    either sign."""
    d = [-0.1 * k for k in range(1, 9)]
    assert paired_test(d) == pytest.approx(2 / 2**8)
    assert paired_test([-v for v in d]) == pytest.approx(2 / 2**8)
    assert paired_test([0.0] * 8) == 1.0


def test_power_and_the_few_participants_warning() -> None:
    assert power([0.1, -0.1]) == {
        "sd": pytest.approx(np.sqrt(0.02)),
        "participants_for_half_width": {"0.03": int(np.ceil((1.96 * np.sqrt(0.02) / 0.03) ** 2))},
    }
    assert power([0.1]) == {"sd": None, "participants_for_half_width": None}
    assert few_participants(FEW_PARTICIPANTS) is None
    assert FEW_PARTICIPANTS == 6  # the smallest n whose Wilcoxon p can be under 0.05
    assert 2 / 2**6 < 0.05 <= 2 / 2**5
    warning = few_participants(5)
    assert warning is not None and "5 participants" in warning and "0.0625" in warning


def test_kappas_median_and_quartiles_are_over_the_runs() -> None:
    """Seven runs of known kappa (the participant's votes against the annotators' majority)
    and one where it is undefined (everyone said yes to everything)."""
    t, f = True, False
    votes = [  # (participant, annotators) per evaluation dialogue; kappa by hand
        ([t, t, f, f], [t, t, f, f]),  # 1
        ([t, t, f, f], [t, f, f, f]),  # po 3/4, pe 1/2: 1/2
        ([t, f, t, f], [t, t, f, f]),  # po 1/2, pe 1/2: 0
        ([t, t, f, f], [f, f, t, t]),  # -1
        ([t, t, t, f], [t, t, f, f]),  # po 3/4, pe 1/2: 1/2
        ([t, t, t, f], [t, t, t, f]),  # 1
        ([t, f, f, f], [t, t, t, f]),  # po 1/2, pe 3/8: 1/5
        ([t, t, t, t], [t, t, t, t]),  # undefined
    ]
    rows: dict[Any, Any] = {}
    for k, (participant, annotators) in enumerate(votes):
        pid = f"P{k + 1}"
        rows[("full", 0, pid)] = [
            log_row(pid, 3 + i, "evaluation", participant_rating=p, annotator_mean=0.9 * a)
            for i, (p, a) in enumerate(zip(participant, annotators, strict=True))
        ]
    kappa = study_statistics(rows, ("full",))["conditions"]["full"]["kappa"]
    assert kappa["runs"] == pytest.approx([1.0, 0.5, 0.0, -1.0, 0.5, 1.0, 0.2, None])
    assert kappa["undefined"] == 1
    assert kappa["median"] == pytest.approx(0.5)
    # Sorted -1, 0, 0.2, 0.5, 0.5, 1, 1: the 25th and 75th percentiles (linear).
    assert kappa["quartiles"] == pytest.approx([0.1, 0.75])


def test_moods_differ_from_fulls_by_more_than_the_l1_threshold_same_dialogue_only() -> None:
    """Same seed, participant and step, both perceived: L1 distances 0, exactly 0.1 (not more:
    the same), 0.2 and 2; a dialogue either side skipped is not compared, nor a participant
    whose runs are of other seeds."""
    from nicosim.study.stats import MOOD_L1, mood_statistics

    assert MOOD_L1 == 0.1
    e = np.eye(5).tolist()
    full = [e[0], [0.05, 0, 0, 0, 0.95], e[2], e[3], e[4], e[1]]
    mine = [e[0], [0, 0.05, 0, 0, 0.95], [0, 0.1, 0.9, 0, 0], e[4], e[1], e[1]]
    assert np.abs(np.subtract(full[1], mine[1])).sum() == MOOD_L1  # exactly at it

    def run(pid: str, moods: list[Any], skipped: int) -> list[Any]:
        return [
            log_row(pid, s, "training", mood=m, status="skipped" if s == skipped else "ok")
            for s, m in enumerate(moods)
        ]

    rows = {
        ("full", 0, "P1"): run("P1", full, skipped=5),
        ("worse", 0, "P1"): run("P1", mine, skipped=4),
        ("full", 1, "P2"): run("P2", full, skipped=-1),
        ("worse", 0, "P2"): run("P2", [e[1]] * 6, skipped=-1),
    }
    assert mood_statistics(rows, "worse", "full")["differs_from_full"] == pytest.approx(0.5)
    assert mood_statistics(rows, "full", "full")["differs_from_full"] is None
