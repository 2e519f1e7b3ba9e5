"""The scan-line rasterizer: a visibility buffer, then three shading modes over it (lecture 9.5).

``rasterize`` knows nothing of lighting: it projects, clips at the near plane, culls back faces
of closed objects and fills a z-buffer, giving per pixel the nearest triangle and its
perspective-correct barycentrics. ``flat``, ``gouraud`` and ``phong`` differ only in where they
evaluate the lighting model: face centroids, triangle corners, or every pixel.
"""

from typing import NamedTuple

import numpy as np

from . import kernels
from .shading import FACTORS, shade, term_count
from .surface import surface_arrays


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
    to_clip = camera.world_to_clip(width, height)
    clip = np.ascontiguousarray(packed.triangles @ to_clip[:, :3].T + to_clip[:, 3])
    setup = np.empty((count, 2, kernels.SETUP_SIZE))
    counts = np.zeros(count, np.int64)
    rows = np.zeros((count, 2, 2), np.int64)
    kernels.setup_triangles(clip, ~packed.two_sided, width, height, setup, counts, rows)
    n_bands = -(-height // kernels.BAND_ROWS)
    starts, entries = kernels.bin_rows(counts, rows, n_bands)
    kernels.fill_bands(setup, rows, starts, entries, depth, ids, b1, b2)
    return VisibilityBuffer(ids, b1, b2, depth)


def phong(buffer, packed, camera, split=False, factors=False):
    """Normals interpolated and renormalized, the model evaluated at every covered pixel.

    Returns terms (H*W, T, 3) and factors (H*W, J, FACTORS) or None (see ``shading.shade``)."""
    pixels = buffer.ids.size
    out = np.zeros((pixels, term_count(packed.n_lights) if split else 1, 3))
    fac = np.zeros((pixels if factors else 0, packed.n_lights, FACTORS))
    kernels.shade_pixels(buffer.ids, buffer.b1, buffer.b2, packed.triangles, packed.vertex_normals,
                         packed.face_normals, packed.two_sided, packed.material_ids, packed.materials,
                         packed.ambient, packed.lights, camera.position, camera.basis()[2],
                         camera.orthographic, out, fac)
    return out, (fac if factors else None)


def gouraud(buffer, packed, camera, split=False, factors=False):
    """The model evaluated at each visible triangle's corners with the vertex normals, the
    resulting intensities interpolated (perspective-correct) across the triangle."""
    visible = np.flatnonzero(kernels.visible_triangles(buffer.ids, len(packed.triangles)))
    corner_ids = np.repeat(visible, 3)
    corner_b1 = np.tile([0.0, 1.0, 0.0], len(visible))
    corner_b2 = np.tile([0.0, 0.0, 1.0], len(visible))
    values, shape = _model_values(corner_ids, corner_b1, corner_b2, True, packed, camera, split, factors)
    corners = np.zeros((len(packed.triangles), 3, values.shape[1]))
    corners[visible] = values.reshape(len(visible), 3, -1)
    out = np.zeros((buffer.ids.size, values.shape[1]))
    kernels.interpolate_corners(buffer.ids, buffer.b1, buffer.b2, corners, out)
    return _unflatten(out, shape)


def flat(buffer, packed, camera, split=False, factors=False):
    """One intensity per triangle: the model at its centroid with the face normal."""
    visible = np.flatnonzero(kernels.visible_triangles(buffer.ids, len(packed.triangles)))
    third = np.full(len(visible), 1.0 / 3.0)
    values, shape = _model_values(visible, third, third, False, packed, camera, split, factors)
    faces = np.zeros((len(packed.triangles), values.shape[1]))
    faces[visible] = values
    out = np.zeros((buffer.ids.size, values.shape[1]))
    kernels.gather_faces(buffer.ids, faces, out)
    return _unflatten(out, shape)


SHADERS = {"flat": flat, "gouraud": gouraud, "phong": phong}


def _model_values(ids, b1, b2, smooth, packed, camera, split, factors):
    """The model at hit points, terms and factors flattened side by side into (P, C)."""
    points, normals, views = surface_arrays(ids, b1, b2, packed, camera, smooth)
    terms, fac = shade(points, normals, views, packed.material_ids[ids], packed.materials, packed.ambient,
                       packed.lights, packed.n_lights, split=split, factors=factors)
    parts = [terms.reshape(len(ids), -1)] + ([fac.reshape(len(ids), -1)] if factors else [])
    return np.concatenate(parts, axis=1), (terms.shape[1], fac.shape[1] if factors else None)


def _unflatten(values, shape):
    n_terms, n_lights = shape
    terms = values[:, :n_terms * 3].reshape(-1, n_terms, 3)
    fac = values[:, n_terms * 3:].reshape(-1, n_lights, FACTORS) if n_lights is not None else None
    return np.ascontiguousarray(terms), fac
