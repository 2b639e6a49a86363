"""``nicosim study``: a population study on Dask (see :mod:`nicosim.population`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from nicosim.commands import open_hint
from nicosim.errors import InvalidInput

__all__ = ["register", "study_command"]

_EPILOG = """\
examples:
  nicosim study --out study                       five conditions, 12 participants, 2 seeds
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
    from nicosim.replay.models import VISION_CHANNELS

    p = subparsers.add_parser(
        "study",
        help="a population study: conditions x participants x seeds, with intervals, on Dask",
        description="Replay the stories for many drawn participants under several conditions\n"
        "and seeds, each run a Dask task, and report each condition against full with 95 %\n"
        "bootstrap intervals and paired tests (STUDY/index.html, STUDY/summary.json).",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, required=True, help="the study's folder")
    p.add_argument("--config", type=Path, help="study TOML file (options below override it)")
    p.add_argument(
        "--conditions", type=_csv, help="comma-separated (default: all of them, full first)"
    )
    p.add_argument("--participants", type=int, help="participants drawn (default 12)")
    p.add_argument("--seeds", type=_seeds, help="comma-separated run seeds (default 0,1)")
    p.add_argument("--population", choices=("drawn", "paper"), help="default drawn")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler")
    p.add_argument("--cache", type=Path, help="models cache (default ~/.cache/nicosim)")
    p.add_argument("--no-shared-perception", action="store_true", help="perceive in every run")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("runs and models (default: the study file's, else the replay's)")
    g.add_argument("--training-story", type=Path)
    g.add_argument("--evaluation-story", type=Path)
    g.add_argument("--updates-per-dialogue", type=int)
    g.add_argument("--batch-size", type=int)
    g.add_argument("--annotators", type=int)
    g.add_argument("--model-seed", type=int)
    g.add_argument("--actors", type=int)
    g.add_argument("--statements", type=int)
    g.add_argument("--vision", choices=VISION_CHANNELS, help="the perception's vision channel")
    for stage in ("vision", "audio", "joint"):
        g.add_argument(f"--epochs-{stage}", type=int)
    g.add_argument("--gwr-epochs", type=int)
    g.add_argument("--expression-episodes", type=int)
    p.set_defaults(func=study_command)


def study_command(args: argparse.Namespace) -> int:
    """Run ``nicosim study``."""
    import dataclasses

    from nicosim.cluster import check_scheduler
    from nicosim.population.config import StudyConfig, StudyError, load_study, study_from_options
    from nicosim.population.execute import run_study
    from nicosim.population.report import write_study_report
    from nicosim.replay.lock import hold_folder

    if args.workers < 1:
        raise InvalidInput("--workers must be >= 1")
    check_scheduler(args.scheduler)
    top = {
        "conditions": args.conditions,
        "participants": args.participants,
        "seeds": args.seeds,
        "updates_per_dialogue": args.updates_per_dialogue,
        "batch_size": args.batch_size,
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
        if args.population is not None:
            changes["population"] = dataclasses.replace(study.population, kind=args.population)
        study = dataclasses.replace(study, **changes) if changes else study
        assert isinstance(study, StudyConfig)
        for story in (study.replay.training_story, study.replay.evaluation_story):
            if story is not None:
                from nicosim.replay.story import load_story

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
    print(open_hint(page))
    return 0
