"""One render split into tiles rendered at once and put back together, bit for bit the image
``render`` gives whole::

    image = shadelab.scale.tiles.render_tiled(scene, 16)          # as render(scene)

A tile is a band of whole rows, rendered by ``render(scene, rows=...)``: the tracers trace
only its pixels, each with the random numbers of its own pixel (the path tracer) or of the
whole image's tiles (the ray tracer's jitter); the rasterizer fills the whole frame's
visibility buffer (a small part of a frame's work) and shades only the band's pixels, every
Gouraud vertex on the triangle the whole frame takes it from. Two renders are not split:
radiosity, whose solution is one system over every patch of the scene, and a denoised image,
which the denoiser filters whole; each is rendered as one tile, with a warning saying so.
"""

import dataclasses
import warnings

import numpy as np

from ..rendering.budget import check
from ..image import Image
from ..progress import progress_bar
from ..scene.fields import SceneError, integer
from ..scene.scene import MAX_SIZE
from . import jobs
from .cluster import Lost, connect, results
from .sweep import in_file, opened

SETTINGS = ("shading", "width", "height", "renderer", "samples", "max_depth", "shadows", "denoise")


def render_tiled(scene, tiles, *, aovs=False, client=None, workers=None, scheduler=None, progress=True,
                 max_memory=None, **settings):
    """``render(scene, aovs=aovs, max_memory=max_memory, **settings)`` (``settings`` among
    SETTINGS) as ``tiles`` bands of rows, rendered where ``client``, ``workers`` and
    ``scheduler`` say (``cluster.connect``: by default in this process) and stacked: the same
    Image (and AOVs), bit for bit. ``progress`` False: no progress bar."""
    scene, _, source = opened(scene)
    tiles = integer(tiles, "tiles", 1, MAX_SIZE)
    unknown = set(settings) - set(SETTINGS)
    if unknown:
        raise TypeError(f"render_tiled() got an unexpected keyword argument {sorted(unknown)[0]!r}")
    try:
        scene = dataclasses.replace(scene, render=dataclasses.replace(
            scene.render, **{key: value for key, value in settings.items() if value is not None}))
        check(scene, scene.render.renderer, scene.render.width, scene.render.height, aovs or scene.render.denoise,
              max_memory)
    except SceneError as error:
        raise in_file(error, source) from None
    height = scene.render.height
    whole = ("radiosity solves the whole scene at once" if scene.render.renderer == "radiosity" else
             "the denoiser filters the whole image at once" if scene.render.denoise else None)
    if whole and tiles > 1:
        warnings.warn(f"{whole}: the image is rendered whole, not in {tiles} tiles", RuntimeWarning, stacklevel=2)
    count = 1 if whole else min(tiles, height)
    bounds = [k * height // count for k in range(count + 1)]
    bands = [None] if whole else list(zip(bounds[:-1], bounds[1:]))
    options = {"aovs": aovs, "max_memory": max_memory}
    parts, seen = [None] * len(bands), set()
    with connect(client, workers, scheduler, announce=progress) as cluster:
        if cluster is None:
            base = jobs.Base(scene)
            function, items = jobs.band, [(base, rows, options) for rows in bands]
        else:
            job = jobs.job_of(scene)
            function, items = jobs.render_band, [(job, rows, options) for rows in bands]
        with progress_bar(len(bands), "tiles", unit="tile", quiet=not progress) as bar:
            try:
                for index, rendered in results(cluster, function, items):
                    jobs.warn_once(rendered, seen)
                    parts[index] = rendered.data
                    bar.update(1)
            except Lost as lost:
                done = sum(part is not None for part in parts)
                raise SceneError(f"{lost}: {done} of {len(bands)} tiles had come back", "scheduler") from None
    if not aovs:
        return Image(np.concatenate(parts), scene.render.gamma)
    image = Image(np.concatenate([part[0] for part in parts]), scene.render.gamma)
    return image, {name: np.concatenate([part[1][name] for part in parts]) for name in parts[0][1]}
