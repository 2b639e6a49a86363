"""The Dask cluster a study's runs or a tuning's trials go to.

:func:`dask_client` gives a :class:`distributed.Client` of a :class:`distributed.LocalCluster`
of worker processes (one thread each: a replay or a trial is single-threaded) bound to
127.0.0.1 with no dashboard, so nothing listens beyond the loopback; or, with
``scheduler="tcp://HOST:PORT"``, of a running scheduler (started by hand with ``dask
scheduler``, by dask-jobqueue on Slurm or PBS, or on Kubernetes), whose workers must see the
same file system and import this nicosim.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from nicosim.errors import InvalidInput

__all__ = ["check_scheduler", "dask_client"]


def check_scheduler(address: str | None) -> None:
    """Refuse a ``--scheduler`` that is not ``tcp://HOST:PORT`` (or ``tls://``)."""
    if address is not None and not address.startswith(("tcp://", "tls://")):
        raise InvalidInput(f"--scheduler {address!r}: expected tcp://HOST:PORT")


@contextmanager
def dask_client(scheduler: str | None, workers: int) -> Iterator[Any]:
    """A Dask client: of ``scheduler``'s cluster, or of a local one bound to 127.0.0.1."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    with (
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            silence_logs=40,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client
