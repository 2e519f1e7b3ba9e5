"""Sweep benchmark: the default sweep against a plain loop, and a cluster's workers against one.

1. ``shadelab.sweep(...)`` as the command runs it by default (in this process, the frames, sweep.csv,
   frames.jsonl and the contact sheet written to a folder) against the anchor, a plain loop of
   the public API::

       scene = shadelab.load_scene(SCENE)
       for k, (n, ks) in enumerate(values):
           frame = with_field(with_field(scene, "materials.left.n", n), "materials.left.ks", ks)
           shadelab.save_image(shadelab.render(frame, progress=False), folder / f"frame_{k:04d}.png")

   on the lecture's slide-14 spheres (examples/slide14_specular_n.toml: three spheres of 20,480
   triangles each, Phong shading, one point light), n and ks of the left sphere varied: 1 frame
   at 640 x 480, 16 frames at 320 x 240 (4 x 4) and 64 frames at 640 x 480 (8 x 8). Target: the
   sweep's time at most 1.05x the loop's, in each.
2. With ``--cluster N``: a cluster of its own processes on loopback (``dask scheduler`` and
   ``dask worker --nthreads 1``), the frames of a path-traced sweep (16 frames of the spheres at
   160 x 120, 16 paths per pixel: the render dominates a frame) on N workers against the same
   on 1 worker. Target: at least 0.85 N times the frames per second of one worker.

Each figure is the median (and the fastest) of RUNS runs after a warm-up, the ways taking turns;
the frames of the two ways are checked to be the same files. The machine's load average is
printed before and after: on a shared machine the ratios move with it.

    python bench/bench_sweep.py
    python bench/bench_sweep.py --runs 7 --cluster 2
"""

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENE = Path(__file__).resolve().parent.parent / "examples" / "slide14_specular_n.toml"
RUNS = 5
TARGETS = {"sweep / loop": 1.05, "cluster": 0.85}
WORKLOADS = (("1 frame, 640 x 480", 640, 480, 1), ("16 frames, 320 x 240", 320, 240, 4),
             ("64 frames, 640 x 480", 640, 480, 8))
TRACED = {"render.renderer": "pathtrace", "render.samples": 16, "render.width": 160, "render.height": 120}


def grid(side):
    """(n values, ks values) of a side x side sweep: n from 1 by 8, ks from 0.1 to 0.9 (0.5 alone)."""
    if side == 1:
        return [1], [0.5]
    return list(range(1, 1 + 8 * side, 8)), [round(0.1 + 0.8 * i / (side - 1), 6) for i in range(side)]


def timed(function):
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def measure(ways, runs):
    """{name: [seconds per run]} of the ``ways`` ({name: function}), after a warm-up, taking turns."""
    for way in ways.values():
        way()
    times = {name: [] for name in ways}
    for _ in range(runs):
        for name, way in ways.items():
            times[name].append(timed(way))
    return times


def same_frames(one, other):
    names = sorted(p.name for p in one.glob("frame_*.png"))
    assert names and names == sorted(p.name for p in other.glob("frame_*.png")), "not the same frames"
    assert all((one / n).read_bytes() == (other / n).read_bytes() for n in names), "the frames differ"


def against_the_loop(runs, folder):
    import shadelab
    from shadelab.scene.edit import with_field

    rows = []
    for name, width, height, side in WORKLOADS:
        ns, kss = grid(side)
        values = {"materials.left.n": ns, "materials.left.ks": kss, "render.width": width, "render.height": height}

        def loop():
            out = folder / "loop"
            out.mkdir(exist_ok=True)
            scene = with_field(with_field(shadelab.load_scene(SCENE), "render.width", width), "render.height", height)
            for k, (n, ks) in enumerate((n, ks) for n in ns for ks in kss):
                frame = with_field(with_field(scene, "materials.left.n", n), "materials.left.ks", ks)
                shadelab.save_image(shadelab.render(frame, progress=False), out / f"frame_{k:04d}.png")

        def default():
            shadelab.sweep(SCENE, values, output=folder / "sweep", force=True, progress=False)

        times = measure({"loop": loop, "sweep": default}, runs)
        same_frames(folder / "loop", folder / "sweep")
        rows.append((name, times))
        for way in ("loop", "sweep"):
            shutil.rmtree(folder / way)
    return rows


class Cluster:
    """A ``dask scheduler`` and ``count`` ``dask worker --nthreads 1`` processes on loopback."""

    def __init__(self, count):
        self.scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                                           "127.0.0.1", "--port", "0", "--dashboard-address", "127.0.0.1:0"],
                                          stderr=subprocess.PIPE, text=True)
        for line in self.scheduler.stderr:
            found = re.search(r"Scheduler at:\s+(\S+)", line)
            if found:
                self.address = found[1]
                break
        self.workers = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                                          "--nthreads", "1", "--no-nanny", "--no-dashboard"],
                                         stderr=subprocess.DEVNULL) for _ in range(count)]
        import distributed

        self.client = distributed.Client(self.address)
        self.client.wait_for_workers(count, timeout=120)

    def close(self):
        self.client.close()
        for process in [*self.workers, self.scheduler]:
            process.kill()
            process.wait()


def on_clusters(count, runs, folder):
    import shadelab

    values = {"materials.left.n": list(range(1, 17)), **TRACED}
    clusters = {1: Cluster(1), count: Cluster(count)}
    try:
        ways = {f"{n} workers": (lambda cluster=cluster, n=n: shadelab.sweep(
            SCENE, values, client=cluster.client, output=folder / f"on{n}", force=True, progress=False))
            for n, cluster in clusters.items()}
        times = measure(ways, runs)
        same_frames(folder / "on1", folder / f"on{count}")
    finally:
        for cluster in clusters.values():
            cluster.close()
    return len(values["materials.left.n"]), times


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=RUNS)
    parser.add_argument("--cluster", type=int, default=0, metavar="N", help="also N workers against 1")
    args = parser.parse_args()

    from shadelab.process import tune_process

    tune_process()                                   # as the shadelab command does
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    folder = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    try:
        rows = against_the_loop(args.runs, folder)
        clustered = on_clusters(args.cluster, args.runs, folder) if args.cluster > 1 else None
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"median (fastest) of {args.runs} runs; target: the sweep at most {TARGETS['sweep / loop']}x the loop")
    print(f"{'workload':<22} {'plain loop':>18} {'default sweep':>18} {'sweep / loop':>20}")
    for name, times in rows:
        loop, there = statistics.median(times["loop"]), statistics.median(times["sweep"])
        best_loop, best = min(times["loop"]), min(times["sweep"])
        print(f"{name:<22} {loop * 1e3:>8.1f} ({best_loop * 1e3:6.1f}) ms {there * 1e3:>8.1f} ({best * 1e3:6.1f}) ms "
              f"{there / loop:>8.3f}x ({best / best_loop:.3f}x)")
    if clustered:
        count, times = clustered
        one, many = (statistics.median(t) for t in times.values())
        best_one, best_many = (min(t) for t in times.values())
        ratio, best = one / many / args.cluster, best_one / best_many / args.cluster
        print(f"{count} path-traced frames at 160 x 120, 16 paths per pixel: 1 worker {count / one:.2f} frames/s, "
              f"{args.cluster} workers {count / many:.2f} frames/s: {ratio:.2f} N (fastest runs {best:.2f} N; "
              f"target >= {TARGETS['cluster']} N)")


if __name__ == "__main__":
    main()
