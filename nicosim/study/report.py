"""The study's report: ``STUDY/summary.json``, its figures and ``STUDY/index.html``.

* ``summary.json``: the design, and per condition
  (:func:`nicosim.study.stats.study_statistics`) each measure's mean with its 95 %
  bootstrap interval over participants, the paired difference against ``full`` with its
  interval and Wilcoxon p, kappa's distribution over runs and the learning curve over the
  training story;
* ``appropriateness.png``: the paper's Fig. 9 per condition, with the intervals as error bars;
* ``differences.png``: each condition minus ``full``, with intervals (a forest plot);
* ``kappa.png``: kappa's distribution per condition; ``learning.png``: the learning curves;
* ``faces.png``: each condition's evaluation appropriateness per portrayed emotion;
* ``moods-<condition>.png``: the mood over the dialogues of the first participants (seed
  ``seeds[0]``), one grid per condition;
* ``index.html``: the tables and figures, what "appropriate" means with the preset faces
  (``presets/``, :mod:`nicosim.replay.output.criteria`) and what was run.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from affect.io import atomic_write, write_json
from nicosim.replay.output.criteria import empathy_section
from nicosim.replay.output.figures import _pyplot, _save, plot_mood_grid
from nicosim.study.config import StudyConfig
from nicosim.study.execute import StudyResult
from nicosim.study.stats import MEASURES, study_statistics
from nicosim.templating import render
from nicosim.words import counted

__all__ = [
    "CONDITIONS_HEADER",
    "conditions_table",
    "conditions_text",
    "learning_figure",
    "write_study_report",
]

_LABEL = {"appropriateness": "participant", "annotator_appropriateness": "mean annotator"}
MOOD_PARTICIPANTS = 3


def _ci_err(mean: float | None, ci: list[float]) -> tuple[float, float, float]:
    m = np.nan if mean is None else mean
    return m, m - ci[0], ci[1] - m


def _fig9(stats: dict[str, Any], path: Path) -> None:
    plt = _pyplot()
    conds = list(stats["conditions"])
    fig, ax = plt.subplots(figsize=(1.6 * len(conds) + 2, 3.6))
    width = 0.38
    for j, measure in enumerate(MEASURES):
        vals = [
            _ci_err(
                stats["conditions"][c][measure]["mean"], stats["conditions"][c][measure]["ci95"]
            )
            for c in conds
        ]
        x = np.arange(len(conds)) + (j - 0.5) * width
        ax.bar(x, [v[0] for v in vals], width, label=_LABEL[measure])
        ax.errorbar(
            x,
            [v[0] for v in vals],
            yerr=[[v[1] for v in vals], [v[2] for v in vals]],
            fmt="none",
            ecolor="black",
            capsize=3,
        )
    ax.set_xticks(np.arange(len(conds)), conds)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("appropriate (fraction)")
    over = counted(stats["participants"], "participant")
    ax.set_title(f"Evaluation appropriateness, 95 % CI over {over}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def _differences(stats: dict[str, Any], path: Path) -> None:
    plt = _pyplot()
    others = [c for c in stats["conditions"] if c != "full"]
    fig, ax = plt.subplots(figsize=(8, 0.6 * max(1, len(others)) * 2 + 1.2))
    y = 0
    ticks, labels = [], []
    for c in others:
        for measure in MEASURES:
            d = stats["conditions"][c][measure].get("vs_full")
            if d is None or d["difference"] is None:
                continue
            m, lo, hi = _ci_err(d["difference"], d["ci95"])
            ax.errorbar(
                [m],
                [y],
                xerr=[[lo], [hi]],
                fmt="o",
                capsize=3,
                color="C0" if measure == MEASURES[0] else "C1",
            )
            ticks.append(y)
            labels.append(f"{c} ({_LABEL[measure]}) p={d['wilcoxon_p']:.3g}")
            y += 1
    ax.axvline(0, color="grey", lw=1)
    ax.set_yticks(ticks, labels, fontsize=8)
    ax.set_xlabel("difference from full (appropriate fraction), 95 % CI")
    ax.set_title("Each condition minus full (the paper's model)", fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def _faces(stats: dict[str, Any], path: Path) -> None:
    """Each condition's evaluation appropriateness per portrayed emotion (``faces``)."""
    plt = _pyplot()
    conds = list(stats["conditions"])
    emotions = sorted({e for c in conds for e in stats["conditions"][c]["faces"]})
    fig, ax = plt.subplots(figsize=(1.5 * len(emotions) + 2.5, 4.0))
    width = 0.8 / max(1, len(conds))
    for j, c in enumerate(conds):
        faces = stats["conditions"][c]["faces"]
        vals = [faces[e]["appropriateness"] if e in faces else np.nan for e in emotions]
        ax.bar(np.arange(len(emotions)) + (j - (len(conds) - 1) / 2) * width, vals, width, label=c)
    ax.set_xticks(np.arange(len(emotions)), [f"{e} portrayed" for e in emotions], fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("appropriate (fraction)")
    ax.set_title("Evaluation appropriateness per portrayed emotion (all runs)", fontsize=10)
    # Below the axes: inside, it would cover the tallest bars.
    ax.legend(fontsize=7, ncol=len(conds), loc="upper center", bbox_to_anchor=(0.5, -0.12))
    fig.tight_layout()
    _save(fig, path)


def _kappa(stats: dict[str, Any], path: Path) -> None:
    plt = _pyplot()
    conds = list(stats["conditions"])
    data = [[k for k in stats["conditions"][c]["kappa"]["runs"] if k is not None] for c in conds]
    fig, ax = plt.subplots(figsize=(1.4 * len(conds) + 2, 3.2))
    for i, d in enumerate(data):
        if d:
            ax.boxplot([d], positions=[i], widths=0.5)
            ax.plot(np.full(len(d), i) + np.linspace(-0.12, 0.12, len(d)), d, "k.", alpha=0.5)
    ax.set_xticks(range(len(conds)), conds)
    ax.set_ylabel("Cohen's kappa (per run)")
    ax.set_title("Agreement of participant and mean annotator")
    fig.tight_layout()
    _save(fig, path)


def _learning(stats: dict[str, Any], path: Path) -> None:
    _save(learning_figure(stats), path)


def learning_figure(stats: dict[str, Any]) -> Any:
    """``learning.png``: each condition's rated-appropriate fraction per training dialogue,
    its ticks at whole dialogue numbers (1, 2, 3, never 2.5)."""
    from matplotlib.ticker import MaxNLocator

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    for c, entry in stats["conditions"].items():
        curve = entry["learning_curve"]
        x = np.arange(1, len(curve) + 1)
        m = np.array([np.nan if p["mean"] is None else p["mean"] for p in curve])
        lo = np.array([p["ci95"][0] for p in curve])
        hi = np.array([p["ci95"][1] for p in curve])
        ax.plot(x, m, marker=".", label=c)
        ax.fill_between(x, lo, hi, alpha=0.15)
    ax.set_xlabel("training dialogue")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("rated appropriate (fraction)")
    ax.set_ylim(-0.05, 1.05)
    ax.set_title("Learning over the training story (95 % CI over participants)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _fmt(v: float | None) -> str:
    return "–" if v is None or np.isnan(v) else f"{v:.3f}"


def _interval(value: float | None, ci: list[float]) -> str:
    return f"{_fmt(value)} [{_fmt(ci[0])}, {_fmt(ci[1])}]"


def _row(condition: str, entry: dict[str, Any]) -> list[str]:
    """A condition's row of the page's table."""
    cells = [condition]
    for measure in MEASURES:
        m = entry[measure]
        cells.append(_interval(m["mean"], m["ci95"]))
        d = m.get("vs_full")
        vs = (
            "–"
            if d is None
            else f"{_interval(d['difference'], d['ci95'])}, p = {d['wilcoxon_p']:.3g}"
        )
        cells.append(vs)
    cells.append(_fmt(entry["kappa"]["median"]))
    return cells


CONDITIONS_HEADER = (
    "condition",
    "participant",
    "vs full",
    "mean annotator",
    "vs full",
    "kappa (median)",
)
"""The columns of the conditions table (the page's first table, the command's last words)."""


def conditions_table(stats: dict[str, Any]) -> list[list[str]]:
    """The rows of the conditions table of :func:`~nicosim.study.stats.study_statistics`'
    figures: per condition each measure's mean [95 % interval], its paired difference from
    ``full`` [interval] with the Wilcoxon p, and kappa's median; three decimals."""
    return [_row(c, entry) for c, entry in stats["conditions"].items()]


def conditions_text(stats: dict[str, Any]) -> str:
    """The conditions table as plain text, columns aligned (what ``nicosim study`` prints)."""
    table = [list(CONDITIONS_HEADER), *conditions_table(stats)]
    widths = [max(len(row[i]) for row in table) for i in range(len(CONDITIONS_HEADER))]
    lines = [
        "  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip()
        for row in table
    ]
    return "\n".join(lines)


def _mood_row(condition: str, entry: dict[str, Any]) -> list[str]:
    """A condition's row of the mood and learning table."""
    mood = entry["mood"]
    return [
        condition,
        _fmt(mood["mixed_share"]),
        _fmt(mood["carry"]),
        _fmt(mood["differs_from_full"]),
        _interval(entry["actor_shift"]["mean"], entry["actor_shift"]["ci95"]),
        _fmt(entry["shown_changed"]["mean"]),
    ]


def _what_was_run(study: StudyConfig) -> list[tuple[str, str]]:
    """The study's design, then every run's replay setting by its option with its value
    (the condition and the seed are each run's own)."""
    from nicosim.replay.config import OPTIONS

    population = ", ".join(f"{k} {v}" for k, v in dataclasses.asdict(study.population).items())
    rows = [
        ("conditions", ", ".join(study.conditions)),
        ("seeds", ", ".join(str(s) for s in study.seeds)),
        ("population", population),
    ]
    per_run = {"--condition", "--seed"}
    for o in OPTIONS:
        if o.option not in per_run:
            value = o.value(study.replay)
            if isinstance(value, bool):  # a flag: given or not, as on the replay's page
                value = "yes" if value else "no"
            rows.append((o.option, "-" if value is None else str(value)))
    return rows


def _oracle(study: StudyConfig) -> dict[str, Any]:
    """The document of the appropriateness oracle that every run of ``study`` rates with."""
    from affect.expression.appropriateness import AppropriatenessOracle

    path = study.replay.appropriateness
    return (AppropriatenessOracle.from_json(path) if path else AppropriatenessOracle()).to_json()


def write_study_report(out: Path, study: StudyConfig, result: StudyResult) -> Path:
    """Write the summary, the figures and the page; return the page's path."""
    stats = study_statistics(result.rows, study.conditions)
    summary: dict[str, Any] = {
        "design": study.to_json(),
        "runs": len(result.rows),
        "ran_now": result.ran,
        "seconds": result.seconds,
        "participants": {
            pid: {"actor": u.actor, "profile": u.profile.description}
            for pid, u in result.users.items()
        },
        "statistics": stats,
    }
    write_json(out / "summary.json", summary)
    _fig9(stats, out / "appropriateness.png")
    _kappa(stats, out / "kappa.png")
    _learning(stats, out / "learning.png")
    _faces(stats, out / "faces.png")
    has_full = "full" in study.conditions and len(study.conditions) > 1
    if has_full:
        _differences(stats, out / "differences.png")
    seed = study.seeds[0]
    pids = list(result.users)[:MOOD_PARTICIPANTS]
    for c in study.conditions:
        plot_mood_grid({p: result.rows[(c, seed, p)] for p in pids}, out / f"moods-{c}.png")

    figs = ["appropriateness.png"] + (["differences.png"] if has_full else [])
    figs += ["faces.png", "kappa.png", "learning.png"]
    figs += [f"moods-{c}.png" for c in study.conditions]
    page = render(
        "study.html",
        conditions=len(study.conditions),
        participants=study.participants,
        seeds=len(study.seeds),
        runs=len(result.rows),
        ran=result.ran,
        header=CONDITIONS_HEADER,
        rows=conditions_table(stats),
        warning=stats["warning"],
        mood_rows=[_mood_row(c, entry) for c, entry in stats["conditions"].items()],
        figures=figs,
        people=[(pid, v["actor"], v["profile"]) for pid, v in summary["participants"].items()],
        appropriate=empathy_section(out, _oracle(study)),
        settings=_what_was_run(study),
    )
    with atomic_write(out / "index.html", "w") as fh:
        fh.write(page)
    return out / "index.html"
