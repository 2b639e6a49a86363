"""``nicosim annotate OUT``: independent annotators rate a finished replay in their browser.

The first run makes the study (``OUT/study/``: a video per evaluation interaction and actor,
attention checks, the database); ``--invite N`` prints N personal links; then the server runs
until Ctrl-C (on 127.0.0.1 unless ``--host`` says otherwise). When it stops, and with
``--report``, the replay's summary (``summary.json``, ``index.html``, Fig. 9) is rewritten with
the real annotators' results. See :mod:`nicosim.web`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from nicosim.errors import InvalidInput

__all__ = ["annotate_command", "register"]

_EPILOG = """\
examples:
  nicosim annotate out --invite 10        make the study, print 10 links, serve it
  nicosim annotate out                    serve it again (annotators resume where they were)
  nicosim annotate out --invite 2 --no-serve   two more links (a running server knows them)
  nicosim annotate out --export ratings.csv    the ratings, one row per trial (or .jsonl)
  nicosim annotate out --report           the summary page with the real ratings so far
"""


def register(subparsers: Any) -> None:
    """Add ``nicosim annotate``."""
    from nicosim.web.serve import DEFAULT_PORT

    p = subparsers.add_parser(
        "annotate",
        help="independent annotators rate a finished replay's interactions in a browser",
        description="Serve the evaluation interactions of the finished replay in OUT to\n"
        "annotators: each rates every interaction (appropriate or not, and the emotion the\n"
        "person showed) through a personal link, in their own order, with attention checks.\n"
        "Ratings are stored in OUT/study/study.sqlite; the admin link shows progress and the\n"
        "export.",
        epilog=_EPILOG,
    )
    p.add_argument(
        "out", type=Path, metavar="OUT", help="the folder of a finished `nicosim replay`"
    )
    p.add_argument("--invite", type=int, default=0, metavar="N", help="print N new links")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        help=f"port (default {DEFAULT_PORT}; 0: any free one)",
    )
    p.add_argument("--no-serve", action="store_true", help="make the study and links, then stop")
    p.add_argument("--export", type=Path, metavar="FILE", help="write the ratings (.csv/.jsonl)")
    p.add_argument(
        "--report", action="store_true", help="rewrite the summary with the real ratings, stop"
    )
    g = p.add_argument_group("a new study (fixed once it is made)")
    g.add_argument("--attention-checks", type=int, default=2, help="at least 2 (default 2)")
    g.add_argument(
        "--max-failed-checks",
        type=int,
        default=0,
        help="checks an annotator may fail and still count (default 0)",
    )
    g.add_argument("--seed", type=int, default=0, help="seeds the attention checks")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=annotate_command)


def annotate_command(args: argparse.Namespace) -> int:
    """Run ``nicosim annotate``."""
    from nicosim.web.serve import bind, run
    from nicosim.web.study import AnnotationStudyConfig, Study

    if args.invite < 0:
        raise InvalidInput(f"--invite: expected a number of annotators >= 0, got {args.invite}")
    config = AnnotationStudyConfig(args.seed, args.attention_checks, args.max_failed_checks)
    bound = None if args.no_serve or args.export or args.report else bind(args.host, args.port)
    study, made = Study.open_or_create(args.out, config, progress=not args.quiet)
    try:
        if made:
            print(
                f"made the study of {args.out}: {len(study.trials)} trials per annotator "
                f"in {study.folder}",
                file=sys.stderr,
            )
        if args.export:
            print(f"wrote {study.write_export(args.export)}", file=sys.stderr)
        if args.export or args.report:
            return _report(args.out) if args.report else 0
        base = bound.url if bound is not None else f"http://{args.host}:{args.port}"
        for annotator, token in study.invite(args.invite) if args.invite else []:
            print(f"{annotator.label} {base}/a/{token}")
        if args.invite:
            print(f"(the links are also in {study.folder / 'invites.txt'})", file=sys.stderr)
        admin = f"{base}/admin/{study.admin_token()}/"
    finally:
        study.close()
    if bound is None:
        return 0
    from nicosim.web.app import annotation_app

    print(f"admin (progress, export, the summary page): {admin}", flush=True)
    print(f"serving the study of {args.out} on {bound.url} (Ctrl-C stops)", flush=True)
    run(annotation_app(args.out, bound.host), bound)
    return _report(args.out)


def _report(out: Path) -> int:
    """Rewrite the replay's summary with the real ratings (if there are any)."""
    from nicosim.replay.output.report import refresh_outputs
    from nicosim.web.results import results_of

    real = results_of(out)
    if real is None:
        print(f"no real ratings yet: the summary of {out} is unchanged", file=sys.stderr)
        return 0
    print(f"the summary with the real ratings: {refresh_outputs(out, real)}", file=sys.stderr)
    return 0
