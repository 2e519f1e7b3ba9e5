"""Radiosity benchmark: the Cornell box (examples/cornell_box.toml, the path tracer's benchmark
scene), hemicube 128, at three patch sizes (about 1,800, 2,900 and 5,100 patches, the cuts
along the blocks' footprints included).

The box is 2 units wide, open at the front: white floor, ceiling and back wall, red left and
green right walls, two white blocks, lit only by the emissive quad set into the ceiling
(ki = 15, Od = 1, a quarter of the box wide). Timed, as medians of RUNS runs after a warm-up,
the sizes taking turns in every run (``anchors.interleaved``): the form factors and the solve
from scratch at each size, and a re-solve after a material change at about 5,100 patches, which
reuses the form factors. The anchor is the smallest size's form factors + solve, in the same
run: the ratios to it and the exponent p of t ~ n^p say how the time grows with the patch
count n (each hemicube draws every patch in front of it: p is 2 for large n, less where the
per-patch pixel work still counts). Targets: 5 s for about 5,000 patches on 2 cores, 0.2 s for
the re-solve. The CPU and the load are printed with the figures. The converged image at
about 5,100 patches, 256 x 256, is written to /tmp/radiosity_cornell.png.

    python bench/bench_radiosity.py
    python bench/bench_radiosity.py --runs 1
"""

import argparse
import math
import os
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from anchors import interleaved  # noqa: E402

SCENE = Path(__file__).resolve().parent.parent / "examples" / "cornell_box.toml"
PATCH_SIZES = (0.35, 0.24, 0.17)      # about 1,800, 2,900 and 5,100 patches
HEMICUBE = 128
RUNS = 3
TARGETS = {"form factors + solve": 5.0, "re-solve after a material change": 0.2}


def cornell_box(patch_size=PATCH_SIZES[-1], hemicube=HEMICUBE, width=256, height=256):
    """The benchmark's scene, set for radiosity."""
    import shadelab

    scene = shadelab.load_scene(SCENE)
    scene.render = shadelab.RenderSettings(width=width, height=height, renderer="radiosity", shading="gouraud",
                                           gamma="srgb")
    scene.radiosity = shadelab.RadiositySettings(patch_size=patch_size, hemicube=hemicube)
    return scene


def machine():
    """The CPU model and the load averages, as lscpu and uptime give them."""
    model = next((line.split(":", 1)[1].strip() for line in subprocess.run(
        ["lscpu"], capture_output=True, text=True).stdout.splitlines() if line.startswith("Model name")), "?")
    return f"{model}, {os.cpu_count()} cores, load {' '.join(f'{x:.2f}' for x in os.getloadavg())}"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=RUNS)
    parser.add_argument("--out", default="/tmp/radiosity_cornell.png")
    args = parser.parse_args()

    import shadelab
    from shadelab import radiosity

    scene = cornell_box()
    settings = scene.radiosity
    packed = shadelab.pack(scene, "radiosity")
    counts = {size: len(radiosity.split(packed, size).areas) for size in PATCH_SIZES}

    def from_scratch(size):
        def run():
            radiosity.clear_cache()                # the form factors computed again
            geometry = radiosity.radiosity_geometry(packed, size, settings.hemicube)
            return radiosity.solve(packed, geometry.patches, geometry.form_factors, settings.tolerance)
        return run

    print(f"on {machine()}")
    scratch = interleaved({size: from_scratch(size) for size in PATCH_SIZES}, args.runs)
    geometry = radiosity.radiosity_geometry(packed, settings.patch_size, settings.hemicube)
    colours = [[1.0, 1.0, 1.0], [0.8, 0.8, 1.0]]
    edits = iter(range(1 << 30))

    def resolve():
        edited = packed.with_material("white", shadelab.Material(color=colours[next(edits) % 2], kd=0.75, ka=0.0,
                                                                 ks=0.0))
        kept = radiosity.radiosity_geometry(edited, settings.patch_size, settings.hemicube)
        assert kept is geometry, "the form factors were computed again"
        return radiosity.solve(edited, kept.patches, kept.form_factors, settings.tolerance)

    resolved = interleaved({"resolve": resolve}, args.runs)["resolve"][0]
    solution = resolve()
    print(f"Cornell box, hemicube {settings.hemicube}, tolerance {settings.tolerance:g}, then load "
          f"{os.getloadavg()[0]:.2f}")
    print(f"{'workload':44s} {'patches':>8s} {'seconds':>9s} {'x anchor':>9s} {'target':>8s}")
    anchor = scratch[PATCH_SIZES[0]][0]
    for size in PATCH_SIZES:
        seconds = scratch[size][0]
        target = f"{TARGETS['form factors + solve']:8.2f}" if size == PATCH_SIZES[-1] else f"{'':8s}"
        print(f"{'form factors + solve, patch size ' + f'{size:g}':44s} {counts[size]:8,d} {seconds:9.3f} "
              f"{seconds / anchor:9.2f} {target}")
    print(f"{'re-solve after a material change':44s} {counts[PATCH_SIZES[-1]]:8,d} {resolved:9.3f} {'':9s} "
          f"{TARGETS['re-solve after a material change']:8.2f}")
    first, last = PATCH_SIZES[0], PATCH_SIZES[-1]
    growth = math.log(scratch[last][0] / scratch[first][0]) / math.log(counts[last] / counts[first])
    print(f"growth: t ~ n^{growth:.2f} from {counts[first]:,} to {counts[last]:,} patches; the last solve took "
          f"{solution.shots} shots, converged: {solution.converged}")

    shown = radiosity.radiosity_render(packed, scene.render.width, scene.render.height,
                                       patch_size=settings.patch_size, hemicube=settings.hemicube).shown
    image = shadelab.Image(shown.color.reshape(scene.render.height, scene.render.width, 3), scene.render.gamma)
    shadelab.save_image(image, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
