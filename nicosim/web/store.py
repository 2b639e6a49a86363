"""The study's SQLite database: trials, annotators and their ratings, durable once acknowledged.

One file, ``study.sqlite``, in WAL mode (readers never wait for the writer, and a reader in
another process, an export say, sees only committed ratings). Ratings are written by one
:class:`RatingWriter` thread: it takes every rating waiting in its queue, stores each with one
``INSERT`` (each rating all or nothing: the statement is its own unit, and one that fails is
rolled back alone), commits the group, and only then tells each submitter its outcome. With
``synchronous=FULL`` the commit returns after the WAL is fsynced, so an acknowledged rating
survives a kill of the server and a power cut as well; grouping pays that fsync (about 3 ms on
this machine's disk) once per group instead of once per rating. ``NORMAL`` would survive a kill
but could lose the last acknowledged ratings on a power cut.

A rating is keyed by (annotator, position in their order), and (annotator, trial) is unique
too: a repeated submission is stored once (``duplicate``, or ``conflict`` when it says
something else than the stored one, which is kept). The schema carries its version
(``PRAGMA user_version``); a database of another version is refused with a clear message.
"""

from __future__ import annotations

import asyncio
import json
import queue
import sqlite3
import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Final, Literal

from affect.errors import NicosimError

__all__ = [
    "SCHEMA_VERSION",
    "Annotator",
    "Outcome",
    "RatingWriter",
    "Store",
    "StoreError",
    "StoredRating",
    "Submission",
    "Trial",
    "TrialSpec",
]

SCHEMA_VERSION: Final = 1
FORMAT: Final = "nicosim.web"
RESPONSES: Final = ("appropriate", "inappropriate")
KINDS: Final = ("interaction", "attention")

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE trials (
    id INTEGER PRIMARY KEY,
    stimulus TEXT NOT NULL UNIQUE,
    kind TEXT NOT NULL CHECK (kind IN ('interaction', 'attention')),
    file TEXT NOT NULL,
    info TEXT NOT NULL
);
CREATE TABLE annotators (
    id INTEGER PRIMARY KEY,
    label TEXT NOT NULL UNIQUE,
    token_hash TEXT NOT NULL UNIQUE,
    created TEXT NOT NULL
);
CREATE TABLE ratings (
    annotator INTEGER NOT NULL REFERENCES annotators (id),
    position INTEGER NOT NULL CHECK (position >= 1),
    trial INTEGER NOT NULL REFERENCES trials (id),
    response TEXT NOT NULL CHECK (response IN ('appropriate', 'inappropriate')),
    emotion TEXT NOT NULL,
    rt_ms INTEGER NOT NULL CHECK (rt_ms >= 0),
    received TEXT NOT NULL,
    PRIMARY KEY (annotator, position),
    UNIQUE (annotator, trial)
) WITHOUT ROWID;
"""


class StoreError(NicosimError):
    """The study database is missing, unreadable, of another format or version, or failing."""


@dataclass(frozen=True)
class TrialSpec:
    """A trial to create: what is shown and what is known about it."""

    stimulus: str
    """Its name in the export (e.g. ``P1-e01-online``, ``check-1``)."""
    kind: Literal["interaction", "attention"]
    file: str
    """The MP4, relative to the study folder."""
    info: Mapping[str, Any]
    """Participant, dialogue, actor, emotions (an interaction); the instruction (a check)."""


@dataclass(frozen=True)
class Trial(TrialSpec):
    """A trial of the study."""

    id: int = 0


@dataclass(frozen=True)
class Annotator:
    """An invited annotator (only their token's hash is stored)."""

    id: int
    label: str
    """Their pseudonym in the export (``A01``, ...)."""
    token_hash: str
    created: str


@dataclass(frozen=True)
class Submission:
    """One rating as submitted (already validated)."""

    annotator: int
    position: int
    """1-based position in the annotator's order."""
    trial: int
    response: str
    """``appropriate`` or ``inappropriate``."""
    emotion: str
    """The emotion the annotator saw the person show (one of the five)."""
    rt_ms: int
    """Response time in milliseconds, from the end of the video to the answer."""


@dataclass(frozen=True)
class StoredRating(Submission):
    """A rating in the database."""

    received: str = ""
    """When the server received it (UTC, ISO 8601 with milliseconds)."""


Outcome = Literal["stored", "duplicate", "conflict", "failed"]
"""What became of a submission: stored now, stored before with the same answers, stored
before with other answers (kept), or not stored (the database failed; nothing changed)."""


def now() -> str:
    """The current UTC time as ISO 8601 with milliseconds."""
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def connect(path: Path) -> sqlite3.Connection:
    """A connection with the study's settings (autocommit mode: transactions are explicit)."""
    conn = sqlite3.connect(path, isolation_level=None, timeout=10.0)
    conn.execute("PRAGMA busy_timeout = 10000")
    conn.execute("PRAGMA synchronous = FULL")
    conn.execute("PRAGMA foreign_keys = ON")
    return conn


class Store:
    """The study database, for reading and for the few writes that are not ratings.

    Args:
        path: ``study.sqlite``.

    Raises:
        StoreError: no such file, not a study database, or another schema version.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise StoreError(f"{self.path}: no study database here")
        try:
            self.conn = connect(self.path)
            version = self.conn.execute("PRAGMA user_version").fetchone()[0]
            fmt = self.conn.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{self.path}: not a study database ({exc})") from None
        if fmt is None or fmt[0] != FORMAT:
            raise StoreError(f"{self.path}: not a study database (format {fmt})")
        if version != SCHEMA_VERSION:
            raise StoreError(
                f"{self.path}: study schema version {version}, this nicosim reads version "
                f"{SCHEMA_VERSION}"
            )

    @classmethod
    def create(
        cls, path: str | Path, meta: Mapping[str, str], trials: Iterable[TrialSpec]
    ) -> Store:
        """Create the database with its schema, ``meta`` and ``trials``, in one transaction."""
        p = Path(path)
        if p.exists():
            raise StoreError(f"{p}: already exists")
        conn = connect(p)
        try:
            conn.execute("PRAGMA journal_mode = WAL")  # kept in the file
            conn.executescript("BEGIN IMMEDIATE;" + _SCHEMA)
            rows = {"format": FORMAT, **meta}
            conn.executemany("INSERT INTO meta VALUES (?, ?)", sorted(rows.items()))
            conn.executemany(
                "INSERT INTO trials (stimulus, kind, file, info) VALUES (?, ?, ?, ?)",
                [(t.stimulus, t.kind, t.file, json.dumps(dict(t.info))) for t in trials],
            )
            conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")
            conn.execute("COMMIT")
        finally:
            conn.close()
        return cls(p)

    def close(self) -> None:
        """Close the connection."""
        self.conn.close()

    def meta(self) -> dict[str, str]:
        """The study's key-value settings."""
        return dict(self.conn.execute("SELECT key, value FROM meta").fetchall())

    def trials(self) -> list[Trial]:
        """Every trial, by id."""
        rows = self.conn.execute("SELECT id, stimulus, kind, file, info FROM trials ORDER BY id")
        return [Trial(s, k, f, json.loads(i), id=n) for n, s, k, f, i in rows]

    def annotator(self, token_hash: str) -> Annotator | None:
        """The annotator with this token hash, or None."""
        row = self.conn.execute(
            "SELECT id, label, token_hash, created FROM annotators WHERE token_hash = ?",
            (token_hash,),
        ).fetchone()
        return None if row is None else Annotator(*row)

    def annotators(self) -> list[Annotator]:
        """Every annotator, in the order they were invited."""
        rows = self.conn.execute(
            "SELECT id, label, token_hash, created FROM annotators ORDER BY id"
        )
        return [Annotator(*r) for r in rows]

    def add_annotators(self, token_hashes: Sequence[str]) -> list[Annotator]:
        """Invite annotators (labels ``A01``, ``A02``, ... continue the existing ones)."""
        created = now()
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            start = self.conn.execute("SELECT COUNT(*) FROM annotators").fetchone()[0]
            width = max(2, len(str(start + len(token_hashes))))
            self.conn.executemany(
                "INSERT INTO annotators (label, token_hash, created) VALUES (?, ?, ?)",
                [(f"A{start + k + 1:0{width}d}", h, created) for k, h in enumerate(token_hashes)],
            )
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        return [a for h in token_hashes if (a := self.annotator(h)) is not None]

    def rated(self, annotator: int) -> dict[int, StoredRating]:
        """An annotator's stored ratings by position."""
        return {r.position: r for r in self.ratings(annotator)}

    def ratings(self, annotator: int | None = None) -> list[StoredRating]:
        """Stored ratings (all, or one annotator's), by annotator and position."""
        sql = "SELECT annotator, position, trial, response, emotion, rt_ms, received FROM ratings"
        args: tuple[int, ...] = ()
        if annotator is not None:
            sql, args = sql + " WHERE annotator = ?", (annotator,)
        rows = self.conn.execute(sql + " ORDER BY annotator, position", args)
        return [StoredRating(*r) for r in rows]


@dataclass
class _Pending:
    submission: Submission
    done: Callable[[Outcome], None]


class RatingWriter:
    """The one thread that writes ratings, in group commits (see the module docstring).

    Args:
        path: ``study.sqlite`` (made by :meth:`Store.create`).
        max_group: most ratings in one commit.
    """

    def __init__(self, path: str | Path, max_group: int = 256) -> None:
        self.path = Path(path)
        self.max_group = max_group
        self._queue: queue.SimpleQueue[_Pending | None] = queue.SimpleQueue()
        if not self.path.is_file():
            raise StoreError(f"{self.path}: no study database here")
        self._thread = threading.Thread(target=self._run, name="rating-writer", daemon=True)
        self._thread.start()

    def submit(self, submission: Submission, done: Callable[[Outcome], None]) -> None:
        """Queue a rating; ``done(outcome)`` is called from the writer thread after the commit."""
        self._queue.put(_Pending(submission, done))

    async def store(self, submission: Submission) -> Outcome:
        """Store a rating and wait (without blocking the event loop) until it is committed."""
        loop = asyncio.get_running_loop()
        future: asyncio.Future[Outcome] = loop.create_future()

        def done(outcome: Outcome) -> None:
            loop.call_soon_threadsafe(_resolve, future, outcome)

        self.submit(submission, done)
        return await future

    def close(self) -> None:
        """Store what is queued, then stop the thread."""
        self._queue.put(None)
        self._thread.join()

    def _run(self) -> None:
        conn = connect(self.path)
        try:
            while True:
                first = self._queue.get()
                if first is None:
                    return
                group = [first]
                stop = False
                while len(group) < self.max_group:
                    try:
                        item = self._queue.get_nowait()
                    except queue.Empty:
                        break
                    if item is None:
                        stop = True
                        break
                    group.append(item)
                outcomes = _commit(conn, [p.submission for p in group])
                for pending, outcome in zip(group, outcomes, strict=True):
                    pending.done(outcome)
                if stop:
                    return
        finally:
            conn.close()


def _resolve(future: asyncio.Future[Outcome], outcome: Outcome) -> None:
    if not future.done():  # the request may have been cancelled (client gone)
        future.set_result(outcome)


_INSERT = (
    "INSERT INTO ratings (annotator, position, trial, response, emotion, rt_ms, received) "
    "VALUES (?, ?, ?, ?, ?, ?, ?) ON CONFLICT DO NOTHING"
)


def _commit(conn: sqlite3.Connection, group: Sequence[Submission]) -> list[Outcome]:
    """Insert a group of ratings in one transaction; the outcome of each."""
    outcomes: list[Outcome] = []
    received = now()
    try:
        conn.execute("BEGIN IMMEDIATE")
        for s in group:
            try:
                cur = conn.execute(
                    _INSERT,
                    (s.annotator, s.position, s.trial, s.response, s.emotion, s.rt_ms, received),
                )
            except sqlite3.IntegrityError:  # e.g. an unknown trial: this rating alone fails
                outcomes.append("failed")
                continue
            if cur.rowcount == 1:
                outcomes.append("stored")
                continue
            old = conn.execute(
                "SELECT position, trial, response, emotion FROM ratings WHERE annotator = ? "
                "AND (position = ? OR trial = ?)",
                (s.annotator, s.position, s.trial),
            ).fetchall()
            same = old == [(s.position, s.trial, s.response, s.emotion)]
            outcomes.append("duplicate" if same else "conflict")
        conn.execute("COMMIT")
    except sqlite3.Error:
        if conn.in_transaction:
            conn.execute("ROLLBACK")
        return ["failed"] * len(group)
    return outcomes
