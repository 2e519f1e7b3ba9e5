"""Derivative AOVs: a render with them against the same render with the other AOVs alone.

The anchor is ``render(scene, aovs=True)`` of ``examples/slide14_specular_n.toml`` (three
spheres of 1,280 triangles, one point light) at 640x480, its packing and visibility buffer
resident; the cases add one derivative (``derivs=["d_ks"]``), one of the light's
(``["d_position_x_0"]``) and all 15 (``derivs=True``), in each shading mode. Medians of RUNS
runs after a warm-up, the cases taking turns (``anchors.interleaved``).

    python bench/bench_derivs.py
"""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from anchors import interleaved  # noqa: E402

RUNS = 9
WIDTH, HEIGHT = 640, 480
CASES = {"d_ks": ["d_ks"], "d_position_x_0": ["d_position_x_0"], "all": True}


def main():
    import shadelab
    from shadelab.rendering import visibility

    scene = shadelab.load_scene(HERE.parent / "examples" / "slide14_specular_n.toml")
    packed = shadelab.pack(scene, "raster")
    buffer = visibility(packed, WIDTH, HEIGHT)

    def case(mode, derivs=False):
        def run():
            shadelab.render(scene, width=WIDTH, height=HEIGHT, shading=mode, packed=packed, buffer=buffer,
                            progress=False, aovs=True, derivs=derivs)
        return run

    print(f"{'mode':<8} {'aovs (s)':>9} " + " ".join(f"{name:>15}" for name in CASES))
    for mode in ("flat", "gouraud", "phong"):
        times = interleaved({"aovs": case(mode), **{name: case(mode, d) for name, d in CASES.items()}}, RUNS)
        anchor = times["aovs"][0]
        print(f"{mode:<8} {anchor:>9.3f} " + " ".join(f"{times[name][0] / anchor:>14.2f}x" for name in CASES))


if __name__ == "__main__":
    main()
