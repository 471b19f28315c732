#!/usr/bin/env python3
"""Render a few frames of a flame3d preset to PNG files.

    PYTHONPATH=bindings/python python3 bindings/python/examples/render_frames.py \
        --preset candle --frames 24 --out out/python

writes out/python/candle_0000.png ... one frame each 1/fps seconds, after a
warm-up so that the flame is fully grown in the first frame.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import List, Optional

try:
    import flame3d
except ModuleNotFoundError as exc:  # run from a checkout without PYTHONPATH
    if exc.name != "flame3d":
        raise
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    import flame3d


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--preset", default="candle", help=f"one of {', '.join(flame3d.presets())} (default: candle)")
    parser.add_argument("--frames", type=int, default=8, help="number of frames (default: 8)")
    parser.add_argument("--out", default="out/python", help="output folder (default: out/python)")
    parser.add_argument("--size", type=int, nargs=2, default=(512, 512), metavar=("W", "H"), help="image size")
    parser.add_argument("--fps", type=float, default=24.0, help="frames per second of simulated time (default: 24)")
    parser.add_argument("--warmup", type=float, default=1.0, help="seconds simulated before the first frame")
    parser.add_argument("--seed", type=int, default=1, help="random seed (default: 1)")
    parser.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE", help="set a parameter, e.g. buoyancy.k=2"
    )
    args = parser.parse_args(argv)
    if args.frames < 1 or args.fps <= 0 or args.warmup < 0:
        parser.error("--frames must be >= 1, --fps > 0 and --warmup >= 0")

    os.makedirs(args.out, exist_ok=True)
    width, height = args.size
    try:
        with flame3d.Flame(args.preset, seed=args.seed) as f:
            for item in args.param:
                name, sep, value = item.partition("=")
                try:
                    number = float(value)
                except ValueError:
                    number = None
                if not sep or number is None:
                    parser.error(f"--param wants NAME=VALUE with a number, got {item!r}")
                f.params[name] = number
            camera = f.default_camera(width / height)
            f.step(args.warmup)
            start = time.perf_counter()
            for i in range(args.frames):
                f.step(1.0 / args.fps)
                path = os.path.join(args.out, f"{args.preset}_{i:04d}.png")
                f.save_png(path, width, height, camera)
                print(f"{path}: t = {f.time:.3f} s, {f.particle_count} particles")
            elapsed = time.perf_counter() - start
    except flame3d.FlameError as exc:
        print(f"render_frames: {exc}", file=sys.stderr)
        return 1
    print(f"{args.frames} frames in {elapsed:.2f} s ({1000 * elapsed / args.frames:.1f} ms a frame, PNG included)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
