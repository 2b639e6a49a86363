"""The local Dask cluster: loopback only, and without the dashboard's diagnostics."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import dask
import distributed  # noqa: F401  (its configuration defaults)

from nicosim.cluster import dask_client


def _worker_timers(dask_worker: Any) -> tuple[bool, float, str | None, str | None]:
    pcs = dask_worker.periodic_callbacks
    env = os.environ
    return (
        "profile" in pcs,
        pcs["tick"].callback_time,
        env.get("MALLOC_TRIM_THRESHOLD_"),
        env.get("OMP_NUM_THREADS"),
    )


def _scheduler_tick(dask_scheduler: Any) -> float:
    return float(dask_scheduler.periodic_callbacks["tick"].callback_time)


def test_local_cluster_runs_without_the_dashboards_diagnostics() -> None:
    # Their defaults cost an idle worker ~56 ms of CPU a second (see nicosim.cluster).
    before = dask.config.get("distributed.worker.profile.enabled")
    with dask_client(None, 1) as client:
        workers = client.run(_worker_timers)
        tick = client.run_on_scheduler(_scheduler_tick)
        addresses = [client.scheduler.address, *workers]
    # No profiler, ticks every second, glibc's own trimming, one OpenMP thread.
    assert list(workers.values()) == [(False, 1000.0, None, "1")]
    assert tick == 1000.0
    assert all(a.startswith("tcp://127.0.0.1:") for a in addresses)
    assert dask.config.get("distributed.worker.profile.enabled") == before  # restored


def test_a_worker_freezes_its_long_lived_heap_once(tmp_path: Path) -> None:
    # After its first run a worker's modules and networks stay out of the collector's walks
    # (nicosim.study.execute._settle_heap); later objects are collected as before. Only in a
    # worker process: a process that runs a study's run itself keeps its collector as it was.
    import subprocess
    import sys

    script = tmp_path / "settle.py"
    script.write_text(
        "import gc\n"
        "import multiprocessing\n"
        "from nicosim.study.execute import _settle_heap\n"
        "def worker():\n"
        "    assert gc.get_freeze_count() == 0\n"
        "    _settle_heap(); n = gc.get_freeze_count(); assert n > 1000, n\n"
        "    cycle = []; cycle.append(cycle); _settle_heap()\n"
        "    assert gc.get_freeze_count() == n  # once per process\n"
        "    del cycle; assert gc.collect() >= 1  # a later cycle is still collected\n"
        "if __name__ == '__main__':\n"
        "    p = multiprocessing.get_context('spawn').Process(target=worker)\n"
        "    p.start(); p.join(); assert p.exitcode == 0, p.exitcode\n"
        "    _settle_heap(); assert gc.get_freeze_count() == 0  # not in the main process\n"
    )
    subprocess.run([sys.executable, str(script)], check=True, cwd=tmp_path)
