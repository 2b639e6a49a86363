"""Population-study benchmark: Dask's scaling and overhead, and what the shared perception saves.

Prints ONE JSON line. A small but real study (the real networks and renderer, models trained
briefly; by default 3 conditions x 4 participants x 1 seed = 12 runs of a 4 + 2 dialogue story
taken from the built-in stories) is run, after a one-condition warm-up study that renders the
participants' recordings into the models cache (so no timed study renders a clip):

* ``serial``: the same 12 replays one after another in one fresh Python process (the library's
  ``run_spec``, no Dask), with the shared perception and the environment the study's local
  cluster gives its worker processes (``distributed.nanny.pre-spawn-environ`` of
  :data:`nicosim.cluster.QUIET_LOCAL_CLUSTER`: one BLAS/OpenMP thread): the baseline;
* ``workers_1`` / ``workers_2``: :func:`nicosim.population.execute.run_study` on a local cluster of
  1 and of 2 worker processes, with the shared perception; each into a fresh folder;
* ``no_shared_perception``: as ``workers_2``, every run perceiving its own clips.

Figures: ``runs_per_minute`` (1 and 2 workers; study wall time, cluster start included);
``scaling_efficiency`` = (time with 1 worker / time with 2) / 2;
``scheduler_overhead_per_task_s`` = (1-worker study - serial) / runs, and its share of a serial
run's time, ``scheduler_overhead_fraction`` (with the cluster's start; ``..._after_start``
without it); ``shared_perception_saving`` = 1 - (time with sharing / time without), with 2
workers. Each measurement also gives its CPU seconds (this process and its children, the
worker processes included), so ``scheduler_cpu_overhead_fraction`` = (1-worker study's CPU -
serial CPU) / serial CPU says what Dask costs whatever else the machine runs, and
``scaling_cpu_efficiency`` = 1-worker study's CPU / 2-worker study's CPU says what a second
worker process adds to the work (1.0: nothing; 2 workers then reach 2x wherever 2 cores are
free). The 1-minute load average before and after each measurement, and the CPU count, say how
busy the machine was (on a machine shared with other jobs, 2 workers cannot reach 2x).

With ``--rounds N`` the serial, 1-worker and 2-worker measurements are repeated N times, in a
rotating order (each comes first, second and last in turn), and every figure is the median of
the rounds' (``per_round`` lists them): the host's speed drifts between minutes by more than
the 5 % a single pass would have to resolve.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_study.py [--cache DIR] [--participants 4]
        [--rounds 3] [--skip-unshared]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from nicosim.cluster import QUIET_LOCAL_CLUSTER
from nicosim.population.config import StudyConfig, load_study
from nicosim.population.execute import plan_study, run_spec, run_study
from nicosim.replay.models import ensure_models
from nicosim.replay.story import builtin_story

TINY_MODELS = {"actors": 2, "statements": 1, "epochs_vision": 1, "epochs_audio": 1,
               "epochs_joint": 1, "gwr_epochs": 3, "expression_episodes": 40}  # fmt: skip
"""Real networks, briefly trained: a run costs what it costs with the default models."""


def _short_story(kind: str, n: int, path: Path) -> Path:
    """The first ``n`` dialogues of a built-in story, as a story file."""
    story = builtin_story(kind)
    text = f'format = 1\ntitle = "{story.title} (first {n})"\n'
    for d in story.dialogues[:n]:
        text += (
            f"\n[[dialogue]]\ntext = {json.dumps(d.text)}\nemotion = {json.dumps(d.emotion)}\n"
            f"duration = {d.duration_s}\n"
        )
    path.write_text(text)
    return path


def _load() -> float:
    return round(os.getloadavg()[0], 2)


def _cpu() -> float:
    """CPU seconds of this process and of its children that have ended (with theirs)."""
    own, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _timed_study(out: Path, study: StudyConfig, cache: Path, **kw: Any) -> dict[str, Any]:
    before, cpu = _load(), _cpu()
    t = time.perf_counter()
    result = run_study(out, study, cache=cache, progress=False, **kw)
    wall = time.perf_counter() - t
    assert result.ran == len(result.rows), "a timed study found runs already done"
    return {"wall_s": round(wall, 2), "cpu_s": round(_cpu() - cpu, 2), **result.seconds,
            "load_before": before, "load_after": _load()}  # fmt: skip


def _serial(out: Path, config: Path, cache: Path) -> dict[str, Any]:
    """The study's runs one after another in a fresh process with a Dask worker's environment."""
    import dask
    import distributed  # noqa: F401  (its configuration defaults)

    with dask.config.set(QUIET_LOCAL_CLUSTER):  # what the study's local cluster sets
        spawn = dask.config.get("distributed.nanny.pre-spawn-environ")
    env = {k: v for k, v in os.environ.items() if k != "MALLOC_TRIM_THRESHOLD_"}
    env |= {k: str(v) for k, v in spawn.items()}
    cmd = [sys.executable, __file__, "--serial-into", str(out), "--study", str(config),
           "--cache", str(cache)]  # fmt: skip
    before, cpu = _load(), _cpu()
    t = time.perf_counter()
    subprocess.run(cmd, check=True, env=env)
    wall = time.perf_counter() - t
    return {"wall_s": round(wall, 2), "cpu_s": round(_cpu() - cpu, 2),
            "load_before": before, "load_after": _load()}  # fmt: skip


def _run_serially(out: Path, study: StudyConfig, cache: Path) -> None:
    models = ensure_models(cache, study.models, progress=False)
    for spec in plan_study(out, study, models, cache):
        run_spec(spec)


def _write_study(root: Path, args: argparse.Namespace) -> Path:
    """The benchmark's study file (the documented TOML format)."""
    _short_story("training", args.training_dialogues, root / "training.toml")
    _short_story("evaluation", args.evaluation_dialogues, root / "evaluation.toml")
    conditions = json.dumps(args.conditions.split(","))
    models = "".join(f"{k} = {v}\n" for k, v in TINY_MODELS.items())
    path = root / "study.toml"
    path.write_text(
        f"format = 1\nconditions = {conditions}\nparticipants = {args.participants}\n"
        'seeds = [0]\ntraining_story = "training.toml"\nevaluation_story = "evaluation.toml"\n'
        f"\n[models]\n{models}"
    )
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cache", type=Path, help="models cache (default: a fresh one)")
    parser.add_argument("--participants", type=int, default=4)
    parser.add_argument("--conditions", default="full,no-memory,pretrained")
    parser.add_argument("--training-dialogues", type=int, default=4)
    parser.add_argument("--evaluation-dialogues", type=int, default=2)
    parser.add_argument(
        "--skip-unshared", action="store_true", help="no study without shared perception"
    )
    parser.add_argument(
        "--rounds", type=int, default=1,
        help="measure serial, 1 and 2 workers this many times, in a rotating order; the "
        "figures are the medians of the rounds' (the host's speed drifts between minutes)",
    )  # fmt: skip
    # Used by the serial baseline's own process:
    parser.add_argument("--serial-into", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--study", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    if args.serial_into is not None:
        _run_serially(args.serial_into, load_study(args.study), args.cache)
        return
    with tempfile.TemporaryDirectory(prefix="bench_study_") as tmp:
        root = Path(tmp)
        cache = args.cache or root / "cache"
        config = _write_study(root, args)
        study = load_study(config)
        t = time.perf_counter()
        ensure_models(cache, study.models, progress=False)
        models_s = time.perf_counter() - t
        # The recordings do not depend on the condition: one condition renders them all.
        warm_study = dataclasses.replace(study, conditions=study.conditions[-1:])
        warm = _timed_study(root / "warm-up", warm_study, cache, workers=2)
        measure = {
            "serial": lambda r: _serial(root / f"r{r}-serial", config, cache),
            "w1": lambda r: _timed_study(root / f"r{r}-w1", study, cache, workers=1),
            "w2": lambda r: _timed_study(root / f"r{r}-w2", study, cache, workers=2),
        }
        order = list(measure)
        rounds: list[dict[str, dict[str, Any]]] = []
        for r in range(max(1, args.rounds)):
            turn = order[r % 3 :] + order[: r % 3]  # each config first, second and last in turn
            rounds.append({name: measure[name](r) for name in turn})
        unshared = None
        if not args.skip_unshared:
            unshared = _timed_study(root / "w2-unshared", study, cache, workers=2,
                                    share_perception=False)  # fmt: skip
    runs = len(study.conditions) * study.participants * len(study.seeds)

    def figures(m: dict[str, dict[str, Any]]) -> dict[str, float]:
        serial, one, two = m["serial"], m["w1"], m["w2"]
        per_run = serial["wall_s"] / runs
        overhead = (one["wall_s"] - serial["wall_s"]) / runs
        after_start = (one["wall_s"] - one["cluster"] - serial["wall_s"]) / runs
        return {
            "serial_wall_s": serial["wall_s"], "w1_wall_s": one["wall_s"],
            "w2_wall_s": two["wall_s"],
            "scaling_efficiency": one["wall_s"] / two["wall_s"] / 2,
            "scaling_cpu_efficiency": one["cpu_s"] / two["cpu_s"],
            "serial_run_s": per_run,
            "scheduler_overhead_per_task_s": overhead,
            "scheduler_overhead_fraction": overhead / per_run,
            "scheduler_overhead_per_task_after_start_s": after_start,
            "scheduler_overhead_fraction_after_start": after_start / per_run,
            "scheduler_cpu_overhead_fraction": (one["cpu_s"] - serial["cpu_s"]) / serial["cpu_s"],
        }  # fmt: skip

    per_round = [figures(m) for m in rounds]
    med = {k: statistics.median(f[k] for f in per_round) for k in per_round[0]}
    serial, one, two = rounds[-1]["serial"], rounds[-1]["w1"], rounds[-1]["w2"]

    def saving(key: str) -> float | None:
        return None if unshared is None else round(1 - two[key] / unshared[key], 3)

    print(
        json.dumps(
            {
                "runs": runs,
                "dialogues_per_run": args.training_dialogues + args.evaluation_dialogues,
                "design": {
                    "conditions": list(study.conditions),
                    "participants": study.participants,
                    "seeds": list(study.seeds),
                    "models": dataclasses.asdict(study.models),
                },
                "rounds": len(rounds),
                "runs_per_minute": {
                    "serial": round(60 * runs / med["serial_wall_s"], 2),
                    "workers_1": round(60 * runs / med["w1_wall_s"], 2),
                    "workers_2": round(60 * runs / med["w2_wall_s"], 2),
                },
                **{k: round(v, 3) for k, v in med.items() if not k.endswith("wall_s")},
                "per_round": [{k: round(v, 3) for k, v in f.items()} for f in per_round],
                "shared_perception_saving": saving("wall_s"),
                "shared_perception_cpu_saving": saving("cpu_s"),
                "seconds": {
                    "models": round(models_s, 1),
                    "warm_up": warm,
                    "serial": serial,  # the last round's
                    "workers_1": one,
                    "workers_2": two,
                    "workers_2_unshared": unshared,
                },
                "cpus": os.cpu_count(),
                "machine": platform.machine(),
            }
        )
    )


if __name__ == "__main__":
    main()
