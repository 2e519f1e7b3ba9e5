"""Rasterizer benchmark: seconds per frame, triangles per second and peak memory.

A geodesic sphere of 200,000 or about 2,000,000 triangles fills about 90 % of a 1920x1080
frame's height; each shading mode renders it with 1 and with 8 point lights, attenuated by
(1, 0.05, 0.01). A frame is rasterization plus shading
of already packed arrays (``raster.rasterize`` then ``raster.SHADERS[mode]``); packing, done
once per scene, is timed separately. Each case runs in its own process so its peak memory is
its own.

    python bench/bench_raster.py            # the full table
    python bench/bench_raster.py --quick    # 200k triangles only
"""

import argparse
import json
import statistics
import subprocess
import sys
import time

WIDTH, HEIGHT = 1920, 1080
RUNS = 9
ATTENUATION = (1.0, 0.05, 0.01)     # fatt = 1 / (c1 + c2 d + c3 d^2) of every light


def geodesic_sphere(triangles):
    """Vertices, faces, exact normals of a unit geodesic sphere of 20 f^2 triangles, f the
    frequency giving about ``triangles``: each face of the icosahedron cut into an f x f grid of
    triangles, its points i A + j B + k C (i + j + k = f) pushed out onto the sphere."""
    import numpy as np

    from shadelab.scene.mesh import icosphere

    corners, icosahedron = icosphere(0)
    f = max(1, int(round((triangles / 20) ** 0.5)))
    i, j = np.divmod(np.arange((f + 1) ** 2), f + 1)
    keep = i + j <= f
    i, j = i[keep], j[keep]
    index = np.full((f + 1, f + 1), -1)
    index[i, j] = np.arange(len(i))
    weights = np.c_[f - i - j, i, j].astype(np.float64)
    # the grid's triangles: (i, j), (i + 1, j), (i, j + 1) and, where it fits, the one opposite
    up = i + j < f
    down = i + j < f - 1
    grid = np.concatenate([np.c_[index[i[up], j[up]], index[i[up] + 1, j[up]], index[i[up], j[up] + 1]],
                           np.c_[index[i[down] + 1, j[down]], index[i[down] + 1, j[down] + 1],
                                 index[i[down], j[down] + 1]]])
    points = np.einsum("pk,fkc->fpc", weights, corners[icosahedron]).reshape(-1, 3)
    faces = (grid[None] + len(i) * np.arange(len(icosahedron))[:, None, None]).reshape(-1, 3)
    # a point on an edge of the icosahedron is the same sum from both of its faces: merge them
    points, inverse = np.unique(points, axis=0, return_inverse=True)
    vertices = points / np.linalg.norm(points, axis=1, keepdims=True)
    return vertices, inverse.reshape(-1)[faces], vertices


def scene_for(triangles, n_lights):
    import numpy as np

    import shadelab

    vertices, faces, normals = geodesic_sphere(triangles)
    rng = np.random.default_rng(1)
    lights = [shadelab.PointLight(position=rng.uniform(-4, 4, 3) + [0, 0, 5], intensity=0.8 / n_lights,
                                  attenuation=ATTENUATION) for _ in range(n_lights)]
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=WIDTH, height=HEIGHT),
        camera=shadelab.Camera(position=[0, 0, 4.3], fov=30),
        ambient=0.2, lights=lights,
        materials={"m": shadelab.Material(ka=0.3, kd=0.6, ks=0.5, n=30)},
        objects=[shadelab.MeshObject.from_arrays(vertices, faces, normals, material="m")],
    )


def run_case(triangles, n_lights, modes):
    """Time one scene in this process (tuned as the shadelab command tunes its own); prints one
    JSON line per mode."""
    import resource

    from shadelab.cli import _tune_process

    _tune_process()
    import shadelab
    from shadelab import raster

    scene = scene_for(triangles, n_lights)
    start = time.perf_counter()
    packed = shadelab.pack(scene)
    pack_seconds = time.perf_counter() - start

    def frame(mode):
        return raster.SHADERS[mode](raster.rasterize(packed, WIDTH, HEIGHT), packed, scene.render.background)

    for mode in modes:
        frame(mode)                                                     # warm-up
        times = []
        for _ in range(RUNS):
            start = time.perf_counter()
            frame(mode)
            times.append(time.perf_counter() - start)
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps(dict(triangles=len(packed.triangles), lights=n_lights, mode=mode,
                              seconds=statistics.median(times), fastest=min(times), pack=pack_seconds,
                              peak_mb=peak)), flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200k triangles only")
    parser.add_argument("--case", nargs=2, type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    modes = ("flat", "gouraud", "phong")
    if args.case:
        run_case(args.case[0], args.case[1], modes)
        return
    sizes = (200_000,) if args.quick else (200_000, 2_000_000)
    rows = []
    for triangles in sizes:
        for n_lights in (1, 8):
            out = subprocess.run([sys.executable, __file__, "--case", str(triangles), str(n_lights)],
                                 check=True, capture_output=True, text=True).stdout
            rows += [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    print(f"{WIDTH}x{HEIGHT}, median and fastest of {RUNS} frames after a warm-up")
    print(f"{'triangles':>10} {'lights':>6} {'shading':>8} {'s/frame':>8} {'fastest':>8} {'Mtri/s':>7} "
          f"{'pack s':>7} {'peak MB':>8}")
    for r in rows:
        print(f"{r['triangles']:>10,} {r['lights']:>6} {r['mode']:>8} {r['seconds']:>8.3f} {r['fastest']:>8.3f} "
              f"{r['triangles'] / r['seconds'] / 1e6:>7.1f} {r['pack']:>7.2f} {r['peak_mb']:>8.0f}")


if __name__ == "__main__":
    main()
