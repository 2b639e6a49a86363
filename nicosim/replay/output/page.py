"""``OUT/index.html``: the summary page of a replay, what a researcher opens first.

One self-contained HTML file (its style inline, nothing fetched from anywhere): the headline
numbers, the figures, the real annotators' results when a study has them
(:mod:`nicosim.web.results`), what "appropriate" means (:mod:`nicosim.replay.output.criteria`), what
was run, and per participant the story video, the mood
figure, the measures and every dialogue with links to its faces. Every link is relative and
names a file that exists, so the page reads the same from the file system and from
``nicosim annotate`` or ``nicosim replay --reward web``, which serve it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from affect.io import atomic_write
from nicosim.pages import Cell, render
from nicosim.replay.log import (
    APPROPRIATENESS_PNG,
    EYES_MP4,
    INDEX_HTML,
    LOG_JSONL,
    MOOD_GRID_PNG,
    MOOD_PNG,
    SUMMARY_JSON,
    VIDEO_MP4,
    Baseline,
    DialogueRow,
)
from nicosim.replay.output.criteria import empathy_section

__all__ = ["write_html_page"]

TEMPLATE = "replay.html"
"""The page's template (``nicosim/templates/``)."""

Table = tuple[Sequence[str], list[list[Cell]]]
"""A table's header and rows."""


@dataclass(frozen=True)
class _File:
    """A link to, or a figure of, a file of the replay; ``rel`` None: it was not written."""

    rel: str | None
    text: str


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.3g}"
    return str(value)


def _cell(value: Any) -> Cell:
    if isinstance(value, Cell):
        return value
    number = isinstance(value, int | float) and not isinstance(value, bool)
    return Cell(_fmt(value), numeric=number)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Table:
    return header, [[_cell(c) for c in row] for row in rows]


def _file(out: Path, rel: str, text: str) -> _File:
    return _File(rel if (out / rel).is_file() else None, text)


def _face(out: Path, pid: str, face: str | None, shown: str | None) -> Cell:
    """A face's thumbnail linked to its image, with the emotion it shows."""
    rel = f"{pid}/{face}" if face else None
    return Cell(_fmt(shown), image=rel if rel and (out / rel).is_file() else None)


def _votes(row: DialogueRow) -> str:
    votes = row.get("annotator_ratings")
    return "-" if votes is None else f"{sum(bool(v) for v in votes)}/{len(votes)}"


def _real_section(real: Mapping[str, Any]) -> dict[str, Any]:
    """The real annotators' measures, as the template shows them."""
    if "note" in real:
        return {"note": real["note"]}
    a, o = real["annotators"], real["overall"]
    measures = [
        ("appropriateness, online-trained actor", o["appropriateness"]),
        ("appropriateness, pre-trained actor", o["baseline_appropriateness"]),
        ("Cohen's kappa, participant vs mean real annotator", o["kappa"]),
        ("Fleiss' kappa among the annotators", o["fleiss_kappa"]),
        ("emotion read as the participant intended", o["emotion_agreement_intended"]),
        ("emotion read as the clip expressed", o["emotion_agreement_expressed"]),
    ]
    per = real["participants"].items()
    checks = real["attention_checks"].items()
    return {
        "invited": a["invited"],
        "included": a["included"],
        "rule": real["exclusion_rule"],
        "excluded": _table(["excluded", "why"], sorted(a["excluded"].items()))
        if a["excluded"]
        else None,
        "measures": _table(["measure (real annotators counted)", "value"], measures),
        "participants": _table(
            ["participant", "online-trained", "pre-trained", "kappa"],
            [(p, v["appropriateness"], v["baseline_appropriateness"], v["kappa"]) for p, v in per],
        ),
        "checks": _table(
            ["annotator", "attention checks answered", "failed"],
            [(k, v["answered"], v["failed"]) for k, v in checks],
        ),
    }


def _participant(
    out: Path, pid: str, rows: Sequence[DialogueRow], s: Mapping[str, Any], real: Any
) -> dict[str, Any]:
    """One participant's section, as the template shows it."""
    video = f"{pid}/{VIDEO_MP4}"
    trials = real.get("trials", {}) if isinstance(real, Mapping) else {}
    header = ["#", "phase", "text", "portrayed", "expressed", "NICO's face", "participant"]
    header += ["simulated annotators", "real annotators", "pre-trained face", "participant"]
    table = []
    for r in rows:
        b: Baseline | dict[str, Any] = r.get("baseline") or {}
        text = r["text"] if r["status"] == "ok" else f"(skipped: {r.get('error')}) {r['text']}"
        real_cell = "-"
        if r["phase"] == "evaluation":
            t = trials.get(f"{pid}-e{int(r['index']) + 1:02d}-online")
            if t and t["appropriate"] is not None:
                real_cell = f"{t['appropriate']:.2f} of {t['votes']}"
        table.append(
            [
                int(r["step"]) + 1,
                r["phase"],
                text,
                r["portrayed"],
                r["expressed"],
                _face(out, pid, r.get("face"), r.get("shown")),
                r.get("participant_rating"),
                _votes(r),
                real_cell,
                _face(out, pid, b.get("face"), b.get("shown")) if b else "-",
                b.get("participant_rating") if b else "-",
            ]
        )
    return {
        "pid": pid,
        "video": _file(out, video, "story video"),
        "eyes": _file(out, f"{pid}/{EYES_MP4}", "what NICO saw"),
        "log": _file(out, f"{pid}/{LOG_JSONL}", "log"),
        "measures": _table(["measure", "value"], list(s.items())),
        "mood": _file(out, f"{pid}/{MOOD_PNG}", f"{pid}: mood"),
        "dialogues": _table(header, table),
    }


def write_html_page(
    out_dir: str | os.PathLike[str],
    rows_by_participant: Mapping[str, Sequence[DialogueRow]],
    summary: Mapping[str, Any],
    settings: Sequence[tuple[str, Any]],
    real: Mapping[str, Any] | None = None,
    oracle: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``out_dir/index.html`` (atomically).

    Args:
        out_dir: the replay's output folder.
        rows_by_participant: each participant's log rows.
        summary: :func:`~nicosim.replay.output.summary.evaluation_summary` of those rows.
        settings: what was run, a (setting, value) row each.
        real: the real annotators' measures (:func:`nicosim.web.results.results_of`), or
            None when there are none.
        oracle: the appropriateness oracle that rated the replay
            (:meth:`~affect.expression.appropriateness.AppropriatenessOracle.to_json`): the
            page says what "appropriate" means with it (None: it does not).

    Returns:
        The page's path.
    """
    out = Path(out_dir)
    o = summary["overall"]
    has_real = real is not None and "overall" in real
    ro = real["overall"] if real is not None and has_real else {}
    headline = [
        ("participant", o["baseline_appropriateness"], o["appropriateness"]),
        (
            "mean simulated annotator",
            o["baseline_annotator_appropriateness"],
            o["annotator_appropriateness"],
        ),
    ]
    if has_real:
        headline.append(
            ("mean real annotator", ro["baseline_appropriateness"], ro["appropriateness"])
        )
    page = render(
        TEMPLATE,
        overall={k: _fmt(o[k]) for k in ("participants", "improvement", "kappa", "skipped")},
        real_kappa=_fmt(ro["kappa"]) if has_real else None,
        pids=list(rows_by_participant),
        summary_json=_file(out, SUMMARY_JSON, "summary.json"),
        headline=_table(
            ["evaluation story, fraction appropriate", "pre-trained actor", "online-trained actor"],
            headline,
        ),
        figures=[
            _file(out, APPROPRIATENESS_PNG, "appropriateness (Fig. 9)"),
            _file(out, MOOD_GRID_PNG, "the mood of every participant (Fig. 7)"),
        ],
        real=_real_section(real) if real is not None else None,
        appropriate=empathy_section(out, oracle) if oracle is not None else None,
        settings=_table(["setting", "value"], settings),
        participants=[
            _participant(out, pid, rows, summary["participants"][pid], real)
            for pid, rows in rows_by_participant.items()
        ],
    )
    path = out / INDEX_HTML
    with atomic_write(path, "w") as fh:
        fh.write(page)
    return path
