"""Patches: the scene's triangles split into the small flat elements radiosity is solved on.

Every triangle of a packing for "radiosity" (triangles only) is split uniformly into k^2
sub-triangles, k = ceil(longest side / patch_size), so that no patch side exceeds
``patch_size`` (default: 1/32 of the diagonal of the scene's bounding box, or larger where that
would make more than DEFAULT_PATCHES). The corners of the lattice are b0 v0 + b1 v1 + b2 v2
with (b1, b2) = (a / k, b / k); the sub-triangles are the upright (a, b), (a + 1, b), (a, b + 1)
and the inverted (a + 1, b), (a + 1, b + 1), (a, b + 1), wound as their triangle, all of its
area / k^2.

Then the patches are cut along the lines where other surfaces touch or cross their triangle
(``contact_lines``: a block standing on the floor, a lamp hung just below the ceiling, a wall
through the floor), each line across the whole plane, so that no patch lies partly under the
block or behind the lamp (its one radiosity would carry the light of one side to the other)
and the pieces meet corner to corner (``cut``).

Corners at one position, rounded to a grid of GRID times the diagonal, are made one
(``snapped``: an edge's lattice computed from either triangle beside it differs by a few
ulps). A patch keeps its triangle's face normal (the radiosity is solved on flat patches) and,
for display, its corners' interpolated vertex normals. Corners are numbered across the scene
for Gouraud display: corners at one position with one vertex normal, one material and one side
of the outline of a surface lying on theirs share a number, so a box's corners are not shared
across its faces, nor a red wall's with the white floor it meets, nor the floor's under a block
with the floor's beside it.
"""

import math
from typing import NamedTuple

import numpy as np

from ..scene.fields import SceneError

MAX_PATCHES = 32768      # 4 GiB of float32 form factors
DEFAULT_DIVISIONS = 32   # the default patch size is the scene's diagonal / this, or larger:
DEFAULT_PATCHES = 3000   # at most this many patches before the cuts along contacts
GRID = 1e-7              # corners closer than this fraction of the diagonal are one vertex
NORMAL_GRID = 1e-4       # vertex normals closer than this are one
CONTACT = 0.25           # a surface this many patch sizes from a triangle's plane, or nearer, touches it
CUT = 1e-9               # corners nearer a cutting line than this times the diagonal lie on it
PAIR_CHUNK = 256         # triangles tested at once for contacts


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
    (patch size, scene diagonal) used; refuses more than MAX_PATCHES patches in all. The
    default size is 1/DEFAULT_DIVISIONS of the diagonal, or larger where that would make more
    than DEFAULT_PATCHES patches: the smallest size that makes no more (so that the form
    factors take a few seconds)."""
    triangles = packed.triangles
    if len(triangles) == 0:
        return np.zeros(0, np.int64), patch_size or 0.0, 0.0
    corners = triangles.reshape(-1, 3)
    diagonal = float(np.linalg.norm(corners.max(axis=0) - corners.min(axis=0)))
    longest = np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=2).max(axis=1)
    areas = np.linalg.norm(np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1)
    real = (areas > 0.0) & np.isfinite(areas)
    if patch_size is None:
        size = default_size(longest[real], diagonal)
    else:
        size = float(patch_size)
    if not size > 0.0:
        raise SceneError(f"must be greater than 0, got {size:g}", "radiosity.patch_size")
    count = patch_count(longest[real], size)
    if count > MAX_PATCHES:
        raise SceneError(f"{size:g} makes {count:.0f} patches, more than the {MAX_PATCHES} allowed"
                         + suggestion(longest[real]), "radiosity.patch_size")
    k = lattice_counts(longest, size)
    k[~real] = 0
    return k, size, diagonal


def patch_count(longest, size):
    """sum k^2 over triangles of these longest sides, k = ceil(longest / size) at least 1, as
    a float (a tiny size would overflow the integers)."""
    k = np.maximum(1.0, np.ceil(longest / size * (1.0 - 1e-12)))
    return float((k * k).sum())


def fewest_size(longest, limit):
    """The smallest patch size making at most ``limit`` patches of triangles of these longest
    sides (the count only falls as the size grows), or None where even one patch per triangle
    is too many."""
    if len(longest) > limit:
        return None
    low, high = 0.0, float(longest.max())              # too many at low, one per triangle at high
    while True:
        middle = 0.5 * (low + high)
        if middle in (low, high):
            return high
        if patch_count(longest, middle) > limit:
            low = middle
        else:
            high = middle


def suggestion(longest):
    """" (try s or more)": the fewest_size for MAX_PATCHES rounded up to three figures, or
    why no size will do."""
    size = fewest_size(longest, MAX_PATCHES)
    if size is None:
        return f"; the scene has {len(longest)} triangles, one patch each at the least"
    shown = float(f"{size:.3g}")
    if shown < size:
        step = 10.0 ** (math.floor(math.log10(size)) - 2)
        shown = float(f"{shown + step:.3g}")
    return f" (try {shown:.3g} or more)"


def lattice_counts(longest, size):
    """(T,) int64: k = ceil(longest side / size), at least 1 (a side of exactly m sizes is m
    patches, not m + 1 by rounding)."""
    return np.maximum(1, np.ceil(longest / size * (1.0 - 1e-12))).astype(np.int64)


def default_size(longest, diagonal):
    """The default patch size for triangles of these longest sides (see ``divisions``)."""
    size = diagonal / DEFAULT_DIVISIONS
    if len(longest) == 0 or patch_count(longest, size) <= DEFAULT_PATCHES:
        return size
    return max(size, fewest_size(longest, DEFAULT_PATCHES) or float(longest.max()))


def split(packed, patch_size=None):
    """The Patches of ``packed`` (triangles only), no side longer than ``patch_size``, cut
    along the lines where other surfaces touch or cross them (``contact_lines``)."""
    k, size, diagonal = divisions(packed, patch_size)
    weights, source = [], []
    for m in np.unique(k[k > 0]):
        group = np.flatnonzero(k == m)
        weights.append(np.broadcast_to(lattice(int(m)), (len(group), int(m * m), 3, 3)).reshape(-1, 3, 3))
        source.append(np.repeat(group, m * m))
    if not source:
        empty = np.zeros((0, 3, 3))
        return Patches(empty, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64),
                       np.zeros(0, bool), empty, np.zeros((0, 3), np.int64), 0, size, diagonal)
    source = np.concatenate(source)
    order = np.argsort(source, kind="stable")        # each triangle's patches together, in triangle order
    source, weights = source[order], np.concatenate(weights)[order]
    receivers, lines, covers = contact_lines(packed, k, size, diagonal)
    weights, source = cut(weights, source, receivers, lines, CUT * max(diagonal, 1e-300))
    triangles = packed.triangles[source]
    corners = np.einsum("pcw,pwd->pcd", weights, triangles)
    keys = position_keys(corners, diagonal)
    corners = snapped(corners, keys)
    vertex_normals = np.einsum("pcw,pwd->pcd", weights, packed.vertex_normals[source])
    vertex_normals /= np.maximum(np.linalg.norm(vertex_normals, axis=2, keepdims=True), 1e-300)
    areas = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
    covered = covered_patches(packed.triangles, corners.mean(axis=1), source, covers)
    vertex_ids, n_vertices = shared_corners(keys, vertex_normals, packed.material_ids[source], covered)
    return Patches(np.ascontiguousarray(corners), corners.mean(axis=1),
                   np.ascontiguousarray(packed.face_normals[source]), areas, source,
                   np.ascontiguousarray(packed.two_sided[source]), np.ascontiguousarray(vertex_normals), vertex_ids,
                   n_vertices, size, diagonal)


def contact_lines(packed, k, size, diagonal):
    """Where other triangles touch or cross each triangle r of ``packed`` split in more than
    one patch (k (T,) of ``divisions``): r is cut along the whole line through each such
    segment that runs through r's inside.

    A triangle c touches r where it lies within CONTACT patch sizes of r's plane: each edge of c
    with both ends that near (all three for a parallel surface lying on r, as a block stands on
    the floor or a lamp hangs just below the ceiling) is a segment, projected onto r's plane;
    c crosses r where its corners lie on both sides farther than that, along the segment where
    its plane meets r's. Returns receivers (L,) int64 and lines (L, 3): line l cuts triangle
    receivers[l], lines[l] the signed distances of its three corners to the cutting plane
    (through the line, perpendicular to r); and covers, the (r, c) pairs (C, 2) of the parallel
    surfaces c lying on r."""
    T = packed.triangles
    none = np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 2), np.int64)
    big = np.flatnonzero(k > 1)
    if len(big) == 0 or len(T) < 2:
        return none
    near = CONTACT * size
    low, high = T.min(axis=1) - near, T.max(axis=1) + near
    pairs = []
    for start in range(0, len(big), PAIR_CHUNK):      # receivers by chunks: their boxes against all
        r = big[start:start + PAIR_CHUNK]
        meets = np.all((low[r, None] <= high[None]) & (low[None] <= high[r, None]), axis=2)
        meets[np.arange(len(r)), r] = False
        rr, cc = np.nonzero(meets)
        pairs.append(np.c_[r[rr], cc])
    r, c = np.concatenate(pairs).T
    if len(r) == 0:
        return none
    origin, normal = T[r, 0], packed.face_normals[r]
    z = np.einsum("pkd,pd->pk", T[c] - origin[:, None], normal)            # (P, 3) heights above r's plane
    on = np.abs(z) <= near
    starts, ends, owners = [], [], []
    for e in range(3):               # edges of c lying on r
        a, b = e, (e + 1) % 3
        both = on[:, a] & on[:, b]
        starts.append(T[c[both], a]), ends.append(T[c[both], b]), owners.append(np.flatnonzero(both))
    crossing = (z.max(axis=1) > near) & (z.min(axis=1) < -near)
    if crossing.any():               # two sign changes along c's boundary: where its plane meets r's
        zc, cc = z[crossing], T[c[crossing]]
        points = []
        for e in range(3):
            a, b = e, (e + 1) % 3
            change = (zc[:, a] >= 0.0) != (zc[:, b] >= 0.0)
            t = np.where(change, zc[:, a] / np.where(change, zc[:, a] - zc[:, b], 1.0), np.nan)
            points.append(cc[:, a] + t[:, None] * (cc[:, b] - cc[:, a]))
        points = np.stack(points, axis=1)                                    # (X, 3 edges, 3), nan where none
        found = ~np.isnan(points[:, :, 0])
        first = np.argmax(found, axis=1)
        last = 2 - np.argmax(found[:, ::-1], axis=1)
        rows = np.arange(len(points))
        starts.append(points[rows, first]), ends.append(points[rows, last]), owners.append(np.flatnonzero(crossing))
    owner = np.concatenate(owners)
    P, Q = np.concatenate(starts), np.concatenate(ends)
    receivers, N, o = r[owner], normal[owner], origin[owner]
    P = P - np.einsum("pd,pd->p", P - o, N)[:, None] * N
    Q = Q - np.einsum("pd,pd->p", Q - o, N)[:, None] * N
    cut_normal = np.cross(Q - P, N)
    length = np.linalg.norm(cut_normal, axis=1)
    keep = length > CUT * diagonal
    receivers, P, Q = receivers[keep], P[keep], Q[keep]
    cut_normal = cut_normal[keep] / length[keep, None]
    inside = runs_inside(barycentric(T[receivers], P), barycentric(T[receivers], Q), CUT)
    receivers, P, cut_normal = receivers[inside], P[inside], cut_normal[inside]
    # the line cuts every triangle of its receiver's plane that it crosses, so that they meet corner to corner
    plane = plane_groups(packed, diagonal)
    members = np.argsort(plane, kind="stable")
    starts = np.searchsorted(plane[members], plane[receivers], "left")
    counts = np.searchsorted(plane[members], plane[receivers], "right") - starts
    line = np.repeat(np.arange(len(receivers)), counts)
    target = members[starts[line] + np.arange(len(line)) - np.repeat(np.cumsum(counts) - counts, counts)]
    lines = np.einsum("pkd,pd->pk", T[target] - P[line, None], cut_normal[line])     # (L, 3)
    eps = CUT * diagonal
    crosses = (lines.max(axis=1) > eps) & (lines.min(axis=1) < -eps) & (k[target] > 1)
    target, lines = target[crosses], lines[crosses]
    # one line once: its distances, signed so the first large one is positive, rounded
    sign = np.where(np.take_along_axis(lines, np.argmax(np.abs(lines) > eps, axis=1)[:, None], 1) < 0, -1, 1)
    rounded = np.round(lines * sign / (1e3 * eps)).astype(np.int64)
    _, first = np.unique(np.c_[target, rounded], axis=0, return_index=True)
    first = np.sort(first)
    flat = on.all(axis=1)
    return target[first], lines[first], np.c_[r[flat], c[flat]]


def plane_groups(packed, diagonal):
    """(T,) int64: one number for the triangles of one plane (face normal and offset rounded)."""
    N = packed.face_normals
    offset = np.einsum("td,td->t", packed.triangles[:, 0], N)
    keys = np.c_[np.round(N / NORMAL_GRID), np.round(offset / (GRID * max(diagonal, 1e-300)))].astype(np.int64)
    return np.unique(keys, axis=0, return_inverse=True)[1].reshape(-1).astype(np.int64)


def barycentric(triangles, points):
    """(n, 3): the barycentric coordinates of points (n, 3), in the planes of triangles (n, 3, 3)."""
    e1, e2 = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    w = points - triangles[:, 0]
    d11, d12, d22 = (e1 * e1).sum(1), (e1 * e2).sum(1), (e2 * e2).sum(1)
    w1, w2 = (w * e1).sum(1), (w * e2).sum(1)
    det = d11 * d22 - d12 * d12
    b1, b2 = (d22 * w1 - d12 * w2) / det, (d11 * w2 - d12 * w1) / det
    return np.c_[1.0 - b1 - b2, b1, b2]


def runs_inside(p, q, eps):
    """(n,) bool: whether the segments from barycentric p to q (n, 3) run through their
    triangle's inside for more than ``eps`` of their parameter, not along one of its edges."""
    d = q - p
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -p / d                               # where b_i = 0
    enter = np.where(d > 0, t, -np.inf).max(axis=1).clip(0.0, None)
    leave = np.where(d < 0, t, np.inf).min(axis=1).clip(None, 1.0)
    outside = np.any((d == 0) & (p < 0), axis=1)
    along_edge = np.any((np.abs(p) <= eps) & (np.abs(q) <= eps), axis=1)
    return (leave - enter > eps) & ~outside & ~along_edge


def cut(weights, source, receivers, lines, eps):
    """The patches (barycentric corner weights (n, 3, 3) of their triangles ``source`` (n,))
    cut along every line of their triangle (``contact_lines``): a patch with corners farther
    than ``eps`` on both sides of a line becomes the triangle beyond the line and the
    quadrilateral on this side, as two triangles, wound as the patch. Every patch a line
    crosses is cut by it, so the cut patches meet corner to corner (no T-junction). Returns
    the weights and sources of the pieces, each triangle's together."""
    if len(receivers) == 0:
        return weights, source
    order = np.argsort(receivers, kind="stable")
    receivers, lines = receivers[order], lines[order]
    count = np.bincount(receivers, minlength=int(source.max()) + 1)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    for l in range(int(count.max())):
        has = np.flatnonzero(count[source] > l)
        if len(has) == 0:
            break
        s = np.einsum("pcw,pw->pc", weights[has], lines[first[source[has]] + l])     # (m, 3) at the corners
        crosses = (s.max(axis=1) > eps) & (s.min(axis=1) < -eps)
        if not crosses.any():
            continue
        index, s = has[crosses], s[crosses]
        w = weights[index]
        side = s > 0.0
        lone = np.argmax((side != np.roll(side, -1, axis=1)) & (side != np.roll(side, 1, axis=1)), axis=1)
        roll = (np.arange(3)[None] + lone[:, None]) % 3                        # the lone corner first
        w = np.take_along_axis(w, roll[:, :, None], axis=1)
        s = np.take_along_axis(s, roll, axis=1)
        a, b, c = w[:, 0], w[:, 1], w[:, 2]
        ab = a + (s[:, 0] / (s[:, 0] - s[:, 1]))[:, None] * (b - a)
        ac = a + (s[:, 0] / (s[:, 0] - s[:, 2]))[:, None] * (c - a)
        pieces = np.concatenate([np.stack([a, ab, ac], 1), np.stack([ab, b, c], 1), np.stack([ab, c, ac], 1)])
        owners = np.tile(source[index], 3)
        e1, e2 = pieces[:, 1, 1:] - pieces[:, 0, 1:], pieces[:, 2, 1:] - pieces[:, 0, 1:]
        real = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]) > 1e-14
        keep = np.ones(len(source), bool)
        keep[index] = False
        weights = np.concatenate([weights[keep], pieces[real]])
        source = np.concatenate([source[keep], owners[real]])
        order = np.argsort(source, kind="stable")
        weights, source = weights[order], source[order]
    return np.ascontiguousarray(weights), source


def covered_patches(triangles, centres, source, covers):
    """(n,) bool: whether each patch's centre (n, 3) lies under one of the surfaces lying on its
    triangle (``covers`` of ``contact_lines``, triangles (T, 3, 3) of the packing); ``source``
    (n,) sorted."""
    covered = np.zeros(len(source), bool)
    if len(covers) == 0:
        return covered
    starts = np.searchsorted(source, covers[:, 0], "left")
    counts = np.searchsorted(source, covers[:, 0], "right") - starts
    pair = np.repeat(np.arange(len(covers)), counts)
    patch = starts[pair] + np.arange(len(pair)) - np.repeat(np.cumsum(counts) - counts, counts)
    b = barycentric(triangles[covers[pair, 1]], centres[patch])
    covered[patch[np.all(b > 0.0, axis=1)]] = True
    return covered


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


def shared_corners(keys, vertex_normals, material_ids, covered):
    """(n, 3) int64 vertex numbers and their count: the corners of one position key, one
    rounded vertex normal, one material and one side of a contact's outline (``covered``
    (n,) bool) share a number."""
    normal = np.round(vertex_normals.reshape(-1, 3) / NORMAL_GRID).astype(np.int64)
    keys = np.concatenate([keys, normal, np.repeat(material_ids, 3)[:, None], np.repeat(covered, 3)[:, None]], axis=1)
    unique, numbers = np.unique(keys, axis=0, return_inverse=True)
    return numbers.reshape(-1, 3).astype(np.int64), len(unique)
