"""The fuzz (issue 33, item 7): every numeric option of every command, with junk values.

Each option that takes a number (``int``, ``float`` or a parser of numbers such as ``WxH``
sizes and seed lists) is given words, ``nan``, infinities, a float and an integer too large
for anything, a negative number, nothing, and digits from other scripts. Each command is run
in-process with its other arguments valid; a value is either refused (exit code 2, one line
on stderr that names the command, no output folder or file left) or accepted. An accepted
value does not start the work: the commands' work functions are replaced by one that raises
:class:`Started`, so the check is that every value is checked where the others are, before
anything is made, and that no value gives a traceback or hangs.

The options are found by walking :func:`nicosim.cli.build_parser`, so a new option is fuzzed
without a line here.
"""

from __future__ import annotations

import argparse
import signal
from collections.abc import Iterator
from pathlib import Path
from types import FrameType
from typing import Any

import pytest

from nicosim.cli import build_parser, main

JUNK: tuple[str, ...] = (
    "abc",
    "nan",
    "inf",
    "-inf",
    "1e400",
    "99999999999999999999",
    "-7",
    "",
    "٣",  # ARABIC-INDIC DIGIT THREE: int() reads it as 3
    "½",
)
"""The values every numeric option is given."""

NUMERIC_PARSERS = {"_size", "parse_resolution", "_seeds"}
"""The options' own parsers of numbers (``WxH`` sizes, resolutions, seed lists), by name."""

SECONDS = 60
"""The most one command may take before it counts as hung (a cold import included)."""


class Started(Exception):
    """Raised where a command would start its work: the value was accepted."""


def _leaves(
    parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """Every command's parser with its words (``("train", "expression")``)."""
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
        return
    for name, child in dict(subs[0].choices).items():
        yield from _leaves(child, (*path, name))


def _numeric(action: argparse.Action) -> bool:
    kind = action.type
    return bool(action.option_strings) and (
        kind in (int, float) or getattr(kind, "__name__", "") in NUMERIC_PARSERS
    )


KNOWN: dict[tuple[str, str], str] = {}
"""Failures the fuzz finds in code outside the CLI's and the trainings' checks, to be fixed
there (strict: a fix makes the case pass, and then its line here goes)."""


def _cases() -> list[Any]:
    cases = []
    for path, parser in _leaves(build_parser()):
        for action in parser._actions:
            if _numeric(action):
                option = action.option_strings[-1]
                known = KNOWN.get((" ".join(path), option))
                marks = [pytest.mark.xfail(strict=True, reason=known)] if known else []
                cases.append(
                    pytest.param(
                        path, option, action.nargs, id=f"{' '.join(path)} {option}", marks=marks
                    )
                )
    return cases


def _base(path: tuple[str, ...], option: str, tmp: Path) -> tuple[list[str], Path]:
    """The command's other arguments (valid, tiny) and the path it would write."""
    from nicosim.replay.config import FLAGS, OPTIONS

    command = path[0]
    outputs = {"render": "f.png", "video": "v.mp4"}
    out = tmp / outputs.get(command, "out")
    if command == "annotate":
        return [*path, str(out)], out
    if command == "face":  # on a port that is not there, but the emulator's for --baud
        acting = [] if option == "--code" else ["--clear"]
        port = ["--emulate"] if option == "--baud" else ["--port", str(tmp / "no-such-port")]
        return [*path, *port, *acting], out
    argv = [*path, "--out", str(out)]
    if command in ("replay", "study"):
        for o in OPTIONS:  # what the option acts through, so that its value is what is tried
            needs = o.needs
            if o.option == option and needs is not None and isinstance(needs.value, str):
                argv += [FLAGS[needs.field], needs.value]
        if command == "replay" and option != "--participants":
            argv += ["--participants", "1"]
        if option == "--port":
            argv += ["--live"]
    return argv, out


@pytest.fixture
def no_work(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Iterator[None]:
    """Every command's work replaced by :class:`Started`; the cache in ``tmp_path``; and an
    alarm that ends a command running longer than :data:`SECONDS`."""

    def started(*args: Any, **kwargs: Any) -> Any:
        raise Started

    monkeypatch.setenv("NICOSIM_CACHE", str(tmp_path / "cache"))
    for work in (
        "nicosim.head.NicoHead.render",  # render: after the head checked camera and size
        "nicosim.video.render_expression_video",
        "nicosim.demo.run_demo",
        "nicosim.replay.api.run_replay",
        "nicosim.study.execute.run_study",
        "nicosim.training.perception.make_folder",  # after every check of the training
        "nicosim.training.expression.pretrain",  # train expression: after its task and agent
        "nicosim.tune.run.dask_client",  # tune: after its study (and its sampler) is made
        "nicosim.robot.face.NicoFace",  # face: after the emulator took its --baud
        "nicosim.web.study.Study.open_or_create",  # annotate: after its port is bound
        "nicosim.web.participant_page.start_in_thread",  # replay --live: the same
    ):
        monkeypatch.setattr(work, started)

    monkeypatch.setattr("nicosim.tune.objectives.prepare_perception", lambda *a, **k: None)

    def hung(signum: int, frame: FrameType | None) -> None:
        raise TimeoutError(f"a command ran for more than {SECONDS} s")

    previous = signal.signal(signal.SIGALRM, hung)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _run(argv: list[str]) -> int | str:
    """``nicosim ARGV``'s exit code, or ``"started"`` when it reached its work."""
    signal.alarm(SECONDS)
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's refusal
        return exc.code if isinstance(exc.code, int) else 1
    except Started:
        return "started"
    finally:
        signal.alarm(0)


@pytest.mark.slow
@pytest.mark.parametrize(("path", "option", "nargs"), _cases())
def test_junk_values_are_refused_in_one_line_or_accepted_never_a_traceback(
    path: tuple[str, ...],
    option: str,
    nargs: Any,
    no_work: None,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    failures = []
    for value in JUNK:
        case = tmp_path / f"case{JUNK.index(value)}"
        case.mkdir()
        base, out = _base(path, option, case)
        given = [option, *[value] * nargs] if isinstance(nargs, int) else [f"{option}={value}"]
        argv = [*base, *given]
        try:
            code = _run(argv)
        except Exception as exc:  # a traceback at the command line
            failures.append(f"{value!r}: {type(exc).__name__}: {exc}")
            continue
        err = capsys.readouterr().err.strip().splitlines()
        if code == "started":
            continue
        if code not in (0, 2):
            failures.append(f"{value!r}: exit code {code}: {err}")
        elif code == 2:
            if len(err) != 1 or not err[0].startswith("nicosim "):
                failures.append(f"{value!r}: not one line: {err}")
            if out.exists():
                failures.append(f"{value!r}: refused ({err}), but {out.name} was left")
    assert not failures, f"nicosim {' '.join(path)} {option}:\n" + "\n".join(failures)
