"""Patches: the scene's triangles split into the small flat elements radiosity is solved on.

Every triangle of a packing for "radiosity" (triangles only) is split uniformly into k^2
sub-triangles, k = ceil(longest side / patch_size), so that no patch side exceeds
``patch_size`` (default: 1/32 of the diagonal of the scene's bounding box). The corners of the
lattice are b0 v0 + b1 v1 + b2 v2 with (b1, b2) = (a / k, b / k); the sub-triangles are the
upright (a, b), (a + 1, b), (a, b + 1) and the inverted (a + 1, b), (a + 1, b + 1), (a, b + 1),
wound as their triangle, all of its area / k^2.

Corners at one position, rounded to a grid of GRID times the diagonal, are made one
(``snapped``: an edge's lattice computed from either triangle beside it differs by a few
ulps). A patch keeps its triangle's face normal (the radiosity is solved on flat patches) and,
for display, its corners' interpolated vertex normals. Corners are numbered across the scene
for Gouraud display: corners at one position with one vertex normal and one material share a
number, so a box's corners are not shared across its faces, nor a red wall's with the white
floor it meets.
"""

import math
from typing import NamedTuple

import numpy as np

from ..scene.fields import SceneError

MAX_PATCHES = 32768      # 4 GiB of float32 form factors
DEFAULT_DIVISIONS = 32   # the default patch size is the scene's diagonal / this
GRID = 1e-7              # corners closer than this fraction of the diagonal are one vertex
NORMAL_GRID = 1e-4       # vertex normals closer than this are one


class Patches(NamedTuple):
    """n patches (world space).

    corners : (n, 3, 3) float64, wound as their triangle; centers : (n, 3) centroids;
    normals : (n, 3) unit face normals; areas : (n,); source : (n,) int64, the packed triangle
    each patch comes from; two_sided : (n,) bool, patches of open surfaces; vertex_normals :
    (n, 3, 3) unit normals at the corners; vertex_ids : (n, 3) int64, the corners numbered
    across patches (see the module); n_vertices : how many numbers; size : the patch size
    used; diagonal : the scene's.
    """

    corners: np.ndarray
    centers: np.ndarray
    normals: np.ndarray
    areas: np.ndarray
    source: np.ndarray
    two_sided: np.ndarray
    vertex_normals: np.ndarray
    vertex_ids: np.ndarray
    n_vertices: int
    size: float
    diagonal: float

    def packed(self, packed):
        """``packed`` (the packing split) with the patches as its triangles, for the
        rasterizer and the shading model: patch t is triangle t."""
        return packed._replace(
            triangles=self.corners, vertex_normals=self.vertex_normals, face_normals=self.normals,
            material_ids=np.ascontiguousarray(packed.material_ids[self.source]),
            two_sided=self.two_sided, vertex_ids=self.vertex_ids)


def divisions(packed, patch_size=None):
    """(T,) int64: k of each triangle of ``packed``, 0 for a degenerate one, and the
    (patch size, scene diagonal) used; refuses more than MAX_PATCHES patches in all."""
    triangles = packed.triangles
    if len(triangles) == 0:
        return np.zeros(0, np.int64), patch_size or 0.0, 0.0
    corners = triangles.reshape(-1, 3)
    diagonal = float(np.linalg.norm(corners.max(axis=0) - corners.min(axis=0)))
    size = diagonal / DEFAULT_DIVISIONS if patch_size is None else float(patch_size)
    if not size > 0.0:
        raise SceneError(f"must be greater than 0, got {size:g}", "radiosity.patch_size")
    longest = np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=2).max(axis=1)
    # a side of exactly m patch sizes is m patches, not m + 1 by rounding
    k = np.maximum(1, np.ceil(longest / size * (1.0 - 1e-12))).astype(np.int64)
    areas = np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1)
    k[~(areas > 0.0) | ~np.isfinite(areas)] = 0
    count = int((k * k).sum())
    if count > MAX_PATCHES:
        smallest = size * math.sqrt(count / MAX_PATCHES)
        raise SceneError(f"{size:g} makes {count} patches, more than the {MAX_PATCHES} allowed "
                         f"(try {smallest:.3g} or more)", "radiosity.patch_size")
    return k, size, diagonal


def split(packed, patch_size=None):
    """The Patches of ``packed`` (triangles only), no side longer than ``patch_size``."""
    k, size, diagonal = divisions(packed, patch_size)
    corners, normals, source = [], [], []
    for m in np.unique(k[k > 0]):
        group = np.flatnonzero(k == m)
        weights = lattice(int(m))                                   # (m^2, 3 corners, 3 weights)
        corners.append(np.einsum("pcw,twd->tpcd", weights, packed.triangles[group]).reshape(-1, 3, 3))
        normals.append(np.einsum("pcw,twd->tpcd", weights, packed.vertex_normals[group]).reshape(-1, 3, 3))
        source.append(np.repeat(group, m * m))
    if not source:
        empty = np.zeros((0, 3, 3))
        return Patches(empty, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64),
                       np.zeros(0, bool), empty, np.zeros((0, 3), np.int64), 0, size, diagonal)
    source = np.concatenate(source)
    order = np.argsort(source, kind="stable")        # each triangle's patches together, in triangle order
    source = source[order]
    corners = np.concatenate(corners)[order]
    keys = position_keys(corners, diagonal)
    corners = snapped(corners, keys)
    vertex_normals = np.concatenate(normals)[order]
    vertex_normals /= np.maximum(np.linalg.norm(vertex_normals, axis=2, keepdims=True), 1e-300)
    areas = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    vertex_ids, n_vertices = shared_corners(keys, vertex_normals, packed.material_ids[source])
    return Patches(corners, corners.mean(axis=1), np.ascontiguousarray(packed.face_normals[source]), areas, source,
                   np.ascontiguousarray(packed.two_sided[source]), np.ascontiguousarray(vertex_normals), vertex_ids,
                   n_vertices, size, diagonal)


def lattice(k):
    """(k^2, 3, 3): the barycentric weights (b0, b1, b2) of the corners of the k^2
    sub-triangles of a triangle (see the module), upright ones first."""
    a, b = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    up = (a + b <= k - 1).ravel()
    down = (a + b <= k - 2).ravel()
    a, b = a.ravel(), b.ravel()
    upright = np.stack([np.c_[a, b], np.c_[a + 1, b], np.c_[a, b + 1]], axis=1)[up]
    inverted = np.stack([np.c_[a + 1, b], np.c_[a + 1, b + 1], np.c_[a, b + 1]], axis=1)[down]
    ab = np.concatenate([upright, inverted]) / k                     # (k^2, 3, 2): b1, b2
    return np.concatenate([1.0 - ab.sum(axis=2, keepdims=True), ab], axis=2)


def position_keys(corners, diagonal):
    """(3 n, 3) int64: the corners (n, 3, 3) rounded to the grid of GRID times ``diagonal``."""
    return np.round(corners.reshape(-1, 3) / (max(diagonal, 1e-300) * GRID)).astype(np.int64)


def snapped(corners, keys):
    """(n, 3, 3): the corners, each moved onto the first of those of its key, so that patches
    sharing a vertex (computed from different triangles, a few ulps apart) share it bit for
    bit, and the hemicube's scan conversion leaves no pixel between them."""
    flat = corners.reshape(-1, 3)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return np.ascontiguousarray(flat[first][inverse.reshape(-1)].reshape(corners.shape))


def shared_corners(keys, vertex_normals, material_ids):
    """(n, 3) int64 vertex numbers and their count: the corners of one position key, one
    rounded vertex normal and one material share a number."""
    normal = np.round(vertex_normals.reshape(-1, 3) / NORMAL_GRID).astype(np.int64)
    keys = np.concatenate([keys, normal, np.repeat(material_ids, 3)[:, None]], axis=1)
    unique, numbers = np.unique(keys, axis=0, return_inverse=True)
    return numbers.reshape(-1, 3).astype(np.int64), len(unique)
