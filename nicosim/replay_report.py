"""The numbers and the page a researcher reads first after ``nicosim replay``.

:func:`evaluation_summary` turns the participants' logs into the paper's measures: the
appropriateness of the faces on the evaluation story (participant and mean annotator),
before online training (the pre-trained actor, logged as ``baseline``) and after, and
Cohen's kappa between participant and mean annotator. :func:`write_summary_page` writes
``OUT/index.md`` with the run's provenance, those numbers and the figures (made by
:mod:`nicosim.replay_figures`, re-exported here). The file-name constants are the names the
page links to.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from affect.io import atomic_write
from nicosim.replay_figures import plot_appropriateness, plot_mood_evolution, plot_mood_grid

__all__ = [
    "APPROPRIATENESS_PNG",
    "INDEX_MD",
    "LOG_JSONL",
    "MOOD_GRID_PNG",
    "MOOD_PNG",
    "VIDEO_MP4",
    "cohen_kappa",
    "evaluation_summary",
    "mean_annotator_votes",
    "plot_appropriateness",
    "plot_mood_evolution",
    "plot_mood_grid",
    "write_summary_page",
]

Row = Mapping[str, Any]

INDEX_MD = "index.md"
APPROPRIATENESS_PNG = "appropriateness.png"
MOOD_GRID_PNG = "moods.png"
MOOD_PNG = "mood.png"
"""Per participant, in ``OUT/<pid>/``, as are the next two."""
VIDEO_MP4 = "story.mp4"
LOG_JSONL = "log.jsonl"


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


def mean_annotator_votes(rows: Sequence[Row]) -> list[bool]:
    """The mean annotator's vote per row: appropriate when at least half the annotators say so.

    Rows without annotator ratings are left out.
    """
    return [float(r["annotator_mean"]) >= 0.5 for r in rows if r.get("annotator_mean") is not None]


def _rated(rows: Sequence[Row]) -> list[Row]:
    """Rows that both the participant and the annotators rated."""
    return [
        r
        for r in rows
        if r.get("participant_rating") is not None and r.get("annotator_mean") is not None
    ]


def _kappa(rows: Sequence[Row]) -> float | None:
    rated = _rated(rows)
    return cohen_kappa([bool(r["participant_rating"]) for r in rated], mean_annotator_votes(rated))


def _mean(values: Sequence[float | bool | None]) -> float | None:
    known = [float(v) for v in values if v is not None]
    return sum(known) / len(known) if known else None


def _participant(rows: Sequence[Row]) -> dict[str, Any]:
    ev = [r for r in rows if r["phase"] == "evaluation"]
    base = [r["baseline"] or {} for r in ev]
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


def evaluation_summary(rows_by_participant: Mapping[str, Sequence[Row]]) -> dict[str, Any]:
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


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.3g}"
    return str(value).replace("|", "\\|").replace("\n", " ")


def _flat(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out: list[tuple[str, Any]] = []
    for k, v in d.items():
        if isinstance(v, Mapping):
            out += _flat(v, f"{prefix}{k}.")
        else:
            out.append((f"{prefix}{k}", v))
    return out


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in rows]


def _votes(row: Row) -> str:
    votes = row.get("annotator_ratings")
    return "-" if votes is None else f"{sum(bool(v) for v in votes)}/{len(votes)}"


def _link(out: Path, rel: str, text: str, image: bool = False) -> str:
    """A relative Markdown link (or image) to ``rel``, or a note that it was not written."""
    if not (out / rel).is_file():
        return f"*({text} not written)*"
    return f"![{text}]({rel})" if image else f"[{text}]({rel})"


def _face(out: Path, pid: str, face: str | None, shown: str | None) -> str | None:
    """The emotion a face shows, linked to its image where there is one."""
    if shown is None or not face or not (out / pid / face).is_file():
        return shown
    return f"[{shown}]({pid}/{face})"


def _participant_section(
    out: Path, pid: str, rows: Sequence[Row], s: Mapping[str, Any]
) -> list[str]:
    lines = [f"## {pid}", ""]
    video, log = f"{pid}/{VIDEO_MP4}", f"{pid}/{LOG_JSONL}"
    lines += [f"{_link(out, video, 'video')} · {_link(out, log, 'log')}", ""]
    lines += [*_table(["measure", "value"], [(k, v) for k, v in s.items()]), ""]
    lines += [_link(out, f"{pid}/{MOOD_PNG}", f"{pid} mood", image=True), ""]
    header = ["#", "text", "portrayed", "expressed", "shown", "participant", "annotators"]
    header += ["pre-trained shown", "pre-trained participant"]
    table = []
    for r in (r for r in rows if r["phase"] == "evaluation"):
        b = r.get("baseline") or {}
        text = r["text"] if r["status"] == "ok" else f"(skipped: {r.get('error')}) {r['text']}"
        table.append([int(r["index"]) + 1, text, r["portrayed"], r["expressed"]])
        table[-1] += [
            _face(out, pid, r.get("face"), r.get("shown")),
            r.get("participant_rating"),
            _votes(r),
            _face(out, pid, b.get("face"), b.get("shown")),
            b.get("participant_rating"),
        ]
    return [*lines, "Evaluation story:", "", *_table(header, table), ""]


def write_summary_page(
    out_dir: str | os.PathLike[str],
    rows_by_participant: Mapping[str, Sequence[Row]],
    summary: Mapping[str, Any],
    extra: Mapping[str, Any],
) -> Path:
    """Write ``out_dir/index.md`` (atomically): provenance, headline numbers, figures, and a
    section per participant. Links and images are relative and name only files that exist.

    Args:
        out_dir: the replay's output folder.
        rows_by_participant: each participant's log rows.
        summary: :func:`evaluation_summary` of those rows.
        extra: what was run (config, seed, timings, model provenance), shown as a table;
            nested mappings are flattened to dotted keys.

    Returns:
        The page's path.
    """
    out = Path(out_dir)
    o = summary["overall"]
    lines = ["# NICO story replay", ""]
    lines += [
        f"{o['participants']} synthetic participants told NICO a training story (the robot "
        "learned online from their ratings), then an evaluation story rated by the "
        "participant and by simulated annotators.",
        "",
    ]
    lines += ["## What was run", "", *_table(["setting", "value"], _flat(extra)), ""]
    lines += ["## Headline", ""]
    lines += _table(
        ["evaluation story, fraction appropriate", "pre-trained actor", "online-trained actor"],
        [
            ("participant", o["baseline_appropriateness"], o["appropriateness"]),
            (
                "mean annotator",
                o["baseline_annotator_appropriateness"],
                o["annotator_appropriateness"],
            ),
        ],
    )
    lines += ["", f"Change after online training (participant): {_fmt(o['improvement'])}; "]
    lines[-1] += f"Cohen's kappa, participant vs mean annotator: {_fmt(o['kappa'])}; "
    lines[-1] += f"skipped dialogues: {o['skipped']}."
    lines += ["", _link(out, APPROPRIATENESS_PNG, "appropriateness", image=True), ""]
    lines += [_link(out, MOOD_GRID_PNG, "mood of every participant", image=True), ""]
    for pid, rows in rows_by_participant.items():
        lines += _participant_section(out, pid, rows, summary["participants"][pid])
    path = out / INDEX_MD
    with atomic_write(path, mode="w") as fh:
        fh.write("\n".join(lines))
    return path
