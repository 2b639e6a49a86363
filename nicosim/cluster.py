"""The Dask cluster a study's runs or a tuning's trials go to.

:func:`dask_client` gives a :class:`distributed.Client` of a :class:`distributed.LocalCluster`
of worker processes (one thread each: a replay or a trial is single-threaded) bound to
127.0.0.1 with no dashboard, so nothing listens beyond the loopback; or, with
``scheduler="tcp://HOST:PORT"``, of a running scheduler (started by hand with ``dask
scheduler``, by dask-jobqueue on Slurm or PBS, or on Kubernetes), whose workers must see the
same file system and import this nicosim.

The local cluster runs with Dask's diagnostics that only a dashboard would show turned down
(:data:`QUIET_LOCAL_CLUSTER`): with their defaults, an idle worker burns about 56 ms of CPU per
second and the client's process (scheduler, nannies) about 45 ms, which a replay's worker,
competing for the same cores and for its own GIL, pays for in every run; with them, 4 and 8 ms.
A ``--scheduler`` cluster keeps its own configuration.

The local cluster has no dashboard, nor any other HTTP page (:data:`NO_DASHBOARD`): a Dask
scheduler starts an HTTP server even without its dashboard, on port 8787 unless told otherwise,
and warned that the port was in use whenever another study or tuning was running; it now
listens on a free loopback port and serves nothing.

On an interrupt (a :class:`KeyboardInterrupt`, :class:`nicosim.interrupt.Interrupted`
included) the local cluster's worker processes are ended first, at once, and only then the
nannies, the client and the scheduler closed. A graceful close cannot finish anyway while a
task still runs (a trial has no dialogue boundary to stop at; a study's runs have been asked to
stop at theirs and waited for before): the nanny would wait 4 s and kill the process all the
same, and meanwhile the worker, closing its connections under a heartbeat in flight, logged the
heartbeat's failure with a traceback.
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, Final

from nicosim.errors import InvalidInput

__all__ = ["NO_DASHBOARD", "QUIET_LOCAL_CLUSTER", "check_scheduler", "dask_client"]

QUIET_LOCAL_CLUSTER: Final[dict[str, Any]] = {
    # The statistical profiler samples every thread's stack every 10 ms, for the dashboard's
    # profile page (the local cluster has no dashboard).
    "distributed.worker.profile.enabled": False,
    # Each server's event loop wakes every 20 ms to measure its own responsiveness (a
    # dashboard and Prometheus metric; also the "event loop was unresponsive" warning).
    "distributed.admin.tick.interval": "1s",
    # CPU, memory, network and disk counters for the dashboard's system page, every 0.5 s.
    "distributed.admin.system-monitor.interval": "5s",
    # The memory limit is still enforced, checked every second rather than every 0.1 s.
    "distributed.worker.memory.monitor-interval": "1s",
    # Dask's nannies also set MALLOC_TRIM_THRESHOLD_=65536 in their workers (to hand freed
    # memory back at once); setting it also stops glibc from raising its mmap threshold, so
    # every array above 128 KiB is mapped and unmapped afresh: a replay in a worker took
    # about 12 % more CPU, in the kernel (page faults). One BLAS/OpenMP thread is kept.
    "distributed.nanny.pre-spawn-environ": {
        "OMP_NUM_THREADS": 1,
        "MKL_NUM_THREADS": 1,
        "OPENBLAS_NUM_THREADS": 1,
    },
}
"""Dask settings of the local cluster (its scheduler, nannies and worker processes)."""

NO_DASHBOARD: Final[dict[str, Any]] = {
    # The pages a scheduler's and a worker's HTTP server serve without the dashboard
    # (health, Prometheus metrics, info, the workers' proxy): none.
    "distributed.scheduler.http.routes": [],
    "distributed.worker.http.routes": [],
}
"""Dask settings of the local cluster, quiet or not: no HTTP pages (it has no dashboard)."""


def check_scheduler(address: str | None) -> None:
    """Refuse a ``--scheduler`` that is not ``tcp://HOST:PORT`` (or ``tls://``)."""
    if address is not None and not address.startswith(("tcp://", "tls://")):
        raise InvalidInput(f"--scheduler {address!r}: expected tcp://HOST:PORT")


@contextmanager
def dask_client(scheduler: str | None, workers: int, *, quiet: bool = True) -> Iterator[Any]:
    """A Dask client: of ``scheduler``'s cluster, or of a local one bound to 127.0.0.1 (with
    :data:`QUIET_LOCAL_CLUSTER` unless not ``quiet``: then with the Dask configuration as it
    is, e.g. for ``benchmarks/bench_cluster.py``'s comparison)."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    with (
        # Set for the cluster's whole life: a nanny restarting a killed worker passes it on.
        dask.config.set({**NO_DASHBOARD, **(QUIET_LOCAL_CLUSTER if quiet else {})}),
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,  # no dashboard (its Bokeh pages)
            # ... and the HTTP server a scheduler starts all the same on a free port, not on
            # 8787 (taken by another study's cluster: a warning); loopback only.
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=40,
        ) as cluster,
        Client(cluster) as client,
    ):
        try:
            yield client
        except KeyboardInterrupt:
            _end_workers(cluster)
            raise


def _end_workers(cluster: Any) -> None:
    """End a local cluster's worker processes at once (SIGKILL), their nannies told not to
    restart them; the cluster's close then finds them ended."""
    for nanny in list(cluster.workers.values()):
        with contextlib.suppress(Exception):  # a nanny or a process already gone
            nanny.close_gracefully()  # the status under which it restarts no worker
            if (pid := nanny.pid) is not None:
                os.kill(pid, signal.SIGKILL)
