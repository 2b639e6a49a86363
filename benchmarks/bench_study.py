"""Population-study benchmark: Dask's scaling and overhead, and what the shared perception saves.

Prints ONE JSON line. A small but real study (the real networks and renderer, models trained
briefly; by default 3 conditions x 4 participants x 1 seed = 12 runs of a 4 + 2 dialogue story
taken from the built-in stories) is run, after a one-condition warm-up study that renders the
participants' recordings into the models cache (so no timed run renders a clip). The host's
speed drifts between minutes by more than the 5 % the overhead must be resolved to (the same
run took 17 s and 26 s a few minutes apart here), so every comparison is made between
measurements taken side by side:

* **the scheduler's overhead, paired run by run.** One process that runs replays one after
  another (``serial``: the library's ``run_spec``, no Dask, spawned with the environment the
  study's local cluster gives its worker processes, ``distributed.nanny.pre-spawn-environ`` of
  :data:`nicosim.cluster.QUIET_LOCAL_CLUSTER`) and a local cluster of one worker process are
  both started; then every run of the study is done by each, back to back (alternately
  first), into two study folders of their own (each with its own shared perception).
  ``scheduler_overhead_per_task_s`` is the mean of (the cluster's run - the same run in the
  serial process), timed where the study times it (from submission to result) and
  ``scheduler_overhead_fraction`` its share of a serial run, with a 95 % percentile-bootstrap
  interval over the pairs (``..._ci95``: what the run-to-run noise allows); ``dispatch_s`` is
  the part spent outside the task (Dask's submission, scheduling, transfer: client time - the
  worker's own timing of the run). The one-off costs of a study are given apart (``fixed_s``: the
  cluster's start and close against the serial process's), with
  ``scheduler_overhead_fraction_with_fixed`` for a study of this size.
* **scaling, whole studies in ABBA order.** Studies of 1 and of 2 worker processes, each into
  a fresh folder with its own cluster (start and close included, as ``nicosim study`` runs),
  in the order 1, 2, 2, 1 (``--rounds`` times), so a drift that is linear over the block
  cancels; ``scaling_efficiency`` = (time with 1 worker / time with 2) / 2 over the sums, and
  ``runs_per_minute`` from the same sums. Each study also gives its CPU seconds (this process
  and its children, the worker processes included): ``scaling_cpu_efficiency`` = 1-worker CPU
  / 2-worker CPU says what a second worker process adds to the work. The 1-minute load
  average before and after each study says how busy the machine was.
* **shared perception**: a 2-worker study in which every run perceives its own clips, between
  the two 2-worker studies of the (first) ABBA block; ``shared_perception_saving`` = 1 -
  (their mean time / its time).

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_study.py [--cache DIR] [--participants 4]
        [--rounds 1] [--skip-unshared] [--skip-paired]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import os
import platform
import resource
import statistics
import tempfile
import time
import traceback
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from nicosim.cache.models import ensure_models
from nicosim.cluster import QUIET_LOCAL_CLUSTER, dask_client
from nicosim.participants.story import builtin_story
from nicosim.study.config import StudyConfig, load_study
from nicosim.study.execute import RunSpec, plan_study, run_spec, run_study

TINY_MODELS = {
    "actors": 2,
    "statements": 1,
    "epochs_vision": 1,
    "epochs_audio": 1,
    "epochs_joint": 1,
    "gwr_epochs": 3,
    "expression_episodes": 40,
}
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
    return {
        "wall_s": round(wall, 2),
        "cpu_s": round(_cpu() - cpu, 2),
        **result.seconds,
        "load_before": before,
        "load_after": _load(),
    }


def _worker_env() -> dict[str, str]:
    """The environment a study's local cluster gives its worker processes."""
    import dask
    import distributed  # noqa: F401  (its configuration defaults)

    with dask.config.set(QUIET_LOCAL_CLUSTER):
        spawn = dask.config.get("distributed.nanny.pre-spawn-environ")
    return {k: str(v) for k, v in spawn.items()}


def _timed_run(spec: RunSpec) -> tuple[str, float, float]:
    """Run ``spec`` here (a Dask task, or in the serial process): its name, wall and CPU s."""
    wall, cpu = time.perf_counter(), time.process_time()
    name = run_spec(spec)
    return name, time.perf_counter() - wall, time.process_time() - cpu


def _serial_loop(conn: Connection) -> None:
    """The serial process: run each spec received, reply with its timing (or the error)."""
    conn.send("ready")
    while (spec := conn.recv()) is not None:
        try:
            conn.send(_timed_run(spec))
        except BaseException:
            conn.send(traceback.format_exc())
            raise


class _SerialProcess:
    """One spawned process that runs replays one after another, as a worker's environment."""

    def __init__(self) -> None:
        ctx = multiprocessing.get_context("spawn")  # as Dask's nannies start their workers
        self.conn, child = ctx.Pipe()
        saved = dict(os.environ)
        os.environ.pop("MALLOC_TRIM_THRESHOLD_", None)
        os.environ.update(_worker_env())
        try:
            t = time.perf_counter()
            self.process = ctx.Process(target=_serial_loop, args=(child,), daemon=True)
            self.process.start()
            assert self.conn.recv() == "ready"
            self.start_s = time.perf_counter() - t
        finally:
            os.environ.clear()
            os.environ.update(saved)

    def run(self, spec: RunSpec) -> tuple[str, float, float]:
        self.conn.send(spec)
        reply = self.conn.recv()
        if isinstance(reply, str):
            raise RuntimeError(f"the serial process failed on {spec.name}:\n{reply}")
        return reply

    def close(self) -> float:
        t = time.perf_counter()
        self.conn.send(None)
        self.process.join()
        return time.perf_counter() - t


SIDES = ("serial", "w1")
TIMES = ("wall_s", "task_s")


def _paired(root: Path, study: StudyConfig, cache: Path) -> dict[str, Any]:
    """Every run of ``study`` by a serial process and by a 1-worker cluster, side by side."""
    models = ensure_models(cache, study.models, progress=False)
    plans = {w: plan_study(root / w, study, models, cache) for w in SIDES}
    for w in plans:
        (root / w).mkdir(parents=True)
    serial = _SerialProcess()
    t = time.perf_counter()
    client_cm = dask_client(None, 1)
    client = client_cm.__enter__()
    cluster_start = time.perf_counter() - t
    rows = []
    try:
        for i, (s_spec, c_spec) in enumerate(zip(plans["serial"], plans["w1"], strict=True)):
            row: dict[str, Any] = {"run": s_spec.name}
            for side in SIDES if i % 2 == 0 else SIDES[::-1]:
                t = time.perf_counter()
                if side == "serial":
                    _, inner, cpu = serial.run(s_spec)
                else:
                    future = client.submit(_timed_run, c_spec, key=f"run-{c_spec.name}", pure=False)
                    _, inner, cpu = future.result()
                row[side] = {"wall_s": time.perf_counter() - t, "task_s": inner, "cpu_s": cpu}
            rows.append(row)
    finally:
        t = time.perf_counter()
        client_cm.__exit__(None, None, None)
        cluster_close = time.perf_counter() - t
        serial_close = serial.close()
    n = len(rows)
    serial_s = sum(r["serial"]["wall_s"] for r in rows)
    w1_s = sum(r["w1"]["wall_s"] for r in rows)
    diffs = [r["w1"]["wall_s"] - r["serial"]["wall_s"] for r in rows]
    dispatch = [r["w1"]["wall_s"] - r["w1"]["task_s"] for r in rows]
    # Which overheads the run-to-run noise allows: a percentile bootstrap over the pairs.
    rng = np.random.default_rng(0)
    pick = rng.integers(0, n, size=(10_000, n))
    serial_w = np.array([r["serial"]["wall_s"] for r in rows])
    w1_w = np.array([r["w1"]["wall_s"] for r in rows])
    boot = w1_w[pick].sum(axis=1) / serial_w[pick].sum(axis=1) - 1
    fixed = {
        "cluster_start": cluster_start,
        "cluster_close": cluster_close,
        "serial_start": serial.start_s,
        "serial_close": serial_close,
    }
    extra = cluster_start + cluster_close - serial.start_s - serial_close
    return {
        "runs": n,
        "serial_run_s": serial_s / n,
        "w1_run_s": w1_s / n,
        "scheduler_overhead_per_task_s": (w1_s - serial_s) / n,
        "scheduler_overhead_fraction": (w1_s - serial_s) / serial_s,
        "scheduler_overhead_fraction_ci95": [float(q) for q in np.percentile(boot, [2.5, 97.5])],
        "scheduler_overhead_median_s": statistics.median(diffs),
        "dispatch_s": {"mean": statistics.fmean(dispatch), "max": max(dispatch)},
        "scheduler_cpu_overhead_fraction": sum(r["w1"]["cpu_s"] for r in rows)
        / sum(r["serial"]["cpu_s"] for r in rows)
        - 1,
        "fixed_s": fixed,
        "scheduler_overhead_fraction_with_fixed": (w1_s - serial_s + extra) / serial_s,
        "per_run": [
            {"run": r["run"], **{f"{side}_{k}": r[side][k] for side in SIDES for k in TIMES}}
            for r in rows
        ],
    }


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
        "--skip-paired", action="store_true", help="no paired serial/1-worker measurement"
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=1,
        help="ABBA blocks of 1- and 2-worker studies (1, 2, 2, 1 each; 0: none)",
    )
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    with tempfile.TemporaryDirectory(prefix="bench_study_") as tmp:
        root = Path(tmp)
        cache = args.cache or root / "cache"
        study = load_study(_write_study(root, args))
        t = time.perf_counter()
        ensure_models(cache, study.models, progress=False)
        models_s = time.perf_counter() - t
        # The recordings do not depend on the condition: one condition renders them all.
        warm_study = dataclasses.replace(study, conditions=study.conditions[-1:])
        warm = _timed_study(root / "warm-up", warm_study, cache, workers=2)
        paired = None if args.skip_paired else _paired(root / "paired", study, cache)
        blocks: list[dict[str, Any]] = []
        unshared = None
        for r in range(args.rounds):
            block: dict[str, Any] = {}
            for k, workers in enumerate((1, 2, 2, 1)):
                if k == 2 and r == 0 and not args.skip_unshared:  # between the 2-worker ones
                    unshared = _timed_study(
                        root / "unshared", study, cache, workers=2, share_perception=False
                    )
                block.setdefault(f"w{workers}", []).append(
                    _timed_study(root / f"r{r}-{k}-w{workers}", study, cache, workers=workers)
                )
            blocks.append(block)
    runs = len(study.conditions) * study.participants * len(study.seeds)

    def total(key: str, workers: int, blocks: list[dict[str, Any]]) -> float:
        return sum(m[key] for b in blocks for m in b[f"w{workers}"])

    scaling = None
    if blocks:
        w1, w2 = total("wall_s", 1, blocks), total("wall_s", 2, blocks)
        studies = 2 * len(blocks)  # of each size
        scaling = {
            "scaling_efficiency": w1 / w2 / 2,
            "scaling_efficiency_per_block": [
                total("wall_s", 1, [b]) / total("wall_s", 2, [b]) / 2 for b in blocks
            ],
            "scaling_cpu_efficiency": total("cpu_s", 1, blocks) / total("cpu_s", 2, blocks),
            "runs_per_minute": {
                "workers_1": 60 * runs * studies / w1,
                "workers_2": 60 * runs * studies / w2,
            },
        }
    saving = None
    if unshared is not None and blocks:
        shared = blocks[0]["w2"]
        saving = {
            key: round(1 - statistics.fmean(m[key] for m in shared) / unshared[key], 3)
            for key in ("wall_s", "cpu_s")
        }

    def rounded(x: Any) -> Any:
        if isinstance(x, float):
            return round(x, 3)
        if isinstance(x, dict):
            return {k: rounded(v) for k, v in x.items()}
        if isinstance(x, list):
            return [rounded(v) for v in x]
        return x

    print(
        json.dumps(
            rounded(
                {
                    "runs": runs,
                    "dialogues_per_run": args.training_dialogues + args.evaluation_dialogues,
                    "design": {
                        "conditions": list(study.conditions),
                        "participants": study.participants,
                        "seeds": list(study.seeds),
                        "models": dataclasses.asdict(study.models),
                    },
                    "scaling": scaling,
                    "paired": paired,
                    "shared_perception_saving": saving,
                    "seconds": {
                        "models": models_s,
                        "warm_up": warm,
                        "blocks": blocks,
                        "workers_2_unshared": unshared,
                    },
                    "cpus": os.cpu_count(),
                    "machine": platform.machine(),
                }
            )
        )
    )


if __name__ == "__main__":
    main()
