"""``nicosim study``: a population study on Dask (see :mod:`nicosim.study`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from nicosim.commands import open_hint
from nicosim.errors import InvalidInput

__all__ = ["register", "study_command"]

_EPILOG = """\
examples:
  nicosim study --out study                       every condition, 12 participants, 2 seeds
  nicosim study --config study.toml --out study   the design from a TOML file
  nicosim study --out study --conditions full,no-memory --participants 24 --seeds 0,1,2
  nicosim study --out study --scheduler tcp://10.0.0.5:8786   on a running Dask cluster
rerun the same command to continue: finished runs are skipped.
"""


def _csv(text: str) -> tuple[str, ...]:
    return tuple(t.strip() for t in text.split(",") if t.strip())


def _seeds(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(t) for t in _csv(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected integers, e.g. 0,1") from None


def register(subparsers: Any) -> None:
    """Add ``nicosim study``."""
    from nicosim.cache.models import VISION_CHANNELS

    p = subparsers.add_parser(
        "study",
        help="a population study: conditions x participants x seeds, with intervals, on Dask",
        description="Replay the stories for many drawn participants under several conditions\n"
        "and seeds, each run a Dask task, and report each condition against full with 95 %\n"
        "bootstrap intervals and paired tests (STUDY/index.html, STUDY/summary.json).",
        epilog=_EPILOG,
    )
    p.add_argument("--out", type=Path, required=True, help="the study's folder")
    p.add_argument("--config", type=Path, help="study TOML file (options below override it)")
    p.add_argument(
        "--conditions", type=_csv, help="comma-separated (default: all of them, full first)"
    )
    p.add_argument("--participants", type=int, help="participants drawn (default 12)")
    p.add_argument("--seeds", type=_seeds, help="comma-separated run seeds (default 0,1)")
    p.add_argument(
        "--population",
        choices=("drawn", "paper"),
        help="participants drawn from a population of expressivities, or the replay's six "
        "profiles, in turn (default drawn)",
    )
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler")
    p.add_argument("--cache", type=Path, help="models cache (default ~/.cache/nicosim)")
    p.add_argument("--no-shared-perception", action="store_true", help="perceive in every run")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group(
        "runs and models",
        "Each as `nicosim replay`'s option of the same name; by default the study file's, "
        "else the replay's.",
    )
    g.add_argument(
        "--training-story",
        type=Path,
        metavar="FILE",
        help="story file (TOML) every participant tells to train NICO",
    )
    g.add_argument(
        "--evaluation-story",
        type=Path,
        metavar="FILE",
        help="story file (TOML) every participant tells to evaluate NICO",
    )
    g.add_argument(
        "--updates-per-dialogue",
        type=int,
        metavar="N",
        help="DDPG updates after each rated training dialogue",
    )
    g.add_argument(
        "--batch-size", type=int, metavar="N", help="DDPG batch size of the online updates"
    )
    g.add_argument(
        "--no-rehearsal",
        dest="rehearsal",
        action="store_const",
        const=False,
        help="learn from the ratings alone, without replaying the pre-training's "
        "experience beside them",
    )
    g.add_argument(
        "--rated-fraction",
        type=float,
        metavar="F",
        help="share of each online minibatch drawn from the ratings",
    )
    g.add_argument(
        "--annotators",
        type=int,
        metavar="N",
        help="simulated annotators who rate each evaluation dialogue",
    )
    g.add_argument(
        "--model-seed",
        type=int,
        metavar="S",
        help="seeds the models every run shares (built once, cached)",
    )
    g.add_argument(
        "--actors", type=int, metavar="N", help="synthetic actors the perception trains on"
    )
    g.add_argument(
        "--statements", type=int, metavar="N", help="statements per synthetic actor, 1 or 2"
    )
    g.add_argument(
        "--vision",
        choices=VISION_CHANNELS,
        help="the perception's vision channel: paper (its small CNN) or fer2013 "
        "(the real-face network, frozen)",
    )
    for stage in ("vision", "audio", "joint"):
        g.add_argument(
            f"--epochs-{stage}",
            type=int,
            metavar="N",
            help=f"perception epochs of the {stage} stage",
        )
    g.add_argument("--gwr-epochs", type=int, metavar="N", help="epochs of the perception's GWR")
    g.add_argument(
        "--expression-episodes",
        type=int,
        metavar="N",
        help="DDPG pre-training episodes of the face",
    )
    from nicosim.eyes.config import SENSINGS, parse_resolution

    g = p.add_argument_group("how the runs see the participants (all runs alike)")
    g.add_argument(
        "--sensing",
        choices=SENSINGS,
        help="direct: the clips' frames (default); eyes: NICO's left eye camera",
    )
    g.add_argument(
        "--participant-distance",
        type=float,
        metavar="M",
        help="metres from the left eye to the participant's face (default 1.0)",
    )
    g.add_argument(
        "--eye-resolution",
        type=parse_resolution,
        metavar="WxH",
        help="the eye camera's image (default 1920x1080)",
    )
    p.set_defaults(func=study_command)


def study_command(args: argparse.Namespace) -> int:
    """Run ``nicosim study``."""
    import dataclasses

    from affect.io import read_json
    from nicosim.cluster import check_scheduler
    from nicosim.folders import hold_folder
    from nicosim.study.config import StudyConfig, StudyError, load_study, study_from_options
    from nicosim.study.execute import run_study
    from nicosim.study.report import conditions_text, write_study_report

    if args.workers < 1:
        raise InvalidInput("--workers must be >= 1")
    check_scheduler(args.scheduler)
    top = {
        "conditions": args.conditions,
        "participants": args.participants,
        "seeds": args.seeds,
        "updates_per_dialogue": args.updates_per_dialogue,
        "batch_size": args.batch_size,
        "rehearsal": args.rehearsal,
        "rated_fraction": args.rated_fraction,
        "annotators": args.annotators,
        "training_story": str(args.training_story.resolve()) if args.training_story else None,
        "evaluation_story": str(args.evaluation_story.resolve()) if args.evaluation_story else None,
    }
    study = load_study(args.config, **top) if args.config else study_from_options(**top)
    models = {
        "seed": args.model_seed,
        "actors": args.actors,
        "statements": args.statements,
        "vision": args.vision,
        "epochs_vision": args.epochs_vision,
        "epochs_audio": args.epochs_audio,
        "epochs_joint": args.epochs_joint,
        "gwr_epochs": args.gwr_epochs,
        "expression_episodes": args.expression_episodes,
    }
    try:
        changes: dict[str, Any] = {}
        if any(v is not None for v in models.values()):
            given = {k: v for k, v in models.items() if v is not None}
            changes["replay"] = dataclasses.replace(
                study.replay, models=dataclasses.replace(study.models, **given)
            )
        sensing = {
            "sensing": args.sensing,
            "distance_m": args.participant_distance,
            "resolution": args.eye_resolution,
        }
        if any(v is not None for v in sensing.values()):
            replay = changes.get("replay", study.replay)
            given = {k: v for k, v in sensing.items() if v is not None}
            changes["replay"] = dataclasses.replace(
                replay, sensing=dataclasses.replace(replay.sensing, **given)
            )
        if args.population is not None:
            changes["population"] = dataclasses.replace(study.population, kind=args.population)
        study = dataclasses.replace(study, **changes) if changes else study
        assert isinstance(study, StudyConfig)
        for story in (study.replay.training_story, study.replay.evaluation_story):
            if story is not None:
                from nicosim.participants.story import load_story

                load_story(story)  # a bad story stops here, before the models are built
    except ValueError as exc:
        raise StudyError(str(exc)) from None
    with hold_folder(args.out):  # the report too: one study per folder
        result = run_study(
            args.out,
            study,
            cache=args.cache,
            scheduler=args.scheduler,
            workers=args.workers,
            share_perception=not args.no_shared_perception,
            progress=not args.quiet,
        )
        page = write_study_report(args.out, study, result)
    stats = read_json(args.out / "summary.json")["statistics"]
    print(conditions_text(stats))  # the page's first table
    if stats["warning"]:
        print(f"nicosim study: warning: {stats['warning']}", file=sys.stderr)
    print(open_hint(page))
    return 0
