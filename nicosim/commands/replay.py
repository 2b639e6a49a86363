"""``nicosim replay``: the simulated user study, the project's main job (see :mod:`nicosim.replay`).

Steps: check the stories and options (errors before anything runs), build or load the cached
models, replay every participant's stories, then write the figures, ``summary.json``,
``index.html`` and ``index.md``. Interrupted (Ctrl-C or killed), it continues from the last
completed dialogue with ``--resume``, to exactly the results of an uninterrupted run.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from shlex import quote
from typing import TYPE_CHECKING, Any

from nicosim.commands import add_settings, open_hint
from nicosim.errors import InvalidInput

if TYPE_CHECKING:
    from nicosim.replay.plan import ReplayPlan
    from nicosim.robot.face import NicoFace
    from nicosim.web.participant_page import ParticipantPage

__all__ = ["EXIT_UNFINISHED", "register", "replay_command"]

EXIT_UNFINISHED = 3
"""Exit code of a ``--reward human`` replay whose input ended before the last rating."""

_EPILOG = """\
examples:
  nicosim replay --out out                    six synthetic participants, scripted reward
  nicosim replay --out out --resume           continue an interrupted replay (same results)
  nicosim replay --out out --resume-if-any    continue the replay in out, or start it
  nicosim replay --out runs/me --participants 1 --reward human   you rate NICO's faces
  nicosim replay --out runs/me --participants 1 --reward web     ... in your browser
  nicosim replay --out runs/me --live      you tell the stories to your camera; NICO sees you
  nicosim replay --out runs/ravdess --data ~/RAVDESS            real actors (RAVDESS layout)
  nicosim replay --training-story my.toml --evaluation-story my_eval.toml --out runs/mine
  nicosim replay --out out --robot-face /dev/ttyACM0   every face on the robot as well
"""


_GROUPS = {
    "models": "models (built once, then cached)",
    "learner": "online learning and raters",
    "annotators": "online learning and raters",
    "live": "the participant's page (--reward web)",
}
"""The help's group of a setting, by its field's first part (the others: the main options)."""


def register(subparsers: Any) -> None:
    """Add ``nicosim replay``: its run's options here, every setting from the config's table
    (:data:`nicosim.replay.config.OPTIONS`), each absent unless given (None), so that
    ``--resume`` can tell a given option from a default."""
    from nicosim.replay.config import OPTIONS, ReplayConfig
    from nicosim.web.serve import DEFAULT_PORT

    p = subparsers.add_parser(
        "replay",
        help="synthetic participants tell NICO stories; NICO learns from their ratings",
        description="Replay the paper's user study in simulation: each participant tells a\n"
        "21-dialogue training story (NICO learns online from their ratings) and a 10-dialogue\n"
        "evaluation story rated by them and by simulated annotators. Writes videos, the mood\n"
        "and appropriateness figures, logs, OUT/summary.json and the page to open,\n"
        "OUT/index.html (OUT/index.md: the same in Markdown). The settings are saved in OUT:\n"
        "--resume continues with them, and refuses an option that contradicts one.",
        epilog=_EPILOG,
    )
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the replay in --out with its saved settings (an error if there is none)",
    )
    p.add_argument(
        "--resume-if-any",
        action="store_true",
        help="continue the replay in --out if there is one, else start it (what "
        "scripts/demo.sh runs)",
    )
    p.add_argument("--overwrite", action="store_true", help="delete a replay in --out first")
    p.add_argument("--workers", type=int, default=2, help="participants in parallel (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    groups = {title: p.add_argument_group(title) for title in dict.fromkeys(_GROUPS.values())}
    page = groups[_GROUPS["live"]]
    page.add_argument(
        "--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)"
    )
    page.add_argument(
        "--port",
        type=int,
        default=DEFAULT_PORT,
        help=f"port (default {DEFAULT_PORT}; 0: any free one)",
    )
    add_settings(
        OPTIONS, ReplayConfig(), lambda o: groups.get(_GROUPS.get(o.field.split(".")[0], ""), p)
    )
    robot = p.add_argument_group("NICO's physical face")
    robot.add_argument(
        "--robot-face",
        metavar="PORT",
        help="show every face on the robot too (its serial port, or 'auto' to find it); "
        "the participants then take turns; if the robot goes away, the replay logs it and "
        "goes on in simulation (default: the simulator only)",
    )
    robot.add_argument(
        "--panels",
        type=Path,
        metavar="FILE",
        help="panel file of the face's displays, as `nicosim face --panels` "
        "reads it (default: NICO's own)",
    )
    robot.add_argument(
        "--robot-panels", type=Path, dest="old_panels", help=argparse.SUPPRESS
    )  # the old name of --panels (deprecated)
    p.set_defaults(func=replay_command)


def replay_command(args: argparse.Namespace) -> int:
    """Run ``nicosim replay``: the config from the options (over the saved one with
    ``--resume``), then :func:`nicosim.replay.run_replay`."""
    from affect.expression.rewards import RatingStopped
    from nicosim.folders import hold_folder
    from nicosim.replay.api import run_replay
    from nicosim.replay.config import OPTIONS, ReplayConfig, read_settings
    from nicosim.replay.log import SETTINGS_JSON
    from nicosim.replay.plan import plan_replay
    from nicosim.replay.run import check_out_folder
    from nicosim.rerun import typed_command

    given = {o.name: getattr(args, o.name) for o in OPTIONS}
    if args.resume_if_any and args.overwrite:
        raise InvalidInput("--resume-if-any and --overwrite contradict each other: choose one")
    resume = args.resume or (args.resume_if_any and (args.out / SETTINGS_JSON).is_file())
    saved = read_settings(args.out) if resume else None
    config = ReplayConfig.from_options(given, saved, where=str(args.out))
    plan = plan_replay(config)  # a bad story, table or data set stops here
    _left_out(plan)
    check_out_folder(args.out, plan.users, resume, args.overwrite)  # before the models
    again = f"nicosim replay --out {quote(str(args.out))} --resume"  # to paste into a shell
    with (
        hold_folder(args.out),  # one replay per folder, for its whole life
        _robot_face(args) as robot,  # a wrong port stops here, before the models
        _participant_page(args, plan) as page,  # served at once: "getting ready"
    ):
        try:
            result = run_replay(
                args.out,
                plan,
                resume=resume,
                overwrite=args.overwrite,
                workers=args.workers,
                rater=page.rater if page is not None else None,
                live=page if config.live else None,
                display=robot,
                progress=not args.quiet,
            )
        except KeyboardInterrupt:
            if resume or (args.out / SETTINGS_JSON).is_file():
                print(
                    f"interrupted: every completed dialogue is saved in {args.out}; "
                    f"`{again}` continues from there, to the results of an uninterrupted run",
                    file=sys.stderr,
                )
            else:  # before the replay's settings: while its models were built
                same = typed_command("replay", f"nicosim replay --out {quote(str(args.out))}")
                print(
                    "interrupted: the model build was interrupted, before the replay started "
                    f"(no half-built model is left in the cache, and no replay in {args.out} "
                    f"to resume); run the same command again to build the models and replay: "
                    f"`{same}`",
                    file=sys.stderr,
                )
            raise
        except RatingStopped:
            print(
                f"stopped before the last rating: every rating given is kept in "
                f"{args.out}/<participant>/ratings.json; `{again}` goes on "
                f"(exit code {EXIT_UNFINISHED})"
            )
            return EXIT_UNFINISHED
        print(result.describe(), file=sys.stderr)  # what was replayed, into where
        _finished(result.page, len(result.skipped), page)
    return 0


def _left_out(plan: ReplayPlan) -> None:
    """Say which of a data set's media files were left out for their names (a misnamed clip
    would otherwise be missed without a word)."""
    index = getattr(plan.recordings, "index", None)
    if index is None or not index.unparsed:
        return
    n, first = len(index.unparsed), index.unparsed[0]
    example = first.relative_to(index.root) if first.is_relative_to(index.root) else first
    print(
        f"nicosim replay: {n} file{'s' if n > 1 else ''} in {index.root} not named as "
        f"{index.name.upper()} names its clips {'were' if n > 1 else 'was'} left out "
        f"(e.g. {example})",
        file=sys.stderr,
    )


def _finished(index: Path, skipped: int, page: ParticipantPage | None) -> None:
    """Say where the results are (and serve them on the participant's page until Ctrl-C)."""
    if skipped:
        print(
            f"skipped {skipped} dialogue(s) whose clip could not be used: each is listed "
            f"with its file and reason under 'Skipped dialogues' in {index}",
            file=sys.stderr,
        )
    print(open_hint(index))
    if page is not None:  # the same link serves the summary, until Ctrl-C
        page.finish(summary=True)
        print(f"the summary is served at {page.url}/out/index.html; Ctrl-C stops", flush=True)
        with contextlib.suppress(KeyboardInterrupt):
            threading.Event().wait()


def _participant_page(
    args: argparse.Namespace, plan: ReplayPlan
) -> contextlib.AbstractContextManager[ParticipantPage | None]:
    """The participant's page for the web reward (a context manager), else a null one."""
    if plan.config.reward != "web":
        return contextlib.nullcontext(None)
    from nicosim.web.participant_page import serve_participant

    @contextlib.contextmanager
    def served() -> Iterator[ParticipantPage]:
        where = (args.out, plan.users[0].pid, plan.stories, args.host, args.port)
        with serve_participant(*where, live=plan.config.live) as page:
            print(f"the participant's page: {page.url} (open it in a browser)", flush=True)
            yield page

    return served()


def _robot_face(
    args: argparse.Namespace,
) -> contextlib.AbstractContextManager[NicoFace | None]:
    """NICO's physical face for ``--robot-face`` (a context manager), else a null one."""
    if args.old_panels is not None:
        print(
            "nicosim replay: --robot-panels is the old name of --panels; use --panels",
            file=sys.stderr,
        )
        if args.panels is not None:
            raise InvalidInput("give --panels once (--robot-panels is its old name)")
        args.panels = args.old_panels
    if args.robot_face is None:
        if args.panels is not None:
            raise InvalidInput("--panels needs --robot-face")
        return contextlib.nullcontext(None)
    from nicosim.robot.face import NicoFace
    from nicosim.robot.routing import DEFAULT_PANELS, load_panels

    panels = load_panels(args.panels) if args.panels else DEFAULT_PANELS
    face = NicoFace(None if args.robot_face == "auto" else args.robot_face, panels=panels)
    print(f"NICO's face on {face.port} shows the replay's faces", file=sys.stderr)
    return face
