"""Ray tracer against POV-Ray 3.7: whole processes at 1920x1080, one ray per pixel, same run.

The anchor is POV-Ray 3.7 rendering the same scene, written by ``anchors.povray_scene`` (exact
spheres and rectangles, a mesh as mesh2, the same camera, point light, hard shadows and
reflection depth), without anti-aliasing, in as many threads as there are cores. Install it
(not a dependency of shadelab) with

    apt-get update && apt-get install povray

Both sides are timed as a whole process from scene file to PNG (start-up, parsing, building
the acceleration structure, tracing, writing): ``shadelab render SCENE -o OUT.png --quiet``
against ``povray`` (``anchors.povray_command``), taking turns within each run after a warm-up
of each. shadelab is the venv's installed ``shadelab`` command where there is one, else
``python -m shadelab.cli`` with this environment (PYTHONPATH=src). ``--check`` compares the
two PNGs instead of timing them.

    PYTHONPATH=src python bench/bench_povray.py             # the table
    PYTHONPATH=src python bench/bench_povray.py --runs 3    # fewer runs
    PYTHONPATH=src python bench/bench_povray.py --check     # image agreement
"""

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np
from anchors import interleaved, povray_command, povray_scene, print_table, process

ROOT = Path(__file__).resolve().parent.parent
WIDTH, HEIGHT = 1920, 1080
RUNS = 5
SCENES = (("raytrace_spheres", "3 spheres + plane, shadows, reflections depth 5"),
          ("raytrace_mirror", "3 spheres + plane, one mirror, depth 5"),
          ("raytrace_mesh", "200k-triangle torus + plane, shadows"))


def shadelab_command():
    """The installed ``shadelab`` command of the project's venv, else this Python's module."""
    installed = ROOT / ".venv" / "bin" / "shadelab"
    return [str(installed)] if installed.exists() else [sys.executable, "-m", "shadelab.cli"]


def commands(name, folder):
    """(shadelab's, POV-Ray's) argument lists for example ``name`` at WIDTH x HEIGHT, writing
    into ``folder`` (POV-Ray's to be run there)."""
    scene = ROOT / "examples" / f"{name}.toml"
    povray_scene(scene, WIDTH, HEIGHT, path=Path(folder) / f"{name}.pov")
    ours = [*shadelab_command(), "render", str(scene), "-o", str(Path(folder) / f"{name}.png"), "--quiet",
            "--width", str(WIDTH), "--height", str(HEIGHT)]
    return ours, povray_command(f"{name}.pov", f"{name}_povray.png", WIDTH, HEIGHT)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=RUNS, help=f"timed runs per case (default {RUNS})")
    parser.add_argument("--check", action="store_true", help="compare the images, do not time")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for name, description in SCENES:
            ours, theirs = commands(name, folder)
            if args.check:
                process(ours)()
                process(theirs, cwd=folder)()
                compare(name, Path(folder) / f"{name}.png", Path(folder) / f"{name}_povray.png")
                continue
            times = interleaved({"shadelab": process(ours), "povray": process(theirs, cwd=folder)}, args.runs)
            rows.append({"case": description, "shadelab": times["shadelab"], "reference": times["povray"]})
    if rows:
        print(f"{WIDTH}x{HEIGHT}, 1 ray per pixel, whole process, seconds: median (fastest) of {args.runs} "
              f"after a warm-up, interleaved; reference: POV-Ray 3.7; ratio = shadelab / reference")
        print_table(rows)


def compare(name, ours, theirs):
    from PIL import Image

    a = np.asarray(Image.open(ours), dtype=np.int16)
    b = np.asarray(Image.open(theirs), dtype=np.int16)[..., :3]
    difference = np.abs(a - b).max(axis=-1)
    print(f"{name}: |shadelab - POV-Ray| in 8-bit levels: mean {difference.mean():.3f}, max {difference.max()}; "
          f"pixels off by more than 4: {np.mean(difference > 4):.4%}")


if __name__ == "__main__":
    main()
