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

__all__ = ["EXIT_UNFINISHED", "described", "register", "replay_command"]

EXIT_UNFINISHED = 3
"""Exit code of a ``--reward human`` replay whose input ended before the last rating."""

_EPILOG = """\
examples:
  nicosim replay --out out                    six synthetic participants, scripted reward
  nicosim replay --out out --resume           continue an interrupted replay (same results)
  nicosim replay --out runs/me --participants 1 --reward human   you rate NICO's faces
  nicosim replay --out runs/me --participants 1 --reward web     ... in your browser
  nicosim replay --out runs/me --live      you tell the stories to your camera; NICO sees you
  nicosim replay --out runs/ravdess --data ~/RAVDESS            real actors (RAVDESS layout)
  nicosim replay --training-story my.toml --evaluation-story my_eval.toml --out runs/mine
  nicosim replay --out out --robot-face /dev/ttyACM0   every face on the robot as well
"""


_RUN_ONLY = (
    "help", "out", "resume", "overwrite", "workers", "quiet", "robot_face", "robot_panels",
    "host", "port",
)  # fmt: skip
"""Options that do not change a replay's results: never saved, never a contradiction."""
_OVERRIDABLE = ("cache",)
"""Saved (a resume finds the models where they were), but another given value is no conflict."""
_PATHS = ("data", "training_story", "evaluation_story", "appropriateness")
_SETTINGS: dict[str, tuple[str, Any, str]] = {}
"""Every other option: its dest -> (option, real default, help), filled by :func:`register`."""


def register(subparsers: Any) -> None:
    """Add ``nicosim replay``."""
    import dataclasses

    from nicosim.replay.conditions import CONDITIONS
    from nicosim.replay.models import VISION_CHANNELS, ModelsConfig
    from nicosim.replay.rating import Learner
    from nicosim.training.perception import PerceptionTraining

    m, lr = ModelsConfig(), Learner()
    epochs = {f.name: f.default for f in dataclasses.fields(PerceptionTraining)}
    p = subparsers.add_parser(
        "replay",
        help="synthetic participants tell NICO stories; NICO learns from their ratings",
        description="Replay the paper's user study in simulation: each participant tells a\n"
        "21-dialogue training story (NICO learns online from their ratings) and a 10-dialogue\n"
        "evaluation story rated by them and by simulated annotators. Writes videos, the mood\n"
        "and appropriateness figures, logs and OUT/index.md. The settings are saved in OUT:\n"
        "--resume continues with them, and refuses an option that contradicts one.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out)")
    p.add_argument("--participants", type=int, default=6, help="participants (default 6)")
    p.add_argument("--seed", type=int, default=0, help="seeds everything (default 0)")
    p.add_argument(
        "--model-seed",
        type=int,
        help="seeds the models and the recordings (default: --seed); a study's runs share one",
    )
    p.add_argument(
        "--condition",
        choices=CONDITIONS,
        default="full",
        help="what NICO runs with: full (the paper's model, default), no-memory, mimicry, "
        "pretrained or random (see nicosim.replay.conditions)",
    )
    p.add_argument(
        "--reward",
        choices=("scripted", "human", "web"),
        default="scripted",
        help="who rates the faces: the participant's script, you at the terminal, or you in "
        "the browser (web: one participant; the page's link is printed) (default scripted)",
    )
    p.add_argument(
        "--data",
        type=Path,
        help="a data set folder: its last actors are the participants, the others train the "
        "perception (default: synthetic actors)",
    )
    p.add_argument(
        "--dataset",
        choices=("ravdess", "savee"),
        default="ravdess",
        help="layout of --data (default ravdess)",
    )
    p.add_argument(
        "--training-story", type=Path, help="story file (TOML; default: the built-in one)"
    )
    p.add_argument(
        "--evaluation-story", type=Path, help="story file (TOML; default: the built-in one)"
    )
    p.add_argument(
        "--appropriateness",
        type=Path,
        help="JSON table of the oracle (default: the built-in table)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the replay in --out with its saved settings",
    )
    p.add_argument("--overwrite", action="store_true", help="delete a replay in --out first")
    p.add_argument("--workers", type=int, default=2, help="participants in parallel (default 2)")
    p.add_argument("--cache", type=Path, help="models cache (default: $NICOSIM_CACHE, else "
                   "~/.cache/nicosim)")  # fmt: skip
    p.add_argument("--no-video", action="store_true", help="skip the story videos")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    g = p.add_argument_group("the participant's page (--reward web)")
    g.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    g.add_argument("--port", type=int, default=8766, help="port (default 8766; 0: any free one)")
    g.add_argument(
        "--live",
        action="store_true",
        help="you tell each dialogue to your camera and microphone on the page, and NICO "
        "perceives your recordings (implies --reward web and one participant; no story video)",
    )
    g = p.add_argument_group("NICO's physical face")
    g.add_argument(
        "--robot-face",
        metavar="PORT",
        help="show every face on the robot too (its serial port, or 'auto' to find it); "
        "the participants then take turns; if the robot goes away, the replay logs it and "
        "goes on in simulation (default: the simulator only)",
    )
    g.add_argument(
        "--robot-panels",
        type=Path,
        metavar="FILE",
        help="panel file of `nicosim face --calibrate` (default: the documented routes)",
    )
    g = p.add_argument_group("online learning and raters")
    g.add_argument(
        "--updates-per-dialogue",
        type=int,
        default=lr.updates_per_dialogue,
        help=f"DDPG updates after each rated dialogue (default {lr.updates_per_dialogue})",
    )
    g.add_argument(
        "--batch-size",
        type=int,
        default=lr.batch_size,
        help=f"DDPG batch size of the online updates (default {lr.batch_size})",
    )
    g.add_argument("--annotators", type=int, default=10, help="simulated annotators (default 10)")
    g = p.add_argument_group("models (built once, then cached)")
    g.add_argument(
        "--actors",
        type=int,
        default=m.actors,
        help=f"synthetic actors the perception trains on (default {m.actors})",
    )
    g.add_argument(
        "--statements",
        type=int,
        default=m.statements,
        help=f"statements per synthetic actor, 1 or 2 (default {m.statements})",
    )
    g.add_argument(
        "--difficulty",
        type=float,
        default=m.difficulty,
        help=f"synthetic difficulty, >= 0 (default {m.difficulty:g})",
    )
    g.add_argument(
        "--vision",
        choices=VISION_CHANNELS,
        default=m.vision,
        help="the perception's vision channel: paper (the paper's small CNN, trained on the "
        f"synthetic actors) or fer2013 (the FER2013 network of real faces, frozen) (default "
        f"{m.vision})",
    )
    for stage in ("vision", "audio", "joint"):
        g.add_argument(
            f"--epochs-{stage}",
            type=int,
            help=f"perception epochs of the {stage} stage (default {epochs[f'epochs_{stage}']})",
        )
    g.add_argument(
        "--gwr-epochs",
        type=int,
        default=m.gwr_epochs,
        help=f"Perception GWR epochs (default {m.gwr_epochs})",
    )
    g.add_argument(
        "--expression-episodes",
        type=int,
        default=m.expression_episodes,
        help=f"DDPG pre-training episodes of the face (default {m.expression_episodes})",
    )
    # The settings are absent from the parsed options unless given, so that --resume can
    # tell a given option from a default; replay_command fills in the defaults.
    for action in p._actions:
        if action.dest not in _RUN_ONLY:
            option = max(action.option_strings, key=len)
            _SETTINGS[action.dest] = (option, action.default, action.help or "")
            action.default = argparse.SUPPRESS
    p.set_defaults(func=replay_command)


def _plain(dest: str, value: Any) -> Any:
    """A setting as saved (JSON): paths absolute."""
    if isinstance(value, Path):
        return str(value.expanduser().resolve())
    return value


def _settings(args: argparse.Namespace) -> dict[str, Any]:
    """The replay's settings: given options, else (with --resume) the saved ones, else defaults.

    Raises:
        InvalidInput: with --resume, a given option contradicts the saved one.
    """
    from nicosim.replay.run import read_settings

    given = {d: _plain(d, getattr(args, d)) for d in _SETTINGS if hasattr(args, d)}
    saved = read_settings(args.out) if args.resume else None
    settings = {d: _plain(d, default) for d, (_, default, _) in _SETTINGS.items()}
    if saved is not None:
        for dest, value in given.items():
            if dest in saved and saved[dest] != value and dest not in _OVERRIDABLE:
                option = _SETTINGS[dest][0]
                raise InvalidInput(
                    f"{option} {_shown(value)} contradicts the replay in {args.out}, saved "
                    f"with {option} {_shown(saved[dest])}: leave {option} out to continue it "
                    "as it was started, or give another --out folder for new settings"
                )
        settings |= {d: v for d, v in saved.items() if d in settings}
    settings |= given
    for dest, value in settings.items():
        setattr(args, dest, Path(value) if dest in _PATHS and value is not None else value)
    return settings


def _shown(value: Any) -> str:
    if value is None:
        return "(not given)"
    if isinstance(value, bool):
        return "(given)" if value else "(not given)"
    return str(value)


def _check_numbers(args: argparse.Namespace) -> None:
    """Refuse values no replay can run with, before anything is built or written."""
    from nicosim.training.perception import check_synthetic

    bounds = (
        ("--participants", args.participants, 1),
        ("--annotators", args.annotators, 1),
        ("--workers", args.workers, 1),
        ("--batch-size", args.batch_size, 1),
        ("--updates-per-dialogue", args.updates_per_dialogue, 0),
        ("--seed", args.seed, 0),
        ("--model-seed", args.model_seed, 0),
        ("--gwr-epochs", args.gwr_epochs, 1),
        ("--expression-episodes", args.expression_episodes, 1),
        *((f"--epochs-{s}", getattr(args, f"epochs_{s}"), 1) for s in ("vision", "audio", "joint")),
    )
    for option, value, least in bounds:
        if value is not None and value < least:
            raise InvalidInput(f"{option} must be >= {least}, got {value}")
    check_synthetic(args.actors, args.statements, args.difficulty)
    if args.annotators > 1000:
        raise InvalidInput(f"--annotators must be at most 1000, got {args.annotators}")


def described(settings: dict[str, Any]) -> list[tuple[str, str, Any]]:
    """The settings as (option, what it is, value) for the page and ``summary.json``."""
    return [(_SETTINGS[d][0], _SETTINGS[d][2].split(" (")[0], v) for d, v in settings.items()]


def _live_settings(args: argparse.Namespace, settings: dict[str, Any], given: set[str]) -> None:
    """``--live`` is one person rating in the browser: refuse an option that says otherwise."""
    for dest, value in (("reward", "web"), ("participants", 1)):
        if dest in given and getattr(args, dest) != value:
            option = _SETTINGS[dest][0]
            raise InvalidInput(
                f"--live: one person tells the stories in the browser; leave {option} out "
                f"(it is {value} with --live), not {option} {getattr(args, dest)}"
            )
        setattr(args, dest, value)
        settings[dest] = value
    args.no_video = settings["no_video"] = True  # the story video needs constant-rate clips


def _cache(args: argparse.Namespace) -> Path:
    from nicosim.replay.models import default_cache

    return Path(args.cache) if args.cache is not None else default_cache()


def _stories(args: argparse.Namespace) -> Any:
    from nicosim.replay.story import builtin_story, load_story

    train = load_story(args.training_story) if args.training_story else builtin_story("training")
    ev = load_story(args.evaluation_story) if args.evaluation_story else builtin_story("evaluation")
    return train, ev


def replay_command(args: argparse.Namespace) -> int:
    """Run ``nicosim replay``."""
    from affect.data import read_dataset
    from affect.expression.appropriateness import AppropriatenessOracle
    from nicosim.replay.lock import hold_folder
    from nicosim.replay.models import ModelsConfig
    from nicosim.replay.rating import Learner
    from nicosim.replay.run import (
        ReplayConfig,
        check_out_folder,
    )
    from nicosim.replay.users import DatasetRecordings, default_participants

    t0 = time.perf_counter()
    if args.resume and args.overwrite:
        raise InvalidInput("--resume and --overwrite contradict each other: choose one")
    given = {d for d in ("reward", "participants") if hasattr(args, d)}
    settings = _settings(args)
    if args.live:
        _live_settings(args, settings, given)
    _check_numbers(args)
    if args.reward == "web" and args.participants != 1:
        raise InvalidInput(
            "--reward web: one participant rates in the browser; use --participants 1, "
            f"not {args.participants}"
        )
    stories = _stories(args)  # a bad story file stops here, before anything runs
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
            if n == 0:
                raise InvalidInput(
                    f"--data {args.data}: no {args.dataset.upper()}-named clip in it or its "
                    "subfolders (e.g. Actor_01/01-01-03-01-01-01-01.mp4 for ravdess)"
                )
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
        if args.live:  # a person: they show what each dialogue asks (the annotators' premise)
            from dataclasses import replace

            from nicosim.replay.users import ExpressivityProfile

            person = ExpressivityProfile(1.0, description="a person at the camera (--live)")
            users = [replace(users[0], actor="camera", profile=person)]
        mcfg = ModelsConfig(
            seed=args.seed if args.model_seed is None else args.model_seed,
            dataset=args.dataset if args.data is not None else "synthetic",
            data=str(args.data.resolve()) if args.data is not None else None,
            held_out=held_out,
            actors=args.actors,
            statements=args.statements,
            difficulty=args.difficulty,
            vision=args.vision,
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
            condition=args.condition,
        )
    except (FileNotFoundError, ValueError) as exc:
        raise InvalidInput(str(exc)) from None
    check_out_folder(args.out, users, args.resume, args.overwrite)  # before models are built
    with hold_folder(args.out):  # one replay per folder, for its whole life
        return _replay(args, t0, settings, users, stories, mcfg, cfg, oracle, recordings)


def _replay(
    args: argparse.Namespace,
    t0: float,
    settings: dict[str, Any],
    users: Any,
    stories: Any,
    mcfg: Any,
    cfg: Any,
    oracle: Any,
    recordings: Any,
) -> int:
    with (
        _robot_face(args) as robot,  # a wrong port stops here, before the models
        _participant_page(args, users, stories) as page,  # served at once: "getting ready"
    ):
        return _replay_with(
            args, t0, settings, users, stories, mcfg, cfg, oracle, recordings, robot, page
        )


def _replay_with(
    args: argparse.Namespace,
    t0: float,
    settings: dict[str, Any],
    users: Any,
    stories: Any,
    mcfg: Any,
    cfg: Any,
    oracle: Any,
    recordings: Any,
    robot: Any,
    page: Any,
) -> int:
    from affect.expression.rewards import RatingStopped
    from nicosim.replay.models import ensure_models
    from nicosim.replay.report import write_outputs
    from nicosim.replay.run import run_replay, synthetic_recordings

    cache = _cache(args)
    models = ensure_models(cache, mcfg, progress=not args.quiet)
    if args.live:
        from affect.perception.encoder import Perception

        recordings = page.recordings(Perception.load(models.perception))
    elif args.data is None:
        recordings = synthetic_recordings(cache, mcfg)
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
            settings=settings,
            robot_face=robot,
            rater=page.rater if page is not None else None,
        )
    except KeyboardInterrupt:
        print(
            f"interrupted: every completed dialogue is saved in {args.out}; "
            f"`nicosim replay --out {args.out} --resume` continues from there, to the results "
            "of an uninterrupted run",
            file=sys.stderr,
        )
        raise
    except RatingStopped:
        print(
            f"stopped before the last rating: every rating given is kept in "
            f"{args.out}/<participant>/ratings.json; `nicosim replay --out {args.out} --resume` "
            f"goes on (exit code {EXIT_UNFINISHED})"
        )
        return EXIT_UNFINISHED
    seconds = {
        "models": round(t1 - t0, 1),
        "replay": round(time.perf_counter() - t1, 1),
        **{f"build_{k}": v for k, v in models.seconds.items()},
    }
    index = write_outputs(
        args.out, rows, users, stories, models, cfg, oracle, seconds, settings=described(settings)
    )
    skipped = [r for pid in rows for r in rows[pid] if r["status"] != "ok"]
    if skipped:
        print(
            f"skipped {len(skipped)} dialogue(s) whose clip could not be used: each is listed "
            f"with its file and reason under 'Skipped dialogues' in {index}",
            file=sys.stderr,
        )
    print(f"open {index}")
    if page is not None:  # the same link serves the summary, until Ctrl-C
        page.finish(summary=True)
        print(f"the summary is served at {page.url}/out/index.html; Ctrl-C stops", flush=True)
        with contextlib.suppress(KeyboardInterrupt):
            threading.Event().wait()
    return 0


def _participant_page(args: argparse.Namespace, users: Any, stories: Any) -> Any:
    """The participant's page for ``--reward web`` (a context manager), else a null one."""
    if args.reward != "web":
        return contextlib.nullcontext(None)
    from nicosim.study.participant import serve_participant

    @contextlib.contextmanager
    def served() -> Any:
        where = (args.out, users[0].pid, stories, args.host, args.port)
        with serve_participant(*where, live=args.live) as page:
            print(f"the participant's page: {page.url} (open it in a browser)", flush=True)
            yield page

    return served()


def _robot_face(args: argparse.Namespace) -> Any:
    """NICO's physical face for ``--robot-face`` (a context manager), else a null one."""
    if args.robot_face is None:
        if args.robot_panels is not None:
            raise InvalidInput("--robot-panels needs --robot-face")
        return contextlib.nullcontext(None)
    from nicosim.robot.face import NicoFace
    from nicosim.robot.panels import DEFAULT_PANELS, load_panels

    panels = load_panels(args.robot_panels) if args.robot_panels else DEFAULT_PANELS
    face = NicoFace(None if args.robot_face == "auto" else args.robot_face, panels=panels)
    print(f"NICO's face on {face.port} shows the replay's faces", file=sys.stderr)
    return face
