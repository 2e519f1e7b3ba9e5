"""The rasterizer, pixel for pixel, against a plain NumPy reference fill.

The reference is written from the definitions, not from the rasterizer: for each pixel centre,
the nearest triangle covering it, coverage decided by edge functions with the top-left rule
(a centre on an edge belongs to the triangle whose left or top edge it is), depth the NDC z
interpolated linearly in screen space, back faces (seen from the eye, in world space) dropped
for closed meshes only. Each edge function is evaluated from the edge's lexicographically
smaller end, so two triangles sharing an edge see exactly opposite values on it.

ids must agree everywhere except at pixels where the answer hangs on rounding: two candidate
depths within TIE, or a centre within TIE pixels of a candidate's edge. Those are counted and
must stay rare. Triangles crossing the near plane are checked against a second reference,
independent of the projection: a ray through each pixel centre.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shadelab
from shadelab.raster import rasterize

TIE = 1e-9


def screen_corners(triangles, camera, width, height):
    """(T, 3, 3): each corner's pixel x, y (row 0 at the top) and NDC z; (T, 3) clip w."""
    m = camera.world_to_clip(width, height)
    x, y, z = triangles[..., 0], triangles[..., 1], triangles[..., 2]
    clip = [m[r, 0] * x + m[r, 1] * y + m[r, 2] * z + m[r, 3] for r in range(4)]
    w = clip[3]
    return np.stack([(clip[0] / w + 1) * width / 2, (1 - clip[1] / w) * height / 2, clip[2] / w], -1), w


def edge_value(a, b, px, py):
    """The edge function of a -> b at (px, py), > 0 to the right of the edge on screen (y down),
    computed from the lexicographically smaller end so that b -> a gives exactly its negative."""
    if (a[0], a[1]) > (b[0], b[1]):
        return -edge_value(b, a, px, py)
    return (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])


def facing_eye(corners, camera):
    """(T,) bool: the counter-clockwise side of each world-space triangle faces the eye."""
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    towards_eye = -camera.basis()[2] if camera.orthographic else camera.position - corners[:, 0]
    return np.einsum("ij,ij->i", normal, np.broadcast_to(towards_eye, normal.shape)) > 0


def triangle_at(screen, w, px, py):
    """For one projected triangle (3, 3) and its clip w (3,), at pixel centres px, py (any shape):
    covered (top-left rule), NDC z, perspective-correct b1, b2, and the distance in pixels from
    the centre to the nearest edge."""
    v = screen[:, :2]
    area = edge_value(v[0], v[1], v[2][0], v[2][1])
    s = np.sign(area)
    covered = np.ones(np.shape(px), bool)
    edges, distance = [], np.full(np.shape(px), np.inf)
    for i in range(3):
        a, b = v[i], v[(i + 1) % 3]
        e = s * edge_value(a, b, px, py)
        # the interior lies to +x of a left edge; below (+y) a horizontal top edge
        dx, dy = s * (a[1] - b[1]), s * (b[0] - a[0])
        on_left_or_top = dx > 0 or (dx == 0 and dy > 0)
        covered &= (e > 0) | ((e == 0) & on_left_or_top)
        edges.append(e)
        distance = np.minimum(distance, np.abs(e) / np.hypot(*(b - a)))
    # screen-space barycentrics: the edge opposite each corner over the whole area
    lam = [edges[1] / abs(area), edges[2] / abs(area), edges[0] / abs(area)]
    z = lam[0] * screen[0, 2] + lam[1] * screen[1, 2] + lam[2] * screen[2, 2]
    over_w = [lam[i] / w[i] for i in range(3)]
    total = over_w[0] + over_w[1] + over_w[2]
    return covered, z, over_w[1] / total, over_w[2] / total, distance


def reference_fill(triangles, two_sided, camera, width, height):
    """The VisibilityBuffer fields (ids, b1, b2, depth) of triangles (T, 3, 3), world space, all
    in front of the near plane; two_sided (T,) bool (False: culled when facing away)."""
    screen, w = screen_corners(triangles, camera, width, height)
    px, py = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    ids = np.full((height, width), -1, np.int32)
    depth = np.full((height, width), np.inf)
    b1, b2 = np.zeros((height, width)), np.zeros((height, width))
    front = facing_eye(triangles, camera)
    for t in range(len(triangles)):
        if not (two_sided[t] or front[t]):
            continue
        v = screen[t, :, :2]
        if edge_value(v[0], v[1], v[2][0], v[2][1]) == 0:
            continue
        covered, z, c1, c2, _ = triangle_at(screen[t], w[t], px, py)
        nearer = covered & (z < depth)
        ids[nearer], depth[nearer], b1[nearer], b2[nearer] = t, z[nearer], c1[nearer], c2[nearer]
    return ids, b1, b2, depth


def compare(packed, camera, width, height):
    """Rasterize ``packed`` (seen from the scene's ``camera``) and check it against the
    reference; returns the number of pixels that differ where rounding decides (ties)."""
    buffer = rasterize(packed, width, height)
    ids, b1, b2, depth = reference_fill(packed.triangles, packed.two_sided, camera, width, height)
    screen, w = screen_corners(packed.triangles, camera, width, height)
    rows, cols = np.nonzero(buffer.ids != ids)
    for r, c in zip(rows, cols):
        px, py = c + 0.5, r + 0.5
        candidates = {}
        for t in (buffer.ids[r, c], ids[r, c]):
            if t >= 0:
                _, z, _, _, distance = triangle_at(screen[t], w[t], np.array(px), np.array(py))
                candidates[t] = (float(z), float(distance))
        near_edge = any(d < TIE for _, d in candidates.values())
        zs = [z for z, _ in candidates.values()]
        same_depth = len(zs) == 2 and abs(zs[0] - zs[1]) < TIE
        assert near_edge or same_depth, (
            f"pixel (row {r}, col {c}): rasterizer {buffer.ids[r, c]}, reference {ids[r, c]}, {candidates}")
    agree = (buffer.ids == ids) & (ids >= 0)
    assert_allclose(buffer.depth[agree], depth[agree], rtol=0, atol=TIE)
    assert_allclose(buffer.b1[agree], b1[agree], rtol=0, atol=1e-8)
    assert_allclose(buffer.b2[agree], b2[agree], rtol=0, atol=1e-8)
    assert np.all(np.isinf(buffer.depth[buffer.ids < 0]))
    return len(rows)


def packed_meshes(meshes, camera):
    """Pack (vertices, faces, closed) meshes seen by ``camera``."""
    objects = [shadelab.MeshObject.from_arrays(v, f, closed=closed) for v, f, closed in meshes]
    return shadelab.pack(shadelab.Scene(camera=camera, objects=objects))


def random_triangles(rng, count, camera, spread=1.5, size=0.8):
    """``count`` triangles of random corners around points in front of ``camera`` (look_at at
    the origin), each corner at least 0.5 in front of the eye."""
    centres = rng.uniform(-spread, spread, (count, 1, 3))
    corners = centres + rng.normal(scale=size, size=(count, 3, 3)) * rng.uniform(0.05, 1, (count, 1, 1))
    ahead = (corners - camera.position) @ camera.basis()[2]
    keep = np.all(ahead > camera.near + 0.5, axis=1)
    return corners[keep]


CAMERAS = {
    "perspective": shadelab.Camera(position=[0.4, 0.7, 5], look_at=[0, 0, 0], up=[0.1, 1, 0], fov=45),
    "orthographic": shadelab.Camera(position=[1, 2, 5], look_at=[0, 0, 0], projection="orthographic",
                                    ortho_height=4),
}
SIZES = [(24, 16), (61, 47)]


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("camera", CAMERAS.values(), ids=CAMERAS.keys())
@pytest.mark.parametrize("width, height", SIZES)
def test_random_triangles_open_and_closed(seed, camera, width, height):
    rng = np.random.default_rng(seed)
    open_part = random_triangles(rng, 25, camera)
    closed_part = random_triangles(rng, 25, camera)
    meshes = [(part.reshape(-1, 3), np.arange(len(part) * 3).reshape(-1, 3), closed)
              for part, closed in ((open_part, False), (closed_part, True))]
    packed = packed_meshes(meshes, camera)
    assert packed.two_sided.sum() == len(open_part) and (~packed.two_sided).sum() == len(closed_part)
    ties = compare(packed, camera, width, height)
    assert ties <= 2, ties


def grid(n, jitter, rng, checkerboard=False):
    """An n x n grid of squares over [-1, 1]^2 (z = 0), two triangles each, counter-clockwise
    seen from +z, interior vertices jittered: every interior edge shared by two triangles.
    ``checkerboard``: the diagonals of every other square run the other way."""
    coords = np.linspace(-1, 1, n + 1)
    gx, gy = np.meshgrid(coords, coords)
    inner = (np.abs(gx) < 1) & (np.abs(gy) < 1)
    gx = gx + inner * rng.uniform(-jitter, jitter, gx.shape)
    gy = gy + inner * rng.uniform(-jitter, jitter, gy.shape)
    index = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = index[:-1, :-1], index[:-1, 1:], index[1:, 1:], index[1:, :-1]
    first, second = np.stack([a, b, c], -1), np.stack([a, c, d], -1)
    if checkerboard:
        flip = (np.add.outer(np.arange(n), np.arange(n)) % 2 == 1)[..., None]
        first = np.where(flip, np.stack([a, b, d], -1), first)
        second = np.where(flip, np.stack([b, c, d], -1), second)
    vertices = np.c_[gx.ravel(), gy.ravel(), np.zeros(gx.size)]
    return vertices, np.concatenate([first.reshape(-1, 3), second.reshape(-1, 3)])


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("closed", [False, True])
def test_shared_edges_perspective(seed, closed):
    rng = np.random.default_rng(seed)
    camera = shadelab.Camera(position=[0.3, -0.2, 3], look_at=[0.1, 0.05, 0], up=[0.2, 1, 0], fov=45)
    vertices, faces = grid(5, 0.15, rng)
    packed = packed_meshes([(vertices, faces, closed)], camera)
    assert compare(packed, camera, 48, 40) <= 2


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("closed", [False, True])
def test_shared_edges_on_the_pixel_lattice(seed, closed):
    """A jittered grid with its corners moved to pixel centres (exact in floating point: pixels
    1/32 wide): centres on edges of every slope and at corners, each decided by the top-left
    rule alone, so no tie is allowed; the pixels inside the grid's outline drawn once, those on
    its right and bottom edges not."""
    camera = shadelab.Camera(position=[0, 0, 5], projection="orthographic", ortho_height=2.0)
    vertices, faces = grid(4, 0.15, np.random.default_rng(seed), checkerboard=True)
    pixels = np.round((0.75 * vertices[:, :2] + 1) * 32 - 0.5) + 0.5
    vertices[:, :2] = pixels / 32 - 1
    packed = packed_meshes([(vertices, faces, closed)], camera)
    assert compare(packed, camera, 64, 64) == 0
    covered = rasterize(packed, 64, 64).ids >= 0
    assert covered[7:55, 8:56].all() and covered.sum() == 48 * 48      # rows 7.5 to 55.5, columns 8.5 to 56.5


def test_coplanar_overlaps_are_ties_the_reference_reports():
    """Two copies of a triangle over each other, and one cut differently in the same plane: the
    depths agree to rounding, so either id may win; everything else must match."""
    camera = CAMERAS["perspective"]
    a = np.array([[-1, -1, 0.2], [1.2, -0.8, -0.3], [0.1, 1.1, 0.4]])
    b = np.array([a[0], 0.5 * (a[1] + a[2]), a[2]])
    meshes = [(np.concatenate([a, a, b]), np.arange(9).reshape(3, 3), False)]
    packed = packed_meshes(meshes, camera)
    buffer = rasterize(packed, 40, 30)
    assert (buffer.ids >= 0).sum() > 100
    compare(packed, camera, 40, 30)



def reference_cast(triangles, two_sided, camera, width, height):
    """Independent of the projection: per pixel, the camera ray through its centre and the
    nearest triangle it meets (Moller-Trumbore) at eye depth >= near, back faces of closed
    meshes dropped. Returns ids, b1, b2 (H, W) and, per triangle and pixel (T, H, W), the
    distance along the ray to the triangle's plane and how far inside the triangle and beyond
    the near plane the ray meets it (the least barycentric, or eye depth - near)."""
    origins, dirs = camera.rays(width, height)
    forward = camera.basis()[2]
    ids = np.full((height, width), -1, np.int32)
    b1, b2 = np.zeros((height, width)), np.zeros((height, width))
    distances = np.full((len(triangles), height, width), np.inf)
    margins = np.full((len(triangles), height, width), -np.inf)
    front = facing_eye(triangles, camera)
    for t, (v0, v1, v2) in enumerate(triangles):
        if not (two_sided[t] or front[t]):
            continue
        e1, e2 = v1 - v0, v2 - v0
        p, s = np.cross(dirs, e2), origins - v0
        q = np.cross(s, e1)
        det = p @ e1
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.einsum("hwc,hwc->hw", s, p) / det
            v = np.einsum("hwc,hwc->hw", dirs, q) / det
            distance = (q @ e2) / det
        inside = np.minimum(np.minimum(u, v), 1 - u - v)
        margin = np.nan_to_num(np.minimum(inside, distance * (dirs @ forward) - camera.near), nan=-np.inf)
        hit = (margin >= 0) & (distance < distances.min(axis=0))
        ids[hit], b1[hit], b2[hit] = t, u[hit], v[hit]
        distances[t], margins[t] = np.where(margin >= 0, distance, np.inf), margin
    return ids, b1, b2, distances, margins


def straddling_triangles(rng, count, camera):
    """Triangles with corners from behind the eye to well in front of it, within the view."""
    right, up, forward = camera.basis()
    depth = rng.uniform(-1.5, 4, (count, 3, 1))
    lateral = rng.uniform(-1, 1, (count, 3, 2)) * (0.2 + 0.7 * np.abs(depth))
    corners = camera.position + depth * forward + lateral[..., :1] * right + lateral[..., 1:] * up
    eye_depth = depth[..., 0]
    return corners[(eye_depth.min(axis=1) < camera.near) & (eye_depth.max(axis=1) > 0.5)]


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("camera", CAMERAS.values(), ids=CAMERAS.keys())
def test_triangles_through_the_near_plane_against_ray_casting(seed, camera):
    """Triangles crossing the near plane, clipped there, against rays through the pixel centres:
    the same ids but where a ray passes within TIE of an edge or of the near plane, or meets
    two triangles at distances within TIE."""
    rng = np.random.default_rng(seed)
    parts = [straddling_triangles(rng, 40, camera)[:8], random_triangles(rng, 12, camera)]
    assert len(parts[0]) >= 6
    meshes = [(part.reshape(-1, 3), np.arange(len(part) * 3).reshape(-1, 3), closed)
              for part, closed in zip(parts, (False, True))]
    packed = packed_meshes(meshes, camera)
    buffer = rasterize(packed, 40, 30)
    ids, b1, b2, distances, margins = reference_cast(packed.triangles, packed.two_sided, camera, 40, 30)
    assert (ids >= 0).sum() > 100
    rows, cols = np.nonzero(buffer.ids != ids)
    for r, c in zip(rows, cols):
        candidates = [t for t in (buffer.ids[r, c], ids[r, c]) if t >= 0]
        on_edge = min(abs(margins[t, r, c]) for t in candidates) < TIE
        same_distance = len(candidates) == 2 and abs(np.subtract(*distances[candidates, r, c])) < TIE
        assert on_edge or same_distance, (r, c, candidates, margins[candidates, r, c], distances[candidates, r, c])
    assert len(rows) <= 2, len(rows)
    agree = (buffer.ids == ids) & (ids >= 0)
    assert_allclose(buffer.b1[agree], b1[agree], rtol=0, atol=1e-8)
    assert_allclose(buffer.b2[agree], b2[agree], rtol=0, atol=1e-8)
