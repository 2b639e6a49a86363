"""nicosim's HTML pages, rendered from the package's Jinja2 templates (``nicosim/templates/``).

The replay's summary page (:mod:`nicosim.replay.output.page`), the study's report
(:mod:`nicosim.study.report`) and the annotation study's admin page
(:mod:`nicosim.web.app`) are each a template; the code gives it the numbers and the rows,
the template says how they look. Every value is escaped (autoescape): a story's text, a
participant's or an annotator's name and a setting's value are shown as text, never as HTML.
The templates ship inside the package (the wheel carries ``nicosim/templates/``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import jinja2

from nicosim.words import counted

__all__ = ["Cell", "render"]


@dataclass(frozen=True)
class Cell:
    """One cell of a table (``tables.html``'s ``table``; a plain string is a text cell)."""

    text: str
    """What the cell says."""
    numeric: bool = False
    """Right-aligned, in tabular figures."""
    image: str | None = None
    """A thumbnail shown above :attr:`text`, linked to its image (a relative path)."""


@functools.cache
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("nicosim", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,  # a name the code forgot fails, not a blank
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.globals["counted"] = counted  # "1 participant", "2 participants"
    return env


def render(name: str, **context: Any) -> str:
    """The template ``name`` of ``nicosim/templates/`` rendered with ``context``."""
    return _environment().get_template(name).render(**context)
