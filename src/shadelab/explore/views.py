"""What the page shows, as pictures: the final image or one term of the model, the three shading
modes side by side with the difference of two of them, each encoded as a PNG.

The final image is ``render(scene)`` itself, and a term is the ``render(scene, aovs=True)`` term
drawn as ``shadelab render --aov`` draws it, so what the page shows is what the command line
writes, pixel for pixel. The rasterizer's visibility buffer of each geometry, camera and size
is kept, so an edit of a material or a light shades it again without rasterizing. (The path
tracer and radiosity refine their pictures over time: ``progressive.py``.)
"""

from typing import NamedTuple

import numpy as np

from ..image import aov_picture, png_bytes
from ..rendering import ray_traced_image, render, visibility
from ..scene.scene import SHADING_MODES
from .state import PER_LIGHT, SPLIT_BY_LIGHT

CLIPPED = np.array([1.0, 0.0, 1.0])    # magenta marks a pixel with a channel above 1
PNG_LEVEL = 1                          # zlib level: the pixels are the same at any level; 1 is fast
KEPT_BUFFERS = 8                       # visibility buffers kept per page
IMAGE_VIEWS = ("image", "clipped")     # the views drawn from the image alone, without the AOVs
RAY_TILE = 16384                       # rays traced between the render thread's other pages' turns


class Frame(NamedTuple):
    """One picture for the page: ``slot`` is "main", a shading mode or "difference"."""

    slot: str
    png: bytes
    width: int
    height: int


def frames(scene, packed, display, preview=False, buffers=None):
    """The Frames of what ``display`` shows; ``preview`` halves the resolution. ``buffers``: a
    page's dict of kept visibility buffers (see ``kept_buffer``)."""
    steps = frame_steps(scene, packed, display, 2 if preview else 1, buffers)
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


def frame_steps(scene, packed, display, scale=1, buffers=None):
    """``frames`` at 1/``scale`` of the resolution, as a generator that yields None between
    its compiled steps (the rasterization, the picture of each shading mode), where the
    caller may stop it, and returns the Frames."""
    settings = scene.render
    width, height = max(1, settings.width // scale), max(1, settings.height // scale)
    modes = SHADING_MODES if display.compare else (None,)
    if settings.renderer == "raytrace":
        traced = yield from _ray_tiles(scene, packed, display, width, height)
        wanted = display.view not in IMAGE_VIEWS
        shown = term_picture(display, *image_and_aovs(ray_traced_image(traced, width, height, settings, wanted),
                                                      wanted), settings.gamma)
        return framed({mode or "main": shown for mode in modes}, display, width, height)
    buffer = None
    if scene.render.renderer == "raster" and buffers is not None:
        buffer = kept_buffer(buffers, packed, width, height)
        yield
    pictures = {}
    for mode in modes:
        pictures[mode or "main"] = picture(scene, packed, display, mode, width, height, buffer)
        yield
    return framed(pictures, display, width, height)


def _ray_tiles(scene, packed, display, width, height):
    """The ray tracer's tiles of ``scene`` at width x height, yielding None after each; returns
    the Traced."""
    from ..trace import trace_tiles

    settings = scene.render
    steps = trace_tiles(packed, width, height, samples=settings.samples, max_depth=settings.max_depth,
                        shadows=settings.casts_shadows(), background=settings.background,
                        aovs=display.view not in IMAGE_VIEWS, bailout=settings.adc_bailout, tile=RAY_TILE)
    while True:
        try:
            next(steps)
        except StopIteration as finished:
            return finished.value
        yield


def image_and_aovs(result, aovs):
    """``render``'s result, asked with ``aovs`` or not, as (image, AOV dict or None)."""
    return result if aovs else (result, None)


def framed(pictures, display, width, height):
    """The Frames of ``pictures`` {slot: (values (H, W, 3), gamma)}, and when ``display``
    compares the shading modes, of the difference of its pair."""
    if display.compare:
        a, b = (np.clip(np.asarray(pictures[mode][0], dtype=np.float64), 0, 1) for mode in display.pair)
        pictures = {**pictures, "difference": (np.abs(a - b) * display.gain, "linear")}
    return [Frame(slot, png(values, gamma), width, height) for slot, (values, gamma) in pictures.items()]


def kept_buffer(buffers, packed, width, height):
    """The visibility buffer of packed's triangles seen from its camera at width x height, from
    ``buffers`` or rasterized into it. Edits replace the arrays they change (never change them
    in place), so the same triangles and camera objects mean the same buffer."""
    key = (id(packed.triangles), id(packed.camera), width, height)
    if key not in buffers:
        if len(buffers) >= KEPT_BUFFERS:
            buffers.clear()
        # the value holds the keyed objects, so that their ids are not reused while it is kept
        buffers[key] = (packed.triangles, packed.camera, visibility(packed, width, height))
    return buffers[key][2]


def picture(scene, packed, display, shading, width, height, buffer=None):
    """(values (H, W, 3) float, gamma) of ``display.view`` rendered with ``shading``."""
    options = dict(packed=packed, shading=shading, width=width, height=height, progress=False, buffer=buffer)
    if display.view in IMAGE_VIEWS:
        return term_picture(display, render(scene, **options), None, scene.render.gamma)
    return term_picture(display, *render(scene, aovs=True, **options), scene.render.gamma)


def term_picture(display, image, aovs, gamma):
    """(values (H, W, 3), gamma) of ``display.view`` from a render's image (H, W, 3) and its
    AOVs (None will do for the IMAGE_VIEWS); a term the AOVs lack shows as black."""
    view = display.view
    if view == "image":
        return image, gamma
    if view == "clipped":
        return np.where(np.any(np.asarray(image) > 1.0, axis=2)[..., None], CLIPPED, np.clip(image, 0, 1)), gamma
    name = view
    if view in PER_LIGHT or (view in SPLIT_BY_LIGHT and display.light is not None):
        name = f"{view}_{display.light or 0}"
    if name not in aovs:        # a term of a light the scene does not have, or the renderer: nothing
        return np.zeros(np.shape(image)), "linear"
    return aov_picture(aovs[name], view), "linear"


def png(values, gamma="linear"):
    """(H, W, 3) float intensities -> PNG bytes, encoded as ``save_image`` encodes them."""
    return png_bytes(values, gamma, PNG_LEVEL)
