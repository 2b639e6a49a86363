"""Which firmware display shows which of nicosim's panels, turned and mirrored how.

nicosim's :class:`~nicosim.wavelet.LedFace` holds the matrices as a viewer sees them. NICO's
face software turns them into the firmware's bitmaps like this (the default table):

==============  =======  ======================================  ======
nicosim panel   display  rotate (degrees counter-clockwise)      mirror
==============  =======  ======================================  ======
``left_brow``   ``l``    90                                      no
``right_brow``  ``r``    90                                      no
``mouth``       ``m``    270 (90 clockwise: 16 x 8 -> 8 x 16)    no
==============  =======  ======================================  ======

The device bitmap is the viewer's matrix mirrored left-right (if ``mirror``), then turned
``rotate`` degrees counter-clockwise (``np.rot90``). Whether the firmware's ``l`` is the
robot's left brow or the viewer's left cannot be known without the robot, so the table is a
TOML file a person at the robot can change (``nicosim face --panels FILE``), found with
``nicosim face --calibrate``: it shows an ``L`` on the robot's left brow, an ``R`` on its right
brow and ``UP`` on the mouth, and prints what to write for whatever the person sees::

    [left_brow]
    display = "l"    # the firmware's display: "l", "r" or "m"
    rotate = 90      # degrees counter-clockwise, viewer's matrix -> device bitmap
    mirror = false   # mirror the viewer's matrix left-right first
    [right_brow]
    display = "r"
    rotate = 90
    mirror = false
    [mouth]
    display = "m"
    rotate = 270
    mirror = false
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Final

import numpy as np
import numpy.typing as npt

from affect.errors import InvalidInput
from nicosim.robot.protocol import DISPLAY_SHAPES
from nicosim.wavelet import BROW_SHAPE, MOUTH_SHAPE, PANELS, LedFace

__all__ = [
    "CALIBRATION",
    "DEFAULT_PANELS",
    "PanelMap",
    "PanelRoute",
    "calibration_text",
    "calibration_variants",
    "load_panels",
]

BoolArray = npt.NDArray[np.bool_]
_VIEW_SHAPES: Final = {"left_brow": BROW_SHAPE, "right_brow": BROW_SHAPE, "mouth": MOUTH_SHAPE}
_SIDE: Final = {
    "left_brow": "the robot's left brow (on your right as you face NICO)",
    "right_brow": "the robot's right brow (on your left)",
    "mouth": "the mouth",
}


@dataclass(frozen=True)
class PanelRoute:
    """How one of nicosim's panels reaches the firmware."""

    display: str
    """The firmware's display: ``"m"``, ``"l"`` or ``"r"``."""
    rotate: int
    """Degrees counter-clockwise from the viewer's matrix to the device bitmap (0, 90, 180, 270)."""
    mirror: bool = False
    """Mirror the viewer's matrix left-right before turning it."""

    def to_device(self, view: npt.ArrayLike) -> BoolArray:
        """The device bitmap of a viewer's matrix."""
        return self.apply(np.asarray(view, dtype=bool))

    def apply(self, m: npt.NDArray[Any]) -> npt.NDArray[Any]:
        """:meth:`to_device` for an array of any type."""
        return np.ascontiguousarray(np.rot90(m[:, ::-1] if self.mirror else m, self.rotate // 90))

    def to_view(self, bitmap: npt.ArrayLike) -> BoolArray:
        """The viewer's matrix of a device bitmap (the inverse of :meth:`to_device`)."""
        m = np.rot90(np.asarray(bitmap, dtype=bool), -(self.rotate // 90))
        return np.ascontiguousarray(m[:, ::-1] if self.mirror else m)


@dataclass(frozen=True)
class PanelMap:
    """The route of each of nicosim's three panels (see the module's table)."""

    left_brow: PanelRoute
    right_brow: PanelRoute
    mouth: PanelRoute

    def __post_init__(self) -> None:
        _validate(self)

    def routes(self) -> dict[str, PanelRoute]:
        """The routes by nicosim panel name."""
        return {"left_brow": self.left_brow, "right_brow": self.right_brow, "mouth": self.mouth}

    def to_device(self, face: LedFace) -> dict[str, BoolArray]:
        """The firmware's bitmaps of a face, by display, in the order ``m``, ``l``, ``r``."""
        views = face.panels()
        out = {route.display: route.to_device(views[p]) for p, route in self.routes().items()}
        return {d: out[d] for d in ("m", "l", "r")}

    def to_view(self, bitmaps: Mapping[str, npt.ArrayLike]) -> LedFace:
        """The face a viewer sees for the firmware's bitmaps (by display)."""
        views = {p: route.to_view(bitmaps[route.display]) for p, route in self.routes().items()}
        return LedFace(**views)

    def to_toml(self) -> str:
        """The map as a panel file."""
        lines = ["# nicosim panel file: which firmware display shows which panel, and how"]
        for name, r in self.routes().items():
            lines += [
                f"[{name}]",
                f'display = "{r.display}"',
                f"rotate = {r.rotate}",
                f"mirror = {'true' if r.mirror else 'false'}",
            ]
        return "\n".join(lines) + "\n"


def _validate(panels: PanelMap) -> None:
    seen: dict[str, str] = {}
    for name, r in panels.routes().items():
        where = f"panel map: [{name}]"
        if r.display not in DISPLAY_SHAPES:
            raise InvalidInput(f'{where} display = {r.display!r}: expected "m", "l" or "r"')
        if isinstance(r.rotate, bool) or r.rotate not in (0, 90, 180, 270):
            raise InvalidInput(f"{where} rotate = {r.rotate!r}: expected 0, 90, 180 or 270")
        if r.display in seen:
            raise InvalidInput(
                f"{where} display = {r.display!r}: [{seen[r.display]}] shows there already; "
                "each display takes one panel"
            )
        seen[r.display] = name
        shape = r.to_device(np.zeros(_VIEW_SHAPES[name], dtype=bool)).shape
        if shape != DISPLAY_SHAPES[r.display]:
            rows, cols = DISPLAY_SHAPES[r.display]
            raise InvalidInput(
                f"{where} turns the {_VIEW_SHAPES[name][1]} x {_VIEW_SHAPES[name][0]} panel "
                f"into {shape[1]} x {shape[0]}, but display {r.display!r} is {cols} wide and "
                f'{rows} tall (the mouth goes to display "m", turned by 90 or 270)'
            )


DEFAULT_PANELS: Final = PanelMap(
    left_brow=PanelRoute("l", 90),
    right_brow=PanelRoute("r", 90),
    mouth=PanelRoute("m", 270),
)
"""NICO face software's routes (see the module's table)."""


def load_panels(path: str | os.PathLike[str]) -> PanelMap:
    """Read a panel file (TOML; a panel or a key left out keeps its default).

    Raises:
        InvalidInput: unreadable file, bad TOML, an unknown panel or key, a bad value, or two
            panels on one display; the message names the file and the field.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InvalidInput(f"cannot read panel file {p}: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InvalidInput(f"panel file {p} is not valid TOML: {exc}") from None
    routes: dict[str, PanelRoute] = {}
    for name in PANELS:
        routes[name] = _route(data.pop(name, {}), DEFAULT_PANELS.routes()[name], f"{p}: [{name}]")
    if data:
        raise InvalidInput(
            f"{p}: unknown panel {', '.join(map(repr, data))}; valid panels: {', '.join(PANELS)}"
        )
    try:
        return PanelMap(**routes)
    except InvalidInput as exc:
        raise InvalidInput(f"{p}: {str(exc).removeprefix('panel map: ')}") from None


def _route(table: Any, default: PanelRoute, where: str) -> PanelRoute:
    if not isinstance(table, dict):
        raise InvalidInput(f"{where} must be a table of display, rotate and mirror")
    keys = {f.name for f in fields(PanelRoute)}
    unknown = set(table) - keys
    if unknown:
        raise InvalidInput(
            f"{where}: unknown key {', '.join(sorted(unknown))}; valid keys: display, rotate, "
            "mirror"
        )
    display = table.get("display", default.display)
    rotate = table.get("rotate", default.rotate)
    mirror = table.get("mirror", default.mirror)
    if not isinstance(display, str):
        raise InvalidInput(f'{where} display = {display!r}: expected "m", "l" or "r"')
    if not isinstance(rotate, int) or isinstance(rotate, bool):
        raise InvalidInput(f"{where} rotate = {rotate!r}: expected 0, 90, 180 or 270")
    if not isinstance(mirror, bool):
        raise InvalidInput(f"{where} mirror = {mirror!r}: expected true or false")
    return PanelRoute(display, rotate % 360 if rotate in (-90, -180, -270) else rotate, mirror)


# -- calibration -------------------------------------------------------------------------------


def _pattern(rows: str) -> BoolArray:
    return np.array([[c == "#" for c in row] for row in rows.split()], dtype=bool)


_L = """
........ .#...... .#...... .#...... .#...... .#...... .#####.. ........
"""
_R = """
........ .####... .#...#.. .#...#.. .####... .#..#... .#...#.. ........
"""
_UP = """
................ .#...#..####.... .#...#..#...#... .#...#..#...#...
.#...#..####.... .#...#..#....... ..###...#....... ................
"""
CALIBRATION: Final = LedFace(left_brow=_pattern(_L), right_brow=_pattern(_R), mouth=_pattern(_UP))
"""The calibration face: ``L`` on the left brow, ``R`` on the right, ``UP`` on the mouth."""
_LETTERS: Final = {"left_brow": "L", "right_brow": "R", "mouth": "UP"}


def _transform(m: BoolArray, k: int, mirror: bool) -> BoolArray:
    return np.rot90(m[:, ::-1] if mirror else m, k)


def calibration_variants(
    panels: PanelMap = DEFAULT_PANELS,
) -> dict[str, list[tuple[BoolArray, PanelRoute]]]:
    """Each way each panel of :data:`CALIBRATION` may look on the robot, with the route that
    shows it right (by panel; the first variant is the pattern as it should look)."""
    return {name: _fixes(name, route) for name, route in panels.routes().items()}


def _fixes(name: str, route: PanelRoute) -> list[tuple[BoolArray, PanelRoute]]:
    """:func:`calibration_variants` of one panel.

    If the person sees G(pattern), the robot turns the bitmap B = D(view) into G(D^-1(B)), so
    the route to use is D' = D o G^-1.
    """
    shape = _VIEW_SHAPES[name]
    index = np.arange(shape[0] * shape[1]).reshape(shape)
    candidates = [
        PanelRoute(route.display, rot, mirror)
        for mirror in (False, True)
        for rot in (0, 90, 180, 270)
    ]
    out = []
    for mirror in (False, True):
        for k in range(4):
            seen = _transform(CALIBRATION.panels()[name], k, mirror)
            if seen.shape != shape:
                continue  # a 16 x 8 display cannot look 8 x 16
            undone = np.rot90(index, -k)  # G^-1 of the index matrix, then D
            undone = undone[:, ::-1] if mirror else undone
            target = route.apply(undone)
            fix = next(
                c
                for c in candidates
                if c.apply(index).shape == target.shape and np.array_equal(c.apply(index), target)
            )
            out.append((seen, fix))
    return out


def _art(images: list[BoolArray], labels: list[str]) -> list[str]:
    width = max(m.shape[1] for m in images) + 3
    lines = ["".join(lab.ljust(width) for lab in labels).rstrip()]
    for r in range(max(m.shape[0] for m in images)):
        row = ""
        for m in images:
            cells = "".join("#" if v else "." for v in m[r]) if r < m.shape[0] else ""
            row += cells.ljust(width)
        lines.append("  " + row.rstrip())
    return lines


def calibration_text(panels: PanelMap = DEFAULT_PANELS) -> str:
    """What the person at the robot should see, and what to write for what they see instead."""
    lines = [
        "NICO's face shows the calibration pattern. Face the robot; each panel should read,",
        "upright and not mirrored:",
    ]
    for name in PANELS:
        lines.append(f"  {_SIDE[name]}: {_LETTERS[name]}")
    lines += [
        "",
        "If the brow on your right shows R and the one on your left L, the brows are swapped:",
        'swap the displays of [left_brow] and [right_brow] ("l" <-> "r") and calibrate again.',
        "",
        "If a panel's letters look turned or mirrored, find the picture below that matches and",
        "put its lines into the panel file (then: nicosim face --panels FILE --calibrate).",
    ]
    for name, variants in calibration_variants(panels).items():
        route = panels.routes()[name]
        labels = [f"({chr(ord('a') + i)})" for i in range(len(variants))]
        lines += ["", f"{_SIDE[name]}:"]
        per_row = 4
        for start in range(0, len(variants), per_row):
            chunk = variants[start : start + per_row]
            lines += _art([seen for seen, _ in chunk], labels[start : start + per_row])
        for label, (_, fix) in zip(labels, variants, strict=True):
            now = " (right as it is)" if fix == route else ""
            lines.append(
                f'  {label} [{name}] display = "{fix.display}", rotate = {fix.rotate}, '
                f"mirror = {'true' if fix.mirror else 'false'}{now}"
            )
    lines += ["", "The panel file now in use:", panels.to_toml().rstrip()]
    return "\n".join(lines)
