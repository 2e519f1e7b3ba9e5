"""Radiosity benchmark: the Cornell box (examples/cornell_box.toml, the path tracer's benchmark
scene) at about 5,000 patches, hemicube 128.

The box is 2 units wide, open at the front: white floor, ceiling and back wall, red left and
green right walls, two white blocks, lit only by the emissive quad set into the ceiling
(ki = 15, Od = 1, a quarter of the box wide). Timed, as medians of RUNS runs after a warm-up:
the form factors and the solve from scratch (target: 10 s on 2 cores), and a re-solve after a
material change (target: 0.2 s), which reuses the form factors. The converged image, 256 x 256,
is written to /tmp/radiosity_cornell.png.

    python bench/bench_radiosity.py
    python bench/bench_radiosity.py --runs 1
"""

import argparse
import statistics
import time
from pathlib import Path

SCENE = Path(__file__).resolve().parent.parent / "examples" / "cornell_box.toml"
PATCH_SIZE = 0.155      # about 5,000 patches
HEMICUBE = 128
RUNS = 3
TARGETS = {"form factors + solve": 10.0, "re-solve after a material change": 0.2}


def cornell_box(patch_size=PATCH_SIZE, hemicube=HEMICUBE, width=256, height=256):
    """The benchmark's scene, set for radiosity."""
    import shadelab

    scene = shadelab.load_scene(SCENE)
    scene.render = shadelab.RenderSettings(width=width, height=height, renderer="radiosity", shading="gouraud",
                                           gamma="srgb")
    scene.radiosity = shadelab.RadiositySettings(patch_size=patch_size, hemicube=hemicube)
    return scene


def median_time(function, runs):
    function()                   # warm-up
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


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

    def from_scratch():
        radiosity.clear_cache()                # the form factors computed again
        geometry = radiosity.radiosity_geometry(packed, settings.patch_size, settings.hemicube)
        return radiosity.solve(packed, geometry.patches, geometry.form_factors, settings.tolerance)

    scratch = median_time(from_scratch, args.runs)
    geometry = radiosity.radiosity_geometry(packed, settings.patch_size, settings.hemicube)
    colours = [[1.0, 1.0, 1.0], [0.8, 0.8, 1.0]]
    edits = iter(range(1 << 30))

    def resolve():
        edited = packed.with_material("white", shadelab.Material(color=colours[next(edits) % 2], kd=0.75, ka=0.0,
                                                                 ks=0.0))
        kept = radiosity.radiosity_geometry(edited, settings.patch_size, settings.hemicube)
        assert kept is geometry, "the form factors were computed again"
        return radiosity.solve(edited, kept.patches, kept.form_factors, settings.tolerance)

    timings = {"form factors + solve": scratch, "re-solve after a material change": median_time(resolve, args.runs)}
    solution = resolve()
    print(f"Cornell box: {len(geometry.patches.areas)} patches, hemicube {settings.hemicube}, tolerance "
          f"{settings.tolerance:g}: {solution.shots} shots, converged: {solution.converged}")
    print(f"{'workload':40s} {'seconds':>9s} {'target':>8s}")
    for name, seconds in timings.items():
        print(f"{name:40s} {seconds:9.3f} {TARGETS[name]:8.2f}")

    shown = radiosity.radiosity_render(packed, scene.render.width, scene.render.height,
                                       patch_size=settings.patch_size, hemicube=settings.hemicube).shown
    image = shadelab.Image(shown.color.reshape(scene.render.height, scene.render.width, 3), scene.render.gamma)
    shadelab.save_image(image, args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
