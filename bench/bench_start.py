"""Start-up: whole-process seconds of the installed package, as ratios to what it cannot avoid.

Each shadelab process is timed beside a reference process that does the least any such
program must: ``import shadelab`` beside ``import numpy``; ``shadelab render`` of the small
slide-14 scene (640x300, 61,440 triangles) beside ``import numpy, PIL.Image``. The two take
turns within each run, after a warm-up of each. ``shadelab figures`` (every figure of the
lecture) is timed on its own, in absolute seconds. The anchors need nothing installed beyond
the project's venv; the package must be installed in it (``pip install .`` or ``-e .``), as
these time the venv's Python and its ``shadelab`` command, never the source tree.

    python bench/bench_start.py               # the table
    python bench/bench_start.py --runs 5      # fewer runs
"""

import argparse
import os
import tempfile
from pathlib import Path

from anchors import interleaved, print_table, process

ROOT = Path(__file__).resolve().parent.parent
PYTHON = ROOT / ".venv" / "bin" / "python"
SHADELAB = ROOT / ".venv" / "bin" / "shadelab"
RUNS = 11
FIGURE_RUNS = 3


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=RUNS, help=f"timed runs per case (default {RUNS})")
    parser.add_argument("--figure-runs", type=int, default=FIGURE_RUNS,
                        help=f"timed runs of `shadelab figures` (default {FIGURE_RUNS}; 0 skips it)")
    args = parser.parse_args()
    if not SHADELAB.exists():
        raise SystemExit(f"{SHADELAB} is missing: install the package into the venv first (pip install -e .)")
    os.environ.pop("PYTHONPATH", None)     # the installed package, never the source tree
    with tempfile.TemporaryDirectory() as folder:
        cases = (("import shadelab", [str(PYTHON), "-c", "import shadelab"],
                  [str(PYTHON), "-c", "import numpy"]),
                 ("shadelab render slide14_specular_n",
                  [str(SHADELAB), "render", str(ROOT / "examples" / "slide14_specular_n.toml"), "-o",
                   f"{folder}/slide14.png", "--quiet"],
                  [str(PYTHON), "-c", "import numpy, PIL.Image"]))
        rows = []
        for name, ours, theirs in cases:
            times = interleaved({"shadelab": process(ours), "reference": process(theirs)}, args.runs)
            rows.append({"case": name, **times})
        print(f"whole process, seconds: median (fastest) of {args.runs} after a warm-up, interleaved; "
              f"reference: `python -c 'import numpy'`, then `python -c 'import numpy, PIL.Image'`; "
              f"ratio = shadelab / reference")
        print_table(rows)
        if args.figure_runs:
            figures = interleaved({"figures": process([str(SHADELAB), "figures", "-o", f"{folder}/figures",
                                                       "--quiet"])}, args.figure_runs)["figures"]
            print(f"shadelab figures: {figures[0]:.2f} s median, {figures[1]:.2f} s fastest of {args.figure_runs} "
                  f"after a warm-up")


if __name__ == "__main__":
    main()
