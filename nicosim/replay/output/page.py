"""``OUT/index.html``: the summary page of a replay, what a researcher opens first.

One self-contained HTML file (its style inline, nothing fetched from anywhere): the headline
numbers, the figures, the real annotators' results when a study has them
(:mod:`nicosim.web.results`), what "appropriate" means (:mod:`nicosim.replay.output.criteria`), what
was run, the face gallery of ``nicosim demo --out OUT/faces`` when there is one
(:func:`gallery_of`), and per participant the story video, the mood figure, the measures
and every dialogue with links to its faces. Every link is relative and
names a file that exists, so the page reads the same from the file system and from
``nicosim annotate`` or ``nicosim replay --reward web``, which serve it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from affect.io import atomic_write
from nicosim.errors import InvalidInput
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
from nicosim.templating import Cell, render

__all__ = [
    "DIALOGUE_HEADER",
    "GALLERY_DIR",
    "MEASURES",
    "ONLINE",
    "FacesLabels",
    "dialogue_table",
    "faces_labels",
    "gallery_of",
    "measure_rows",
    "text_of",
    "write_html_page",
]

TEMPLATE = "replay.html"
"""The page's template (``nicosim/templates/``)."""

Table = tuple[Sequence[str], list[list[Cell]]]
"""A table's header and rows."""


@dataclass(frozen=True)
class _File:
    """A link to, or a figure of, a file of the replay; ``rel`` None: it was not written."""

    rel: str | None
    text: str


GALLERY_DIR = "faces"
"""Where the face gallery of a replay goes (``nicosim demo --out OUT/faces``,
``scripts/demo.sh``): the pages link it when it is there."""

MEASURES: dict[str, str] = {
    "evaluation_dialogues": "evaluation dialogues",
    "skipped": "skipped dialogues",
    "appropriateness": "appropriateness, online-trained actor: participant",
    "annotator_appropriateness": "appropriateness, online-trained actor: mean simulated annotator",
    "baseline_appropriateness": "appropriateness, pre-trained actor: participant",
    "baseline_annotator_appropriateness": (
        "appropriateness, pre-trained actor: mean simulated annotator"
    ),
    "kappa": "Cohen's kappa, participant vs mean simulated annotator",
    "training_mean_reward": "mean reward on the training story",
}
"""A participant's measures (:func:`~nicosim.replay.output.summary.evaluation_summary`) as
both pages label them; a key not here reads as its words."""

DIALOGUE_HEADER = (
    "#",
    "phase",
    "text",
    "portrayed",
    "expressed",
    "NICO's face",
    "participant",
    "simulated annotators",
    "real annotators",
    "pre-trained face",
    "participant",
)
"""The columns of a participant's "every dialogue" table, on both pages."""


def _number(value: float) -> str:
    """A number as a person wrote it: ``1000`` and ``0.001``, not ``1e+03``; a measured one
    (``0.8333333``, ``1023.456``) to three significant digits, never in exponents above 1."""
    if math.isnan(value) or math.isinf(value):
        return str(value)
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    written = repr(value)
    if len(written.lstrip("-")) <= 7 and "e" not in written:
        return written
    if abs(value) >= 100:
        return f"{value:.1f}"
    return f"{value:.3g}"


def text_of(value: Any) -> str:
    """A value as both pages show it: None as ``-``, yes/no, numbers as written
    (:func:`_number`), a size ``(1920, 1080)`` as ``1920x1080``, other sequences by commas."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return _number(value)
    if isinstance(value, tuple) and len(value) == 2 and all(type(v) is int for v in value):
        return f"{value[0]}x{value[1]}"
    if isinstance(value, list | tuple):
        return ", ".join(text_of(v) for v in value) or "-"
    return str(value)


ONLINE = "online-trained actor"
"""What made NICO's evaluation faces, by default: the actor, trained online in the story."""


@dataclass(frozen=True)
class FacesLabels:
    """How both pages say what produced NICO's faces: the online-trained actor, or a custom
    face policy (``run_replay(..., face=)``, recorded in ``summary.json``'s ``face_policy``)."""

    faces: str
    """The faces' column and measures: ``online-trained actor``, ``face policy NAME``."""
    change: str
    """The headline's change in appropriateness, from the pre-trained actor's faces."""
    intro: str
    """The pages' first sentence's note on the training story."""


def faces_labels(policy: Mapping[str, Any] | None) -> FacesLabels:
    """The labels for ``policy`` (:func:`nicosim.replay.run.face_record`'s, or None)."""
    if not policy:
        return FacesLabels(
            ONLINE, "Change after online training", "the robot learned online from their ratings"
        )
    name = str(policy.get("name"))
    described = f": {policy['description']}" if policy.get("description") else ""
    return FacesLabels(
        f"face policy {name}",
        f"Change with the face policy {name}, from the pre-trained actor's faces",
        f"NICO's faces came from the custom face policy {name}{described}",
    )


def measure_rows(measures: Mapping[str, Any], faces: str = ONLINE) -> list[tuple[str, Any]]:
    """A participant's measures as (label, value) rows (:data:`MEASURES`), ``faces`` saying
    what produced the faces (:attr:`FacesLabels.faces`)."""
    return [
        (MEASURES.get(k, k.replace("_", " ")).replace(ONLINE, faces), v)
        for k, v in measures.items()
    ]


def gallery_of(out: Path) -> dict[str, str | None] | None:
    """The face gallery in ``out/faces`` (:data:`GALLERY_DIR`): its sheet, its transition video
    and its ``index.md`` as relative paths (None: not written); None when there is none."""
    from nicosim.folders import folder_kind

    folder = out / GALLERY_DIR
    try:
        if folder_kind(folder) != "gallery":
            return None
    except InvalidInput:  # a marker of no known kind: not a gallery
        return None
    files = {"sheet": "gallery.png", "video": "faces.mp4", "index": "index.md"}
    return {k: f"{GALLERY_DIR}/{f}" if (folder / f).is_file() else None for k, f in files.items()}


def _cell(value: Any) -> Cell:
    if isinstance(value, Cell):
        return value
    number = isinstance(value, int | float) and not isinstance(value, bool)
    return Cell(text_of(value), numeric=number)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Table:
    return header, [[_cell(c) for c in row] for row in rows]


def _file(out: Path, rel: str, text: str) -> _File:
    return _File(rel if (out / rel).is_file() else None, text)


def _face(out: Path, pid: str, face: str | None, shown: str | None) -> Cell:
    """A face's thumbnail linked to its image, with the emotion it shows."""
    rel = f"{pid}/{face}" if face else None
    return Cell(text_of(shown), image=rel if rel and (out / rel).is_file() else None)


def _votes(row: DialogueRow) -> str:
    votes = row.get("annotator_ratings")
    return "-" if votes is None else f"{sum(bool(v) for v in votes)}/{len(votes)}"


def _real_section(real: Mapping[str, Any], faces: str = ONLINE) -> dict[str, Any]:
    """The real annotators' measures, as the template shows them."""
    if "note" in real:
        return {"note": real["note"]}
    a, o = real["annotators"], real["overall"]
    measures = [
        (f"appropriateness, {faces}", o["appropriateness"]),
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
            ["participant", faces.removesuffix(" actor"), "pre-trained", "kappa"],
            [(p, v["appropriateness"], v["baseline_appropriateness"], v["kappa"]) for p, v in per],
        ),
        "checks": _table(
            ["annotator", "attention checks answered", "failed"],
            [(k, v["answered"], v["failed"]) for k, v in checks],
        ),
    }


def dialogue_table(
    out: Path,
    pid: str,
    rows: Sequence[DialogueRow],
    real: Any,
    face: Callable[[Path, str, str | None, str | None], Any],
) -> list[list[Any]]:
    """Every dialogue of a participant, training and evaluation, a row of
    :data:`DIALOGUE_HEADER` each; ``face(out, pid, file, shown)`` shows a face (each page its
    way: a thumbnail, a link)."""
    trials = real.get("trials", {}) if isinstance(real, Mapping) else {}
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
                face(out, pid, r.get("face"), r.get("shown")),
                r.get("participant_rating"),
                _votes(r),
                real_cell,
                face(out, pid, b.get("face"), b.get("shown")) if b else "-",
                b.get("participant_rating") if b else "-",
            ]
        )
    return table


def _participant(
    out: Path,
    pid: str,
    rows: Sequence[DialogueRow],
    s: Mapping[str, Any],
    real: Any,
    faces: str = ONLINE,
) -> dict[str, Any]:
    """One participant's section, as the template shows it."""
    video = f"{pid}/{VIDEO_MP4}"
    return {
        "pid": pid,
        "video": _file(out, video, "story video"),
        "eyes": _file(out, f"{pid}/{EYES_MP4}", "what NICO saw"),
        "log": _file(out, f"{pid}/{LOG_JSONL}", "log"),
        "measures": _table(["measure", "value"], measure_rows(s, faces)),
        "mood": _file(out, f"{pid}/{MOOD_PNG}", f"{pid}: mood"),
        "dialogues": _table(DIALOGUE_HEADER, dialogue_table(out, pid, rows, real, _face)),
    }


def _gallery(out: Path) -> dict[str, Any] | None:
    """The gallery section (:func:`gallery_of`) as the template shows it."""
    found = gallery_of(out)
    if found is None:
        return None
    return {
        "sheet": _File(found["sheet"], "NICO's face gallery"),
        "video": _File(found["video"], "transitions between the emotions"),
        "index": _File(found["index"], "the gallery's page (Markdown)"),
    }


def write_html_page(
    out_dir: str | os.PathLike[str],
    rows_by_participant: Mapping[str, Sequence[DialogueRow]],
    summary: Mapping[str, Any],
    settings: Sequence[tuple[str, Any]],
    real: Mapping[str, Any] | None = None,
    oracle: Mapping[str, Any] | None = None,
    policy: Mapping[str, Any] | None = None,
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
        policy: the custom face policy that produced the faces
            (:func:`nicosim.replay.run.face_record`'s), or None: the labels say so.

    Returns:
        The page's path.
    """
    out = Path(out_dir)
    o = summary["overall"]
    labels = faces_labels(policy)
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
        overall={k: text_of(o[k]) for k in ("participants", "improvement", "kappa", "skipped")},
        real_kappa=text_of(ro["kappa"]) if has_real else None,
        pids=list(rows_by_participant),
        summary_json=_file(out, SUMMARY_JSON, "summary.json"),
        headline=_table(
            ["evaluation story, fraction appropriate", "pre-trained actor", labels.faces],
            headline,
        ),
        labels=labels,
        figures=[
            _file(out, APPROPRIATENESS_PNG, "appropriateness (Fig. 9)"),
            _file(out, MOOD_GRID_PNG, "the mood of every participant (Fig. 7)"),
        ],
        real=_real_section(real, labels.faces) if real is not None else None,
        appropriate=empathy_section(out, oracle) if oracle is not None else None,
        settings=_table(["setting", "value"], settings),
        gallery=_gallery(out),
        participants=[
            _participant(out, pid, rows, summary["participants"][pid], real, labels.faces)
            for pid, rows in rows_by_participant.items()
        ],
    )
    path = out / INDEX_HTML
    with atomic_write(path, "w") as fh:
        fh.write(page)
    return path
