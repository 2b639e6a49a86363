"""The local Dask cluster starts no dashboard (no port 8787, no warning that it is taken), and
an interrupt ends its workers first, at once (issue 33, items 9 and 11)."""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
import textwrap
import urllib.error
import urllib.request
import warnings
from typing import Any

import pytest

from nicosim.cluster import dask_client
from tests.support import ROOT


def _http_port(dask_server: Any) -> tuple[str, int]:
    return (dask_server.http_server.address, dask_server.http_server.port)


def _scheduler_http(dask_scheduler: Any) -> tuple[str, int]:
    return _http_port(dask_scheduler)


def _worker_http(dask_worker: Any) -> tuple[str, int]:
    return _http_port(dask_worker)


def _status(where: tuple[str, int], path: str) -> int:
    host, port = where
    try:
        with urllib.request.urlopen(f"http://{host}:{port}{path}", timeout=10) as r:
            return int(r.status)
    except urllib.error.HTTPError as exc:
        return exc.code


def test_the_local_cluster_starts_no_dashboard_even_with_8787_taken() -> None:
    taken = socket.socket()
    with contextlib.suppress(OSError):  # already taken (another cluster): as good
        taken.bind(("127.0.0.1", 8787))
        taken.listen()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with dask_client(None, 1) as client:
                scheduler = client.run_on_scheduler(_scheduler_http)
                workers = list(client.run(_worker_http).values())
                pages = {
                    f"{where[1]}{path}": _status(where, path)
                    for where in [scheduler, *workers]
                    for path in ("/status", "/health", "/metrics", "/info/main/workers.html")
                }
    finally:
        taken.close()
    assert not [str(w.message) for w in caught if "already in use" in str(w.message)]
    # The HTTP server a scheduler starts even without a dashboard: loopback, a free port.
    assert scheduler[0] == "127.0.0.1" and scheduler[1] != 8787, scheduler
    assert all(host == "127.0.0.1" for host, _ in workers), workers
    assert set(pages.values()) == {404}, pages  # no dashboard, nor any other page


@pytest.mark.slow  # a cluster of two workers in a fresh process
def test_an_interrupt_ends_the_workers_at_once_before_the_cluster_closes() -> None:
    """With a task still running (a trial has no boundary to stop at), a graceful close waits
    4 s for the worker and kills it anyway, while the worker, closing under a heartbeat in
    flight, could log that heartbeat's traceback (the flaky tests/nicosim/test_interrupt.py
    tuning test). An interrupt ends the worker processes first: the cluster is closed in well
    under those 4 s, nothing is logged, and no worker outlives it."""
    code = textwrap.dedent(
        """
        import os, sys, time
        from nicosim.cluster import dask_client

        def busy():
            end = time.time() + 60
            while time.time() < end:
                sum(range(10_000))

        if __name__ == "__main__":
            try:
                with dask_client(None, 2) as client:
                    pids = list(client.run(os.getpid).values())
                    futures = [client.submit(busy, pure=False) for _ in pids]
                    while sum(map(len, client.processing().values())) < len(pids):
                        time.sleep(0.05)
                    time.sleep(1.5)  # running, heartbeats going
                    t0 = time.monotonic()
                    raise KeyboardInterrupt
            except KeyboardInterrupt:
                took = time.monotonic() - t0
            alive = [p for p in pids if os.path.exists(f"/proc/{p}")]
            print(f"{took:.2f} {alive}")
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    took, alive = done.stdout.split(maxsplit=1)
    assert float(took) < 2.5, (took, done.stderr)
    assert alive.strip() == "[]"
    assert done.stderr == "", done.stderr
