"""Training-curve and confusion-matrix images (matplotlib, Agg back-end, no display needed)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS
from affect.io import atomic_write

__all__ = ["plot_confusions", "plot_history"]


def _figure() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_history(path: str | os.PathLike[str], history: Sequence[Mapping[str, Any]]) -> None:
    """Loss and validation accuracy per epoch, one colour per training stage, as a PNG."""
    plt = _figure()
    fig, (ax_loss, ax_acc) = plt.subplots(1, 2, figsize=(10, 4))
    step = 0
    for stage in dict.fromkeys(h["stage"] for h in history):
        rows = [h for h in history if h["stage"] == stage]
        x = np.arange(step + 1, step + len(rows) + 1)
        step += len(rows)
        ax_loss.plot(x, [h["loss"] for h in rows], "o-", label=stage)
        ax_acc.plot(x, [h["val_accuracy"] for h in rows], "o-", label=stage)
    ax_loss.set(xlabel="epoch (all stages)", ylabel="training loss", title="Training loss")
    ax_acc.set(
        xlabel="epoch (all stages)",
        ylabel="accuracy",
        ylim=(0, 1),
        title="Validation accuracy (held-out actors)",
    )
    ax_acc.axhline(1 / len(EMOTIONS), color="grey", ls=":", label="chance")
    for ax in (ax_loss, ax_acc):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    with atomic_write(path) as fh:
        fig.savefig(fh, format="png", dpi=100)
    plt.close(fig)


def plot_confusions(
    path: str | os.PathLike[str], matrices: Mapping[str, npt.NDArray[np.int64]]
) -> None:
    """Row-normalised confusion matrices side by side (true emotion on the rows), as a PNG."""
    plt = _figure()
    fig, axes = plt.subplots(1, len(matrices), figsize=(4.2 * len(matrices), 4.2), squeeze=False)
    for ax, (name, m) in zip(axes[0], matrices.items(), strict=True):
        rows = m.sum(axis=1, keepdims=True)
        frac = np.divide(m, rows, out=np.zeros(m.shape), where=rows > 0)
        ax.imshow(frac, vmin=0, vmax=1, cmap="Blues")
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                ax.text(
                    j,
                    i,
                    str(m[i, j]),
                    ha="center",
                    va="center",
                    color="white" if frac[i, j] > 0.5 else "black",
                    fontsize=8,
                )
        acc = np.trace(m) / max(1, m.sum())
        ax.set(
            title=f"{name}: accuracy {acc:.2f}",
            xticks=range(len(EMOTIONS)),
            yticks=range(len(EMOTIONS)),
            xlabel="predicted",
            ylabel="true",
        )
        ax.set_xticklabels([e[:4] for e in EMOTIONS])
        ax.set_yticklabels([e[:4] for e in EMOTIONS])
    fig.tight_layout()
    with atomic_write(path) as fh:
        fig.savefig(fh, format="png", dpi=100)
    plt.close(fig)
