"""``nicosim face``: show an expression on NICO's physical face, calibrate it, or emulate it."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from affect.emotions import EMOTIONS, parse_emotion
from affect.expression.layout import CODE_SIZE, preset, validate_code
from nicosim.errors import InvalidInput

__all__ = ["register"]

_EXAMPLES = """\
examples:
  nicosim face --emotion happiness                  find the face's port, show happiness
  nicosim face --port /dev/ttyACM0 --code 1 0 1 0 1 0 1 0 -1 -.5 1 0 -1 -.5 1 0
  nicosim face --port /dev/ttyACM0 --calibrate      L, R and UP on the panels, and what to do
  nicosim face --port /dev/ttyACM0 --clear
  nicosim face --emulate                            the firmware on a pseudo-terminal (Ctrl-C)
  nicosim face --emulate --emotion anger            emulate, show, print the LEDs, exit
"""


def _code(args: argparse.Namespace) -> Any:
    if args.code is not None:
        return validate_code(args.code, clip=args.clip, what="--code")
    try:
        return preset(parse_emotion(args.emotion))
    except ValueError as exc:
        raise InvalidInput(str(exc)) from None


def _side_by_side(face: Any) -> str:
    """The matrices laid out as the face looks to a viewer (the robot's right brow on the
    left), ``#`` for a lit LED."""

    def text(m: Any, r: int) -> str:
        return "".join("#" if v else "." for v in m[r])

    brows = [f"  {text(face.right_brow, r)}  {text(face.left_brow, r)}" for r in range(8)]
    mouth = [f"   {text(face.mouth, r)}" for r in range(face.mouth.shape[0])]
    return "\n".join([*brows, "", *mouth])


def _act(face: Any, args: argparse.Namespace) -> str:
    """Do what the options ask on ``face`` (a NicoFace); return what to print."""
    from nicosim.robot.routing import CALIBRATION, calibration_text

    if args.clear:
        face.clear()
        return f"cleared the face on {face.port}"
    if args.calibrate:
        face.show(CALIBRATION)
        return calibration_text(face.panels)
    code = _code(args)
    face.set_expression(code)
    what = "--code" if args.code is not None else args.emotion
    return f"showed {what} on {face.port}\n{_side_by_side(face.leds)}"


def _serve(emulator: Any) -> int:
    print(
        f"NICO face emulator on {emulator.port} at {emulator.baud} baud; try:\n"
        f"  nicosim face --port {emulator.port} --emotion happiness\n"
        "Ctrl-C stops it.",
        flush=True,
    )
    version = emulator.version
    try:
        while True:
            new = emulator.wait_for_change(version, timeout=1.0)
            if new == version:
                continue
            while (settled := emulator.wait_for_change(new, timeout=0.05)) != new:
                new = settled  # wait for the rest of the face's displays
            version = new
            print(f"{time.strftime('%H:%M:%S')} the face now shows:", flush=True)
            print(_side_by_side(emulator.view()), flush=True)
    except KeyboardInterrupt:
        print("emulator stopped", file=sys.stderr)
        return 0


MAX_BAUD = 4_000_000
"""The fastest line rate a USB serial adapter of the face is driven at."""


def _face(args: argparse.Namespace) -> int:
    from nicosim.robot.emulator import FirmwareEmulator
    from nicosim.robot.face import NicoFace
    from nicosim.robot.routing import DEFAULT_PANELS, load_panels

    if not 1 <= args.baud <= MAX_BAUD:
        raise InvalidInput(
            f"--baud {args.baud}: expected a line rate in 1..{MAX_BAUD}, e.g. 115200"
        )
    panels = load_panels(args.panels) if args.panels else DEFAULT_PANELS
    acting = args.clear or args.calibrate or args.code is not None or args.emotion is not None
    if args.emulate:
        if args.port:
            raise InvalidInput("--emulate makes its own port: leave out --port")
        with FirmwareEmulator(baud=args.baud, panels=panels) as emulator:
            if not acting:
                return _serve(emulator)
            with NicoFace(emulator.port, panels=panels, baud=args.baud, boot_wait=0) as face:
                print(_act(face, args))
            print(f"the emulator's displays show:\n{_side_by_side(emulator.view())}")
        return 0
    if not acting:
        raise InvalidInput("say what to show: --emotion, --code, --calibrate or --clear")
    with NicoFace(args.port, panels=panels, baud=args.baud, boot_wait=args.boot_wait) as face:
        print(_act(face, args))
    return 0


def register(sub: Any) -> None:
    """Add ``face`` to the CLI."""
    p = sub.add_parser(
        "face",
        help="show an expression on NICO's physical LED face (or emulate its firmware)",
        description="Show an expression on NICO's physical LED face over its serial "
        "protocol, drawn exactly as the simulator draws it; calibrate which display "
        "shows which panel; or run an emulator of the face's firmware on a "
        "pseudo-terminal, to try all this without a robot.",
        epilog=_EXAMPLES,
    )
    what = p.add_mutually_exclusive_group()
    what.add_argument("--emotion", help=f"a learned NICO preset: {', '.join(EMOTIONS)}")
    what.add_argument(
        "--code",
        type=float,
        nargs=CODE_SIZE,
        metavar="X",
        help="16 wavelet parameters in [-1, 1]: left brow, right brow, upper lip, "
        "lower lip, each (yStretch, yOffset, xStretch, xOffset)",
    )
    what.add_argument(
        "--calibrate",
        action="store_true",
        help="show L, R and UP on the panels and print what to write in the panel file",
    )
    what.add_argument("--clear", action="store_true", help="switch every LED off")
    p.add_argument("--clip", action="store_true", help="clip --code values into [-1, 1]")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--port", help="the face's serial port (default: the first whose maker has 'duino')"
    )
    where.add_argument(
        "--emulate",
        action="store_true",
        help="run the face firmware's emulator on a pseudo-terminal and print its port",
    )
    p.add_argument(
        "--panels",
        metavar="FILE",
        help="panel file (TOML) routing the panels to the displays (default: NICO's own)",
    )
    p.add_argument("--baud", type=int, default=115200, help="line rate (default: 115200)")
    p.add_argument(
        "--boot-wait",
        type=float,
        default=2.0,
        metavar="S",
        help="seconds to wait for the board's reset after opening the port (default: 2)",
    )
    p.set_defaults(func=_face)
