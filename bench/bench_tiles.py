"""Tiles benchmark: the path-traced Cornell box (examples/cornell_box.toml, max_depth 8) at
1024 x 1024, rendered whole in this process against ``--tiles 16`` on a LocalCluster of 2
workers (one thread each): the same two cores, the same image bit for bit (checked). Target:
the tiles within 10 % of the whole render's time. Beside them, the 16 tiles rendered one after
another in this process (``workers=1``), which is what splitting alone costs.

The scene's 64 paths per pixel would take minutes a run on 2 cores; the benchmark traces
SAMPLES (2 by default, ``--samples`` to change), which keeps the work per tile the same kind
(every path of a tile is traced as the untiled render traces it).

Medians of RUNS runs, the three taking turns, after a warm-up of each at 128 x 128; the
cluster is made once beforehand. The machine's load average is printed before and after.

    python bench/bench_tiles.py
    python bench/bench_tiles.py --samples 8 --runs 1
"""

import argparse
import logging
import os
import statistics
import time
from pathlib import Path

SCENE = Path(__file__).resolve().parent.parent / "examples" / "cornell_box.toml"
SIZE = 1024
TILES = 16
SAMPLES = 2
RUNS = 3
WORKERS = 2
TARGET = 1.10       # tiled time / whole time, at most


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=RUNS)
    parser.add_argument("--samples", type=int, default=SAMPLES)
    args = parser.parse_args()

    import distributed
    import numpy as np

    import shadelab
    from shadelab.process import tune_process
    from shadelab.scale.tiles import render_tiled

    tune_process()                                   # as the shadelab command, and each worker, do
    scene = shadelab.load_scene(SCENE)
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    cluster = distributed.LocalCluster(n_workers=WORKERS, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.CRITICAL)
    client = distributed.Client(cluster)
    ways = {
        "whole, 1 process": lambda size: shadelab.render(scene, width=size, height=size, samples=args.samples,
                                                         progress=False),
        f"{TILES} tiles, {WORKERS} workers": lambda size: render_tiled(scene, TILES, client=client, width=size,
                                                                      height=size, samples=args.samples,
                                                                      progress=False),
        f"{TILES} tiles, 1 process": lambda size: render_tiled(scene, TILES, workers=1, width=size, height=size,
                                                              samples=args.samples, progress=False),
    }
    try:
        for way in ways.values():
            way(128)                                     # warm-up
        times, images = {name: [] for name in ways}, {}
        for _ in range(args.runs):
            for name, way in ways.items():
                start = time.perf_counter()
                images[name] = way(SIZE)
                times[name].append(time.perf_counter() - start)
    finally:
        client.close()
        cluster.close()
    whole = images["whole, 1 process"]
    assert all(np.array_equal(image, whole) for image in images.values()), "the tiles differ from the whole image"
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"Cornell box {SIZE} x {SIZE}, {args.samples} paths per pixel, max_depth {scene.render.max_depth}; "
          f"median (fastest) of {args.runs}; every image the same, bit for bit")
    reference = statistics.median(times["whole, 1 process"])
    for name, taken in times.items():
        print(f"{name:<22} {statistics.median(taken):7.2f} s ({min(taken):6.2f})  "
              f"{statistics.median(taken) / reference:5.2f}x the whole render's time")
    tiled = statistics.median(times[f"{TILES} tiles, {WORKERS} workers"]) / reference
    print(f"{TILES} tiles on {WORKERS} workers: {tiled:.2f}x the whole render's time (target <= {TARGET:.2f}x)")


if __name__ == "__main__":
    main()
