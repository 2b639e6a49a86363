"""The docs point at things that exist: every repository path that ``README.md`` and
``docs/*.md`` name is in the tree, every ``affect.``/``nicosim.`` name in their code spans
resolves, and every ``nicosim`` command they show exists and takes the options shown (its
``--help``, run in-process, lists them).

A path in a code span or a shell block counts as the repository's when its first part is one
of the checkout's top-level entries (``nicosim/participants/story.py``, ``renders/*.png``); an
output such as ``out/index.html`` or ``P1/log.jsonl`` is not checked. A link is resolved from its
page's folder. ``CHANGELOG.md`` is history: it names what was.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import io
import itertools
import re
import shlex
from collections.abc import Iterator
from pathlib import Path

import pytest

from nicosim.cli import main
from tests.support import ROOT

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
TOP = {"affect", "nicosim", "tests", "benchmarks", "scripts", "assets", "renders", "docs", ".ci"}
TOP |= {"pyproject.toml", "README.md", "CHANGELOG.md"}
SHELL = {"bash", "sh", "console", "shell"}
GYM_ID = re.compile(r"nicosim/\w+-v\d+")  # a Gymnasium id, not a path

FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)
LINK = re.compile(r"\]\(([^)\s]+)\)")
SPAN = re.compile(r"`([^`\n]+)`")
DOTTED = re.compile(r"(?<![\w/])(?:affect|nicosim)(?:\.[A-Za-z_]\w*)+")
OPTION = re.compile(r"(?<![\w-])--[a-z][\w-]*")


def _shell(text: str) -> list[str]:
    """The lines of the shell blocks, continuation lines joined."""
    blocks = [m[2] for m in FENCE.finditer(text) if m[1] in SHELL]
    return [line for body in blocks for line in body.replace("\\\n", " ").splitlines()]


def _spans(text: str) -> list[str]:
    """The code spans outside the fenced blocks."""
    return SPAN.findall(FENCE.sub("", text))


def _is_repo_path(word: str) -> bool:
    first = word.split("/", 1)[0]
    return first in TOP and ("/" in word or "." in first) and not GYM_ID.fullmatch(word)


def _paths(doc: Path, root: Path) -> Iterator[tuple[str, Path]]:
    """(path, the folder it is relative to) for each path ``doc`` names."""
    text = doc.read_text(encoding="utf-8")
    for target in LINK.findall(FENCE.sub("", text)):
        target = target.split("#", 1)[0]
        if target and "://" not in target and not target.startswith("mailto:"):
            yield target, doc.parent
    for word in [w for s in _spans(text) for w in s.split()] + " ".join(_shell(text)).split():
        word = word.strip("'\",;:()[]").split("=", 1)[-1]
        if _is_repo_path(word):
            yield word, root


def broken_paths(doc: Path, root: Path = ROOT) -> list[str]:
    """The paths ``doc`` names that do not exist (a glob must match something)."""
    broken = []
    for path, base in dict.fromkeys(_paths(doc, root)):
        found = any(base.glob(path.rstrip("/"))) if "*" in path else (base / path).exists()
        if not found:
            broken.append(path)
    return sorted(broken)


def _resolves(name: str) -> bool:
    """``name`` is a module, or an attribute of one (``nicosim.head.NicoHead.render``)."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ModuleNotFoundError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False
        return True
    return False


def unknown_names(doc: Path) -> list[str]:
    """The dotted ``affect.``/``nicosim.`` names of ``doc``'s code spans that do not resolve."""
    names = {n for s in _spans(doc.read_text(encoding="utf-8")) for n in DOTTED.findall(s)}
    return sorted(n for n in names if not _resolves(n))


def commands(text: str) -> Iterator[list[str]]:
    """The arguments of each ``nicosim ...`` in the shell blocks' lines and the code spans."""
    for line in _shell(text) + _spans(text):
        try:
            words = shlex.split(line.split(" #", 1)[0])
        except ValueError:  # an unclosed quote: not a command line
            continue
        for i, word in enumerate(words):
            if word == "nicosim" or word.endswith("/nicosim"):
                yield words[i + 1 :]
                break


@functools.cache
def _help(path: tuple[str, ...]) -> str | None:
    """The output of ``nicosim PATH --help``, or None where it is refused."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        try:
            main([*path, "--help"])
        except SystemExit as exc:
            return out.getvalue() if exc.code == 0 else None
    return None


def bad_commands(doc: Path) -> list[str]:
    """The commands ``doc`` shows that do not exist, or with an option their help lacks."""
    bad = []
    for args in commands(doc.read_text(encoding="utf-8")):
        shown = " ".join(["nicosim", *args])
        path: tuple[str, ...] = ()
        words = list(itertools.takewhile(lambda w: not w.startswith("-"), args))
        if words and words[0].isupper():  # `nicosim COMMAND --help`: a placeholder
            continue
        for word in words:  # sub-commands, then positional arguments (their help is the same)
            if _help((*path, word)) is None:
                bad.append(f"{shown}: no such command {' '.join((*path, word))!r}")
                break
            path = (*path, word)
        if len(path) < len(words):
            continue
        known = set(OPTION.findall(_help(path) or ""))
        missing = [o for a in args if OPTION.fullmatch(o := a.split("=", 1)[0]) and o not in known]
        if missing:
            bad.append(f"{shown}: {', '.join(missing)} not in its --help")
    return bad


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_path_and_name_the_docs_give_exists(doc: Path) -> None:
    assert broken_paths(doc) == []
    assert unknown_names(doc) == []


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_command_the_docs_show_exists(doc: Path) -> None:
    assert bad_commands(doc) == []


def test_the_checks_catch_a_broken_path_name_and_command(tmp_path: Path) -> None:
    doc = tmp_path / "docs" / "bad.md"
    doc.parent.mkdir()
    doc.write_text(
        "See `nicosim/replay/nowhere.py`, [the map](design.md), ![x](missing.png),\n"
        "`nicosim.participants.story.no_such_thing`, `nicosim.participants.story` and "
        "`out/index.html`.\n\n"
        "```bash\nbash scripts/no_such_script.sh\nnicosim replay --out out   # --fine\n"
        "nicosim frobnicate --out x\nnicosim replay --no-such-option 3\n"
        "nicosim train perception --out runs/p\nnicosim train nothing\nnicosim COMMAND --help\n"
        "nicosim render --code 1 0 -1 -.5 \\\n    --size 64x48 --out c.png\n```\n",
        encoding="utf-8",
    )
    (doc.parent / "design.md").touch()
    assert broken_paths(doc) == [
        "missing.png",
        "nicosim/replay/nowhere.py",
        "scripts/no_such_script.sh",
    ]
    assert unknown_names(doc) == ["nicosim.participants.story.no_such_thing"]
    assert bad_commands(doc) == [
        "nicosim frobnicate --out x: no such command 'frobnicate'",
        "nicosim replay --no-such-option 3: --no-such-option not in its --help",
        "nicosim train nothing: no such command 'train nothing'",
    ]


RUNNABLE = [ROOT / "README.md", ROOT / "docs" / "robot-face.md"]
"""Pages whose Python blocks are whole programs (others show fragments)."""


@pytest.mark.render
@pytest.mark.parametrize("doc", RUNNABLE, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_the_python_examples_run(doc: Path) -> None:
    blocks = [m[2] for m in FENCE.finditer(doc.read_text(encoding="utf-8")) if m[1] == "python"]
    assert blocks, f"{doc.name} has no Python example"
    for code in blocks:
        with contextlib.redirect_stdout(io.StringIO()):
            exec(compile(code, str(doc), "exec"), {"__name__": "__docs__"})


def test_the_map_is_short_and_names_every_package() -> None:
    """docs/design.md is a map (issue 30): at most 250 lines of at most 100 characters, with a
    paragraph for every package of the library."""
    lines = (ROOT / "docs" / "design.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 250
    assert [n for n, line in enumerate(lines, 1) if len(line) > 100] == []
    text = "\n".join(lines)
    missing = []
    for init in sorted([*ROOT.glob("affect/*/__init__.py"), *ROOT.glob("nicosim/*/__init__.py")]):
        folder = init.parent.relative_to(ROOT)
        name = f"`{folder}/`" if folder.parts[0] == "nicosim" else f"`{folder.name}/`"
        if name not in text:
            missing.append(str(folder))
    assert missing == []
