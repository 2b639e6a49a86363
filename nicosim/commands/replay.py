"""``nicosim replay``: the simulated user study, the project's main job (see :mod:`nicosim.replay`).

Steps: check the stories and options (errors before anything runs), build or load the cached
models, replay every participant's stories, then write the figures, ``summary.json`` and
``index.md``. Interrupted (Ctrl-C or killed), it continues from the last completed dialogue
with ``--resume``, to exactly the results of an uninterrupted run.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import threading
import time
from pathlib import Path
from typing import Any

from nicosim.errors import InvalidInput

__all__ = ["register", "replay_command"]

_EPILOG = """\
examples:
  nicosim replay --out out                    six synthetic participants, scripted reward
  nicosim replay --out out --resume           continue an interrupted replay (same results)
  nicosim replay --out runs/me --participants 1 --reward human   you rate NICO's faces
  nicosim replay --out runs/me --participants 1 --reward web     ... in your browser
  nicosim replay --out runs/ravdess --data ~/RAVDESS            real actors (RAVDESS layout)
  nicosim replay --training-story my.toml --evaluation-story my_eval.toml --out runs/mine
"""


def register(subparsers: Any) -> None:
    """Add ``nicosim replay``."""
    from nicosim.replay.models import ModelsConfig
    from nicosim.replay.rating import Learner

    m, lr = ModelsConfig(), Learner()
    p = subparsers.add_parser(
        "replay",
        help="synthetic participants tell NICO stories; NICO learns from their ratings",
        description="Replay the paper's user study in simulation: each participant tells a\n"
        "21-dialogue training story (NICO learns online from their ratings) and a 10-dialogue\n"
        "evaluation story rated by them and by simulated annotators. Writes videos, the mood\n"
        "and appropriateness figures, logs and OUT/index.md.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out)")
    p.add_argument("--participants", type=int, default=6, help="participants (default 6)")
    p.add_argument("--seed", type=int, default=0, help="seeds everything (default 0)")
    p.add_argument(
        "--reward",
        choices=("scripted", "human", "web"),
        default="scripted",
        help="who rates: the scripted oracle, you at the terminal, or you in the browser "
        "(web: one participant; the page's link is printed)",
    )
    p.add_argument("--host", default="127.0.0.1", help="web: address (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=8766, help="web: port (default 8766; 0: any)")
    p.add_argument(
        "--data",
        type=Path,
        help="a data set folder: its last actors are the participants, the others train the "
        "perception",
    )
    p.add_argument("--dataset", choices=("ravdess", "savee"), default="ravdess")
    p.add_argument("--training-story", type=Path, help="story file (default: the built-in one)")
    p.add_argument("--evaluation-story", type=Path, help="story file (default: built-in)")
    p.add_argument("--appropriateness", type=Path, help="JSON table of the oracle")
    p.add_argument("--resume", action="store_true", help="continue the replay in --out")
    p.add_argument("--overwrite", action="store_true", help="delete a replay in --out first")
    p.add_argument("--workers", type=int, default=2, help="participants in parallel (default 2)")
    p.add_argument("--cache", type=Path, help="models cache (default ~/.cache/nicosim)")
    p.add_argument("--no-video", action="store_true", help="skip the story videos")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("online learning and raters")
    g.add_argument(
        "--updates-per-dialogue",
        type=int,
        default=lr.updates_per_dialogue,
        help=f"DDPG updates after each rated dialogue (default {lr.updates_per_dialogue})",
    )
    g.add_argument("--batch-size", type=int, default=lr.batch_size, help=f"default {lr.batch_size}")
    g.add_argument("--annotators", type=int, default=10, help="simulated annotators (default 10)")
    g = p.add_argument_group("models (built once, then cached)")
    g.add_argument("--actors", type=int, default=m.actors, help="synthetic training actors")
    g.add_argument("--statements", type=int, default=m.statements, help="per synthetic actor")
    g.add_argument("--difficulty", type=float, default=m.difficulty)
    for stage in ("vision", "audio", "joint"):
        g.add_argument(f"--epochs-{stage}", type=int, help="perception epochs (default: its own)")
    g.add_argument("--gwr-epochs", type=int, default=m.gwr_epochs)
    g.add_argument("--expression-episodes", type=int, default=m.expression_episodes)
    p.set_defaults(func=replay_command)


def _stories(args: argparse.Namespace) -> Any:
    from nicosim.replay.story import builtin_story, load_story

    train = load_story(args.training_story) if args.training_story else builtin_story("training")
    ev = load_story(args.evaluation_story) if args.evaluation_story else builtin_story("evaluation")
    return train, ev


def replay_command(args: argparse.Namespace) -> int:
    """Run ``nicosim replay``."""
    from affect.data import read_dataset
    from affect.expression.appropriateness import AppropriatenessOracle
    from nicosim.replay.models import ModelsConfig
    from nicosim.replay.rating import Learner
    from nicosim.replay.run import ReplayConfig
    from nicosim.replay.users import DatasetRecordings, default_participants

    t0 = time.perf_counter()
    stories = _stories(args)  # a bad story file stops here, before anything runs
    if args.resume and args.overwrite:
        raise InvalidInput("--resume and --overwrite contradict each other: choose one")
    if args.workers < 1 or args.updates_per_dialogue < 0 or args.batch_size < 1:
        raise InvalidInput("--workers and --batch-size must be >= 1, --updates-per-dialogue >= 0")
    if args.reward == "web" and args.participants != 1:
        raise InvalidInput(
            f"--reward web: one participant rates in the browser; use --participants 1, "
            f"not {args.participants}"
        )
    try:
        oracle = (
            AppropriatenessOracle.from_json(args.appropriateness)
            if args.appropriateness
            else AppropriatenessOracle()
        )
        recordings: Any = None  # synthetic: made once the models are there
        held_out: tuple[str, ...] = ()
        if args.data is not None:
            index = read_dataset(args.dataset, args.data)
            n, most = len(index.actors), len(index.actors) - 2
            if args.participants > most:  # the perception trains on one actor, validates on one
                raise InvalidInput(
                    f"{args.data}: of its {n} actors, {min(args.participants, n)} would be "
                    f"participants (held out of the perception's training), leaving "
                    f"{max(0, n - args.participants)} to train and validate the perception, "
                    "which needs 2: "
                    + (f"use --participants {most} or fewer" if most > 0 else "too few actors")
                )
            users = default_participants(args.participants, args.seed, index.actors[::-1])
            held_out = tuple(sorted(u.actor for u in users))
            recordings = DatasetRecordings(index)
        else:
            users = default_participants(args.participants, args.seed)
        mcfg = ModelsConfig(
            seed=args.seed,
            dataset=args.dataset if args.data is not None else "synthetic",
            data=str(args.data.resolve()) if args.data is not None else None,
            held_out=held_out,
            actors=args.actors,
            statements=args.statements,
            difficulty=args.difficulty,
            epochs_vision=args.epochs_vision,
            epochs_audio=args.epochs_audio,
            epochs_joint=args.epochs_joint,
            gwr_epochs=args.gwr_epochs,
            expression_episodes=args.expression_episodes,
        )
        cfg = ReplayConfig(
            seed=args.seed,
            reward=args.reward,
            learner=Learner(args.updates_per_dialogue, args.batch_size),
            annotators=args.annotators,
            video=not args.no_video,
        )
    except (FileNotFoundError, ValueError) as exc:
        raise InvalidInput(str(exc)) from None
    with contextlib.ExitStack() as stack:
        page = None
        if args.reward == "web":  # served at once: the page says NICO is getting ready
            from nicosim.study.participant import serve_participant

            page = stack.enter_context(
                serve_participant(args.out, users[0].pid, stories, args.host, args.port)
            )
            print(f"the participant's page: {page.url} (open it in a browser)", flush=True)
        return _run(args, stories, users, mcfg, cfg, oracle, recordings, t0, page)


def _run(
    args: argparse.Namespace,
    stories: Any,
    users: Any,
    mcfg: Any,
    cfg: Any,
    oracle: Any,
    recordings: Any,
    t0: float,
    page: Any,
) -> int:
    """Build or load the models, replay, write the outputs (and keep serving a web page)."""
    from affect.expression.rewards import RatingStopped
    from nicosim.replay.models import default_cache, ensure_models
    from nicosim.replay.report import write_outputs
    from nicosim.replay.run import run_replay, synthetic_recordings

    cache: Path = args.cache or default_cache()
    models = ensure_models(cache, mcfg)
    if args.data is None:
        key = mcfg.key("seed", "difficulty")
        folder = cache / f"participants-v2-{key}"  # v2: encoded reproducibly (ultrafast)
        recordings = synthetic_recordings(folder, args.seed, args.difficulty)
    t1 = time.perf_counter()
    try:
        rows = run_replay(
            args.out,
            users,
            stories,
            models,
            cfg,
            oracle,
            recordings,
            resume=args.resume,
            overwrite=args.overwrite,
            workers=args.workers,
            progress=not args.quiet,
            rater=page.rater if page is not None else None,
        )
    except KeyboardInterrupt:
        print(
            f"interrupted: every completed dialogue is saved in {args.out}; the same command "
            "with --resume continues from there, to the results of an uninterrupted run",
            file=sys.stderr,
        )
        raise
    except RatingStopped:
        print(
            f"stopped: every rating given is kept in {args.out}/<participant>/ratings.json; "
            "run the same command with --resume to go on"
        )
        return 0
    seconds = {
        "models": round(t1 - t0, 1),
        "replay": round(time.perf_counter() - t1, 1),
        **{f"build_{k}": v for k, v in models.seconds.items()},
    }
    index = write_outputs(args.out, rows, users, stories, models, cfg, oracle, seconds)
    print(f"open {index}")
    if page is not None:
        page.finish(summary=True)
        print(f"the summary is served at {page.url}/out/index.html; Ctrl-C stops", flush=True)
        with contextlib.suppress(KeyboardInterrupt):
            threading.Event().wait()
    return 0
