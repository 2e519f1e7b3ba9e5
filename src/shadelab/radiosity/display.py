"""Showing a radiosity solution: the camera's view rasterized, the patches' radiosities spread
over their pixels, and the lecture's specular term added per pixel (the classical two-pass
method: view-independent diffuse light from radiosity, the view-dependent highlight from the
lights).

    gouraud  (the default) each vertex takes the area-weighted mean of the radiosities of the
             patches that share it, interpolated across each patch with the pixel's
             perspective-correct barycentrics (``raster.modes.interpolate_corners``)
    flat     every pixel of a patch takes the patch's own B (``raster.modes.gather_faces``)
    phong    as gouraud: radiosity has no normal to interpolate

The specular term is ``raster.modes.phong`` on the patches with a copy of the materials
without ki, ka and kd (and Ia = 0), shadowed by ``raster.shadows.visibility_at`` with
``shadows``. The image is split in four parts that sum to it where a surface is: intrinsic
(ki Od), diffuse (the lights' direct diffuse term, part of E), ambient (B - E: what arrived
by inter-reflection, the environment's Ia included) and specular.
"""

from typing import NamedTuple

import numpy as np

from .. import packed as pk
from ..raster import rasterize
from ..raster.modes import gather_faces, interpolate_corners, phong

PARTS = ("intrinsic", "diffuse", "ambient", "specular")    # the parts of a Display that sum to its color


class Display(NamedTuple):
    """color, intrinsic, diffuse, ambient, specular : (H*W, 3) float32 (row by row; color the
    background where no surface is, the parts 0 there); buffer : the VisibilityBuffer of the
    patches (patch t is triangle t of ``Patches.packed``)."""

    color: np.ndarray
    intrinsic: np.ndarray
    diffuse: np.ndarray
    ambient: np.ndarray
    specular: np.ndarray
    buffer: object


def display(packed, patches, solution, width, height, shading="gouraud", shadows=True, background=(0.0, 0.0, 0.0),
            buffer=None, specular=None, quiet=True):
    """The Display of ``solution`` on ``patches`` (of ``packed``) at width x height, seen
    from packed.camera. ``buffer`` and ``specular`` reuse an earlier Display's (same patches,
    camera and size; for the specular term also the same lights and materials), as when the
    solution has only taken more shots."""
    scene = patches.packed(packed)
    if buffer is None:
        buffer = rasterize(scene, width, height)
    n = len(patches.areas)
    values = np.ascontiguousarray(np.concatenate([solution.intrinsic, solution.direct, solution.B - solution.E],
                                                 axis=1), dtype=np.float64)               # (n, 9)
    out = np.empty((buffer.ids.size, values.shape[1]))
    empty = np.zeros(values.shape[1])
    if shading == "flat":
        gather_faces(buffer.ids, np.arange(n, dtype=np.int32), values, empty, out)
    else:
        interpolate_corners(buffer.ids, buffer.b1, buffer.b2, np.arange(n, dtype=np.int32),
                            patches.vertex_ids.astype(np.int32), vertex_means(patches, values), empty, out)
    intrinsic, diffuse, ambient = out[:, 0:3], out[:, 3:6], out[:, 6:9]
    if specular is None:
        specular = specular_term(scene, buffer, shadows, quiet)
    color = intrinsic + diffuse + ambient + specular
    color[buffer.ids.reshape(-1) < 0] = background
    return Display(*(np.asarray(part, dtype=np.float32) for part in (color, intrinsic, diffuse, ambient, specular)),
                   buffer)


def vertex_means(patches, values):
    """(U, C): at each shared vertex, the area-weighted mean of the values (n, C) of the
    patches using it."""
    ids = patches.vertex_ids.reshape(-1)
    weights = np.repeat(patches.areas, 3)
    total = np.bincount(ids, weights, minlength=patches.n_vertices)
    means = np.empty((patches.n_vertices, values.shape[1]))
    for c in range(values.shape[1]):
        means[:, c] = np.bincount(ids, weights * np.repeat(values[:, c], 3), minlength=patches.n_vertices)
    return np.ascontiguousarray(means / np.maximum(total, 1e-300)[:, None])


def specular_term(scene, buffer, shadows=True, quiet=True):
    """(H*W, 3) float64: the lights' specular term at every covered pixel of ``buffer``
    (``scene``: the patches as a packing), 0 elsewhere and where no material has ks."""
    pixels = buffer.ids.size
    used = np.unique(scene.material_ids)
    if not len(scene.lights) or not np.any(scene.materials[used, pk.KS] > 0.0):
        return np.zeros((pixels, 3))
    materials = scene.materials.copy()
    materials[:, [pk.KI, pk.KA, pk.KD, pk.KR, pk.KT]] = 0.0
    highlight = scene._replace(materials=materials, ambient=np.zeros(3))
    vis = None
    if shadows:
        from ..raster.shadows import visibility_at

        vis = visibility_at(highlight, buffer.ids.reshape(-1), buffer.b1.reshape(-1), buffer.b2.reshape(-1), True,
                            quiet=quiet)
    terms, _ = phong(buffer, highlight, np.zeros(3), vis=vis)
    return terms[:, 0].astype(np.float64)
