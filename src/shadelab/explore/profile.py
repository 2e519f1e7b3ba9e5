"""The scan-line profile: the intensity I along a line drawn across the picture, each term of
the model beside it, so that Gouraud's Mach bands and missed highlights, and clipping, read as
numbers.

The pixels of the line from (x0, y0) to (x1, y1) (row 0 at the top) are those a DDA steps
through, one per column or row along its longer side. At each the terms are the render's own
AOVs (``render(scene, aovs=True)``; for the path tracer and radiosity, the picture as the page's
refinement has it), so they sum to the pixel's I (to float32's last bit), and I is the image
itself. In the compare view
the line is read in each shading mode (flat, Gouraud, Phong) for its I alone.
"""

import numpy as np

from ..rendering import render
from ..scene.fields import SceneError
from ..scene.scene import SHADING_MODES
from .display import Display
from .progressive import PROGRESSIVE, refinement
from .views import kept_buffer

MAX_POINTS = 4096       # pixels of a profile's line, at most (a side of the largest picture)
TERM_ORDER = ("intrinsic", "ambient", "diffuse", "specular", "reflected", "transmitted")   # stacked bottom up


def line_pixels(start, end, width, height):
    """(P, 2) int: the pixels (x, y) of the line from ``start`` to ``end`` ([x, y] each, pixels
    of a width x height picture), one per step along its longer side, ends included."""
    for name, point in (("from", start), ("to", end)):
        if (not isinstance(point, list) or len(point) != 2
                or any(isinstance(v, bool) or not isinstance(v, int) for v in point)
                or not (0 <= point[0] < width and 0 <= point[1] < height)):
            raise SceneError(f"expected a pixel [x, y] with x from 0 to {width - 1} and y from 0 to {height - 1}, "
                             f"got {point!r}", name)
    steps = max(abs(end[0] - start[0]), abs(end[1] - start[1]))
    t = np.linspace(0.0, 1.0, steps + 1)
    return np.rint(np.outer(1 - t, start) + np.outer(t, end)).astype(np.int64)


def profile(scene, packed, start, end, compare=False, refined=None, buffers=None):
    """A dict (JSON-ready) of I along the line from ``start`` to ``end`` of ``scene`` at its render
    size: ``points`` (P, 2), ``pixel`` (P, 3) the image's I, ``terms`` [{aov, light, values (P, 3)}]
    bottom up (the ki Od, ambient, then each light's diffuse and specular, and the ray tracers'
    kr I(R), kt I(T)), and with ``compare`` ``modes`` {flat, gouraud, phong: (P, 3) I}."""
    settings = scene.render
    points = line_pixels(start, end, settings.width, settings.height)
    if len(points) > MAX_POINTS:
        raise SceneError(f"at most {MAX_POINTS} pixels, got {len(points)}", "to")
    xs, ys = points[:, 0], points[:, 1]
    if settings.renderer in PROGRESSIVE:
        image, aovs, _ = (refined or refinement(scene, packed, Display())).rendered()
    else:
        buffer = kept_buffer(buffers, packed, settings.width, settings.height) \
            if buffers is not None and settings.renderer == "raster" else None
        _, aovs = render(scene, aovs=True, packed=packed, progress=False, buffer=buffer)
        # the picture shown (Gouraud's sum of interpolated terms differs from its interpolated sum in the last bit)
        image = render(scene, packed=packed, progress=False, buffer=buffer)
    terms = []
    for kind in TERM_ORDER:
        per_light = [name for name in aovs if name.startswith(kind + "_") and name.removeprefix(kind + "_").isdigit()]
        for name in per_light or [kind] * (kind in aovs):       # the lights' sum only where it is not split
            if np.ndim(aovs[name]) == 3:
                light = int(name.rpartition("_")[2]) if name != kind else None
                terms.append({"aov": kind, "light": light, "values": np.asarray(aovs[name])[ys, xs]})
    terms.sort(key=lambda term: (term["light"] is not None, term["light"] or 0, TERM_ORDER.index(term["aov"])))
    result = {"points": points, "pixel": np.asarray(image)[ys, xs], "terms": terms,
              "renderer": settings.renderer, "shading": settings.shading}
    if compare and settings.renderer != "pathtrace":
        result["modes"] = {mode: np.asarray(render(scene, packed=packed, shading=mode, progress=False))[ys, xs]
                           for mode in SHADING_MODES}
    return result
