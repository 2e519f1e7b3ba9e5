"""Rasterizer against Mesa's llvmpipe: seconds per 1920x1080 Phong frame, in the same run.

The anchor is OpenGL on llvmpipe, Mesa's multi-threaded software rasterizer, drawing the same
packed triangles with the same camera and a per-fragment shader of the same model (see
``anchors.llvmpipe_frame``). Install it (not a dependency of shadelab) with

    pip install moderngl                                     # into the project's venv
    apt-get update && apt-get install libegl1 libgl1-mesa-dri libegl-mesa0

The scenes are bench_raster.py's: a geodesic sphere of 200,000 or about 2,000,000 triangles
filling about 90 % of the frame's height, lit by 1 or 8 point lights attenuated by
(1, 0.05, 0.01). A shadelab frame is ``render(scene, packed=packed, progress=False)`` (the
geometry resident), an llvmpipe frame one draw into an RGBA8 framebuffer, ``finish`` and the
read-back of the 8-bit pixels; the two take turns within each run, after a warm-up of each,
each size in its own process. ``--check`` compares the two images (llvmpipe's in float)
instead of timing them. The table's head gives the CPU and the load average at the start.

    PYTHONPATH=src python bench/bench_llvmpipe.py              # 200k x {1, 8} lights, 2M x 1 light
    PYTHONPATH=src python bench/bench_llvmpipe.py --full       # and 2M x 8 lights
    PYTHONPATH=src python bench/bench_llvmpipe.py --check      # image agreement, 200k triangles
"""

import argparse
import json
import os
import platform
import subprocess
import sys

import numpy as np
from anchors import gl_renderer, interleaved, llvmpipe_frame, print_table
from bench_raster import HEIGHT, WIDTH, scene_for

RUNS = 5


def run_case(triangles, lights, runs):
    """Time shadelab and llvmpipe on one scene in this process (tuned as the shadelab command
    tunes its own); prints one JSON line."""
    from shadelab.cli import _tune_process

    _tune_process()
    import shadelab

    scene = scene_for(triangles, lights)
    packed = shadelab.pack(scene)
    frame = llvmpipe_frame(packed, WIDTH, HEIGHT, background=scene.render.background, dtype="f1")
    times = interleaved({"shadelab": lambda: shadelab.render(scene, packed=packed, progress=False),
                         "llvmpipe": frame}, runs)
    case = f"{len(packed.triangles):,} triangles, {lights} light{'s' * (lights > 1)}"
    print(json.dumps({"case": case, "shadelab": times["shadelab"], "reference": times["llvmpipe"]}), flush=True)


def check(triangles, lights):
    """Print how far shadelab's image is from llvmpipe's on one scene."""
    import shadelab

    scene = scene_for(triangles, lights)
    packed = shadelab.pack(scene)
    ours = np.asarray(shadelab.render(scene, packed=packed, progress=False))
    theirs = llvmpipe_frame(packed, WIDTH, HEIGHT, background=scene.render.background)()
    difference = np.abs(ours - theirs).max(axis=-1)
    print(f"{len(packed.triangles):,} triangles, {lights} lights: |shadelab - llvmpipe| mean "
          f"{difference.mean():.2e}, 99.9th percentile {np.percentile(difference, 99.9):.2e}, max "
          f"{difference.max():.3f}; pixels off by more than 1/255: {np.mean(difference > 1 / 255):.4%}")


def _cpu():
    """The CPU's model name (lscpu's), else the platform's processor string."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return platform.processor() or "unknown CPU"
    names = [line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name")]
    return names[0] if names else platform.processor() or "unknown CPU"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=RUNS, help=f"timed runs per case (default {RUNS})")
    parser.add_argument("--full", action="store_true", help="also 2M triangles with 8 lights")
    parser.add_argument("--check", action="store_true", help="compare the images, do not time")
    parser.add_argument("--case", nargs=2, type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.check:
        for lights in (1, 8):
            check(200_000, lights)
        return
    if args.case:
        run_case(*args.case, args.runs)
        return
    cases = [(200_000, 1), (200_000, 8), (2_000_000, 1)] + [(2_000_000, 8)] * args.full
    load = os.getloadavg()
    rows = []
    for triangles, lights in cases:
        out = subprocess.run([sys.executable, __file__, "--case", str(triangles), str(lights), "--runs",
                              str(args.runs)], check=True, capture_output=True, text=True).stdout
        rows += [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    print(f"{WIDTH}x{HEIGHT} Phong, seconds per frame, median (fastest) of {args.runs} after a warm-up, "
          f"interleaved; reference: {gl_renderer()}, RGBA8; ratio = shadelab / reference")
    print(f"CPU: {_cpu()}, {os.cpu_count()} cores; load average {load[0]:.2f} at the start, "
          f"{os.getloadavg()[0]:.2f} at the end")
    print_table(rows)


if __name__ == "__main__":
    main()
