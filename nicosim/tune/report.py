"""A tuning's outputs in ``OUT/``: ``best.json``, ``trials.csv`` and ``trials.png``.

* ``best.json``: the best trial (number, value, searched parameters, and the whole
  configuration they make: a :class:`DDPGConfig`, or the perception's ``TrainConfig`` and
  ``MCCNNConfig``, as dictionaries), the default configuration's value beside it, the counts of
  trials, the settings and where the study is stored;
* ``trials.csv``: one row per trial (number, state, value, whether it is the default, every
  parameter, the training reward, seconds, the error of a failed one);
* ``trials.png``: the value of every trial with the best so far, the default marked, and one
  panel per parameter (value against the parameter), to see where the good region lies.
"""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path
from typing import Any

from affect.io import atomic_write, write_json
from nicosim.tune.objectives import expression_config, perception_configs
from nicosim.tune.run import TuneConfig, TuneResult
from nicosim.tune.space import SPACES

__all__ = ["best_config", "trials_table", "write_tune_report"]


def best_config(cfg: TuneConfig, params: dict[str, Any]) -> dict[str, Any]:
    """The whole configuration a point of the space makes (the first seed's)."""
    seed = cfg.seeds[0]
    if cfg.kind == "expression":
        return dict(expression_config(params, seed, cfg.episodes).to_dict())
    train, net = perception_configs(params, seed, cfg.identity())
    return {"train": dataclasses.asdict(train), "net": dataclasses.asdict(net)}


def _rows(study: Any, cfg: TuneConfig) -> list[dict[str, Any]]:
    names = [p.name for p in SPACES[cfg.kind]]
    rows = []
    for t in study.trials:
        rows.append(
            {
                "number": t.number,
                "state": t.state.name,
                "value": t.value,
                "default": bool(t.user_attrs.get("default", False)),
                **{n: t.params.get(n) for n in names},
                "training_reward": t.user_attrs.get("training_reward"),
                "seconds": t.user_attrs.get("seconds"),
                "error": t.user_attrs.get("error", ""),
            }
        )
    return rows


def trials_table(study: Any, cfg: TuneConfig, top: int = 10) -> str:
    """The best ``top`` complete trials as a text table (for the terminal)."""
    rows = [r for r in _rows(study, cfg) if r["value"] is not None]
    rows.sort(key=lambda r: -r["value"])
    names = [p.name for p in SPACES[cfg.kind]]
    lines = [f"{'trial':>5}  {'value':>7}  " + "  ".join(names)]
    for r in rows[:top]:
        vals = "  ".join(_fmt(r[n]).rjust(len(n)) for n in names)
        mark = "*" if r["default"] else " "
        lines.append(f"{r['number']:>4}{mark}  {r['value']:7.4f}  {vals}")
    lines.append("(* the project's default configuration)")
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _plot(study: Any, cfg: TuneConfig, path: Path) -> None:
    import numpy as np
    from matplotlib.ticker import MaxNLocator, NullFormatter

    from nicosim.replay.output.figures import _pyplot, _save

    plt = _pyplot()
    rows = [r for r in _rows(study, cfg) if r["value"] is not None]
    space = SPACES[cfg.kind]
    cols = 4
    prow = -(-len(space) // cols)
    fig = plt.figure(figsize=(12, 3.2 + 2.4 * prow))
    grid = fig.add_gridspec(1 + prow, cols, height_ratios=[1.5] + [1.0] * prow)
    ax = fig.add_subplot(grid[0, :])
    x = np.array([r["number"] for r in rows])
    y = np.array([r["value"] for r in rows])
    ax.plot(x, y, "o", ms=4, color="tab:blue", label="trial")
    if len(y):
        ax.step(x, np.maximum.accumulate(y), where="post", color="tab:orange", label="best so far")
    for r in rows:
        if r["default"]:
            ax.plot(r["number"], r["value"], "*", ms=14, color="tab:red", label="default")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("trial")
    ax.set_ylabel("held-out reward" if cfg.kind == "expression" else "validation accuracy")
    ax.set_title(f"nicosim tune {cfg.kind}: {len(rows)} trials (TPE)")
    handles, labels = ax.get_legend_handles_labels()
    seen = dict(zip(labels, handles, strict=True))
    ax.legend(seen.values(), seen.keys(), fontsize=8)
    for i, p in enumerate(space):
        a = fig.add_subplot(grid[1 + i // cols, i % cols])
        vals = [r[p.name] for r in rows]
        if p.kind == "choice":
            pos = {c: j for j, c in enumerate(p.choices)}
            vals = [pos.get(v, -1) for v in vals]
            a.set_xticks(range(len(p.choices)), [str(c) for c in p.choices], fontsize=7)
            a.set_xlim(-0.5, len(p.choices) - 0.5)
        a.scatter(vals, y, s=10)
        for v, r in zip(vals, rows, strict=True):
            if r["default"]:
                a.plot(v, r["value"], "*", ms=9, color="tab:red")
        if p.log:
            a.set_xscale("log")
            a.xaxis.set_minor_formatter(NullFormatter())
        a.set_title(p.name, fontsize=9)
        a.tick_params(labelsize=7)
    fig.tight_layout()
    _save(fig, path)


def write_tune_report(out: Path, cfg: TuneConfig, result: TuneResult) -> Path:
    """Write ``best.json``, ``trials.csv`` and ``trials.png``; return ``best.json``'s path."""
    from optuna.trial import TrialState

    study = result.study
    rows = _rows(study, cfg)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]) if rows else ["number"])
    writer.writeheader()
    writer.writerows(rows)
    with atomic_write(out / "trials.csv", "w") as fh:
        fh.write(buf.getvalue())
    _plot(study, cfg, out / "trials.png")
    best = study.best_trial
    default = [r for r in rows if r["default"] and r["value"] is not None]
    states = [t.state for t in study.trials]
    doc = {
        "kind": cfg.kind,
        "study_name": study.study_name,
        "storage": result.storage,
        "sampler": "optuna.samplers.TPESampler",
        "objective": "held-out reward of the noise-free actor (maximised)"
        if cfg.kind == "expression"
        else "fused validation accuracy on held-out actors (maximised)",
        "best": {
            "trial": best.number,
            "value": best.value,
            "params": best.params,
            "config": best_config(cfg, best.params),
        },
        "default": {"trial": default[0]["number"], "value": default[0]["value"]}
        if default
        else None,
        "trials": {
            "complete": states.count(TrialState.COMPLETE),
            "failed": states.count(TrialState.FAIL),
            "ran_now": result.ran,
        },
        "settings": cfg.identity(),
    }
    write_json(out / "best.json", doc)
    return out / "best.json"
