"""Benchmark of NICO's physical face: faces per second through the driver and the paced firmware
emulator, against the protocol's own limit. Prints one JSON line.

    .venv/bin/python benchmarks/bench_face.py

The emulator (:class:`nicosim.robot.emulator.FirmwareEmulator`, a pseudo-terminal served from a
thread of this process) paces the line at 115200 baud, ten bits a byte, and ends each command
after the firmware's 4 ms of silence. A run shows ``--faces`` random codes, one after the other,
with every reply checked by the driver and every face read back from the emulator (it must be
the simulator's). Figures:

- ``faces_per_s``: faces shown per second of wall time;
- ``protocol_limit_faces_per_s``: the same faces' commands and replies on the wire at the baud
  rate plus one 4 ms gap per command (only the displays that changed count, as the driver sends
  only those), i.e. what a host and a firmware that cost nothing would reach; ``ratio`` is the
  first over the second;
- ``full_face_bytes`` / ``full_face_limit_per_s``: the mean bytes of a face that changes all
  three displays, and the rate the line allows for such faces;
- ``latency_ms_*``: from the call of ``set_expression`` to the emulator holding the face's last
  new bitmap;
- ``half_updated_ms_max``: the longest time a face was shown partly updated (first to last
  changed display of one face), beside ``panel_command_ms_max``, the longest single display's
  command on the line (the mouth's) and ``panel_gap_ms_max``, the longest wait between two
  displays of one face (which should not exceed one display's command);
- ``rasterize_batch_codes_per_s``: :func:`nicosim.wavelet.rasterize_batch` on batches of 1000;
  ``rasterize_one_us``: one code, as the head draws a frame's.

The best of ``--rounds`` runs is kept (the machine is shared; ``load_average_1min`` says how
busy it was); latency percentiles come from that run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from dataclasses import dataclass

import numpy as np

from affect.expression.layout import validate_code
from nicosim.robot import protocol
from nicosim.robot.emulator import FirmwareEmulator
from nicosim.robot.face import NicoFace
from nicosim.robot.routing import DEFAULT_PANELS
from nicosim.wavelet import rasterize, rasterize_batch, rasterize_valid


def _limit_seconds(codes: np.ndarray, baud: int) -> tuple[float, list[int]]:
    """Seconds the line needs for these faces, shown in order from an unknown face, and the
    bytes of each face that changes all three displays."""
    total, full = 0.0, []
    shown: dict[str, np.ndarray | None] = dict.fromkeys(protocol.DISPLAYS)
    for i, code in enumerate(codes):
        bitmaps = DEFAULT_PANELS.to_device(rasterize(code))
        nbytes, changed = 0, 0
        for display, bitmap in bitmaps.items():
            old = shown[display]
            if old is not None and np.array_equal(old, bitmap):
                continue
            command = protocol.raw_command(display, bitmap)
            reply = protocol.raw_reply(display, bitmap)
            if i:  # the first face fills the displays; the timed run starts after it
                total += protocol.command_seconds(command, reply, baud)
            nbytes += len(command) + len(reply)
            changed += 1
            shown[display] = bitmap
        if changed == 3:
            full.append(nbytes)
    return total, full


@dataclass
class Run:
    """One timed run."""

    wall: float
    latencies: list[float]
    spans: list[float]
    gaps: list[float]
    exact: bool


def _run(codes: np.ndarray, baud: int) -> Run:
    with FirmwareEmulator(baud=baud) as emulator, NicoFace(emulator.port, boot_wait=0) as face:
        face.set_expression(codes[0])
        latencies: list[float] = []
        spans: list[float] = []
        gaps: list[float] = []
        exact = True
        start = time.perf_counter()
        for code in codes[1:]:
            t0 = time.monotonic()
            face.set_expression(code)
            t1 = time.monotonic()
            times = [u.time for u in emulator.updates if t0 <= u.time <= t1]
            if times:
                latencies.append(times[-1] - t0)
                spans.append(times[-1] - times[0])
                gaps.extend(np.diff(times).tolist())
            exact &= emulator.view() == rasterize(code)
        wall = time.perf_counter() - start
    return Run(wall, latencies, spans, gaps, bool(exact))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--faces", type=int, default=120, help="faces per run (default 120)")
    parser.add_argument("--rounds", type=int, default=3, help="runs; the best is kept")
    parser.add_argument("--baud", type=int, default=protocol.BAUD)
    args = parser.parse_args()
    codes = np.random.default_rng(0).uniform(-1, 1, size=(args.faces + 1, 16)).astype(np.float32)
    limit_s, full = _limit_seconds(codes, args.baud)
    runs = [_run(codes, args.baud) for _ in range(args.rounds)]
    best = min(runs, key=lambda r: r.wall)
    wall = best.wall
    lat = np.array(best.latencies) * 1e3
    full_mean = statistics.fmean(full)
    full_commands = len(protocol.DISPLAYS)
    full_s = full_mean * protocol.BITS_PER_BYTE / args.baud + full_commands * protocol.IDLE_GAP_S
    mouth = np.ones(protocol.DISPLAY_SHAPES["m"], dtype=bool)
    mouth_s = protocol.command_seconds(
        protocol.raw_command("m", mouth), protocol.raw_reply("m", mouth), args.baud
    )
    batch = np.random.default_rng(1).uniform(-1, 1, size=(1000, 16))
    rate = 0.0
    for _ in range(5):
        t = time.perf_counter()
        rasterize_batch(batch)
        rate = max(rate, len(batch) / (time.perf_counter() - t))
    one = [validate_code(c) for c in batch]
    single = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        for c in one:
            rasterize_valid(c)
        single = min(single, (time.perf_counter() - t) / len(one))
    result = {
        "baud": args.baud,
        "faces": args.faces,
        "faces_per_s": round(args.faces / wall, 2),
        "protocol_limit_faces_per_s": round(args.faces / limit_s, 2),
        "ratio": round(limit_s / wall, 3),
        "full_face_bytes": round(full_mean, 1),
        "full_face_limit_per_s": round(1.0 / full_s, 2),
        "latency_ms_median": round(float(np.median(lat)), 2),
        "latency_ms_p95": round(float(np.percentile(lat, 95)), 2),
        "latency_ms_max": round(float(lat.max()), 2),
        "half_updated_ms_median": round(float(np.median(best.spans)) * 1e3, 2),
        "half_updated_ms_max": round(max(best.spans) * 1e3, 2),
        "panel_gap_ms_median": round(float(np.median(best.gaps)) * 1e3, 2),
        "panel_gap_ms_max": round(max(best.gaps) * 1e3, 2),
        "panel_command_ms_max": round(mouth_s * 1e3, 2),
        "round_trip_exact": all(r.exact for r in runs),
        "rasterize_batch_codes_per_s": round(rate),
        "rasterize_one_us": round(single * 1e6, 2),
        "rounds": args.rounds,
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
