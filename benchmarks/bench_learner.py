"""How far online learning moves the pre-trained actor, from how many ratings; one JSON line.

The ratings are a finished replay's (``--replay OUT``, its participant ``--participant``): the
training dialogues' moods, faces and rewards, in order. For each number of ratings and of
updates per rating, a fresh copy of the pre-trained actor (the replay's models cache) takes
the first ratings into its online buffer and the updates that follow each (as
``nicosim.replay.rating.learn`` does, the updates after the last rating included); the figure
is the RMS difference of the 16 parameters between its faces and the pre-trained actor's for
the participant's evaluation moods.

Keys:
    shift: ``{"R ratings, U updates": RMS}`` for R in ``--ratings`` and U in ``--updates``.
    evaluation_moods: how many moods the shift is measured on.
    agent: the pre-trained checkpoint.

Usage: ``python benchmarks/bench_learner.py --replay out [--participant P1]
[--ratings 1,3,21] [--updates 1,5,50]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from affect.expression.ddpg import DDPG
from affect.expression.replay_buffer import ReplayBuffer
from nicosim.replay.config import Learner, read_settings
from nicosim.replay.log import LOG_JSONL, read_log
from nicosim.replay.models import ensure_models
from nicosim.replay.plan import plan_replay


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--replay", type=Path, required=True, help="a finished replay's folder")
    p.add_argument("--participant", default="P1")
    p.add_argument("--ratings", default="1,3,21", help="comma-separated rating counts")
    p.add_argument("--updates", default="1,5,50", help="comma-separated updates per rating")
    args = p.parse_args()
    config = read_settings(args.replay)
    if config is None:
        raise SystemExit(f"{args.replay}: no replay settings (settings.json) there")
    plan = plan_replay(config)
    agent_path = ensure_models(plan.cache, plan.models, progress=False).agent
    rows = read_log(args.replay / args.participant / LOG_JSONL)
    rated = [
        (r, float(reward))
        for r in rows
        if r["phase"] == "training" and (reward := r.get("reward")) is not None
    ]
    moods = np.array([r["mood"] for r in rows if r["phase"] == "evaluation"], np.float32)
    before = DDPG.load(agent_path).act_batch(moods)
    batch = Learner().batch_size
    shift: dict[str, float] = {}
    for n in (int(v) for v in args.ratings.split(",")):
        for updates in (int(v) for v in args.updates.split(",")):
            agent, buffer = DDPG.load(agent_path), ReplayBuffer(Learner().buffer_size)
            for r, reward in rated[:n]:
                buffer.add(r["mood"], np.asarray(r["code"], np.float32), reward)
                for _ in range(updates):
                    agent.update(buffer.sample(batch, agent.sample_rng))
            rms = float(np.sqrt(np.mean((agent.act_batch(moods) - before) ** 2)))
            shift[f"{n} ratings, {updates} updates"] = round(rms, 4)
    print(json.dumps({"shift": shift, "evaluation_moods": len(moods), "agent": str(agent_path)}))


if __name__ == "__main__":
    main()
