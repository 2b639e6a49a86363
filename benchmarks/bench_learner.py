"""How online learning moves the pre-trained actor, and what it does for appropriateness; one
JSON line.

The moods are a finished replay's (``--replay OUT``) or a study's runs (``--replay STUDY
--condition full``): each participant's training and evaluation dialogues, in order, as its
``log.jsonl`` holds them. Two measurements, both on a fresh copy of the pre-trained actor (the
replay's models cache):

* ``shift``: participant ``--participant``'s logged ratings (moods, faces, rewards), the first R
  of them into the online buffer with U updates after each, as the learner before rehearsal did
  (the ratings alone); the figure is the RMS difference of the 16 parameters between its faces
  and the pre-trained actor's for the participant's evaluation moods.
* ``learners``: for every participant, the training story's learning loop run again on its
  moods (``nicosim.replay.rating.learn``: the actor's face with exploration, the participant's
  scripted rating of it for the portrayed emotion, the updates), once per learner: ``ratings
  alone`` (``Learner(rehearsal=False)``) and ``rehearsal`` (the default ``Learner()``: the
  pre-training's buffer replayed beside the ratings). Per learner: the evaluation dialogues'
  appropriateness with the pre-trained actor and after learning (the oracle's judgement of
  each face for the dialogue's portrayed emotion, as the replay rates it), the paired
  difference with its 95 % interval over participant-runs (normal), the faces' shift, and the
  critic's correlation with the scripted reward on 400 plausible moods and noisy pre-trained
  faces (the pre-trained critic's, for reference).

Keys: ``shift``, ``evaluation_moods``; ``reach`` (how near each evaluation mood comes to the
nearest mood its participant's ratings were given for, L1 over the five fractions, beside the
same distance to the next participant's evaluation moods); ``learners`` (each with
``by_portrayed``: the evaluation dialogues' appropriateness per portrayed emotion, before and
after); ``critic_correlation_pretrained``; ``runs`` (participant-runs: a study's participants
times its seeds; the interval treats each as one); ``agent``.

Usage: ``python benchmarks/bench_learner.py --replay out [--participant P1] [--ratings 1,3,21]
[--updates 1,5,50]`` (a study: ``--replay study --condition full [--seeds 0]``).
"""

from __future__ import annotations

import argparse
import itertools
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from affect.expression.appropriateness import AppropriatenessOracle
from affect.expression.ddpg import DDPG
from affect.expression.mood_vectors import plausible_moods
from affect.expression.rehearsal import pretraining_experience
from affect.expression.replay_buffer import ReplayBuffer
from affect.expression.rewards import SymmetryReward
from nicosim.cache.models import ensure_models
from nicosim.replay.config import Learner, ReplayConfig, read_settings
from nicosim.replay.log import LOG_JSONL, read_log
from nicosim.replay.plan import plan_replay
from nicosim.replay.rating import learn
from nicosim.replay.record import Face, Felt

LEARNERS = {"ratings alone": Learner(rehearsal=False), "rehearsal": Learner()}


def _shift(agent_path: Path, rows: Sequence[Mapping[str, Any]], args: argparse.Namespace) -> dict:
    rated = [
        (r, float(reward))
        for r in rows
        if r["phase"] == "training" and (reward := r.get("reward")) is not None
    ]
    moods = np.array([r["mood"] for r in rows if r["phase"] == "evaluation"], np.float32)
    before = DDPG.load(agent_path).act_batch(moods)
    shift: dict[str, float] = {}
    for n in (int(v) for v in args.ratings.split(",")):
        for updates in (int(v) for v in args.updates.split(",")):
            # The replay's own learning step, as the learner before rehearsal ran it.
            learner = Learner(updates_per_dialogue=updates, rehearsal=False)
            agent, buffer = DDPG.load(agent_path), ReplayBuffer(learner.buffer_size)
            for r, reward in rated[:n]:
                felt = Felt(tuple(r["memory"]), tuple(r["mood"]), int(r["valence"]))
                learn(agent, buffer, learner, felt, Face(tuple(r["code"]), ""), reward)
            rms = float(np.sqrt(np.mean((agent.act_batch(moods) - before) ** 2)))
            shift[f"{n} ratings, {updates} updates"] = round(rms, 4)
    return {"shift": shift, "evaluation_moods": len(moods)}


def _reach(runs: Sequence[Sequence[Mapping[str, Any]]]) -> dict[str, float]:
    """How near the rated moods come to the evaluated ones: each evaluation mood's L1 distance
    to the nearest of its participant's rated training moods (mean and 90th percentile), and
    the same distance between two participants' evaluation moods for scale (0 to 2)."""
    near, across = [], []
    evaluated = []
    for rows in runs:
        ok = [r for r in rows if r.get("status") == "ok"]
        train = np.array([r["mood"] for r in ok if r["phase"] == "training"])
        ev = np.array([r["mood"] for r in ok if r["phase"] == "evaluation"])
        if len(train) and len(ev):
            near.extend(np.abs(ev[:, None, :] - train[None, :, :]).sum(axis=2).min(axis=1))
            evaluated.append(ev)
    for a, b in itertools.pairwise(evaluated):
        across.extend(np.abs(a[:, None, :] - b[None, :, :]).sum(axis=2).min(axis=1))
    return {
        "nearest_rated_l1_mean": round(float(np.mean(near)), 3),
        "nearest_rated_l1_p90": round(float(np.percentile(near, 90)), 3),
        "nearest_other_participant_l1_mean": round(float(np.mean(across)), 3),
    }


def _critic_correlation(agent: DDPG, probe: tuple[np.ndarray, np.ndarray, np.ndarray]) -> float:
    moods, faces, reward = probe
    return float(np.corrcoef(agent.q_values(moods, faces).ravel(), reward)[0, 1])


def _relearn(
    agent_path: Path,
    rows: Sequence[Mapping[str, Any]],
    learner: Learner,
    oracle: AppropriatenessOracle,
    probe: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple[float, float, float, float, dict[str, list[tuple[bool, bool]]]]:
    """(appropriateness before, after, faces' RMS shift, critic correlation, and per portrayed
    emotion each evaluation dialogue's (before, after) judgement) for one participant's stories
    with ``learner``."""
    agent, pretrained = DDPG.load(agent_path), DDPG.load(agent_path)
    rehearsal = pretraining_experience(agent_path) if learner.rehearsal else None
    buffer = ReplayBuffer(learner.buffer_size)
    ok = [r for r in rows if r.get("status") == "ok"]
    for r in (r for r in ok if r["phase"] == "training"):
        mood = np.asarray(r["mood"], np.float32)
        code = agent.act(mood, explore=True)
        reward = oracle.judge(r["portrayed"], code)[1]
        felt = Felt(tuple(r["memory"]), tuple(mood.tolist()), int(r["valence"]))
        face = Face(tuple(code.tolist()), "")
        learn(agent, buffer, learner, felt, face, reward, rehearsal)
    ev = [r for r in ok if r["phase"] == "evaluation"]
    moods = np.array([r["mood"] for r in ev], np.float32)
    after, before = agent.act_batch(moods), pretrained.act_batch(moods)

    judged = [
        (r["portrayed"], oracle.judge(r["portrayed"], b)[0], oracle.judge(r["portrayed"], a)[0])
        for r, b, a in zip(ev, before, after, strict=True)
    ]
    by: dict[str, list[tuple[bool, bool]]] = {}
    for emotion, was, now in judged:
        by.setdefault(emotion, []).append((was, now))
    shift = float(np.sqrt(np.mean((after - before) ** 2)))
    was_ok = float(np.mean([j[1] for j in judged]))
    now_ok = float(np.mean([j[2] for j in judged]))
    return was_ok, now_ok, shift, _critic_correlation(agent, probe), by


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--replay", type=Path, required=True, help="a finished replay's (or study's) folder"
    )
    p.add_argument("--condition", help="a study's condition whose runs give the moods")
    p.add_argument("--seeds", help="a study's seeds to take (comma-separated; default all)")
    p.add_argument("--participant", default="P1", help="whose ratings the shift table replays")
    p.add_argument("--ratings", default="1,3,21", help="comma-separated rating counts")
    p.add_argument("--updates", default="1,5,50", help="comma-separated updates per rating")
    args = p.parse_args()
    if args.condition:
        folders = sorted(
            f for f in (args.replay / "runs" / args.condition).glob("seed-*") if f.is_dir()
        )
        if args.seeds:
            folders = [f for f in folders if f.name.removeprefix("seed-") in args.seeds.split(",")]
    else:
        folders = [args.replay]
    config: ReplayConfig | None
    if args.condition:  # a study's runs share the design's replay settings
        doc = json.loads((args.replay / "study.json").read_text(encoding="utf-8"))
        config = ReplayConfig.from_json(doc["replay"], f"{args.replay}/study.json")
    else:
        config = read_settings(args.replay)
    if config is None or not folders:
        raise SystemExit(f"{args.replay}: no replay settings (settings.json) or runs there")
    plan = plan_replay(config)
    agent_path = ensure_models(plan.cache, plan.models, progress=False).agent
    logs = sorted(f for folder in folders for f in folder.glob(f"P*/{LOG_JSONL}"))
    out: dict[str, Any] = _shift(
        agent_path, read_log(folders[0] / args.participant / LOG_JSONL), args
    )
    rng = np.random.default_rng(5)
    moods = plausible_moods(400, rng).astype(np.float32)
    pretrained = DDPG.load(agent_path)
    noise = 0.3 * rng.standard_normal((400, 16))
    faces = np.clip(pretrained.act_batch(moods) + noise, -1, 1).astype(np.float32)
    probe = (moods, faces, SymmetryReward().batch(moods, faces))
    out["critic_correlation_pretrained"] = round(_critic_correlation(pretrained, probe), 3)
    out["reach"] = _reach([read_log(f) for f in logs])
    out["learners"] = {}
    for name, learner in LEARNERS.items():
        got = [_relearn(agent_path, read_log(f), learner, plan.oracle, probe) for f in logs]
        res = np.array([g[:4] for g in got])
        pooled: dict[str, list[tuple[bool, bool]]] = {}
        for g in got:
            for emotion, pairs in g[4].items():
                pooled.setdefault(emotion, []).extend(pairs)
        diff = res[:, 1] - res[:, 0]
        half = 1.96 * float(diff.std(ddof=1)) / np.sqrt(len(diff))
        out["learners"][name] = {
            "pretrained": round(float(res[:, 0].mean()), 4),
            "after": round(float(res[:, 1].mean()), 4),
            "difference": round(float(diff.mean()), 4),
            "interval": [round(float(diff.mean()) - half, 4), round(float(diff.mean()) + half, 4)],
            "shift": round(float(res[:, 2].mean()), 4),
            "critic_correlation": round(float(res[:, 3].mean()), 3),
            "by_portrayed": {
                e: {
                    "dialogues": len(v),
                    "pretrained": round(float(np.mean([x[0] for x in v])), 3),
                    "after": round(float(np.mean([x[1] for x in v])), 3),
                }
                for e, v in sorted(pooled.items())
            },
        }
    out |= {"runs": len(logs), "agent": str(agent_path)}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
