"""Figures of a story replay: the robot's mood over the interactions (the paper's Fig. 7) and
the appropriateness of its expressions (Fig. 9). Matplotlib with the Agg back-end, PNGs
written atomically.

:data:`EMOTION_COLOURS` is the one palette of the replay: the figures and the video's mood
bars both use it, so an emotion has the same colour everywhere.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from affect.emotions import EMOTIONS
from affect.io import atomic_write
from nicosim.replay.log import DialogueRow

__all__ = [
    "EMOTION_COLOURS",
    "emotion_rgb",
    "mood_evolution_figure",
    "mood_grid_figure",
    "plot_appropriateness",
    "plot_mood_evolution",
    "plot_mood_grid",
]

EMOTION_COLOURS: dict[str, str] = {
    "anger": "#d62728",
    "happiness": "#f2b701",
    "sadness": "#1f77b4",
    "surprise": "#9467bd",
    "neutral": "#a0a0a0",
}
"""Hex colour of each emotion, in :data:`affect.emotions.EMOTIONS` order."""


def emotion_rgb(emotion: str) -> tuple[int, int, int]:
    """The palette colour of ``emotion`` as an (R, G, B) tuple of 0-255 ints."""
    h = EMOTION_COLOURS[emotion].lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: str | os.PathLike[str]) -> None:
    plt = _pyplot()
    with atomic_write(path) as fh:
        fig.savefig(fh, format="png", dpi=100)
    plt.close(fig)


def _mood_axes(ax: Any, rows: Sequence[DialogueRow], title: str) -> None:
    """The mood's fractions as stacked areas over the interactions (as the paper's Fig. 7
    draws them: each emotion's band is its fraction of the mood's nodes), evaluation marked."""
    x = np.array([int(r["step"]) + 1 for r in rows])
    mood = np.array([r["mood"] for r in rows], dtype=float).reshape(len(rows), len(EMOTIONS))
    if len(rows):
        ax.stackplot(
            x,
            mood.T,
            colors=[EMOTION_COLOURS[e] for e in EMOTIONS],
            labels=list(EMOTIONS),
            alpha=0.9,
            linewidth=0,
        )
    evaluation = [int(r["step"]) + 1 for r in rows if r["phase"] == "evaluation"]
    if evaluation:
        # A light veil keeps the colours readable; the line and labels mark the phases.
        start = min(evaluation) - 0.5
        ax.axvspan(start, max(evaluation) + 0.5, color="white", alpha=0.25, lw=0)
        ax.axvline(start, color="black", lw=1.5)
        top = ax.get_xaxis_transform()
        ax.text(start - 0.3, 1.01, "training", ha="right", va="bottom", fontsize=8, transform=top)
        ax.text(start + 0.3, 1.01, "evaluation", ha="left", va="bottom", fontsize=8, transform=top)
    skipped = [int(r["step"]) + 1 for r in rows if r["status"] != "ok"]
    for s in skipped:
        ax.axvline(s, color="black", ls=":", lw=0.8)
    ax.set(xlabel="interaction", ylabel="mood (fraction)", ylim=(0, 1))
    ax.set_title(title, pad=14)
    if len(x):
        ax.set_xlim(x.min() - 0.5, x.max() + 0.5)


def plot_mood_evolution(rows: Sequence[DialogueRow], path: str | os.PathLike[str]) -> None:
    """One participant's mood over the training and evaluation dialogues (Fig. 7), as a PNG.

    Args:
        rows: the participant's log rows, in order.
        path: the PNG to write.
    """
    _save(mood_evolution_figure(rows), path)


def mood_evolution_figure(rows: Sequence[DialogueRow]) -> Any:
    """The figure of :func:`plot_mood_evolution` (its legend inside the figure)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.6))
    pid = rows[0]["participant"] if rows else "?"
    _mood_axes(ax, rows, f"{pid}: the robot's mood over the interactions")
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=8, title="emotion")
    fig.tight_layout()
    return fig


def plot_mood_grid(
    rows_by_participant: Mapping[str, Sequence[DialogueRow]], path: str | os.PathLike[str]
) -> None:
    """Every participant's mood evolution in one grid of panels (three per row), as a PNG."""
    _save(mood_grid_figure(rows_by_participant), path)


def mood_grid_figure(rows_by_participant: Mapping[str, Sequence[DialogueRow]]) -> Any:
    """The figure of :func:`plot_mood_grid`; its legend, below the panels, takes as many rows
    as it needs to fit the figure's width (one participant's panel is narrower than five
    emotions in a row)."""
    plt = _pyplot()
    n = max(1, len(rows_by_participant))
    cols = min(3, n)
    nrows = math.ceil(n / cols)
    fig, axes = plt.subplots(
        nrows, cols, figsize=(4.2 * cols, 2.9 * nrows + 0.6), squeeze=False, sharey=True
    )
    flat = list(axes.flat)
    for ax, (pid, rows) in zip(flat, rows_by_participant.items(), strict=False):
        _mood_axes(ax, rows, pid)
    for ax in flat[len(rows_by_participant) :]:
        ax.set_visible(False)
    handles, labels = flat[0].get_legend_handles_labels()
    renderer = fig.canvas.get_renderer()
    for ncol in range(max(1, len(labels)), 0, -1):
        legend = fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=9)
        width = legend.get_window_extent(renderer).width
        if width <= 0.98 * fig.bbox.width or ncol == 1:
            break
        legend.remove()
    below = legend.get_window_extent(renderer).height / fig.bbox.height
    fig.suptitle("The robot's mood over the interactions")
    fig.tight_layout(rect=(0, below + 0.01, 1, 1))
    return fig


def _fraction(values: Sequence[bool | None]) -> float:
    known = [bool(v) for v in values if v is not None]
    return float(np.mean(known)) if known else math.nan


def _mean(values: Sequence[float | None]) -> float:
    known = [float(v) for v in values if v is not None]
    return float(np.mean(known)) if known else math.nan


def _grouped_bars(ax: Any, labels: list[str], series: dict[str, list[float]]) -> None:
    width = 0.8 / len(series)
    x = np.arange(len(labels))
    for i, (name, values) in enumerate(series.items()):
        bars = ax.bar(x + (i - (len(series) - 1) / 2) * width, values, width, label=name)
        ax.bar_label(bars, fmt="%.2f", fontsize=7, padding=1)
    ax.set_xticks(x, labels)
    ax.set(ylim=(0, 1.3), ylabel="fraction appropriate")
    ax.set_yticks(np.linspace(0, 1, 6))
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", ncol=len(series))


def plot_appropriateness(
    rows_by_participant: Mapping[str, Sequence[DialogueRow]],
    path: str | os.PathLike[str],
    kappa: float | None,
    real: Mapping[str, float | None] | None = None,
    real_label: str = "mean real annotator",
) -> None:
    """Appropriateness of the robot's faces on the evaluation story (Fig. 9), as a PNG.

    Left: per participant, the fraction of evaluation dialogues the participant rated
    appropriate beside the mean annotator's (the simulated annotators', or the real ones'
    when ``real`` is given). Right: the participant's ratings of the pre-trained actor
    (baseline) against the online-trained one. The last group of each panel is the mean over
    participants.

    Args:
        rows_by_participant: each participant's log rows.
        path: the PNG to write.
        kappa: Cohen's kappa of participant and mean annotator, or None when undefined.
        real: per participant, the real annotators' appropriateness of the online-trained
            faces (:mod:`nicosim.web.results`); None: the simulated annotators are drawn.
        real_label: the legend of the real annotators' bars.
    """
    plt = _pyplot()
    labels, part, annot, base = [], [], [], []
    for pid, rows in rows_by_participant.items():
        ev = [r for r in rows if r["phase"] == "evaluation"]
        labels.append(pid)
        part.append(_fraction([r["participant_rating"] for r in ev]))
        if real is None:
            annot.append(_mean([r["annotator_mean"] for r in ev]))
        else:
            value = real.get(pid)
            annot.append(math.nan if value is None else float(value))
        baselines = [r.get("baseline") for r in ev]
        base.append(_fraction([b.get("participant_rating") if b else None for b in baselines]))
    labels.append("mean")
    for values in (part, annot, base):
        finite = [v for v in values if not math.isnan(v)]
        values.append(float(np.mean(finite)) if finite else math.nan)
    fig, (ax_l, ax_r) = plt.subplots(1, 2, figsize=(12, 4))
    who = "mean annotator" if real is None else real_label
    _grouped_bars(ax_l, labels, {"participant": part, who: annot})
    k = "undefined" if kappa is None else f"{kappa:.2f}"
    ax_l.set_title(f"Participant and {who} evaluations (kappa = {k})")
    _grouped_bars(ax_r, labels, {"pre-trained actor": base, "online-trained actor": part})
    ax_r.set_title("Participant ratings: pre-trained vs online-trained actor")
    fig.tight_layout()
    _save(fig, path)
