"""The scan-line rasterizer: a visibility buffer, then three shading modes over it (lecture 9.5).

``rasterize`` knows nothing of lighting: it projects, clips at the near plane, culls back faces
of closed objects and fills a z-buffer, giving per pixel the nearest triangle and its
perspective-correct barycentrics. ``flat``, ``gouraud`` and ``phong`` differ only in where they
evaluate the lighting model: face centroids, triangle corners, or every pixel.
"""

from typing import NamedTuple

import numpy as np

from . import kernels
from .shading import FACTORS, term_count


class VisibilityBuffer(NamedTuple):
    """Per pixel (H, W): ``ids`` the nearest triangle (int32, -1 where none), ``b1``, ``b2`` its
    perspective-correct barycentrics (b0 = 1 - b1 - b2), ``depth`` its NDC z (inf where none)."""

    ids: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    depth: np.ndarray


def rasterize(packed, camera, width, height):
    """Scan-convert every triangle of ``packed`` into a VisibilityBuffer of height x width."""
    count = len(packed.triangles)
    depth = np.full((height, width), np.inf)
    ids = np.full((height, width), -1, np.int32)
    b1, b2 = np.zeros((height, width)), np.zeros((height, width))
    if count == 0:
        return VisibilityBuffer(ids, b1, b2, depth)
    to_clip, cull = camera.world_to_clip(width, height), ~packed.two_sided
    counts = np.empty(count, np.int64)
    kernels.count_triangles(packed.triangles, to_clip, cull, width, height, counts)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    records = int(offsets[-1])
    setup, owner = np.empty((records, kernels.SETUP_SIZE)), np.empty(records, np.int64)
    rows = np.empty((records, 2), np.int64)
    kernels.setup_triangles(packed.triangles, to_clip, cull, width, height, offsets, setup, owner, rows)
    starts, entries = kernels.bin_rows(rows, -(-height // kernels.BAND_ROWS))
    kernels.fill_bands(setup, owner, rows, starts, entries, depth, ids, b1, b2)
    return VisibilityBuffer(ids, b1, b2, depth)


def phong(buffer, packed, camera, background, split=False, factors=False, vis=None):
    """Normals interpolated and renormalized, the model evaluated at every covered pixel.

    ``vis`` (H*W, K): visibility of each light row per pixel, or None. Returns terms
    (H*W, T, 3) and factors (H*W, J, FACTORS) or None (see ``shading.shade``). Without
    ``split`` the terms are the float32 image, ``background`` where no surface is; with it,
    float64 and zero there."""
    pixels = buffer.ids.size
    out = (np.empty((pixels, term_count(packed.n_lights), 3)) if split
           else np.empty((pixels, 1, 3), np.float32))
    fac = np.zeros((pixels if factors else 0, packed.n_lights, FACTORS))
    kernels.shade_pixels(buffer.ids, buffer.b1, buffer.b2, packed.triangles, packed.vertex_normals,
                         packed.face_normals, packed.two_sided, packed.material_ids, packed.materials,
                         packed.ambient, packed.lights, camera.position, camera.basis()[2],
                         camera.orthographic, _visibility(vis, packed), np.asarray(background, float), out, fac)
    return out, (fac if factors else None)


def gouraud(buffer, packed, camera, background, split=False, factors=False, vis=None):
    """The model evaluated once at each vertex of the visible triangles with its vertex normal
    (lecture 9.5), the resulting intensities interpolated (perspective-correct) across each
    triangle. On a two-sided surface a vertex takes its side from the first visible triangle
    that uses it.

    ``vis`` (U, K): visibility per shaded vertex (see ``sample_points``)."""
    visible, index = kernels.visible_triangles(buffer.ids, len(packed.triangles))
    corner_rows, ids, b1, b2 = kernels.shared_vertices(visible, packed.vertex_ids)
    values, shape = _model_values(ids, b1, b2, True, packed, camera, split, factors, vis)
    out = np.empty((buffer.ids.size, values.shape[1]), np.float64 if split else np.float32)
    kernels.interpolate_corners(buffer.ids, buffer.b1, buffer.b2, index, corner_rows, values,
                                _empty_value(background, split), out)
    return _unflatten(out, shape)


def flat(buffer, packed, camera, background, split=False, factors=False, vis=None):
    """One intensity per triangle: the model at its centroid with the face normal.

    ``vis`` (V, K): visibility per centroid of the visible triangles (see ``sample_points``)."""
    visible, index = kernels.visible_triangles(buffer.ids, len(packed.triangles))
    values, shape = _model_values(*sample_points(buffer, packed, "flat", visible), packed, camera, split,
                                  factors, vis)
    out = np.empty((buffer.ids.size, values.shape[1]), np.float64 if split else np.float32)
    kernels.gather_faces(buffer.ids, index, values, _empty_value(background, split), out)
    return _unflatten(out, shape)


SHADERS = {"flat": flat, "gouraud": gouraud, "phong": phong}


def sample_points(buffer, packed, mode, visible=None):
    """Where shading ``mode`` evaluates the model, as hits (ids, b1, b2) and whether it uses the
    interpolated normals, in the order its ``vis`` takes: every pixel for phong (id -1 where
    empty), the vertices of the visible triangles for gouraud, their centroids for flat.
    ``visible``: the visible triangles, if already known."""
    if mode == "phong":
        return buffer.ids.ravel(), buffer.b1.ravel(), buffer.b2.ravel(), True
    if visible is None:
        visible = kernels.visible_triangles(buffer.ids, len(packed.triangles))[0]
    if mode == "gouraud":
        return (*kernels.shared_vertices(visible, packed.vertex_ids)[1:], True)
    third = np.full(len(visible), 1.0 / 3.0)
    return visible, third, third, False


def _empty_value(background, split):
    """What an empty pixel holds: the background in a summed image, zeros in separate terms."""
    return np.zeros(0) if split else np.asarray(background, dtype=np.float64)


def _visibility(vis, packed):
    return np.ones((0, len(packed.lights))) if vis is None else np.ascontiguousarray(vis, dtype=np.float64)


def _model_values(ids, b1, b2, smooth, packed, camera, split, factors, vis):
    """The model at hits, terms and factors flattened side by side into (P, C)."""
    count = len(ids)
    terms = np.empty((count, term_count(packed.n_lights) if split else 1, 3))
    fac = np.zeros((count if factors else 0, packed.n_lights, FACTORS))
    kernels.shade_samples(ids, b1, b2, smooth, packed.triangles, packed.vertex_normals, packed.face_normals,
                          packed.two_sided, packed.material_ids, packed.materials, packed.ambient, packed.lights,
                          camera.position, camera.basis()[2], camera.orthographic, _visibility(vis, packed),
                          terms, fac)
    values = np.concatenate([terms.reshape(count, -1), fac.reshape(count, -1)], axis=1) if factors \
        else terms.reshape(count, -1)
    return values, (terms.shape[1], packed.n_lights if factors else None)


def _unflatten(values, shape):
    n_terms, n_lights = shape
    terms = values[:, :n_terms * 3].reshape(-1, n_terms, 3)
    fac = values[:, n_terms * 3:].reshape(len(values), n_lights, FACTORS) if n_lights is not None else None
    return terms, fac
