"""What ``nicosim train expression`` shows: the reward curve and the gallery of learned faces."""

from __future__ import annotations

from pathlib import Path
from typing import Final

import numpy as np

from affect.emotions import EMOTIONS
from affect.expression.ddpg import DDPG
from affect.expression.mood_vectors import one_hot

__all__ = ["GALLERY_MOODS", "plot_reward_curve", "render_gallery"]


def _mix(**shares: float) -> np.ndarray:
    m = np.zeros(len(EMOTIONS), dtype=np.float32)
    for name, share in shares.items():
        m[EMOTIONS.index(name)] = share
    return m


GALLERY_MOODS: Final[dict[str, np.ndarray]] = {
    **{e: one_hot(i) for i, e in enumerate(EMOTIONS)},
    "anger+sadness": _mix(anger=0.5, sadness=0.5),
    "happiness+surprise": _mix(happiness=0.5, surprise=0.5),
    "happiness+neutral": _mix(happiness=0.5, neutral=0.5),
    "sadness+neutral": _mix(sadness=0.6, neutral=0.4),
}
"""The moods whose learned faces the gallery shows."""


def plot_reward_curve(
    path: Path, rewards: list[float], evals: list[tuple[int, float]], window: int = 50
) -> None:
    """Reward per episode, its running mean and the held-out evaluations (the paper's Fig. 6a)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from affect.io import atomic_write

    r = np.asarray(rewards, dtype=np.float64)
    episodes = np.arange(1, len(r) + 1)
    running = np.array([np.nanmean(r[max(0, i - window + 1) : i + 1]) for i in range(len(r))])
    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=120)
    ax.plot(episodes, r, ".", ms=2, alpha=0.3, color="0.5", label="episode reward")
    ax.plot(episodes, running, color="C3", lw=2, label=f"average of last {window} (exploring)")
    if evals:
        e = np.asarray(evals)
        ax.plot(e[:, 0], e[:, 1], "o-", ms=3, color="C0", label="actor, held-out moods")
    ax.set(xlabel="episode", ylabel="reward", ylim=(0, 1), title="Expression learning: reward")
    ax.legend(loc="lower right")
    fig.tight_layout()
    with atomic_write(path) as fh:
        fig.savefig(fh, format="png")
    plt.close(fig)


def render_gallery(folder: Path, agent: DDPG) -> list[Path]:
    """The actor's face for each of :data:`GALLERY_MOODS` (one PNG each, and a contact sheet)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from affect.io import atomic_write
    from nicosim.head import NicoHead
    from nicosim.render import write_png

    folder.mkdir(parents=True, exist_ok=True)
    codes = agent.act_batch(np.stack(list(GALLERY_MOODS.values())))
    written, images = [], []
    with NicoHead() as head:
        for name, code in zip(GALLERY_MOODS, codes, strict=True):
            head.set_expression(code)
            image = head.render("front", 320, 240)
            written.append(write_png(folder / f"{name}.png", image))
            images.append(image)
    cols = 5
    rows = -(-len(images) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.4 * cols, 2.1 * rows), dpi=110)
    for ax in axes.flat:
        ax.axis("off")
    for ax, name, image in zip(axes.flat, GALLERY_MOODS, images, strict=False):
        ax.imshow(image)
        ax.set_title(name, fontsize=9)
    fig.tight_layout()
    with atomic_write(folder / "gallery.png") as fh:
        fig.savefig(fh, format="png")
    plt.close(fig)
    return [*written, folder / "gallery.png"]
