"""Every command's ``--help`` reads as written for a user (issue 25): no Sphinx or reST markup,
no doubled defaults, every option explained, and examples of that very command.

The test walks the parser the CLI builds, so a new command or option is checked as it comes.
"""

from __future__ import annotations

import argparse
import re
import shlex
from collections.abc import Iterator
from pathlib import Path

import pytest

from nicosim.cli import build_parser

MARKUP = re.compile(r"``|:(?:func|class|mod|meth|attr|data|obj|exc|ref|doc):|`[^`\s]+`_")
"""reST literals and Sphinx roles: what a docstring may hold and a help must not."""
EXAMPLE = re.compile(r"^  (nicosim\b.*)$", re.M)


def _commands(
    parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
) -> Iterator[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    """(path of sub-commands, parser) of the CLI and every command and sub-command in it."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield from _commands(child, (*path, name))


COMMANDS = dict(_commands(build_parser()))


def _ids() -> list[str]:
    return [" ".join(("nicosim", *p)) for p in COMMANDS]


def _option_helps(parser: argparse.ArgumentParser) -> Iterator[tuple[str, str | None]]:
    """(option or argument, its help as the user reads it) of every argument of ``parser``."""
    formatter = parser._get_formatter()
    for action in parser._actions:
        if action.help == argparse.SUPPRESS:
            continue  # a hidden, deprecated spelling
        name = "/".join(action.option_strings) or str(action.metavar or action.dest)
        if isinstance(action, argparse._SubParsersAction):
            yield name, action.help
            for choice in action._choices_actions:
                yield f"{name} {choice.dest}", choice.help
            continue
        yield name, formatter._expand_help(action) if action.help else None


@pytest.mark.parametrize("path", list(COMMANDS), ids=_ids())
def test_help_is_written_for_a_user(path: tuple[str, ...]) -> None:
    parser = COMMANDS[path]
    text = parser.format_help()
    assert not MARKUP.search(text), f"markup in the help: {MARKUP.search(text)}"
    for name, help_text in _option_helps(parser):
        assert help_text and help_text.strip(), f"{name} has no help"
        assert help_text.count("(default") <= 1, f"{name}: doubled default: {help_text}"
        assert "(default: None)" not in help_text and "(default: False)" not in help_text
    examples = EXAMPLE.findall(text.split("examples:", 1)[-1]) if "examples:" in text else []
    assert examples, "no examples"
    command = " ".join(("nicosim", *path))
    for line in examples:  # the examples are of this command, not another's
        assert line == command or line.startswith(command + " "), line
        words = shlex.split(re.split(r"\s{2,}|\s#", line)[0])[1:]  # less the comment
        try:
            COMMANDS[()].parse_args(words)  # and the parser takes them
        except SystemExit:
            pytest.fail(f"the example does not parse: {line}")


def test_help_names_the_page_the_replay_writes() -> None:
    """The replay prints ``open OUT/index.html``; its help said it writes ``OUT/index.md``."""
    from nicosim.replay.log import INDEX_HTML

    text = " ".join(COMMANDS[("replay",)].format_help().split())
    assert f"OUT/{INDEX_HTML}" in text


def test_one_name_and_one_default_port_for_the_same_thing() -> None:
    """The face's panel file is ``--panels`` in ``face`` and ``replay``; the servers of
    ``replay --reward web`` and ``annotate`` listen on the same default port."""
    from nicosim.web.serve import DEFAULT_PORT

    replay, face, annotate = (COMMANDS[(c,)] for c in ("replay", "face", "annotate"))
    for parser in (replay, face):
        assert "--panels" in parser._option_string_actions
    assert "--robot-panels" not in replay.format_help()  # kept as a hidden, deprecated alias
    for parser in (replay, annotate):
        assert parser._option_string_actions["--port"].default == DEFAULT_PORT


def test_the_deprecated_panels_spelling_still_works(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from nicosim.cli import main

    code = main(["replay", "--out", str(tmp_path / "r"), "--robot-panels", "p.toml"])
    err = capsys.readouterr().err
    assert code == 2 and "--robot-panels is the old name of --panels" in err
    assert "--panels needs --robot-face" in err
    assert not (tmp_path / "r").exists()
