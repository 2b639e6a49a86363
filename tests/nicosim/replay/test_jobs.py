"""nicosim.replay.jobs and .pool: a frozen, picklable Job apart from its per-process context; a
job leaves torch's thread count as it found it; ``workers=1`` runs in the caller's process."""

from __future__ import annotations

import dataclasses
import os
import pickle
import shutil
import threading
from pathlib import Path

import numpy as np
import pytest
import torch

from affect.expression.layout import preset
from nicosim.cache.models import Models
from nicosim.interrupt import Stopped
from nicosim.participants.recordings import synthetic_recordings
from nicosim.replay.conditions import FaceInput
from nicosim.replay.config import Learner, ReplayConfig
from nicosim.replay.jobs import Job, JobContext, run_job, run_key
from nicosim.replay.plan import plan_replay
from tests.support import EVAL, TRAIN, tiny_models_config, write_story


def _job(tmp_path: Path) -> Job:
    """A job of the default replay's first participant, on models that are only paths."""
    plan = plan_replay(ReplayConfig(participants=1))
    models = Models(*(tmp_path / n for n in ("mccnn.pt", "gwr.npz", "agent")), {}, {})
    recordings = synthetic_recordings(tmp_path, plan.models)
    key = run_key(plan.users, plan.stories, models, plan.config, plan.oracle, recordings)
    return Job(
        plan.users[0],
        plan.stories,
        models,
        plan.config,
        plan.oracle,
        tmp_path / "out",
        recordings,
        key,
        resume=False,
    )


def test_a_job_is_frozen_and_picklable(tmp_path: Path) -> None:
    job = _job(tmp_path)
    with pytest.raises(dataclasses.FrozenInstanceError):
        job.resume = True  # type: ignore[misc]
    again = pickle.loads(pickle.dumps(job))
    assert again.run_key == job.run_key and again.folder == tmp_path / "out" / "P1"
    # What shows or drives a job is not part of it.
    context = {f.name for f in dataclasses.fields(JobContext)}
    assert context.isdisjoint(f.name for f in dataclasses.fields(Job))


def test_a_stopped_job_leaves_torchs_threads_as_it_found_them(tmp_path: Path) -> None:
    seen: list[int] = []

    def boundary() -> None:  # the first boundary, before any model is loaded
        seen.append(torch.get_num_threads())
        raise Stopped("stopped by the test")

    before = torch.get_num_threads()
    torch.set_num_threads(3)
    try:
        with pytest.raises(Stopped):
            run_job(_job(tmp_path), JobContext(boundary=boundary))
        assert seen == [1]  # the job runs on one thread
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)


class _HereOnly:
    """A face policy that cannot be pickled (it holds a lock), noting where it is asked."""

    name = "here-only"

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.asked: list[int] = []

    def face(self, x: FaceInput) -> np.ndarray:
        with self.lock:
            self.asked.append(os.getpid())
        return preset("neutral")


@pytest.mark.slow
def test_one_worker_runs_here_and_leaves_torchs_threads_as_they_were(
    tmp_path: Path, tiny_models: Path
) -> None:
    from nicosim.replay.api import run_replay

    shutil.copytree(tiny_models, tmp_path / "cache")
    config = ReplayConfig(
        participants=2,
        video=False,
        annotators=3,
        models=tiny_models_config(),
        learner=Learner(updates_per_dialogue=5),
        training_story=str(write_story(tmp_path / "train.toml", "Train", TRAIN)),
        evaluation_story=str(write_story(tmp_path / "eval.toml", "Eval", EVAL)),
        cache=str(tmp_path / "cache"),
    )
    policy = _HereOnly()
    with pytest.raises((TypeError, pickle.PicklingError)):
        pickle.dumps(policy)
    before = torch.get_num_threads()
    torch.set_num_threads(3)
    try:
        result = run_replay(tmp_path / "out", config, workers=1, face=policy, progress=False)
        assert torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)
    dialogues = len(TRAIN) + len(EVAL)
    assert [len(result.rows[p]) for p in ("P1", "P2")] == [dialogues, dialogues]
    assert set(policy.asked) == {os.getpid()}  # every face was asked for in this process
    assert len(policy.asked) == 2 * dialogues
    assert result.describe() == f"replayed {2 * dialogues} dialogues of 2 participants into " + (
        str(tmp_path / "out")
    )
