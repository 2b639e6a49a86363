"""``nicosim tune expression|perception``: a hyper-parameter search (see :mod:`nicosim.tune`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from nicosim.commands import open_hint

__all__ = ["register", "tune_command"]

_EPILOG = """\
examples:
  nicosim tune expression --out tune/expr                      50 trials of 1000 episodes
  nicosim tune expression --out tune/expr --trials 80          continue the same study to 80
  nicosim tune expression --out tune/expr --storage sqlite:///tune.db --scheduler tcp://HOST:8786
  nicosim tune perception --out tune/perc --trials 20
  nicosim tune perception --out tune/perc --data ~/RAVDESS --dataset ravdess
  nicosim tune perception --out tune/mine --data clips.csv     your own clips (a manifest)
rerun the same command to continue: the study is kept in OUT/tune.journal (or --storage).
"""


def _seeds(text: str) -> tuple[int, ...]:
    items = [t.strip() for t in text.split(",")]
    if not all(t.isascii() and t.isdigit() for t in items):
        raise argparse.ArgumentTypeError(
            f"--seeds {text!r}: expected integers >= 0 separated by commas, none empty, e.g. 0,1"
        )
    return tuple(int(t) for t in items)


def _dataset(args: argparse.Namespace) -> str:
    """``--dataset``, else what ``--data`` is: a manifest (``.csv``) or a RAVDESS folder."""
    from nicosim.replay.config import is_manifest

    if args.dataset is not None:
        return str(args.dataset)
    return "manifest" if is_manifest(args.data) else "ravdess"


def register(subparsers: Any) -> None:
    """Add ``nicosim tune``."""
    from nicosim.cache.models import VISION_CHANNELS
    from nicosim.tune.run import TuneConfig

    d = TuneConfig()
    parser = subparsers.add_parser(
        "tune",
        help="hyper-parameter search with Optuna's TPE, trials on Dask (expression, perception)",
        description="Search the expression generator's or the perception's hyper-parameters\n"
        "with Optuna's TPE sampler (Hyperopt's algorithm, as the paper), every trial a Dask\n"
        "task; the study is stored in OUT/tune.journal (or --storage URL) and resumes.\n"
        "Writes OUT/best.json, OUT/trials.csv and OUT/trials.png.",
        epilog=_EPILOG,
    )
    sub = parser.add_subparsers(dest="what", metavar="WHAT", required=True, help="what to tune")
    for kind, help_text, trials in (
        ("expression", "the DDPG: learning rates, noise, updates, network widths", 50),
        ("perception", "the MCCNN: learning rates, weight decay, batch, dropout, widths", 20),
    ):
        examples = "\n".join(e for e in _EPILOG.splitlines() if f"tune {kind} " in e)
        p = sub.add_parser(
            kind,
            help=help_text,
            description=f"Search the hyper-parameters of {help_text}. Writes OUT/best.json, "
            "OUT/trials.csv and OUT/trials.png; rerun the same command to continue.",
            epilog=f"examples:\n{examples}\n",
        )
        p.add_argument("--out", type=Path, required=True, help="the tuning's folder")
        p.add_argument(
            "--trials",
            type=int,
            default=trials,
            help=f"finished trials to reach (default {trials})",
        )
        p.add_argument(
            "--seeds",
            type=_seeds,
            default=d.seeds,
            help="training seeds, a trial's value their mean (default 0)",
        )
        p.add_argument(
            "--sampler-seed",
            type=int,
            default=d.sampler_seed,
            help="seed of the TPE sampler (default 0)",
        )
        p.add_argument("--storage", help="database URL (default: OUT/tune.journal)")
        p.add_argument("--study-name", help=f"name of the study in the storage (default {kind})")
        p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
        p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        if kind == "expression":
            p.add_argument(
                "--episodes",
                type=int,
                default=d.episodes,
                help=f"episodes per trial (default {d.episodes})",
            )
        else:
            p.add_argument(
                "--data",
                type=Path,
                help="a data set folder, or a CSV manifest of your own clips "
                "(default: synthetic actors)",
            )
            p.add_argument(
                "--dataset",
                choices=("ravdess", "savee", "manifest"),
                help="layout of --data (default: manifest for a .csv file, else ravdess)",
            )
            p.add_argument(
                "--actors",
                type=int,
                default=d.actors,
                help=f"synthetic actors (default {d.actors})",
            )
            p.add_argument(
                "--statements",
                type=int,
                default=d.statements,
                help=f"per synthetic actor (default {d.statements})",
            )
            p.add_argument(
                "--detector",
                choices=("dlib", "haar", "none"),
                default=d.detector,
                help="how faces are found (none: clips framed on the face)",
            )
            p.add_argument(
                "--vision",
                choices=VISION_CHANNELS,
                default=d.vision,
                help="the vision channel: fer2013 (the real-face network, frozen) "
                f"or paper (its small CNN) (default {d.vision})",
            )
            p.add_argument(
                "--audio-swap",
                type=float,
                default=d.audio_swap,
                help="joint-stage windows heard with another window's audio "
                f"(default {d.audio_swap})",
            )
            for stage, default in (
                ("vision", d.epochs_vision),
                ("audio", d.epochs_audio),
                ("joint", d.epochs_joint),
            ):
                p.add_argument(
                    f"--epochs-{stage}",
                    type=int,
                    default=default,
                    help=f"epochs of the {stage} stage (default {default})",
                )
        p.set_defaults(func=tune_command, kind=kind)


def tune_command(args: argparse.Namespace) -> int:
    """Run ``nicosim tune``."""
    from nicosim.cluster import check_scheduler
    from nicosim.errors import InvalidInput
    from nicosim.tune.report import trials_table, write_tune_report
    from nicosim.tune.run import TuneConfig, TuneError, run_tuning

    if args.workers < 1:
        raise InvalidInput("--workers must be >= 1")
    check_scheduler(args.scheduler)
    options: dict[str, Any] = {
        "kind": args.kind,
        "trials": args.trials,
        "seeds": args.seeds,
        "sampler_seed": args.sampler_seed,
    }
    if args.kind == "expression":
        options["episodes"] = args.episodes
    else:
        options |= {
            "dataset": "synthetic" if args.data is None else _dataset(args),
            "data": None if args.data is None else str(args.data.expanduser().resolve()),
            "actors": args.actors,
            "statements": args.statements,
            "detector": args.detector,
            "epochs_vision": args.epochs_vision,
            "epochs_audio": args.epochs_audio,
            "epochs_joint": args.epochs_joint,
            "vision": args.vision,
            "audio_swap": args.audio_swap,
        }
    try:
        cfg = TuneConfig(**options)
    except ValueError as exc:
        raise TuneError(str(exc)) from None
    result = run_tuning(
        args.out,
        cfg,
        storage=args.storage,
        study_name=args.study_name,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.quiet,
    )
    best = write_tune_report(args.out, cfg, result)
    print(trials_table(result.study, cfg))
    t = result.study.best_trial
    print(
        f"best: trial {t.number}, value {t.value:.4f}; {result.ran} trials run now, "
        f"{len(result.study.trials)} in {result.storage}"
    )
    print(open_hint(best, args.out / "trials.png"))
    return 0
