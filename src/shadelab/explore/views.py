"""What the page shows, as pictures: the final image or one term of the model, the three shading
modes side by side with the difference of two of them, at the size the page has for them, and
when nothing changes, antialiased.

The final image is ``render(scene)`` itself, and a term is the ``render(scene, aovs=True)`` term
drawn as ``shadelab render --aov`` draws it, so what the page shows is what the command line
writes, pixel for pixel, for the scene at the size shown (``shown_scene``: the largest with the
scene's aspect that fits the page's viewport). The rasterizer's visibility buffer of each
geometry, camera and size is kept, and with it the last image shaded on it in each mode, so an
edit of a material shades again only the pixels of that material (the modes' ``pixels``), an
edit of the lights or Ia shades the kept buffer again, and the shadow rays' visibility is kept
while the lights and the materials' kt stay as they are; only a camera or geometry edit
rasterizes again.

Frames are encoded as PNG (``png``, the exact pixels), or where a better frame replaces them
soon (a preview, a first smaller frame, a frame while the hand moves) as JPEG, which takes a
fraction of the time (``encode_frame``). The antialiased frames (``antialiased_steps``) are the
mean, in linear intensities before the encoding, of renders whose cameras are turned by a
fraction of a pixel: AA_SAMPLES positions on a stratified grid within each pixel; the ray
tracer's comes from its own jittered samples. (The path tracer and radiosity refine their
pictures over time: ``progressive.py``.)
"""

import dataclasses
import io
import math
import struct
import zlib
from typing import NamedTuple

import numpy as np

from .. import packed as pk
from ..image import aov_picture, encode
from ..raster import SHADERS, sample_points
from ..raster.shadows import visibility_at
from ..rendering import ray_traced_image, render, visibility
from ..scene.scene import SHADING_MODES
from ..vec import unit
from .caps import CAPS
from .display import PER_LIGHT, SPLIT_BY_LIGHT

CLIPPED = np.array([1.0, 0.0, 1.0])    # magenta marks a pixel with a channel above 1
PNG_LEVEL = 1                          # zlib level of the frames' PNGs (any level: the same pixels; 1 is fast)
JPEG_QUALITY = 90                      # of the frames a better one replaces soon (no chroma subsampling)
KEPT_BYTES = 1 << 28                   # of the visibility buffers and images a page keeps (256 MB)
IMAGE_VIEWS = ("image", "clipped")     # the views drawn from the image alone, without the AOVs
RAY_TILE = 16384                       # rays traced between the render thread's other pages' turns
GRID = 4                               # the antialiased frames' samples: a GRID x GRID grid in each pixel ...
AA_SAMPLES = (4, 16)                   # ... shown after the first 4 (one per row and column), then all 16
ROTATED_GRID = ((0, 1), (1, 3), (2, 0), (3, 2))     # those 4, (column, row) cells of the grid
RAY_SAMPLES = 4                        # the ray tracer's samples per pixel in its antialiased frame, at least


class Frame(NamedTuple):
    """One picture for the page: ``slot`` is "main", a shading mode or "difference";
    ``values`` (H, W, 3) the intensities encoded with ``gamma``; ``antialias`` the samples per
    pixel averaged (1: none)."""

    slot: str
    values: np.ndarray
    gamma: str
    width: int
    height: int
    antialias: int = 1

    @property
    def png(self):
        """The PNG file of the frame, encoded as ``save_image`` encodes it."""
        return png(self.values, self.gamma)


def shown_scene(scene, display):
    """``scene`` at the size the page shows it: the largest width x height with the scene's
    aspect within ``display.viewport`` (device pixels) and CAPS; the scene itself where the
    display has no viewport (or the size is already that)."""
    if display.viewport is None:
        return scene
    settings = scene.render
    limits = (min(display.viewport[0], CAPS["width"]), min(display.viewport[1], CAPS["height"]))
    scale = min(limits[0] / settings.width, limits[1] / settings.height)
    width, height = (max(1, min(limit, round(side * scale))) for limit, side in zip(limits, (settings.width,
                                                                                             settings.height)))
    if (width, height) == (settings.width, settings.height):
        return scene
    return dataclasses.replace(scene, render=dataclasses.replace(settings, width=width, height=height))


def frames(scene, packed, display, preview=False, buffers=None):
    """The Frames of what ``display`` shows; ``preview`` halves the resolution. ``buffers``: a
    page's dict of kept visibility buffers and images (see ``kept_buffer``)."""
    return finished(frame_steps(scene, packed, display, 2 if preview else 1, buffers))


def frame_steps(scene, packed, display, scale=1, buffers=None):
    """``frames`` at 1/``scale`` of the resolution, as a generator that yields None between
    its compiled steps (the rasterization, the picture of each shading mode, the ray tracer's
    tiles), where the caller may stop it, and returns the Frames."""
    settings = scene.render
    width, height = max(1, settings.width // scale), max(1, settings.height // scale)
    modes = SHADING_MODES if display.compare else (None,)
    if settings.renderer == "raytrace":
        shown = yield from _ray_traced_picture(scene, packed, display, width, height, settings.samples)
        return framed({mode or "main": shown for mode in modes}, display, width, height)
    buffer = None
    if settings.renderer == "raster" and buffers is not None:
        buffer = kept_buffer(buffers, packed, width, height)
        yield
    pictures = {}
    for mode in modes:
        pictures[mode or "main"] = picture(scene, packed, display, mode, width, height, buffer, buffers)
        yield
    return framed(pictures, display, width, height)


def antialiases(scene):
    """Whether ``antialiased_steps`` has frames for ``scene``: for the rasterizer, and for the
    ray tracer with fewer than RAY_SAMPLES samples per pixel."""
    settings = scene.render
    return settings.renderer == "raster" or (settings.renderer == "raytrace" and settings.samples < RAY_SAMPLES)


def antialiased_steps(scene, packed, display):
    """The antialiased frames of what ``display`` shows (see the module), as a generator: it
    yields None between its compiled steps, where the caller may stop it, and a list of Frames
    (their ``antialias`` the samples per pixel) once a picture is ready: for the rasterizer
    after AA_SAMPLES[0] and AA_SAMPLES[1] samples, for the ray tracer once, with RAY_SAMPLES
    samples. Nothing for the other renderers (``antialiases``)."""
    if not antialiases(scene):
        return
    settings = scene.render
    width, height = settings.width, settings.height
    modes = SHADING_MODES if display.compare else (None,)
    if settings.renderer == "raytrace":
        shown = yield from _ray_traced_picture(scene, packed, display, width, height, RAY_SAMPLES)
        yield framed({mode or "main": shown for mode in modes}, display, width, height, RAY_SAMPLES)
        return
    sums, gammas = {}, {}
    for count, (dx, dy) in enumerate(sample_offsets(), 1):
        camera = sample_camera(scene.camera, width, height, dx, dy)
        moved = packed.with_camera(camera)
        buffer = visibility(moved, width, height)
        yield
        for mode in modes:
            slot = mode or "main"
            values, gammas[slot] = picture(scene, moved, display, mode, width, height, buffer)
            sums[slot] = sums[slot] + values if slot in sums else np.asarray(values, dtype=np.float64)
            yield
        if count in AA_SAMPLES:
            yield framed({slot: (total / count, gammas[slot]) for slot, total in sums.items()}, display, width,
                         height, count)


def sample_offsets():
    """The antialiased frames' positions in a pixel, (dx, dy) from its centre in pixels, on the
    GRID x GRID grid of cell centres: first one per row and column (a rotated grid, centred),
    then the others, row by row. Every prefix of AA_SAMPLES positions has its mean at the centre."""
    cells = list(ROTATED_GRID)
    cells += [(column, row) for row in range(GRID) for column in range(GRID) if (column, row) not in cells]
    return [((column + 0.5) / GRID - 0.5, (row + 0.5) / GRID - 0.5) for column, row in cells]


def sample_camera(camera, width, height, dx, dy):
    """``camera`` turned (perspective) or moved (orthographic) so that the centre of each pixel
    of its width x height picture sees what the point (dx, dy) pixels right of and below that
    centre sees in ``camera``'s (exactly at the middle of the picture, and for an orthographic
    camera everywhere)."""
    right, up, forward = camera.basis()
    if camera.orthographic:
        step = camera.ortho_height / height
        shift = dx * step * right - dy * step * up
        return dataclasses.replace(camera, position=camera.position + shift, look_at=camera.look_at + shift)
    step = 2 * math.tan(math.radians(camera.fov) / 2) / height      # a pixel, at unit distance
    distance = np.linalg.norm(camera.look_at - camera.position)
    turned = unit(forward + dx * step * right - dy * step * up)
    return dataclasses.replace(camera, look_at=camera.position + distance * turned)


def _ray_traced_picture(scene, packed, display, width, height, samples):
    """(values, gamma) of ``display.view`` ray traced with ``samples`` rays per pixel, in tiles,
    yielding None after each."""
    from ..trace import trace_tiles

    settings = scene.render
    wanted = display.view not in IMAGE_VIEWS
    traced = yield from quieted(trace_tiles(packed, width, height, samples=samples, max_depth=settings.max_depth,
                                            shadows=settings.casts_shadows(), background=settings.background,
                                            aovs=wanted, bailout=settings.adc_bailout, tile=RAY_TILE))
    return term_picture(display, *image_and_aovs(ray_traced_image(traced, width, height, settings, wanted), wanted),
                        settings.gamma)


def image_and_aovs(result, aovs):
    """``render``'s result, asked with ``aovs`` or not, as (image, AOV dict or None)."""
    return result if aovs else (result, None)


def framed(pictures, display, width, height, antialias=1):
    """The Frames of ``pictures`` {slot: (values (H, W, 3), gamma)}, and when ``display``
    compares the shading modes, of the difference of its pair."""
    if display.compare:
        a, b = (np.clip(np.asarray(pictures[mode][0], dtype=np.float64), 0, 1) for mode in display.pair)
        pictures = {**pictures, "difference": (np.abs(a - b) * display.gain, "linear")}
    return [Frame(slot, values, gamma, width, height, antialias) for slot, (values, gamma) in pictures.items()]


class _Shaded(NamedTuple):
    """The image last shaded on a kept buffer in one mode: (H*W, 3) float32, of ``packed``
    with ``background``, and ``vis``, the shadow rays' visibility it used (or None)."""

    buffer: object
    packed: object
    background: np.ndarray
    vis: np.ndarray
    image: np.ndarray


def kept_buffer(buffers, packed, width, height):
    """The visibility buffer of packed's triangles seen from its camera at width x height, from
    ``buffers`` or rasterized into it. Edits replace the arrays they change (never change them
    in place), so the same triangles and camera objects mean the same buffer."""
    key = ("visibility", id(packed.triangles), id(packed.camera), width, height)
    if key not in buffers:
        # the value holds the keyed objects, so that their ids are not reused while it is kept
        buffer = visibility(packed, width, height)
        _keep(buffers, key, (packed.triangles, packed.camera, buffer), buffer)
    return _used(buffers, key)[2]


def shaded_image(scene, packed, mode, buffer, buffers):
    """``render(scene, packed=packed, shading=mode, buffer=buffer)``, (H, W, 3) float32, from
    the image ``buffers`` keeps of this buffer and mode: the same where no material, light,
    Ia or background changed; the pixels of the changed materials shaded again (Phong) or the
    buffer shaded again (the other modes, and after an edit of a light, Ia or the background),
    with the kept visibility of the shadow rays while the lights and the kt are as they were."""
    settings = scene.render
    height, width = buffer.ids.shape
    key = ("shaded", mode, width, height)
    kept = buffers.get(key)
    if kept is not None and (kept.buffer is not buffer or kept.packed.material_ids is not packed.material_ids):
        kept = None
    shadows = settings.casts_shadows() and len(packed.lights) > 0
    # the shadow rays' visibility depends on the lights and on each material's kt (what it lets through)
    lights_kept = (kept is not None and (kept.vis is not None) == shadows and np.array_equal(kept.packed.lights,
                                                                                             packed.lights)
                   and np.array_equal(kept.packed.materials[:, pk.KT], packed.materials[:, pk.KT]))
    if lights_kept:
        vis = kept.vis
    elif shadows:
        vis = visibility_at(packed, *sample_points(buffer, packed, mode), quiet=True)
    else:
        vis = None
    background = np.asarray(settings.background, dtype=np.float64)
    image = None
    if lights_kept and np.array_equal(kept.packed.ambient, packed.ambient) and np.array_equal(kept.background,
                                                                                              background):
        changed = np.flatnonzero(np.any(kept.packed.materials != packed.materials, axis=1))
        if not len(changed):
            image = kept.image
        elif mode == "phong":
            pixels, covered = material_pixels(buffers, buffer, packed, changed)
            if 2 * len(pixels) <= covered:      # else shading them all is faster than picking them out
                image = kept.image.copy()
                image[pixels] = SHADERS[mode](buffer, packed, background, vis=None if vis is None else vis[pixels],
                                              pixels=pixels)[0][:, 0]
    if image is None:
        image = SHADERS[mode](buffer, packed, background, vis=vis)[0][:, 0]
    _keep(buffers, key, _Shaded(buffer, packed, background, vis, image), (vis, image))
    return image.reshape(height, width, 3)


def material_pixels(buffers, buffer, packed, rows):
    """(pixels, covered): the pixels (flat indices, ascending for each row) of ``buffer`` whose
    triangle has one of the materials ``packed.materials[rows]``, and how many pixels any
    triangle covers, from the buffer's pixels sorted by material, kept in ``buffers``."""
    key = ("materials", id(buffer))
    if key not in buffers:
        ids = buffer.ids.reshape(-1)
        materials = np.where(ids >= 0, packed.material_ids[np.maximum(ids, 0)], -1)
        order = np.argsort(materials, kind="stable")
        starts = np.searchsorted(materials[order], np.arange(len(packed.materials) + 1))
        _keep(buffers, key, (buffer, order, starts), (order, starts))
    _, order, starts = _used(buffers, key)
    return np.concatenate([order[starts[row]:starts[row + 1]] for row in rows]), len(order) - starts[0]


def _keep(buffers, key, value, arrays):
    """Keep ``value`` under ``key``, ``arrays`` the arrays it holds of its own, dropping the
    least recently used values until the arrays of those kept take at most KEPT_BYTES."""
    size = sum(0 if array is None else array.nbytes for array in arrays)
    sizes = buffers.setdefault("bytes", {})
    buffers.pop(key, None)
    sizes.pop(key, None)
    while sizes and sum(sizes.values()) + size > KEPT_BYTES:
        oldest = next(iter(sizes))
        del sizes[oldest], buffers[oldest]
    buffers[key], sizes[key] = value, size


def _used(buffers, key):
    """The value kept under ``key``, now the most recently used."""
    sizes = buffers["bytes"]
    sizes[key] = sizes.pop(key)
    return buffers[key]


def picture(scene, packed, display, shading, width, height, buffer=None, buffers=None):
    """(values (H, W, 3) float, gamma) of ``display.view`` rendered with ``shading``;
    ``buffers``: the page's kept buffers and images, from which an image view of the
    rasterizer's ``buffer`` is shaded again (``shaded_image``)."""
    if display.view in IMAGE_VIEWS and buffer is not None and buffers is not None:
        mode = shading or scene.render.shading
        return term_picture(display, shaded_image(scene, packed, mode, buffer, buffers), None, scene.render.gamma)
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
    """(H, W, 3) float intensities -> PNG bytes of the pixels ``save_image`` writes (``encode``):
    each row with PNG's Sub filter (a byte less the one of the pixel to its left), deflated at
    PNG_LEVEL with zlib's run-length strategy, in about a third of Pillow's time."""
    pixels = encode(values, gamma)
    height, width, _ = pixels.shape
    rows = pixels.reshape(height, 3 * width)
    filtered = np.empty((height, 3 * width + 1), np.uint8)
    filtered[:, 0] = 1                                  # the row's filter: Sub
    filtered[:, 1:4] = rows[:, :3]
    np.subtract(rows[:, 3:], rows[:, :-3], out=filtered[:, 4:])
    deflate = zlib.compressobj(PNG_LEVEL, zlib.DEFLATED, zlib.MAX_WBITS, 8, zlib.Z_RLE)
    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)     # 8 bits, RGB, no interlace
    data = deflate.compress(filtered) + deflate.flush()
    return b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", header) + _chunk(b"IDAT", data) + _chunk(b"IEND", b"")


def _chunk(kind, data):
    """A PNG chunk: its length, kind, data and CRC."""
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def encode_frame(frame, lossy=False):
    """(bytes, format) of a Frame for the page: its PNG ("png"), or with ``lossy`` (a frame
    that a better one replaces soon) a JPEG of the same pixels at JPEG_QUALITY ("jpeg")."""
    if not lossy:
        return frame.png, "png"
    from PIL import Image as PILImage

    out = io.BytesIO()
    PILImage.fromarray(encode(frame.values, frame.gamma), "RGB").save(out, format="JPEG", quality=JPEG_QUALITY,
                                                                       subsampling=0)
    return out.getvalue(), "jpeg"


def finished(steps):
    """What the generator ``steps`` returns, run to its end."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value


def quieted(steps):
    """The generator ``steps`` yielding None for each of its values; returns what it returns."""
    while True:
        try:
            next(steps)
        except StopIteration as done:
            return done.value
        yield
