"""Showing a radiosity solution: the camera's view rasterized, the patches' inter-reflected
light spread over their pixels, and the lights' direct terms computed per pixel (the classical
two-pass method: the smooth, view-independent inter-reflection from radiosity, the direct light
with its sharp shadows and the view-dependent highlight from the lights).

    gouraud  (the default) each vertex takes the area-weighted mean of the values of the
             patches that share it (patches.py says which do), interpolated across each patch
             with the pixel's perspective-correct barycentrics (``raster.modes.interpolate_corners``)
    flat     every pixel of a patch takes the patch's own values (``raster.modes.gather_faces``)
    phong    as gouraud: radiosity has no normal to interpolate

The lights' direct diffuse and specular terms are ``raster.modes.phong`` on the patches with
the materials' diffuse and specular terms alone (``model.only``, and Ia = 0), shadowed by
``raster.shadows.visibility_at`` with ``shadows``, in every display mode. The image is split
in four parts that sum to it where a surface is: intrinsic (ki Od, from the patches), diffuse
(the lights' direct diffuse term, per pixel), ambient (B - E from the patches: what arrived by
inter-reflection, the environment's Ia included; once every emitting patch has shot, the
emitters' first bounce in it comes per pixel, ``direct.py``) and specular (per pixel).
"""

from typing import NamedTuple

import numpy as np

from .. import packed as pk
from ..raster import rasterize
from ..model import TERM, only, surface_arrays, term_slot
from ..raster.modes import gather_faces, interpolate_corners, phong
from .direct import MAX_EMITTERS, emitter_direct, emitters, patch_share
from .solve import opaque

PARTS = ("intrinsic", "diffuse", "ambient", "specular")    # the parts of a Display that sum to its color


class Display(NamedTuple):
    """color, intrinsic, diffuse, ambient, specular : (H*W, 3) float32 (row by row; color the
    background where no surface is, the parts 0 there); buffer : the VisibilityBuffer of the
    patches (patch t is triangle t of ``Patches.packed``); direct : (H*W, 9) float64, the
    lights' direct diffuse and specular terms (``direct_terms``) and the emitters' direct light
    (``direct.py``, part of ambient; NaN until every emitting patch has shot)."""

    color: np.ndarray
    intrinsic: np.ndarray
    diffuse: np.ndarray
    ambient: np.ndarray
    specular: np.ndarray
    buffer: object
    direct: np.ndarray


def display(packed, patches, solution, width, height, shading="gouraud", shadows=True, background=(0.0, 0.0, 0.0),
            buffer=None, direct=None, quiet=True, geometry=None):
    """The Display of ``solution`` on ``patches`` (of ``packed``) at width x height, seen
    from packed.camera. ``buffer`` and ``direct`` reuse an earlier Display's (same patches,
    camera and size; for ``direct`` also the same lights and materials), as when the solution
    has only taken more shots. ``geometry``: the opaque ``trace.Geometry`` of packed's
    triangles for the emitters' shadow rays (built when needed and None)."""
    scene = patches.packed(packed)
    if buffer is None:
        buffer = rasterize(scene, width, height)
    n = len(patches.areas)
    triangles, radiance, emitting = emitters(patches, solution)
    # the emitters' light per pixel once every emitting patch has shot its own (until then, that of the patches)
    two_pass = (0 < len(triangles) <= MAX_EMITTERS
                and np.all(solution.shot[emitting].sum(axis=1) >= solution.source[emitting].sum(axis=1)))
    first_bounce = patch_share(solution.form_factors, solution, emitting) if two_pass else 0.0
    values = np.ascontiguousarray(np.concatenate([solution.intrinsic, solution.B - solution.E - first_bounce],
                                                 axis=1), dtype=np.float64)                 # (n, 6)
    out = np.empty((buffer.ids.size, values.shape[1]))
    empty = np.zeros(values.shape[1])
    if shading == "flat":
        gather_faces(buffer.ids, np.arange(n, dtype=np.int32), values, empty, out)
    else:
        interpolate_corners(buffer.ids, buffer.b1, buffer.b2, np.arange(n, dtype=np.int32),
                            patches.vertex_ids.astype(np.int32), vertex_means(patches, values), empty, out)
    intrinsic, ambient = out[:, 0:3], out[:, 3:6]
    if direct is None:
        direct = np.concatenate([direct_terms(scene, buffer, shadows, quiet), np.full((buffer.ids.size, 3), np.nan)],
                                axis=1)
    if two_pass and np.isnan(direct[:, 6]).any():        # not yet computed
        direct = direct.copy()
        direct[:, 6:9] = emitters_at_pixels(packed, patches, solution, buffer, triangles, radiance, geometry)
    diffuse, highlight = direct[:, 0:3], direct[:, 3:6]
    if two_pass:
        ambient = ambient + direct[:, 6:9]
    color = intrinsic + diffuse + ambient + highlight
    color[buffer.ids.reshape(-1) < 0] = background
    return Display(*(np.asarray(part, dtype=np.float32) for part in (color, intrinsic, diffuse, ambient, highlight)),
                   buffer, direct)


def emitters_at_pixels(packed, patches, solution, buffer, triangles, radiance, geometry=None):
    """(H*W, 3): the emitting triangles' direct light at every covered pixel (``direct``)."""
    ids = buffer.ids.reshape(-1)
    covered = np.flatnonzero(ids >= 0)
    out = np.zeros((ids.size, 3))
    if len(covered) == 0:
        return out
    if geometry is None:
        from ..trace.geometry import Geometry

        geometry = Geometry(opaque(packed))
    points, _, _ = surface_arrays(ids[covered], buffer.b1.reshape(-1)[covered], buffer.b2.reshape(-1)[covered],
                                  patches.packed(packed), smooth=False)
    patch = ids[covered]
    out[covered] = emitter_direct(points, patches.normals[patch], solution.rho[patch], packed.triangles[triangles],
                                  radiance, packed.face_normals[triangles], geometry, patches.diagonal)
    return out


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


def direct_terms(scene, buffer, shadows=True, quiet=True):
    """(H*W, 6) float64: the lights' direct diffuse (columns 0..2) and specular (3..5) terms,
    summed over the lights, at every covered pixel of ``buffer`` (``scene``: the patches as a
    packing), 0 elsewhere."""
    pixels = buffer.ids.size
    used = np.unique(scene.material_ids)
    if not len(scene.lights) or not np.any(scene.materials[used][:, [pk.KD, pk.KS]] > 0.0):
        return np.zeros((pixels, 6))
    highlight = scene._replace(materials=only(scene.materials, "diffuse", "specular"), ambient=np.zeros(3))
    vis = None
    if shadows:
        from ..raster.shadows import visibility_at

        vis = visibility_at(highlight, buffer.ids.reshape(-1), buffer.b1.reshape(-1), buffer.b2.reshape(-1), True,
                            quiet=quiet)
    terms, _ = phong(buffer, highlight, np.zeros(3), split=True, vis=vis)
    out = np.zeros((pixels, 6))
    for j in range(scene.n_lights):
        out[:, 0:3] += terms[:, term_slot(TERM["diffuse"], j)]
        out[:, 3:6] += terms[:, term_slot(TERM["specular"], j)]
    return out
