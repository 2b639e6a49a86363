"""``nicosim render``, ``nicosim video`` and ``nicosim demo``: pictures and videos of the face."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from affect.emotions import EMOTIONS, parse_emotion
from affect.expression.layout import CODE_SIZE, preset, validate_code
from nicosim.errors import InvalidInput

__all__ = ["register"]


def _size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d{1,6})\s*[xX,]\s*(\d{1,6})\s*", text)
    if not m:
        raise argparse.ArgumentTypeError(f"size {text!r} must look like WIDTHxHEIGHT, e.g. 640x480")
    return int(m.group(1)), int(m.group(2))


def _check_timing(seconds_per: float, fps: float | None = None) -> None:
    """Refuse a video timing that no video can have (nan, inf, <= 0), before any work."""
    if not (math.isfinite(seconds_per) and 0 < seconds_per <= 3600):
        raise InvalidInput(f"--seconds-per {seconds_per} must be positive and at most 3600")
    if fps is not None and not (math.isfinite(fps) and 0 < fps <= 1000):
        raise InvalidInput(f"--fps {fps} must be positive and at most 1000")


def _emotion_code(name: str) -> npt.NDArray[np.float32]:
    try:
        return preset(parse_emotion(name))
    except ValueError as exc:
        raise InvalidInput(str(exc)) from None


def _add_view_options(p: argparse.ArgumentParser, default_size: str) -> None:
    p.add_argument(
        "--camera",
        default="front",
        help="camera: front, three_quarter, wide, left_eye, right_eye (default: front)",
    )
    p.add_argument(
        "--size",
        type=_size,
        default=_size(default_size),
        metavar="WxH",
        help=f"image size in pixels (default: {default_size})",
    )
    p.add_argument(
        "--neck",
        type=float,
        nargs=2,
        default=(0.0, 0.0),
        metavar=("PAN", "TILT"),
        help="neck pan and tilt in degrees (default: 0 0)",
    )


def _head(args: argparse.Namespace) -> Any:
    from nicosim.head import NicoHead

    head = NicoHead()
    head.check_camera(args.camera)
    head.check_size(*args.size)
    pan, tilt = (math.radians(v) for v in args.neck)
    head.set_neck(pan, tilt)
    return head


def _participant_frame(video: str | None) -> Any:
    """The first frame of ``video``, or a synthetic actor's neutral face."""
    if video is None:
        from affect.data.synthetic import SyntheticConfig
        from affect.data.synthetic.actors import render_clip

        frames, _ = render_clip(SyntheticConfig(n_actors=1, duration_s=0.5), 1, "neutral", 1, 1, 1)
        return frames[0]
    from affect.media import MediaError, iter_frames

    try:
        return next(iter_frames(video, max_frames=1))
    except (MediaError, StopIteration) as exc:
        raise InvalidInput(f"--participant {video}: no video frame to show ({exc})") from None


def _render(args: argparse.Namespace) -> int:
    from nicosim.render import check_image_path, write_image

    check_image_path(args.out)
    if args.code is not None:
        try:
            code = validate_code(args.code, clip=args.clip, what="--code")
        except ValueError as exc:
            raise InvalidInput(str(exc)) from None
    else:
        code = _emotion_code(args.emotion)
    from nicosim.head import EYE_CAMERAS

    with _head(args) as head:
        head.set_expression(code)
        if args.camera in EYE_CAMERAS:
            from nicosim.eyes.stand_in import seat_still

            seat_still(head, _participant_frame(args.participant), args.size)
        elif args.participant is not None:
            raise InvalidInput(f"--participant: camera {args.camera} does not see the participant")
        image = head.render(args.camera, *args.size)
    write_image(args.out, image)
    print(f"wrote {args.out} ({args.size[0]}x{args.size[1]}, camera {args.camera})")
    return 0


def _video(args: argparse.Namespace) -> int:
    from nicosim.video import render_expression_video

    _check_timing(args.seconds_per, args.fps)
    names = [e for e in args.emotions.split(",") if e.strip()]
    if not names:
        raise InvalidInput(f"--emotions needs at least one of: {', '.join(EMOTIONS)}")
    keys = [_emotion_code(n) for n in names]
    with _head(args) as head:
        render_expression_video(
            head,
            args.out,
            keys,
            seconds_per=args.seconds_per,
            fps=args.fps,
            camera=args.camera,
            size=args.size,
        )
    seconds = len(keys) * args.seconds_per
    print(f"wrote {args.out} ({seconds:g} s, {args.fps:g} fps, {len(keys)} key expressions)")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from nicosim.demo import run_demo

    _check_timing(args.seconds_per)
    w, h = args.size
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise InvalidInput(f"--size {w}x{h}: width and height must be integers in [16, 4096]")
    out = Path(args.out)
    summary = run_demo(out, size=args.size, seconds_per=args.seconds_per)
    print(f"wrote the gallery, the transition video and {summary.name} to {out}/")
    return 0


def _golden(args: argparse.Namespace) -> int:
    from nicosim import golden, paths
    from nicosim.render import write_png

    folder = Path(args.folder) if args.folder else paths.renders_dir()
    if args.update:
        written = golden.write_references(folder)
        print(f"wrote {len(written)} reference files to {folder}/; look at them before committing")
        return 0
    failed = 0
    for result in golden.compare(folder):
        status = "ok" if result.ok else "DIFFERS"
        print(
            f"{result.name:24s} leds {'equal' if result.leds_equal else 'DIFFER'}  "
            f"rms {result.rms:6.3f} (tolerance {golden.RMS_TOLERANCE})  {status}"
        )
        if not result.ok:
            failed += 1
            if args.diff_dir:
                Path(args.diff_dir).mkdir(parents=True, exist_ok=True)
                write_png(
                    Path(args.diff_dir) / f"{result.name}_expected_actual_diff.png",
                    result.side_by_side(),
                )
    return 1 if failed else 0


def register(sub: Any) -> None:
    """Add ``render``, ``video``, ``demo`` and ``golden`` to the CLI."""
    p = sub.add_parser(
        "render",
        help="render one expression to a PNG (or JPEG)",
        description="Render NICO's face showing one expression, a learned preset or your own "
        "16 parameters, to a PNG or JPEG image, from one of the head's cameras.",
        epilog="""\
examples:
  nicosim render --emotion happiness --out face.png
  nicosim render --emotion anger --camera three_quarter --size 1280x960 --out anger.jpg
  nicosim render --code 1 0 1 0 1 0 1 0 -1 -.5 1 0 -1 -.5 1 0 --out mine.png
  nicosim render --emotion surprise --neck 20 -10 --camera wide --out turned.png
  nicosim render --emotion neutral --camera left_eye --out seen.png   what NICO's left eye sees
  nicosim render --camera left_eye --participant clip.mp4 --size 1920x1080 --out you.png
""",
    )
    what = p.add_mutually_exclusive_group()
    what.add_argument(
        "--emotion",
        default="neutral",
        help=f"a learned NICO preset: {', '.join(EMOTIONS)} (default: neutral)",
    )
    what.add_argument(
        "--code",
        type=float,
        nargs=CODE_SIZE,
        metavar="X",
        help="16 wavelet parameters in [-1, 1]: left brow, right brow, upper lip, "
        "lower lip, each (yStretch, yOffset, xStretch, xOffset)",
    )
    p.add_argument("--clip", action="store_true", help="clip --code values into [-1, 1]")
    _add_view_options(p, "640x480")
    p.add_argument(
        "--participant",
        metavar="VIDEO",
        help="with an eye camera: the first frame of this clip on the seated participant's "
        "face screen (default: a synthetic actor's neutral face)",
    )
    p.add_argument("--out", required=True, help="output image file: .png or .jpg")
    p.set_defaults(func=_render)

    p = sub.add_parser(
        "video",
        help="render an MP4 of smooth transitions between emotions",
        description="Render an H.264 MP4 of the face moving smoothly through "
        "key expressions (the 16 parameters are interpolated).",
        epilog="""\
examples:
  nicosim video --out faces.mp4                     all five emotions, 1.5 s each
  nicosim video --emotions anger,happiness,neutral --seconds-per 1.5 --out faces.mp4
  nicosim video --emotions sadness,happiness --fps 50 --size 1280x720 --out smooth.mp4
""",
    )
    p.add_argument(
        "--emotions",
        default=",".join(EMOTIONS),
        help="comma-separated key emotions (default: all five)",
    )
    p.add_argument("--seconds-per", type=float, default=1.5, help="seconds per key (default: 1.5)")
    p.add_argument("--fps", type=float, default=25.0, help="frames per second (default: 25)")
    _add_view_options(p, "640x480")
    p.add_argument("--out", required=True, help="output .mp4 file")
    p.set_defaults(func=_video)

    p = sub.add_parser(
        "demo",
        help="render the gallery of emotions and a transition video",
        description="Render the five learned NICO emotions and a mixed one from "
        "several cameras, their LED matrices, a contact sheet and a "
        "transition video into one folder, with an index.md.",
        epilog="""\
examples:
  nicosim demo --out out/                           the gallery and the video in out/
  nicosim demo --out small/ --size 320x240 --seconds-per 1
""",
    )
    p.add_argument("--out", default="out", help="output folder (default: out)")
    p.add_argument(
        "--size",
        type=_size,
        default=_size("640x480"),
        metavar="WxH",
        help="image size in pixels (default: 640x480)",
    )
    p.add_argument(
        "--seconds-per",
        type=float,
        default=1.5,
        help="video seconds per emotion (default: 1.5)",
    )
    p.set_defaults(func=_demo)

    p = sub.add_parser(
        "golden",
        help="check (or regenerate) the reference renders",
        description="Compare the face rendered now with the reference renders "
        "(LED matrices exactly, images by pixel RMS); --update "
        "rewrites the references after an intended change.",
        epilog="""\
examples:
  nicosim golden                                    compare with the project's renders/
  nicosim golden --diff-dir diffs/                  and write an image of each difference
  nicosim golden --update                           rewrite the references (look at them!)
""",
    )
    p.add_argument("--update", action="store_true", help="rewrite the references")
    p.add_argument("--folder", help="reference folder (default: the project's renders/)")
    p.add_argument("--diff-dir", help="write expected|actual|difference images of failures here")
    p.set_defaults(func=_golden)
