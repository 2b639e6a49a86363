"""``nicosim study``: a population study on Dask (see :mod:`nicosim.study`)."""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path
from shlex import quote
from typing import Any

from nicosim.commands import add_settings, open_hint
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
    """``"full,no-memory"`` -> its items; an empty item (``full,``, ``0,,1``) is refused, not
    dropped: it is a slip of the hand, and the study it leaves is not the one meant."""
    items = tuple(t.strip() for t in text.split(","))
    if not all(items):
        raise argparse.ArgumentTypeError(
            f"{text!r}: an empty item (expected names separated by single commas, e.g. a,b)"
            if any(items)
            else f"{text!r}: expected at least one item, separated by commas, e.g. a,b"
        )
    return items


def _seeds(text: str) -> tuple[int, ...]:
    """``"0,1"`` -> ``(0, 1)``: whole numbers in ASCII digits, no empty item."""
    try:
        items = _csv(text)
    except argparse.ArgumentTypeError:
        items = ()
    if not items or not all(re.fullmatch(r"[+-]?[0-9]+", t) for t in items):
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected whole numbers separated by single commas, e.g. 0,1"
        )
    return tuple(int(t) for t in items)


def register(subparsers: Any) -> None:
    """Add ``nicosim study``: its own options here, the runs' from the replay's table (the
    options marked for studies, :data:`nicosim.replay.config.STUDY_OPTIONS`)."""
    from nicosim.replay.config import STUDY_OPTIONS
    from nicosim.study.config import STUDY_REPLAY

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
    p.add_argument("--seeds", type=_seeds, help="comma-separated run seeds (default 0,1)")
    p.add_argument(
        "--population",
        choices=("drawn", "paper"),
        help="participants drawn from a population of expressivities, or the replay's six "
        "profiles, in turn (default drawn)",
    )
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", help="tcp://HOST:PORT of a running Dask scheduler")
    p.add_argument("--no-shared-perception", action="store_true", help="perceive in every run")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    runs = p.add_argument_group(
        "runs and models",
        "Each as `nicosim replay`'s option of the same name, for every run; by default the "
        "study file's, else the study's default shown.",
    )
    add_settings(STUDY_OPTIONS, STUDY_REPLAY, lambda o: runs)
    p.set_defaults(func=study_command)


def study_command(args: argparse.Namespace) -> int:
    """Run ``nicosim study``."""
    from affect.io import read_json
    from nicosim.cluster import check_scheduler
    from nicosim.folders import check_folder_kind, hold_folder
    from nicosim.replay.config import STUDY_OPTIONS
    from nicosim.rerun import typed_command
    from nicosim.study.config import study_from_options
    from nicosim.study.execute import run_study
    from nicosim.study.report import conditions_text, write_study_report

    if args.workers < 1:
        raise InvalidInput("--workers must be >= 1")
    check_scheduler(args.scheduler)
    study = study_from_options(
        args.config,
        conditions=args.conditions,
        seeds=args.seeds,
        population=args.population,
        replay={o.name: getattr(args, o.name) for o in STUDY_OPTIONS},
    )
    check_folder_kind(args.out, "study")  # another command's folder: refused, untouched
    with hold_folder(args.out):  # the report too: one study per folder
        try:
            result = run_study(
                args.out,
                study,
                scheduler=args.scheduler,
                workers=args.workers,
                share_perception=not args.no_shared_perception,
                progress=not args.quiet,
            )
        except KeyboardInterrupt:
            same = typed_command(
                "study", f"nicosim study --out {quote(str(args.out))} (with the same options)"
            )
            print(
                "interrupted: every finished run is kept, and each run stopped at its last "
                f"saved dialogue; `{same}` continues the study from there",
                file=sys.stderr,
            )
            raise
        page = write_study_report(args.out, study, result)
    stats = read_json(args.out / "summary.json")["statistics"]
    print(conditions_text(stats))  # the page's first table
    if stats["warning"]:
        print(f"nicosim study: warning: {stats['warning']}", file=sys.stderr)
    print(open_hint(page))
    return 0
