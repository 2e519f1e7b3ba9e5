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

With ``--accuracy`` it checks radiosity against the path tracer instead, on the same box with
its ceiling made whole and the quad hung GAP below it (the upper side of the quad lights the
ceiling behind it), and on that box with the quad replaced by a point light: radiosity at
256 x 256, averaged 2 x 2, against path-traced references at 128 x 128 (``--samples`` paths per
pixel, twice, seeds 0 and 1, max_depth 12), each as the bias and the mean absolute error in % of
the reference's mean and the worst 4 x 4 block (8 x 8 at 256), the quad and 2 pixels around it
left out; the two references against each other say how much of the error is their noise.

    python bench/bench_radiosity.py
    python bench/bench_radiosity.py --runs 1
    python bench/bench_radiosity.py --accuracy --samples 2048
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
GAP = 0.01           # the hung quad below the whole ceiling, --accuracy


def cornell_box(patch_size=PATCH_SIZES[-1], hemicube=HEMICUBE, width=256, height=256):
    """The benchmark's scene, set for radiosity."""
    import shadelab

    scene = shadelab.load_scene(SCENE)
    scene.render = shadelab.RenderSettings(width=width, height=height, renderer="radiosity", shading="gouraud",
                                           gamma="srgb")
    scene.radiosity = shadelab.RadiositySettings(patch_size=patch_size, hemicube=hemicube)
    return scene


def hung_lamp(point_light=False):
    """The box with its ceiling whole and the quad hung GAP below it (or, with ``point_light``,
    a point light of intensity 3 at (0, 1.9, 0) in its place)."""
    import shadelab

    scene = shadelab.load_scene(SCENE)
    ceiling = [o for o in scene.objects if isinstance(o, shadelab.Plane) and abs(o.point[1] - 2) < 1e-9]
    scene.objects = [o for o in scene.objects if not any(o is c for c in ceiling)]
    scene.objects.append(shadelab.Plane(point=[0, 2, 0], normal=[0, -1, 0], size=2, material="white"))
    if point_light:
        scene.lights = [shadelab.PointLight(position=[0, 1.9, 0], intensity=3.0)]
    else:
        scene.objects.append(shadelab.Plane(point=[0, 2 - GAP, 0], normal=[0, -1, 0], size=0.5, material="light"))
    return scene


def errors(image, reference, left_out):
    """Bias and mean absolute error in % of the reference's mean, the worst 4 x 4 block in %
    and where it is (row, column of blocks): grey images (H, W), ``left_out`` (H, W) bool."""
    import numpy as np

    keep = ~left_out
    mean = reference[keep].mean()
    h, w = reference.shape
    blocks = lambda a: np.where(keep, a, 0).reshape(h // 4, 4, w // 4, 4).sum(axis=(1, 3))
    whole = blocks(np.ones_like(reference)) == 16
    relative = np.where(whole, np.abs(blocks(image) - blocks(reference)) / np.maximum(blocks(reference), 1e-300), 0)
    worst = np.unravel_index(np.argmax(relative), relative.shape)
    return (100 * (image[keep].mean() - mean) / mean, 100 * np.abs(image - reference)[keep].mean() / mean,
            100 * relative.max(), tuple(int(i) for i in worst))


def accuracy(samples, patch_sizes):
    """Print radiosity's errors against the path tracer on the hung-lamp box and the point-lit box."""
    import numpy as np
    import shadelab
    from shadelab import radiosity

    for name, point_light in (("quad hung below the ceiling", False), ("point light", True)):
        scene = hung_lamp(point_light)
        references = []
        for seed in (0, 1):
            scene.render = shadelab.RenderSettings(width=128, height=128, renderer="pathtrace", samples=samples,
                                                   max_depth=12, seed=seed)
            references.append(np.asarray(shadelab.render(scene, progress=False), dtype=np.float64).mean(axis=2))
        reference = (references[0] + references[1]) / 2
        lamp = reference > 0.9 * 15 if not point_light else np.zeros(reference.shape, bool)
        grown = lamp.copy()
        for dy in range(-2, 3):
            for dx in range(-2, 3):
                grown |= np.roll(np.roll(lamp, dy, 0), dx, 1)
        noise = errors(references[0], references[1], grown)[1]
        print(f"{name}: the two references differ by {noise:.2f}% of the mean (the noise of their mean adds "
              f"about {noise / 2:.2f}% to the mean absolute errors)")
        packed = shadelab.pack(scene, "radiosity")
        for size in patch_sizes:
            radiosity.clear_cache()
            solved = radiosity.radiosity_render(packed, 256, 256, patch_size=size, hemicube=HEMICUBE)
            image = solved.shown.color.reshape(128, 2, 128, 2, 3).astype(np.float64).mean(axis=(1, 3, 4))
            bias, mae, worst, at = errors(image, reference, grown)
            print(f"  {len(solved.patches.areas):6,d} patches (size {solved.patches.size:.3g}): bias {bias:+.2f}%, "
                  f"mean absolute error {mae:.2f}%, worst 4 x 4 block {worst:.0f}% at block {at}")


def machine():
    """The CPU model and the load averages, as lscpu and uptime give them."""
    model = next((line.split(":", 1)[1].strip() for line in subprocess.run(
        ["lscpu"], capture_output=True, text=True).stdout.splitlines() if line.startswith("Model name")), "?")
    return f"{model}, {os.cpu_count()} cores, load {' '.join(f'{x:.2f}' for x in os.getloadavg())}"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=RUNS)
    parser.add_argument("--out", default="/tmp/radiosity_cornell.png")
    parser.add_argument("--accuracy", action="store_true", help="radiosity against the path tracer (see above)")
    parser.add_argument("--samples", type=int, default=2048, help="paths per pixel of each reference")
    args = parser.parse_args()
    if args.accuracy:
        print(f"on {machine()}")
        accuracy(args.samples, (None, PATCH_SIZES[-1]))
        return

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
