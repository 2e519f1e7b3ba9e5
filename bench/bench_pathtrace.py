"""Path tracer against Mitsuba 3: the Cornell box, 512x512, 64 samples, max_depth 8, same run.

What counts is time x MSE: the seconds a render takes times its mean squared error (linear,
unclamped, over pixels and channels) against a converged render, Mitsuba's ``path``
integrator at REFERENCE_SPP samples per pixel (computed once, in renders of the bench's size,
cached in REFERENCE; recomputed when the scene file is newer). Mitsuba runs twice, with its
``independent`` sampler and with its ``ldsampler`` (a scrambled (0, 2)-sequence, the kind of
numbers shadelab's path tracer draws for the pixel and its first vertices): the sampler alone
changes Mitsuba's MSE several times over. All renderers run on all cores; after a warm-up of
each they take turns within every run, each run with its own seed, and the table gives the
medians. The anchor is ``mitsuba_anchor.mitsuba_scene``: the same scene in Mitsuba's
physical units (``llvm_ad_rgb``; install: see that module).

    PYTHONPATH=src python bench/bench_pathtrace.py              # the table
    PYTHONPATH=src python bench/bench_pathtrace.py --runs 3     # fewer runs
    PYTHONPATH=src python bench/bench_pathtrace.py --check      # converged shadelab against the reference
    PYTHONPATH=src python bench/bench_pathtrace.py --anchor     # Mitsuba against closed forms
"""

import argparse
import dataclasses
import importlib.util
import statistics
import time
from pathlib import Path

import numpy as np
from mitsuba_anchor import mitsuba_render

import shadelab
from shadelab.image import encode

ROOT = Path(__file__).resolve().parent.parent
SCENE = ROOT / "examples" / "cornell_box.toml"
REFERENCE = Path("/tmp/cornell_reference.npy")
REFERENCE_SPP = 4096
CHECK_SPP = 1024
RUNS = 5
SAMPLERS = ("independent", "ldsampler")   # Mitsuba's: independent numbers, and its scrambled (0, 2)-sequence


def with_seed(scene, seed, samples=None):
    """``scene`` with render seed ``seed`` (and ``samples``, if given)."""
    changes = {"seed": seed} if samples is None else {"seed": seed, "samples": samples}
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, **changes))


def reference(scene):
    """(H, W, 3) float32: Mitsuba at REFERENCE_SPP, the mean of renders of the scene's samples
    each (seeds 1000, 1001, ...: none that a timed run uses), cached in REFERENCE."""
    shape = (scene.render.height, scene.render.width, 3)
    if REFERENCE.exists() and REFERENCE.stat().st_mtime > SCENE.stat().st_mtime:
        image = np.load(REFERENCE)
        if image.shape == shape:
            return image
    spp = scene.render.samples
    chunks = REFERENCE_SPP // spp
    print(f"computing the reference: Mitsuba, {REFERENCE_SPP} samples per pixel in {chunks} renders ...", flush=True)
    total = np.zeros(shape, np.float64)
    for k in range(chunks):
        total += mitsuba_render(scene, spp, 1000 + k)[0]
    image = (total / chunks).astype(np.float32)
    np.save(REFERENCE, image)
    return image


def shadelab_render(scene):
    """(image, seconds): shadelab's path tracer, the whole ``render`` call timed; SystemExit
    with a clear message where shadelab has no path tracer."""
    if importlib.util.find_spec("shadelab.trace.pathtrace") is None:
        raise SystemExit("shadelab has no path tracer yet (shadelab.trace.pathtrace is missing): "
                         "nothing to compare with Mitsuba")
    start = time.perf_counter()
    image = shadelab.render(scene, renderer="pathtrace", progress=False)
    return np.asarray(image, dtype=np.float32), time.perf_counter() - start


def mitsuba_case(sampler):
    """Mitsuba with ``sampler`` at a scene's samples and seed: scene -> (image, seconds)."""
    return lambda scene: mitsuba_render(scene, scene.render.samples, scene.render.seed, sampler=sampler)


def mse(image, ref, where=Ellipsis):
    """Mean squared error of ``image`` against ``ref`` over the pixels ``where`` and channels."""
    return float(np.mean((np.asarray(image, np.float64)[where] - ref[where]) ** 2))


def bench(scene, runs):
    """The table: shadelab and Mitsuba (each of SAMPLERS), ``runs`` seeds each, interleaved."""
    ref = reference(scene)
    off_light = ~np.any(ref > 1, axis=-1)      # all but the light's own pixels, whose edges' noise both share
    cases = {"shadelab": shadelab_render, **{f"mitsuba {sampler}": mitsuba_case(sampler) for sampler in SAMPLERS}}
    for render in cases.values():       # warm-up: compiled kernels, Mitsuba's JIT
        render(scene)
    results = {name: [] for name in cases}
    for run in range(runs):
        for name, render in cases.items():
            image, seconds = render(with_seed(scene, run))
            results[name].append((seconds, mse(image, ref), mse(image, ref, off_light)))
    settings = scene.render
    print(f"Cornell box {settings.width}x{settings.height}, {settings.samples} samples, max_depth "
          f"{settings.max_depth}; reference: Mitsuba {REFERENCE_SPP} spp; medians of {runs} runs after a "
          f"warm-up, interleaved; MSE linear, 'off light': without the {np.count_nonzero(~off_light)} "
          f"pixels where the reference exceeds 1; ratio: shadelab's time x MSE / this row's (target <= 1)")
    print(f"{'renderer':<20} {'seconds':>8} {'MSE':>10} {'time x MSE':>10} {'ratio':>6} "
          f"{'off light':>10} {'time x MSE':>10} {'ratio':>6}")
    products = {name: [statistics.median(t * e for t, e, _ in rows), statistics.median(t * e for t, _, e in rows)]
                for name, rows in results.items()}
    for name, rows in results.items():
        seconds, errors, errors_off = (statistics.median(column) for column in zip(*rows))
        ratios = [ours / theirs for ours, theirs in zip(products["shadelab"], products[name])]
        print(f"{name:<20} {seconds:>8.3f} {errors:>10.3e} {products[name][0]:>10.3e} {ratios[0]:>6.2f} "
              f"{errors_off:>10.3e} {products[name][1]:>10.3e} {ratios[1]:>6.2f}")


def check(scene, samples):
    """shadelab at ``samples`` per pixel against the reference: are they the same in expectation?"""
    ref = reference(scene)
    image, seconds = shadelab_render(with_seed(scene, 7, samples))
    difference = np.asarray(image, np.float64) - ref
    print(f"shadelab {samples} spp ({seconds:.1f} s) against Mitsuba {REFERENCE_SPP} spp, linear, "
          f"per channel (R, G, B):")
    print(f"  mean of the reference         {_triple(ref.mean(axis=(0, 1)))}")
    print(f"  mean difference (bias)        {_triple(difference.mean(axis=(0, 1)))}")
    print(f"  mean |difference|             {_triple(np.abs(difference).mean(axis=(0, 1)))}")
    eight_bit = np.abs(encode(image, "srgb").astype(int) - encode(ref, "srgb"))
    print(f"  mean |difference|, 0..255     {_triple(eight_bit.mean(axis=(0, 1)))}  (sRGB, clipped)")
    h, w = ref.shape[0] // 8, ref.shape[1] // 8
    blocks = difference[:8 * h, :8 * w].reshape(8, h, 8, w, 3).mean(axis=(1, 3))
    means = ref[:8 * h, :8 * w].reshape(8, h, 8, w, 3).mean(axis=(1, 3))
    worst = np.unravel_index(np.argmax(np.abs(blocks) / np.maximum(means, 1e-3)), blocks.shape)
    print(f"  largest relative bias of 8x8 blocks: {blocks[worst] / means[worst]:+.2%} "
          f"(block row {worst[0]}, column {worst[1]}, channel {'RGB'[worst[2]]})")


def _triple(values):
    return "  ".join(f"{v:+.5f}" for v in values)


def anchor():
    """Mitsuba through ``mitsuba_scene`` against three closed forms of the path tracer's contract
    and against shadelab's ray tracer where the two models coincide."""
    from shadelab import Camera, Material, Plane, PointLight, RenderSettings, Scene, Sphere

    def scene(camera, objects, lights=(), ambient=0.0, max_depth=8, size=33):
        return Scene(render=RenderSettings(width=size, height=size, renderer="pathtrace", max_depth=max_depth),
                     camera=camera, ambient=ambient, lights=list(lights), objects=objects)

    # 1. a wide plane under a point light, the centre pixel seen from straight above:
    #    I = kd Od IL cos / d^2 (no inter-reflection: a plane does not see itself)
    od, kd, il, light = np.array([1.0, 0.5, 0.25]), 0.8, 2.0, np.array([0.6, 2.0, 0.0])
    floor = Plane(point=[0, 0, 0], normal=[0, 1, 0], size=1000, material=Material(color=od, kd=kd, ks=0))
    top = Camera(position=[0, 5, 0], look_at=[0, 0, 0], up=[0, 0, -1], fov=1)
    d = np.linalg.norm(light)
    exact = kd * od * il * (light[1] / d) / d ** 2
    image = mitsuba_render(scene(top, [floor], [PointLight(position=light, intensity=il, attenuation=[0, 0, 1])]),
                           spp=4096)[0]
    print(f"plane under a point light, centre pixel: Mitsuba {_triple(image[16, 16])}, "
          f"kd Od IL cos/d^2 {_triple(exact)}")

    # 2. a sphere under Ia alone: kd Od Ia everywhere on it, background where rays escape
    ia, od = 0.7, np.array([0.9, 0.6, 0.3])
    ball = Sphere(center=[0, 0, 0], radius=1, material=Material(color=od, kd=0.8, ks=0))
    front = Camera(position=[0, 0, 5], look_at=[0, 0, 0], fov=30)
    for depth in (0, 8):
        image = mitsuba_render(scene(front, [ball], ambient=ia, max_depth=depth), spp=1024)[0]
        inside = image[12:21, 12:21].reshape(-1, 3).mean(axis=0)
        print(f"sphere under Ia, max_depth {depth}: Mitsuba {_triple(inside)} (centre 9x9 mean), kd Od Ia "
              f"{_triple(0.8 * od * ia)}; corner pixel {_triple(image[0, 0])} (background 0)")

    # 3. furnace: inside a closed box, every surface albedo rho and emitting E:
    #    E (1 - rho^(d+2)) / (1 - rho) at max_depth d
    rho, e = 0.5, 1.0
    walls = [Plane(point=0.5 * n, normal=-n, size=1, material=Material(color=1, kd=rho, ks=0, ki=e))
             for n in np.r_[np.eye(3), -np.eye(3)]]
    inside_camera = Camera(position=[0, 0, 0.1], look_at=[0.1, 0.2, -1], fov=90)
    for depth in (0, 1, 8):
        image = mitsuba_render(scene(inside_camera, walls, max_depth=depth, size=32), spp=1024)[0]
        print(f"furnace rho {rho}, E {e}, max_depth {depth}: Mitsuba mean {image.mean():.5f} "
              f"(min {image.min():.5f}, max {image.max():.5f}), exact {e * (1 - rho ** (depth + 2)) / (1 - rho):.5f}")

    # 4. max_depth 0 with no emitter is the ray tracer with shadows and ambient 0 (camera,
    #    pixels, point light, fatt, background: the whole mapping against shadelab itself)
    example = shadelab.load_scene(ROOT / "examples" / "ambient_vs_paths.toml")
    direct = dataclasses.replace(example, ambient=0.0, render=dataclasses.replace(
        example.render, max_depth=0, width=160, height=120))
    traced = np.asarray(shadelab.render(direct, renderer="raytrace", samples=64, shadows=True, progress=False))
    difference = mitsuba_render(direct, spp=1024)[0] - traced
    print(f"ambient_vs_paths at max_depth 0, ambient 0, 160x120, against shadelab's raytrace (64 samples): "
          f"mean difference {_triple(difference.mean(axis=(0, 1)))}, mean |difference| "
          f"{_triple(np.abs(difference).mean(axis=(0, 1)))}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=RUNS, help=f"timed runs per renderer (default {RUNS})")
    parser.add_argument("--check", action="store_true", help="compare converged images, do not time")
    parser.add_argument("--samples", type=int, default=CHECK_SPP, help=f"shadelab's samples for --check "
                                                                        f"(default {CHECK_SPP})")
    parser.add_argument("--anchor", action="store_true", help="check Mitsuba's conversion against closed forms")
    args = parser.parse_args()
    if args.anchor:
        anchor()
        return
    scene = shadelab.load_scene(SCENE)
    if args.check:
        check(scene, args.samples)
    else:
        bench(scene, args.runs)


if __name__ == "__main__":
    main()
