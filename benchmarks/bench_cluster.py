"""The local Dask cluster's own CPU: what its processes burn while a task runs.

Prints ONE JSON line. A 1-worker :func:`nicosim.cluster.dask_client` cluster runs one task that
sleeps ``--seconds``; the worker process's CPU time over the task (all its threads: Dask's own,
the task's thread only sleeps) and this process's (the client, the scheduler and the nanny)
are divided by the task's wall time: milliseconds of CPU per second, which a real task pays by
sharing the cores and the worker's GIL with them. Measured with Dask's default settings
(``dask_defaults``) and with nicosim's (``nicosim``: :data:`nicosim.cluster.QUIET_LOCAL_CLUSTER`),
alternately, ``--repeats`` times each; the medians, and ``saving`` = 1 - nicosim / defaults of
the total. CPU time, unlike wall time, hardly depends on what else the machine runs.

    .venv/bin/python benchmarks/bench_cluster.py [--seconds 10] [--repeats 2]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

import dask
import distributed  # noqa: F401  (its configuration defaults)

from nicosim import cluster


def _sleep(seconds: float) -> float:
    """A task: sleep; return its process's CPU seconds meanwhile."""
    c = time.process_time()
    time.sleep(seconds)
    return time.process_time() - c


def _measure(seconds: float, quiet: bool) -> dict[str, float]:
    with cluster.dask_client(None, 1, quiet=quiet) as client:
        client.submit(_sleep, 0.1, pure=False).result()  # the worker is up and warm
        own = time.process_time()
        t = time.perf_counter()
        worker = client.submit(_sleep, seconds, pure=False).result()
        wall = time.perf_counter() - t
        own = time.process_time() - own
    return {"worker_ms_per_s": 1000 * worker / wall, "client_ms_per_s": 1000 * own / wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=2)
    args = parser.parse_args()
    runs: dict[str, list[dict[str, float]]] = {"dask_defaults": [], "nicosim": []}
    load = [round(os.getloadavg()[0], 2)]
    for _ in range(args.repeats):
        for name in runs:
            runs[name].append(_measure(args.seconds, quiet=name == "nicosim"))
            load.append(round(os.getloadavg()[0], 2))
    out: dict[str, Any] = {}
    for name, got in runs.items():
        med = {k: round(statistics.median(r[k] for r in got), 1) for k in got[0]}
        out[name] = med | {"total_ms_per_s": round(sum(med.values()), 1)}
    saving = 1 - out["nicosim"]["total_ms_per_s"] / out["dask_defaults"]["total_ms_per_s"]
    print(
        json.dumps(
            out
            | {
                "saving": round(saving, 3),
                "settings": cluster.QUIET_LOCAL_CLUSTER,
                "seconds": args.seconds,
                "repeats": args.repeats,
                "dask": dask.__version__,
                "load": load,
                "cpus": os.cpu_count(),
            }
        )
    )


if __name__ == "__main__":
    main()
