"""Counts as a reader reads them: "1 participant", "2 participants" (never "1 seeds").

Everything nicosim prints or shows with a count (the console, the pages, the figures' titles)
says it with :func:`counted`; the templates have it as ``counted`` too (:mod:`nicosim.templating`).
"""

from __future__ import annotations

__all__ = ["counted"]

_IRREGULAR = {"person": "people", "child": "children"}


def counted(n: object, noun: str, plural: str | None = None) -> str:
    """``n`` and ``noun``, singular for 1 (and "1.0"), plural otherwise: ``counted(1,
    "seed")`` is "1 seed", ``counted(3, "seed")`` "3 seeds"; ``plural`` for a noun that does
    not take "s" ("es" after s, x, ch and sh is added by itself)."""
    try:
        one = float(str(n)) == 1.0
    except ValueError:
        one = False
    if one:
        return f"{n} {noun}"
    if plural is None:
        plural = _IRREGULAR.get(noun)
    if plural is None:
        plural = noun + ("es" if noun.endswith(("s", "x", "ch", "sh")) else "s")
    return f"{n} {plural}"
