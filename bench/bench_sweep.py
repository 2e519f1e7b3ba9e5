"""Sweep benchmark: frames per second on a 2-worker LocalCluster against one process, and what
the cluster costs per frame.

1. 64 frames of the lecture's slide-14 spheres (examples/slide14_specular_n.toml: three spheres
   of 20,480 triangles, Phong shading) at 640 x 480, n and ks of the left sphere over 8 values
   each, written to a folder as ``shadelab sweep`` writes them (the frames, sweep.csv, the
   contact sheet): on a LocalCluster of 2 workers (one thread each) against ``workers=1``
   (this process, the kernels on both cores). Target: >= 1.7x the frames per second. Also
   against ``workers=1`` with the kernels on one core (one worker's share of the machine).
2. The same sweep of 256 frames at 64 x 64, where a frame's render is small beside what the
   cluster adds to it (scheduling, sending the task and the PNG back, writing it): the wall
   time per frame on the 2 workers, less a frame's render (``render()`` alone, timed here on
   one core) shared by the 2 workers. Target: <= 20 ms per frame.

Then, from one more run on the cluster: a frame's time on a worker (Dask's task stream) and the
CPU time this process spends per frame (the client and the LocalCluster's scheduler, which
run here): the serial part, which bounds the frames per second of a cluster of any size.

Each is the median (and the fastest) of RUNS runs after a warm-up, the two ways taking turns,
the cluster made once beforehand (its start is reported, not counted); the frames of the two
are checked to be the same files. The machine's load average is printed before and after: on
a shared machine the ratio moves with it.

    python bench/bench_sweep.py
    python bench/bench_sweep.py --runs 3
"""

import argparse
import logging
import os
import statistics
import tempfile
import time
from pathlib import Path

SCENE = Path(__file__).resolve().parent.parent / "examples" / "slide14_specular_n.toml"
RUNS = 5
WORKERS = 2
TARGETS = {"speed-up": 1.7, "overhead": 0.020}


def values(width, height, side):
    """The sweep: side x side frames of width x height, n from 1 and ks from 0.1 to 0.9 on the left sphere."""
    return {"materials.left.n": list(range(1, 1 + 8 * side, 8)),
            "materials.left.ks": [round(0.1 + 0.8 * i / (side - 1), 6) for i in range(side)],
            "render.width": width, "render.height": height}


def timed(function):
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", type=int, default=RUNS)
    args = parser.parse_args()

    import distributed

    import shadelab
    from shadelab.process import tune_process
    from shadelab.scale.jobs import Base
    from shadelab.scene.edit import with_field
    from shadelab.threads import set_threads

    tune_process()                                   # as the shadelab command, and each worker, do
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    start = time.perf_counter()
    cluster = distributed.LocalCluster(n_workers=WORKERS, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=logging.CRITICAL)
    client = distributed.Client(cluster)
    print(f"LocalCluster of {WORKERS} workers started in {time.perf_counter() - start:.2f} s")
    folder = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    results, tasks, serial = {}, {}, {}
    try:
        for name, width, height, side in (("640 x 480", 640, 480, 8), ("64 x 64", 64, 64, 16)):
            sweep_values, count = values(width, height, side), side * side

            def on_cluster():
                shadelab.sweep(SCENE, sweep_values, client=client, output=folder / "cluster", force=True,
                               progress=False)

            def here():
                shadelab.sweep(SCENE, sweep_values, workers=1, output=folder / "here", force=True, progress=False)

            def here_on_one_core():
                set_threads(1)
                try:
                    shadelab.sweep(SCENE, sweep_values, workers=1, output=folder / "one", force=True, progress=False)
                finally:
                    set_threads()

            on_cluster(), here(), here_on_one_core()    # warm-up
            times = {"cluster": [], "here": [], "one core": []}
            for _ in range(args.runs):
                times["cluster"].append(timed(on_cluster))
                times["here"].append(timed(here))
                times["one core"].append(timed(here_on_one_core))
            results[name] = {way: (statistics.median(t) / count, min(t) / count) for way, t in times.items()}
            with distributed.get_task_stream(client) as stream:      # once more, to see where the time goes
                start = time.process_time()
                on_cluster()
                serial[name] = (time.process_time() - start) / count
            tasks[name] = statistics.median(sum(part["stop"] - part["start"] for part in task["startstops"]
                                                if part["action"] == "compute")
                                            for task in stream.data if task["key"].startswith("render_frame"))
            assert all((folder / "cluster" / f.name).read_bytes() == f.read_bytes()
                       for f in (folder / "here").glob("frame_*.png")), "the frames differ"

        scene = shadelab.load_scene(SCENE)
        scene = with_field(with_field(scene, "render.width", 64), "render.height", 64)
        base = Base(scene)                           # its triangles packed once, as a sweep's frames are
        set_threads(1)                               # a frame's render on one core, as a worker renders it
        shadelab.render(scene, packed=base.packed(scene), progress=False)
        one = statistics.median(timed(lambda: shadelab.render(scene, packed=base.packed(scene), progress=False))
                                for _ in range(20))
        set_threads()
    finally:
        client.close()
        cluster.close()

    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"per frame, median (fastest run) of {args.runs}:")
    print(f"{'sweep':<24} {'1 process':>18} {f'{WORKERS} workers':>18} {'ratio':>14}")
    for name, timing in results.items():
        (here, here_best), (there, there_best) = timing["here"], timing["cluster"]
        print(f"{name:<24} {here * 1e3:>7.1f} ({here_best * 1e3:5.1f}) ms "
              f"{there * 1e3:>7.1f} ({there_best * 1e3:5.1f}) ms {here / there:>6.2f}x ({here_best / there_best:.2f}x)")
    for name in results:
        print(f"{name}: a frame on a worker (its task, on one core) {tasks[name] * 1e3:.1f} ms; this process (the "
              f"client and the LocalCluster's scheduler) {serial[name] * 1e3:.1f} ms of CPU a frame")
    (here, here_best), (there, there_best) = results["640 x 480"]["here"], results["640 x 480"]["cluster"]
    print(f"640 x 480: {1 / there:.1f} frames/s on {WORKERS} workers, {1 / here:.1f} in 1 process: {here / there:.2f}x "
          f"(fastest runs {here_best / there_best:.2f}x; target >= {TARGETS['speed-up']}x)")
    single, single_best = results["640 x 480"]["one core"]
    print(f"640 x 480: against 1 process with its kernels on one core ({1 / single:.1f} frames/s): "
          f"{single / there:.2f}x (fastest runs {single_best / there_best:.2f}x)")
    there, there_best = results["64 x 64"]["cluster"]
    added, added_best = there - one / WORKERS, there_best - one / WORKERS
    print(f"64 x 64: {there * 1e3:.1f} ms a frame on {WORKERS} workers ({there_best * 1e3:.1f} fastest), of which the "
          f"render {one * 1e3:.1f} ms on one core / {WORKERS}: the cluster adds {added * 1e3:.1f} ms a frame "
          f"({added_best * 1e3:.1f}; target <= {TARGETS['overhead'] * 1e3:.0f} ms)")


if __name__ == "__main__":
    main()
