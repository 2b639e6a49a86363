"""The study folder ``OUT/study/`` of a finished replay: made once, then opened by every server.

It holds ``study.sqlite`` (:mod:`nicosim.web.store`), ``stimuli/`` (one MP4 per evaluation
interaction and actor, :mod:`nicosim.web.stimuli`), ``admin.txt`` (the study's admin token)
and ``invites.txt`` (every annotator's personal token), the last two readable by their owner
only. The folder is built under a temporary name and renamed into place, under a lock, so a
kill leaves no half-made study and two commands started at once make one study.

Attention checks are instructed-response trials: one of the study's videos with the
instruction to give a stated answer whatever it shows. **Exclusion rule**: an annotator who
answers more than ``max_failed_checks`` (default 0) of the checks otherwise than instructed
(both the appropriateness and the emotion must match) is excluded from the results; so is one
who has not rated every trial (listed as incomplete).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import hashlib
import io
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from affect.emotions import EMOTIONS
from affect.errors import InvalidInput, NicosimError, UnwritablePath
from affect.io import atomic_write
from nicosim.folders import hold_folder
from nicosim.web.stimuli import (
    Interaction,
    evaluation_interactions,
    stimuli_plan,
    write_stimulus,
)
from nicosim.web.store import RESPONSES, Annotator, Store, StoredRating, Trial, TrialSpec, now
from nicosim.web.tokens import new_token, token_hash, trial_order

__all__ = [
    "EXPORT_FIELDS",
    "AnnotationStudyConfig",
    "AnnotationStudyError",
    "Study",
    "check_passed",
    "instruction",
]

STUDY_DIR: Final = "study"
DB: Final = "study.sqlite"
EXPORT_FIELDS: Final = (
    "annotator",
    "trial",
    "stimulus",
    "kind",
    "response",
    "emotion",
    "response_time_ms",
    "timestamp",
)
"""The columns of the export, one row per rated trial."""
RESPONSE_LABELS: Final = {"appropriate": "appropriate", "inappropriate": "not appropriate"}
"""What the page's buttons say for each response."""


class AnnotationStudyError(NicosimError):
    """The annotators' study folder cannot be made or used as asked (the message says why and
    what to do)."""


@dataclass(frozen=True)
class AnnotationStudyConfig:
    """How the annotators' study of a replay is made (fixed when it is created): its attention
    checks and the exclusion rule."""

    seed: int = 0
    """Seeds the attention checks (their videos and instructed answers)."""
    attention_checks: int = 2
    """Instructed-response trials mixed into every annotator's order (at least 2)."""
    max_failed_checks: int = 0
    """Checks an annotator may fail and still count (the exclusion rule)."""

    def __post_init__(self) -> None:
        if self.attention_checks < 2:
            raise InvalidInput(
                f"attention_checks: expected at least 2, got {self.attention_checks}"
            )
        if not 0 <= self.max_failed_checks < self.attention_checks:
            raise InvalidInput(
                f"max_failed_checks: expected 0 to {self.attention_checks - 1}, "
                f"got {self.max_failed_checks}"
            )


def instruction(trial: Trial) -> str | None:
    """The instruction an attention check shows (None for an interaction)."""
    if trial.kind != "attention":
        return None
    want = trial.info["instructed"]
    return (
        "Attention check: whatever this video shows, answer "
        f'"{RESPONSE_LABELS[want["response"]]}" and "{want["emotion"]}".'
    )


def check_passed(trial: Trial, rating: StoredRating) -> bool:
    """Whether an attention check was answered as instructed."""
    want = trial.info["instructed"]
    return rating.response == want["response"] and rating.emotion == want["emotion"]


def _digest(interactions: Sequence[Interaction]) -> str:
    """What the stimuli were made from: a changed replay log changes it."""
    doc = [asdict(i) | {"participant_ratings": None} for i in interactions]
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    lock = out / ".study.lock"
    try:
        fh = lock.open("a")
    except OSError as exc:  # a read-only replay: the study's lock and database go beside it
        raise UnwritablePath(
            f"cannot write into {out} ({exc.strerror}): the annotation study keeps its lock "
            f"and {STUDY_DIR}/{DB} in the replay's folder; make it writable, or copy the "
            "replay to a folder you can write"
        ) from None
    with fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _write_private(path: Path, text: str) -> None:
    """Write a file only its owner can read (the tokens), atomically."""
    with atomic_write(path, "w") as fh:
        os.fchmod(fh.fileno(), 0o600)  # before it is renamed into place
        fh.write(text)


class Study:
    """An opened study folder.

    Use :meth:`open` or :meth:`create` (or :meth:`open_or_create`), not the constructor.
    """

    def __init__(self, out: Path, store: Store) -> None:
        self.out = out
        self.folder = out / STUDY_DIR
        self.store = store
        meta = store.meta()
        self.config = AnnotationStudyConfig(**json.loads(meta["config"]))
        self.admin_hash = meta["admin"]
        self.trials = {t.id: t for t in store.trials()}
        self._orders: dict[int, list[Trial]] = {}

    # -- making and opening -----------------------------------------------------------------
    @classmethod
    def open(cls, out: str | Path, *, check_replay: bool = True) -> Study:
        """Open the study of the replay in ``out``.

        Raises:
            AnnotationStudyError: no study there, or one made from another replay.
            StoreError: its database is unreadable or of another version.
        """
        root = Path(out)
        db = root / STUDY_DIR / DB
        if not db.is_file():
            raise AnnotationStudyError(
                f"{root}: no study here yet (run `nicosim annotate {root}` first)"
            )
        study = cls(root, Store(db))
        if check_replay:
            made_from = study.store.meta().get("replay")
            if made_from != _digest(evaluation_interactions(root)):
                study.close()
                raise AnnotationStudyError(
                    f"{root / STUDY_DIR} was made from another replay of {root} (its evaluation "
                    "logs changed since): move that folder away to start a new study"
                )
        return study

    @classmethod
    def open_or_create(
        cls, out: str | Path, config: AnnotationStudyConfig | None = None, *, progress: bool = True
    ) -> tuple[Study, bool]:
        """Open the study of ``out``, making it first if there is none; (study, made now)."""
        root = Path(out)
        evaluation_interactions(root)  # a folder without a finished replay stops here
        with _locked(root):
            if (root / STUDY_DIR / DB).is_file():
                return cls.open(root), False
            with hold_folder(root):  # not while a replay runs (resumed) in the folder
                return cls._create(root, config or AnnotationStudyConfig(), progress), True

    @classmethod
    def create(
        cls, out: str | Path, config: AnnotationStudyConfig | None = None, *, progress: bool = True
    ) -> Study:
        """Make the study of the finished replay in ``out``: stimuli, checks, database.

        Raises:
            InvalidInput: no finished replay in ``out``, or an unreadable clip.
            AnnotationStudyError: there is a study already.
        """
        root = Path(out)
        evaluation_interactions(root)
        with _locked(root):
            if (root / STUDY_DIR).exists():
                raise AnnotationStudyError(f"{root / STUDY_DIR} exists already")
            with hold_folder(root):
                return cls._create(root, config or AnnotationStudyConfig(), progress)

    @classmethod
    def _create(cls, out: Path, config: AnnotationStudyConfig, progress: bool) -> Study:
        from tqdm import tqdm

        from nicosim.head import NicoHead

        interactions = evaluation_interactions(out)
        for stale in out.glob(".study-*.tmp"):  # left by a killed attempt (we hold the lock)
            shutil.rmtree(stale, ignore_errors=True)
        tmp = Path(tempfile.mkdtemp(prefix=".study-", suffix=".tmp", dir=out))  # mode 0700
        try:
            (tmp / "stimuli").mkdir(mode=0o700)
            plan = stimuli_plan(interactions)
            specs: list[TrialSpec] = []
            with NicoHead() as head:
                for inter, actor, name in tqdm(
                    plan, desc="stimuli", unit="video", disable=not progress
                ):
                    file = f"stimuli/{name}.mp4"
                    write_stimulus(inter, actor, tmp / file, head)
                    info = {
                        "participant": inter.participant,
                        "dialogue": inter.index + 1,
                        "actor": actor,
                        "text": inter.text,
                        "intended": inter.intended,
                        "expressed": inter.expressed,
                    }
                    specs.append(TrialSpec(name, "interaction", file, info))
            specs += _checks(specs, config)
            admin = new_token()
            _write_private(tmp / "admin.txt", admin + "\n")
            meta = {
                "config": json.dumps(asdict(config)),
                "admin": token_hash(admin),
                "replay": _digest(interactions),
                "created": now(),
            }
            Store.create(tmp / DB, meta, specs).close()
            tmp.rename(out / STUDY_DIR)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return cls.open(out, check_replay=False)

    def close(self) -> None:
        """Close the database."""
        self.store.close()

    # -- annotators -----------------------------------------------------------------------
    def admin_token(self) -> str:
        """The study's admin token (from ``admin.txt``)."""
        return (self.folder / "admin.txt").read_text().strip()

    def invite(self, n: int) -> list[tuple[Annotator, str]]:
        """Invite ``n`` annotators: each (annotator, personal token), also kept in
        ``invites.txt``."""
        if n < 1:
            raise InvalidInput(f"--invite: expected a positive number of annotators, got {n}")
        tokens = [new_token() for _ in range(n)]
        added = self.store.add_annotators([token_hash(t) for t in tokens])
        invites = self.folder / "invites.txt"
        old = invites.read_text() if invites.is_file() else ""
        new = "".join(f"{a.label} {t}\n" for a, t in zip(added, tokens, strict=True))
        _write_private(invites, old + new)
        return list(zip(added, tokens, strict=True))

    def order(self, annotator: Annotator) -> list[Trial]:
        """The annotator's trials in their order (drawn from their token)."""
        if annotator.id not in self._orders:
            ids = sorted(self.trials)
            inter = [i for i in ids if self.trials[i].kind == "interaction"]
            checks = [i for i in ids if self.trials[i].kind == "attention"]
            order = trial_order(annotator.token_hash, inter, checks)
            self._orders[annotator.id] = [self.trials[i] for i in order]
        return self._orders[annotator.id]

    # -- export ---------------------------------------------------------------------------
    def export_rows(self) -> list[dict[str, Any]]:
        """Every stored rating as one row of :data:`EXPORT_FIELDS`."""
        labels = {a.id: a.label for a in self.store.annotators()}
        return [
            {
                "annotator": labels[r.annotator],
                "trial": r.position,
                "stimulus": self.trials[r.trial].stimulus,
                "kind": self.trials[r.trial].kind,
                "response": r.response,
                "emotion": r.emotion,
                "response_time_ms": r.rt_ms,
                "timestamp": r.received,
            }
            for r in self.store.ratings()
        ]

    def export_csv(self) -> str:
        """The export as CSV (a header row, then one row per rated trial)."""
        buf = io.StringIO()
        writer = csv.DictWriter(buf, EXPORT_FIELDS, lineterminator="\n")
        writer.writeheader()
        writer.writerows(self.export_rows())
        return buf.getvalue()

    def export_jsonl(self) -> str:
        """The export as JSON lines (one object per rated trial)."""
        return "".join(json.dumps(r) + "\n" for r in self.export_rows())

    def write_export(self, path: str | os.PathLike[str]) -> Path:
        """Write the export to ``path`` (``.csv`` or ``.jsonl``), atomically."""
        p = Path(path)
        if p.suffix not in (".csv", ".jsonl"):
            raise InvalidInput(f"--export {p}: expected a .csv or .jsonl file name")
        text = self.export_csv() if p.suffix == ".csv" else self.export_jsonl()
        try:
            with atomic_write(p, "w") as fh:
                fh.write(text)
        except OSError as exc:
            raise InvalidInput(f"--export {p}: {exc}") from None
        return p


def _checks(specs: Sequence[TrialSpec], config: AnnotationStudyConfig) -> list[TrialSpec]:
    """The attention checks: each shows one of the study's videos (distinct where there are
    enough) with an instructed answer, drawn from the study's seed."""
    rng = np.random.default_rng([config.seed, 4242])
    k = config.attention_checks
    videos = rng.choice(len(specs), size=k, replace=k > len(specs))
    out = []
    for j, v in enumerate(videos):
        instructed = {
            "response": RESPONSES[int(rng.integers(len(RESPONSES)))],
            "emotion": EMOTIONS[int(rng.integers(len(EMOTIONS)))],
        }
        out.append(
            TrialSpec(f"check-{j + 1}", "attention", specs[int(v)].file, {"instructed": instructed})
        )
    return out
