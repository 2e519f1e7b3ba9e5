"""Ray-tracing benchmark: whole ``shadelab render`` processes at 1920x1080, one sample per pixel.

Three scenes, each an example file: three spheres on a plane with a point
light, hard shadows and reflections to depth 5 (``raytrace_spheres``); the same under a
16-sample spherical light (``raytrace_area_light``); a 200,000-triangle mesh on a plane with
shadows (``raytrace_mesh``). Each is timed as a whole process (start-up, scene load, render,
PNG) with the ray tracer, and with the rasterizer with and without shadows beside it, as the
median of RUNS runs after one warm-up run. A last table gives the closest-hit rate of the
compiled queries (Embree's C API from a prange loop) on the mesh scene's primary rays, in one
and in two threads, and the time the mesh takes to enter Embree.

    python bench/bench_trace.py            # the tables
    python bench/bench_trace.py --runs 3   # fewer runs
"""

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SCENES = (("raytrace_spheres", "3 spheres + plane, point light, shadows, reflections depth 5", 1.0),
          ("raytrace_area_light", "the same, 16-sample spherical light", 2.5),
          ("raytrace_mesh", "200,000-triangle mesh + plane, point light, shadows", 1.5))
RENDERERS = (("raytrace", ["--renderer", "raytrace"]),
             ("raster", ["--renderer", "raster", "--no-shadows"]),
             ("raster + shadows", ["--renderer", "raster", "--shadows"]))


def whole_process(scene, options, runs):
    """(median, fastest) seconds of ``shadelab render scene options`` as a fresh process, after
    a warm-up; on a shared machine the fastest run is the one least disturbed by other work."""
    with tempfile.TemporaryDirectory() as folder:
        command = [sys.executable, "-m", "shadelab.cli", "render", str(scene), "-o", f"{folder}/out.png", "-q",
                   *options]
        subprocess.run(command, check=True)
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            subprocess.run(command, check=True)
            times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def embree_rates(runs):
    """({threads: closest-hit rays per second per thread}, seconds for the mesh to enter Embree)
    on the mesh scene's primary rays."""
    import numpy as np

    import shadelab
    from shadelab.packed import camera_frame
    from shadelab.process import set_threads
    from shadelab.trace import rays
    from shadelab.trace.embree import Triangles
    from shadelab.trace.geometry import Geometry

    scene = shadelab.load_scene(EXAMPLES / "raytrace_mesh.toml")
    settings = scene.render
    packed = shadelab.pack(scene, renderer="raytrace")
    Triangles(packed.triangles)
    builds = []
    for _ in range(runs):
        start = time.perf_counter()
        Triangles(packed.triangles)
        builds.append(time.perf_counter() - start)
    geometry = Geometry(packed)
    count = settings.width * settings.height
    origins, dirs = np.empty((count, 3)), np.empty((count, 3))
    frame = camera_frame(packed.camera, settings.width, settings.height)
    rays.primary_rays(0, settings.width, settings.height, np.zeros((0, 2)), frame, False, origins, dirs)
    rates = {}
    for threads in (1, 2):
        set_threads(threads)
        geometry.closest_hit(origins, dirs)
        times = []
        for _ in range(runs):
            start = time.perf_counter()
            geometry.closest_hit(origins, dirs)
            times.append(time.perf_counter() - start)
        rates[threads] = count / statistics.median(times) / threads
    set_threads(None)
    return rates, statistics.median(builds), len(packed.triangles)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="timed runs per case (default 5)")
    args = parser.parse_args()
    print(f"1920x1080, 1 sample per pixel, whole `shadelab render` process, seconds: median (fastest) of "
          f"{args.runs} runs after a warm-up")
    print(f"{'scene':<62} {'target':>6} " + " ".join(f"{name:>18}" for name, _ in RENDERERS))
    for name, text, target in SCENES:
        seconds = [whole_process(EXAMPLES / f"{name}.toml", options, args.runs) for _, options in RENDERERS]
        print(f"{text:<62} {target:>6.1f} " + " ".join(f"{f'{m:.2f} ({b:.2f})':>18}" for m, b in seconds), flush=True)
    rates, build, triangles = embree_rates(args.runs)
    print(f"\nclosest hit, 2,073,600 primary rays on the {triangles:,}-triangle mesh scene (Mrays/s per thread): "
          + ", ".join(f"{threads} thread{'s' if threads > 1 else ''}: {rate / 1e6:.1f}" for threads, rate in rates.items()))
    print(f"the mesh into Embree (vertices shared, BVH built): {build * 1000:.1f} ms, median of {args.runs}")


if __name__ == "__main__":
    main()
