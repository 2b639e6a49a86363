"""``OUT/index.html``: the summary page of a replay, what a researcher opens first.

One self-contained HTML file (its style inline, nothing fetched from anywhere): the headline
numbers, the figures, the real annotators' results when a study has them
(:mod:`nicosim.study.results`), what was run, and per participant the story video, the mood
figure, the measures and every dialogue with links to its faces. Every link is relative and
names a file that exists, so the page reads the same from the file system and from
``nicosim annotate`` or ``nicosim replay --reward web``, which serve it.
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from affect.io import atomic_write
from nicosim.replay.log import (
    APPROPRIATENESS_PNG,
    INDEX_HTML,
    LOG_JSONL,
    MOOD_GRID_PNG,
    MOOD_PNG,
    SUMMARY_JSON,
    VIDEO_MP4,
    Baseline,
    DialogueRow,
)

__all__ = ["write_html_page"]

_STYLE = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 0; color: #1c1c22; background: #fafafc; }
main { max-width: 1150px; margin: 0 auto; padding: 1rem 1.5rem 3rem; }
h1 { font-size: 1.6rem; } h2 { margin-top: 2rem; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6rem 0; background: #fff; }
th, td { border: 1px solid #d6d6de; padding: 0.2rem 0.5rem; text-align: left; vertical-align: top; }
th { background: #f0f0f4; } td.n { text-align: right; font-variant-numeric: tabular-nums; }
img.fig { max-width: 100%; border: 1px solid #ddd; background: #fff; }
img.face { width: 96px; height: 72px; display: block; }
video { max-width: 100%; background: #000; }
.note { color: #5a5a66; } .missing { color: #a11; }
details { margin: 0.6rem 0; }
"""


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.3g}"
    return str(value)


def _e(value: Any) -> str:
    return html.escape(_fmt(value))


def _cell(value: Any) -> str:
    number = isinstance(value, int | float) and not isinstance(value, bool)
    return f'<td class="n">{_e(value)}</td>' if number else f"<td>{_e(value)}</td>"


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(c.html if isinstance(c, _Raw) else _cell(c) for c in row) + "</tr>"
        for row in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


class _Raw:
    """A cell that is already HTML."""

    def __init__(self, html_text: str) -> None:
        self.html = f"<td>{html_text}</td>"


def _exists(out: Path, rel: str) -> bool:
    return (out / rel).is_file()


def _link(out: Path, rel: str, text: str) -> str:
    if not _exists(out, rel):
        return f'<span class="missing">({html.escape(text)} not written)</span>'
    return f'<a href="{html.escape(rel)}">{html.escape(text)}</a>'


def _figure(out: Path, rel: str, alt: str) -> str:
    if not _exists(out, rel):
        return f'<p class="missing">({html.escape(alt)} not written)</p>'
    return f'<p><a href="{rel}"><img class="fig" src="{rel}" alt="{html.escape(alt)}"></a></p>'


def _face(out: Path, pid: str, face: str | None, shown: str | None) -> _Raw:
    """A face's thumbnail linked to its image, with the emotion it shows."""
    label = html.escape(_fmt(shown))
    if not face or not _exists(out, f"{pid}/{face}"):
        return _Raw(label)
    rel = html.escape(f"{pid}/{face}")
    return _Raw(f'<a href="{rel}"><img class="face" src="{rel}" alt="{label}"></a>{label}')


def _votes(row: DialogueRow) -> str:
    votes = row.get("annotator_ratings")
    return "-" if votes is None else f"{sum(bool(v) for v in votes)}/{len(votes)}"


def _real_section(real: Mapping[str, Any]) -> str:
    if "note" in real:
        return f"<h2>Real annotators</h2><p class='note'>{html.escape(real['note'])}</p>"
    a, o = real["annotators"], real["overall"]
    parts = ["<h2>Real annotators</h2>"]
    parts.append(
        f"<p>{a['invited']} invited; {len(a['included'])} counted "
        f"({html.escape(', '.join(a['included']) or 'none')}). Exclusion rule: "
        f"{html.escape(real['exclusion_rule'])}.</p>"
    )
    if a["excluded"]:
        parts.append(_table(["excluded", "why"], sorted(a["excluded"].items())))
    parts.append(
        _table(
            ["measure (real annotators counted)", "value"],
            [
                ("appropriateness, online-trained actor", o["appropriateness"]),
                ("appropriateness, pre-trained actor", o["baseline_appropriateness"]),
                ("Cohen's kappa, participant vs mean real annotator", o["kappa"]),
                ("Fleiss' kappa among the annotators", o["fleiss_kappa"]),
                ("emotion read as the participant intended", o["emotion_agreement_intended"]),
                ("emotion read as the clip expressed", o["emotion_agreement_expressed"]),
            ],
        )
    )
    per = real["participants"]
    parts.append(
        _table(
            ["participant", "online-trained", "pre-trained", "kappa"],
            [
                (p, v["appropriateness"], v["baseline_appropriateness"], v["kappa"])
                for p, v in per.items()
            ],
        )
    )
    checks = real["attention_checks"]
    parts.append(
        _table(
            ["annotator", "attention checks answered", "failed"],
            [(k, v["answered"], v["failed"]) for k, v in checks.items()],
        )
    )
    parts.append(
        "<p class='note'>The ratings, one row per trial: <code>nicosim annotate OUT --export "
        "ratings.csv</code> (or <code>.jsonl</code>).</p>"
    )
    return "".join(parts)


def _participant(
    out: Path, pid: str, rows: Sequence[DialogueRow], s: Mapping[str, Any], real: Any
) -> str:
    parts = [f'<h2 id="{html.escape(pid)}">{html.escape(pid)}</h2>']
    video = f"{pid}/{VIDEO_MP4}"
    if _exists(out, video):
        parts.append(
            f'<p><video controls preload="metadata" src="{html.escape(video)}"></video></p>'
        )
    parts.append(
        f"<p>{_link(out, video, 'story video')} · {_link(out, f'{pid}/{LOG_JSONL}', 'log')}</p>"
    )
    parts.append(_table(["measure", "value"], list(s.items())))
    parts.append(_figure(out, f"{pid}/{MOOD_PNG}", f"{pid}: mood"))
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
    parts.append("<h3>Every dialogue</h3>" + _table(header, table))
    return "".join(parts)


def write_html_page(
    out_dir: str | os.PathLike[str],
    rows_by_participant: Mapping[str, Sequence[DialogueRow]],
    summary: Mapping[str, Any],
    settings: Sequence[tuple[str, Any]],
    real: Mapping[str, Any] | None = None,
) -> Path:
    """Write ``out_dir/index.html`` (atomically).

    Args:
        out_dir: the replay's output folder.
        rows_by_participant: each participant's log rows.
        summary: :func:`~nicosim.replay.summary.evaluation_summary` of those rows.
        settings: what was run, a (setting, value) row each.
        real: the real annotators' measures (:func:`nicosim.study.results.results_of`), or
            None when there are none.

    Returns:
        The page's path.
    """
    out = Path(out_dir)
    o = summary["overall"]
    has_real = real is not None and "overall" in real
    ro = real["overall"] if real is not None and has_real else {}
    headline = [
        ("participant", o["baseline_appropriateness"], o["appropriateness"]),
        ("mean simulated annotator", o["baseline_annotator_appropriateness"],
         o["annotator_appropriateness"]),
    ]  # fmt: skip
    if has_real:
        headline.append(
            ("mean real annotator", ro["baseline_appropriateness"], ro["appropriateness"])
        )
    kappas = f"Cohen's kappa, participant vs mean simulated annotator: {_e(o['kappa'])}"
    if has_real:
        kappas += f"; vs mean real annotator: {_e(ro['kappa'])}"
    nav = " · ".join(
        f'<a href="#{html.escape(p)}">{html.escape(p)}</a>' for p in rows_by_participant
    )
    parts = [
        '<!doctype html><html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>NICO story replay</title><style>{_STYLE}</style></head><body><main>",
        "<h1>NICO story replay</h1>",
        f"<p>{o['participants']} participants told NICO a training story (the robot learned "
        "online from their ratings), then an evaluation story rated by the participant and by "
        "annotators.</p>",
        f"<p>Participants: {nav} · {_link(out, SUMMARY_JSON, 'summary.json')}</p>",
        "<h2>Headline</h2>",
        _table(
            ["evaluation story, fraction appropriate", "pre-trained actor", "online-trained actor"],
            headline,
        ),
        f"<p>Change after online training (participant): {_e(o['improvement'])}. {kappas}. "
        f"Skipped dialogues: {_e(o['skipped'])}.</p>",
        _figure(out, APPROPRIATENESS_PNG, "appropriateness (Fig. 9)"),
        _figure(out, MOOD_GRID_PNG, "the mood of every participant (Fig. 7)"),
    ]
    if real is not None:
        parts.append(_real_section(real))
    parts.append("<h2>What was run</h2><details><summary>settings, models, timings</summary>")
    parts.append(_table(["setting", "value"], settings) + "</details>")
    for pid, rows in rows_by_participant.items():
        parts.append(_participant(out, pid, rows, summary["participants"][pid], real))
    parts.append("</main></body></html>\n")
    path = out / INDEX_HTML
    with atomic_write(path, "w") as fh:
        fh.write("\n".join(parts))
    return path
