"""Simulated raters against a running study server, for ``bench_raters.py`` and the load and
fault tests (``tests/nicosim/web/test_study_server.py``); a benchmark's helper, not part of the
library.

Each rater is an async HTTP client (aiohttp: about a tenth of httpx's processor time per
request, which matters with the server on the same two cores) with its own connection, as a
browser has: it takes a personal link from a shared pool, reads its state, and posts a rating
for every trial left (random valid answers), either back to back or at a person's pace (one
rating every ``pace_s`` seconds, on a fixed schedule, so a slow answer does not make the next
one later).
When its link is done it takes the next one, until the pool is empty or the deadline passes.
Every answer is recorded: its latency, its HTTP status and, for an acknowledged rating, what
was acknowledged, so a test can check the database against it.
"""

from __future__ import annotations

import asyncio
import random
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from affect.emotions import EMOTIONS

__all__ = ["Acked", "LoadResult", "run_raters"]


@dataclass(frozen=True)
class Acked:
    """A rating the server acknowledged (stored now or before)."""

    token: str
    position: int
    response: str
    emotion: str


@dataclass
class LoadResult:
    """What the raters saw."""

    latencies_s: list[float] = field(default_factory=list)
    """Seconds from sending each rating to its answer (acknowledged ratings only)."""
    acked: list[Acked] = field(default_factory=list)
    statuses: dict[str, int] = field(default_factory=dict)
    """How many answers of each kind (``200 stored``, ``409``, ``error``, ...)."""
    seconds: float = 0.0
    """Wall time of the whole run."""

    def count(self, key: str) -> None:
        self.statuses[key] = self.statuses.get(key, 0) + 1


async def _rater(
    client: Any,
    base: str,
    pool: list[str],
    result: LoadResult,
    seed: int,
    pace_s: float | None,
    deadline: float,
    start: float,
) -> None:
    import aiohttp

    sent = 0
    while pool and time.monotonic() < deadline:
        token = pool.pop()
        try:
            async with client.get(f"{base}/a/{token}/state") as r:
                state = await r.json()
        except (aiohttp.ClientError, ValueError):
            result.count("error")
            return
        for position in range(1, int(state["total"]) + 1):
            if pace_s is not None:  # a fixed schedule: one rating every pace_s
                await asyncio.sleep(max(0.0, start + sent * pace_s - time.monotonic()))
            if time.monotonic() >= deadline:
                return
            # The answers depend on (seed, link, trial) only: a rating sent again is the same.
            answer = random.Random(f"{seed}/{token}/{position}")
            response = answer.choice(("appropriate", "inappropriate"))
            emotion = answer.choice(EMOTIONS)
            body = {
                "position": position,
                "response": response,
                "emotion": emotion,
                "rt_ms": answer.randrange(300, 4000),
            }
            t = time.perf_counter()
            try:
                async with client.post(f"{base}/a/{token}/rating", json=body) as r:
                    answer = await r.json()
                    status = r.status
            except (TimeoutError, aiohttp.ClientError, ValueError):
                result.count("error")  # e.g. the server was killed: not acknowledged
                return
            sent += 1
            if status == 200:
                result.latencies_s.append(time.perf_counter() - t)
                result.count(f"200 {answer['outcome']}")
                result.acked.append(Acked(token, position, response, emotion))
            else:
                result.count(str(status))


async def _run(
    base: str, tokens: Sequence[str], raters: int, pace_s: float | None, seconds: float, seed: int
) -> LoadResult:
    import aiohttp

    result = LoadResult()
    pool = list(reversed(tokens))
    start = time.monotonic()
    deadline = start + seconds
    timeout = aiohttp.ClientTimeout(total=30.0)
    clients = [
        aiohttp.ClientSession(connector=aiohttp.TCPConnector(limit=1), timeout=timeout)
        for _ in range(raters)
    ]
    try:
        # Raters start spread over one pace interval, as people do not click in step.
        async def one(k: int) -> None:
            offset = (k / raters) * pace_s if pace_s else 0.0
            await asyncio.sleep(offset)
            await _rater(clients[k], base, pool, result, seed, pace_s, deadline, start + offset)

        await asyncio.gather(*(one(k) for k in range(raters)))
    finally:
        await asyncio.gather(*(c.close() for c in clients))
    result.seconds = time.monotonic() - start
    return result


def run_raters(
    base: str,
    tokens: Sequence[str],
    *,
    raters: int = 50,
    pace_s: float | None = None,
    seconds: float = 60.0,
    seed: int = 0,
) -> LoadResult:
    """Run ``raters`` concurrent raters over the links ``tokens`` against ``base``.

    Args:
        base: the server's URL (``http://127.0.0.1:PORT``).
        tokens: the annotators' tokens, taken in turn by whichever rater is free.
        raters: concurrent raters.
        pace_s: seconds between one rater's ratings (None: back to back).
        seconds: the deadline of the whole run.
        seed: seeds the answers.
    """
    return asyncio.run(_run(base, tokens, raters, pace_s, seconds, seed))
