"""Fit benchmark: a 4-field fit (ka, kd, ks, n of one material) from a 512 x 512 target.

The scene: examples/fit_ball.toml, one sphere of 5,120 triangles (subdivisions 4) filling 58 % of
a 512 x 512 image, Phong shading, a point light and ambient light, rasterized, no shadows. The target is its own
render (float32, linear); the fit starts from ka = 0.1, kd = 0.9, ks = 0.05, n = 4 (true: 0.3,
0.5, 0.4, 25). Timed: ``shadelab.fit`` (packing, rasterizing, the search over n, the bounded
least squares, the Jacobian), the median (and the fastest) of RUNS runs after a warm-up; the
anchor, timed in the same run taking turns with it, is one ``shadelab.render`` of the scene at
512 x 512. Target: the fit in at most 2 s. The machine's load average is printed before and
after.

    python bench/bench_fit.py
    python bench/bench_fit.py --runs 3
"""

import argparse
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, os.path.dirname(__file__))
from anchors import interleaved  # noqa: E402

import shadelab  # noqa: E402
from shadelab.scene.edit import with_field  # noqa: E402

SCENE = Path(__file__).resolve().parent.parent / "examples" / "fit_ball.toml"
START = {"materials.ball.ka": 0.1, "materials.ball.kd": 0.9, "materials.ball.ks": 0.05, "materials.ball.n": 4.0}
TARGET_SECONDS = 2.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    print("load before:", " ".join(f"{x:.2f}" for x in os.getloadavg()))
    scene = shadelab.load_scene(SCENE)
    target = np.asarray(shadelab.render(scene, progress=False), dtype=np.float64)
    start = scene
    for field, value in START.items():
        start = with_field(start, field, value)
    fitted = {}

    def fit():
        fitted["scene"], fitted["report"] = shadelab.fit(start, target, list(START))

    times = interleaved({"fit": fit, "render": lambda: shadelab.render(scene, progress=False)}, args.runs)
    print(fitted["report"])
    (fit_median, fit_best), (render_median, render_best) = times["fit"], times["render"]
    print(f"fit    {fit_median:.3f} s (fastest {fit_best:.3f}), target <= {TARGET_SECONDS} s: "
          f"{'met' if fit_median <= TARGET_SECONDS else 'NOT met'}")
    print(f"render {render_median:.3f} s (fastest {render_best:.3f}); fit / render = {fit_median / render_median:.1f}")
    print("load after:", " ".join(f"{x:.2f}" for x in os.getloadavg()))


if __name__ == "__main__":
    main()
