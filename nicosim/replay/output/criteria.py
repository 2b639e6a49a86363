"""What "appropriate" means, as the replay's and the study's pages show it to a reader.

The scripted participant and the simulated annotators rate a face by the appropriateness
oracle's table (:mod:`affect.expression.appropriateness`): which face answers which perceived
emotion. It encodes empathy, not mimicry, so an angry face answering anger is rated "no".
:func:`empathy_section` says the table in words, one sentence per emotion a person shows, and
as a grid with NICO's preset face of each emotion above its column. The faces are the reference
renders of the presets (:func:`nicosim.paths.renders_dir`, the front camera at 320x240), copied
into the page's folder (``presets/``) so that every link of the page stays relative.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final

from affect.emotions import EMOTIONS
from affect.io import atomic_write
from nicosim.templating import Cell

__all__ = ["PRESETS_DIR", "empathy_section", "empathy_sentences", "preset_faces"]

PRESETS_DIR: Final = "presets"
"""The folder of the preset faces beside a page (``OUT/presets/anger.png``, ...)."""


def _either(words: Sequence[str]) -> str:
    """``a``, ``a or b``, ``a, b or c``."""
    if len(words) <= 1:
        return "".join(words)
    return f"{', '.join(words[:-1])} or {words[-1]}"


def _entry(table: Mapping[str, Mapping[str, float]], shown: str, face: str) -> float:
    return float(table.get(shown, {}).get(face, 0.0))


def empathy_sentences(oracle: Mapping[str, Any]) -> list[str]:
    """One sentence per emotion a person shows: which of NICO's faces answer it appropriately
    (``oracle`` is :meth:`AppropriatenessOracle.to_json`'s document)."""
    table, threshold = oracle["table"], float(oracle["threshold"])
    sentences = []
    for shown in EMOTIONS:
        yes = [f for f in EMOTIONS if _entry(table, shown, f) >= threshold]
        no = [f for f in EMOTIONS if f not in yes]
        sentence = f"When the person shows {shown}, NICO's face is appropriate if it shows "
        sentence += _either(yes)
        sentence += f"; {_either(no)} is rated no." if no else "."
        sentences.append(sentence)
    return sentences


def preset_faces(out: Path) -> dict[str, str | None]:
    """Copy the preset faces into ``out/presets/``; each emotion's relative path (None where
    this installation has no reference render of it)."""
    from nicosim.paths import renders_dir

    try:
        renders: Path | None = renders_dir()
    except FileNotFoundError:
        renders = None
    faces: dict[str, str | None] = {}
    for emotion in EMOTIONS:
        source = renders / f"{emotion}.png" if renders is not None else None
        if source is None or not source.is_file():
            faces[emotion] = None
            continue
        rel = f"{PRESETS_DIR}/{emotion}.png"
        (out / PRESETS_DIR).mkdir(exist_ok=True)
        data = source.read_bytes()
        target = out / rel
        if not target.is_file() or target.read_bytes() != data:
            with atomic_write(target) as fh:
                fh.write(data)
        faces[emotion] = rel
    return faces


def empathy_section(out: Path, oracle: Mapping[str, Any]) -> dict[str, Any]:
    """The pages' "What appropriate means" section (the preset faces copied into ``out``):
    whether the table is the built-in one, its sentences, the threshold and the grid (header,
    rows of cells) for ``tables.html``."""
    table, threshold = oracle["table"], float(oracle["threshold"])
    faces = preset_faces(out)
    header = ["the person shows", *(f"NICO shows {f}" for f in EMOTIONS)]
    rows: list[list[str | Cell]] = [
        ["NICO's preset face", *(Cell(f, image=faces[f]) for f in EMOTIONS)]
    ]
    for shown in EMOTIONS:
        cells: list[str | Cell] = [shown]
        for face in EMOTIONS:
            value = _entry(table, shown, face)
            cells.append(Cell(f"{'yes' if value >= threshold else 'no'} ({value:g})"))
        rows.append(cells)
    from affect.expression.appropriateness import DEFAULT_TABLE

    builtin = all(
        _entry(table, s, f) == _entry(DEFAULT_TABLE, s, f) for s in EMOTIONS for f in EMOTIONS
    )
    return {
        "builtin": builtin,
        "sentences": empathy_sentences(oracle),
        "threshold": f"{threshold:g}",
        "grid": (header, rows),
    }
