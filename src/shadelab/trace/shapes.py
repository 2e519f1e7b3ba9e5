"""The exact shapes of the ray tracer, compiled: spheres and rectangles (planes) met by rays,
the closest hit among them, and the light they let through along shadow rays.

A ray o + t d (d unit) meets the sphere |x - c| = r where t^2 + 2 b t + c' = 0, b = (o - c).d,
c' = |o - c|^2 - r^2, and the rectangle (corner q, unit normal n, dual axes f1, f2) at
t = (q - o).n / d.n where the point's a = (x - q).f1 and b = (x - q).f2 both lie in [0, 1].
The tables are those of ``packed`` (SPHERE_COLUMNS and PLANE_COLUMNS per row), as ``tables.Tables``
gives them.
"""

from __future__ import annotations

import cython
from cython.cimports.libc.math import copysign, fabs, sqrt
from cython.cimports.shadelab.model import INF, incident, incident_t
from cython.cimports.shadelab.trace.rays import offset_origin
from cython.cimports.shadelab.trace.tables import PLANE_COLUMNS, SPHERE_COLUMNS, TEST_A, TEST_B, TEST_COLUMNS, tables_t
from cython.cimports.shadelab.vec import vec3
from cython.parallel import prange

from .. import packed as pk

if not cython.compiled:
    vec3 = tuple
    tables_t = object

CENTER = cython.declare(cython.Py_ssize_t, pk.CENTER)
RADIUS = cython.declare(cython.Py_ssize_t, pk.RADIUS)
CORNER = cython.declare(cython.Py_ssize_t, pk.CORNER)
NORMAL = cython.declare(cython.Py_ssize_t, pk.NORMAL)
OWNER = cython.declare(cython.Py_ssize_t, pk.OWNER)
MASK_BITS = cython.declare(cython.Py_ssize_t, 63)   # shapes a bit mask of _may_block can hold
SIDE_MARGIN = cython.declare(cython.double, 1e-9)   # relative margin of _side's verdict
# columns of a sample bound (see shape_visibility)
END_A = cython.declare(cython.Py_ssize_t, 0)
BOUND_RADIUS = cython.declare(cython.Py_ssize_t, 3)
END_B = cython.declare(cython.Py_ssize_t, 4)

@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def sphere_roots(o: vec3, d: vec3, S: cython.pointer(tables_t), s: cython.Py_ssize_t) -> tuple[cython.double, cython.double]:
    """Both t of |o + t d - c| = r (d unit) for sphere s, in increasing order, or (inf, inf)
    where the ray misses the sphere or it lies wholly behind o."""
    row: cython.p_const_double = S.spheres
    at: cython.Py_ssize_t = s * SPHERE_COLUMNS
    ox: cython.double = o[0] - row[at + CENTER]
    oy: cython.double = o[1] - row[at + CENTER + 1]
    oz: cython.double = o[2] - row[at + CENTER + 2]
    b: cython.double = ox * d[0] + oy * d[1] + oz * d[2]
    c: cython.double = ox * ox + oy * oy + oz * oz - row[at + RADIUS] * row[at + RADIUS]
    disc: cython.double = b * b - c
    if disc < 0.0 or (b > 0.0 and c > 0.0):     # missed, or o outside and moving away: both t < 0
        return INF, INF
    # q = -(b + sign(b) sqrt(disc)) and c / q: the two roots without cancellation
    q: cython.double = -(b + copysign(sqrt(disc), b))
    if q == 0.0:
        return 0.0, 0.0
    other: cython.double = c / q
    if q <= other:
        return q, other
    return other, q


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def plane_t(o: vec3, d: vec3, S: cython.pointer(tables_t), q: cython.Py_ssize_t, t_max: cython.double) -> cython.double:
    """t where the ray meets rectangle q, or inf where it does not meet it before t_max (the
    rectangle's own extent is tested only for a t short of t_max). From its row of
    ``tables.plane_tests``."""
    row: cython.p_const_double = S.plane_tests
    at: cython.Py_ssize_t = q * TEST_COLUMNS
    denominator: cython.double = d[0] * row[at] + d[1] * row[at + 1] + d[2] * row[at + 2]
    numerator: cython.double = row[at + 3] - (o[0] * row[at] + o[1] * row[at + 1] + o[2] * row[at + 2])
    if denominator == 0.0 or (numerator > 0.0) != (denominator > 0.0):     # parallel, or t <= 0
        return INF
    t: cython.double = numerator / denominator
    if not (0.0 < t < t_max):
        return INF
    at += TEST_A
    a: cython.double = (o[0] + t * d[0]) * row[at] + (o[1] + t * d[1]) * row[at + 1] + (o[2] + t * d[2]) * row[at + 2] \
        - row[at + 3]
    if not (0.0 <= a <= 1.0):
        return INF
    at += TEST_B - TEST_A
    b: cython.double = (o[0] + t * d[0]) * row[at] + (o[1] + t * d[1]) * row[at + 1] + (o[2] + t * d[2]) * row[at + 2] \
        - row[at + 3]
    if 0.0 <= b <= 1.0:
        return t
    return INF


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def nearest_shape(o: vec3, d: vec3, S: cython.pointer(tables_t), first_id: cython.Py_ssize_t, t: cython.double,
                  prim: cython.longlong) -> tuple[cython.double, cython.longlong]:
    """(t, prim): the nearest exact shape along o + t d where nearer than the hit already
    found (t, prim), else that hit. Sphere s has id first_id + s, plane q first_id + S + q."""
    s: cython.Py_ssize_t
    q: cython.Py_ssize_t
    roots: tuple[cython.double, cython.double]
    root: cython.double
    for s in range(S.n_spheres):
        roots = sphere_roots(o, d, S, s)
        root = roots[0] if roots[0] > 0.0 else roots[1]
        if 0.0 < root < t:
            t, prim = root, first_id + s
    for q in range(S.n_planes):
        root = plane_t(o, d, S, q, t)
        if root < t:
            t, prim = root, first_id + S.n_spheres + q
    return t, prim


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def shape_blocks(o: vec3, d: vec3, S: cython.pointer(tables_t), t_max: cython.double) -> cython.bint:
    """Whether any exact shape lies on o + t d, 0 < t < t_max (the first one found answers)."""
    s: cython.Py_ssize_t
    q: cython.Py_ssize_t
    roots: tuple[cython.double, cython.double]
    for s in range(S.n_spheres):
        roots = sphere_roots(o, d, S, s)
        if 0.0 < roots[0] < t_max or 0.0 < roots[1] < t_max:
            return True
    for q in range(S.n_planes):
        if plane_t(o, d, S, q, t_max) < t_max:
            return True
    return False


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _tested(mask: cython.longlong, i: cython.Py_ssize_t) -> cython.bint:
    """Whether shape i is in a bit mask from _may_block (shapes past the MASK_BITS-th always are)."""
    return i >= MASK_BITS or (mask >> i) & 1 == 1


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _fan_distance2(x: vec3, p: vec3, bounds: cython.double[:, ::1], i: cython.Py_ssize_t) -> cython.double:
    """The squared distance from x to the triangle (p, a, b), a and b the ends of bound i's
    segment (a segment from p where a = b): the closest point by its Voronoi region, as in
    Ericson, Real-Time Collision Detection, 5.1.5."""
    abx: cython.double = bounds[i, END_B] - bounds[i, END_A]
    aby: cython.double = bounds[i, END_B + 1] - bounds[i, END_A + 1]
    abz: cython.double = bounds[i, END_B + 2] - bounds[i, END_A + 2]
    # the triangle's corners p (A), a (B), b (C); edges B - A and C - A, and x from each corner
    ex: cython.double = bounds[i, END_A] - p[0]
    ey: cython.double = bounds[i, END_A + 1] - p[1]
    ez: cython.double = bounds[i, END_A + 2] - p[2]
    fx: cython.double = ex + abx
    fy: cython.double = ey + aby
    fz: cython.double = ez + abz
    px: cython.double = x[0] - p[0]
    py: cython.double = x[1] - p[1]
    pz: cython.double = x[2] - p[2]
    d1: cython.double = ex * px + ey * py + ez * pz
    d2: cython.double = fx * px + fy * py + fz * pz
    u: cython.double
    v: cython.double
    if d1 <= 0.0 and d2 <= 0.0:
        u, v = 0.0, 0.0
    else:
        d3: cython.double = ex * (px - ex) + ey * (py - ey) + ez * (pz - ez)
        d4: cython.double = fx * (px - ex) + fy * (py - ey) + fz * (pz - ez)
        d5: cython.double = ex * (px - fx) + ey * (py - fy) + ez * (pz - fz)
        d6: cython.double = fx * (px - fx) + fy * (py - fy) + fz * (pz - fz)
        vc: cython.double = d1 * d4 - d3 * d2
        vb: cython.double = d5 * d2 - d1 * d6
        va: cython.double = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:
            u, v = 1.0, 0.0
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
            u, v = d1 / (d1 - d3), 0.0
        elif d6 >= 0.0 and d5 <= d6:
            u, v = 0.0, 1.0
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
            u, v = 0.0, d2 / (d2 - d6)
        elif va <= 0.0 and d4 - d3 >= 0.0 and d5 - d6 >= 0.0:
            v = (d4 - d3) / ((d4 - d3) + (d5 - d6))
            u = 1.0 - v
        else:
            u, v = vb / (va + vb + vc), vc / (va + vb + vc)
    px, py, pz = px - u * ex - v * fx, py - u * ey - v * fy, pz - u * ez - v * fz
    return px * px + py * py + pz * pz


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _may_block(p: vec3, o: vec3, bounds: cython.double[:, ::1], i: cython.Py_ssize_t,
               S: cython.pointer(tables_t)) -> tuple[cython.longlong, cython.longlong]:
    """Bit masks of the spheres and the planes that may block a shadow ray from p, which
    starts at o (p moved off its surface, to the side the ray leaves it) and runs parallel to
    the segment from p to a point of bound i (see ``shape_visibility``), as far.

    Those rays are the segments from p into the bound moved by o - p, and each segment from p
    into the bound lies within its radius of the triangle (p, a, b): a sphere further than
    r + radius from that triangle, moved, misses them all, and so does one wholly behind o
    (on the side of o - p's plane through o that no ray enters, as the sphere p lies on); a
    plane with o and the whole bound (moved) clearly on one side is crossed by none of them.
    The margins, far above rounding, keep every ray that the per-ray test could find blocked."""
    radius: cython.double = bounds[i, BOUND_RADIUS]
    one: cython.longlong = 1
    spheres_mask: cython.longlong = 0
    planes_mask: cython.longlong = 0
    s: cython.Py_ssize_t
    q: cython.Py_ssize_t
    reach: cython.double
    margin: cython.double
    x: vec3
    side_o: cython.double
    low: cython.double
    high: cython.double
    side_a: cython.double
    side_b: cython.double
    sx: cython.double = o[0] - p[0]
    sy: cython.double = o[1] - p[1]
    sz: cython.double = o[2] - p[2]
    scale: cython.double = 1.0 + fabs(p[0]) + fabs(p[1]) + fabs(p[2])     # of the coordinates, for the margins
    c: cython.Py_ssize_t
    for c in range(3):
        scale += fabs(bounds[i, END_A + c]) + fabs(bounds[i, END_B + c])
    shift: cython.double = sqrt(sx * sx + sy * sy + sz * sz)
    sphere: cython.p_const_double
    plane: cython.p_const_double
    at: cython.Py_ssize_t
    sphere = S.spheres
    for s in range(min(S.n_spheres, MASK_BITS)):
        at = s * SPHERE_COLUMNS
        x = (sphere[at + CENTER] - sx, sphere[at + CENTER + 1] - sy, sphere[at + CENTER + 2] - sz)
        margin = SIDE_MARGIN * (scale + fabs(x[0]) + fabs(x[1]) + fabs(x[2]) + sphere[at + RADIUS])
        # the centre's height over o's plane, times |o - p|: below -(r + margin) |o - p|, behind it
        if (x[0] - p[0]) * sx + (x[1] - p[1]) * sy + (x[2] - p[2]) * sz < -(sphere[at + RADIUS] + margin) * shift:
            continue
        reach = sphere[at + RADIUS] + radius + margin
        if _fan_distance2(x, p, bounds, i) <= reach * reach:
            spheres_mask |= one << s
    plane = S.planes
    for q in range(min(S.n_planes, MASK_BITS)):
        at = q * PLANE_COLUMNS
        side_o = ((o[0] - plane[at + CORNER]) * plane[at + NORMAL] + (o[1] - plane[at + CORNER + 1]) * plane[at + NORMAL + 1]
                  + (o[2] - plane[at + CORNER + 2]) * plane[at + NORMAL + 2])
        side_a = ((bounds[i, END_A] + sx - plane[at + CORNER]) * plane[at + NORMAL]
                  + (bounds[i, END_A + 1] + sy - plane[at + CORNER + 1]) * plane[at + NORMAL + 1]
                  + (bounds[i, END_A + 2] + sz - plane[at + CORNER + 2]) * plane[at + NORMAL + 2])
        side_b = ((bounds[i, END_B] + sx - plane[at + CORNER]) * plane[at + NORMAL]
                  + (bounds[i, END_B + 1] + sy - plane[at + CORNER + 1]) * plane[at + NORMAL + 1]
                  + (bounds[i, END_B + 2] + sz - plane[at + CORNER + 2]) * plane[at + NORMAL + 2])
        margin = SIDE_MARGIN * (scale + fabs(plane[at + CORNER]) + fabs(plane[at + CORNER + 1])
                                + fabs(plane[at + CORNER + 2]))
        low, high = min(side_a, side_b) - radius, max(side_a, side_b) + radius
        if not ((side_o > margin and low > margin) or (side_o < -margin and high < -margin)):
            planes_mask |= one << q
    return spheres_mask, planes_mask


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _light_masks(p: vec3, N: vec3, G: vec3, bounds: cython.double[:, ::1], i: cython.Py_ssize_t,
                 S: cython.pointer(tables_t)) -> tuple[cython.double, cython.longlong, cython.longlong]:
    """For the rows of the light of row i at point p (shading normal N, geometric G): the vis
    all its rows have where one settles them all (-1 where not), and the masks of the shapes
    their shadow rays must be tested against (all bits for a light without a bound)."""
    if bounds[i, BOUND_RADIUS] < 0.0:
        return -1.0, -1, -1
    side: cython.int = _side(p, N, bounds, i)
    if side < 0:
        return 0.0, 0, 0                 # every sample behind the surface
    masks: tuple[cython.longlong, cython.longlong]
    other: tuple[cython.longlong, cython.longlong]
    # the rays leave along +G or -G as the sample lies; a bound on both sides takes both
    lean: cython.int = _side(p, G, bounds, i)
    if lean != 0:
        masks = _may_block(p, offset_origin(p, G, (lean * G[0], lean * G[1], lean * G[2])), bounds, i, S)
    else:
        masks = _may_block(p, offset_origin(p, G, G), bounds, i, S)
        other = _may_block(p, offset_origin(p, G, (-G[0], -G[1], -G[2])), bounds, i, S)
        masks = (masks[0] | other[0], masks[1] | other[1])
    if side > 0 and masks[0] == 0 and masks[1] == 0:
        return 1.0, 0, 0                 # every sample in front, and no shape between
    return -1.0, masks[0], masks[1]


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _side(p: vec3, N: vec3, bounds: cython.double[:, ::1], i: cython.Py_ssize_t) -> cython.int:
    """1 where all of bound i (an area light's samples) lies in front of the surface at p
    (normal N), so that N.L > 0 towards each sample; -1 where all of it lies behind; 0 where
    it straddles the surface's plane or row i has no bound. The margin, far above rounding,
    keeps the verdict that of N.L for every sample."""
    radius: cython.double = bounds[i, BOUND_RADIUS]
    if radius < 0.0:
        return 0
    ax: cython.double = bounds[i, END_A] - p[0]
    ay: cython.double = bounds[i, END_A + 1] - p[1]
    az: cython.double = bounds[i, END_A + 2] - p[2]
    bx: cython.double = bounds[i, END_B] - p[0]
    by: cython.double = bounds[i, END_B + 1] - p[1]
    bz: cython.double = bounds[i, END_B + 2] - p[2]
    n_dot_a: cython.double = N[0] * ax + N[1] * ay + N[2] * az
    n_dot_b: cython.double = N[0] * bx + N[1] * by + N[2] * bz
    margin: cython.double = radius + SIDE_MARGIN * (1.0 + fabs(ax) + fabs(ay) + fabs(az) + fabs(bx) + fabs(by)
                                                    + fabs(bz) + radius)
    if min(n_dot_a, n_dot_b) > margin:
        return 1
    if max(n_dot_a, n_dot_b) < -margin:
        return -1
    return 0


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _transmittance(o: vec3, d: vec3, t_max: cython.double, S: cython.pointer(tables_t),
                   spheres_mask: cython.longlong, planes_mask: cython.longlong) -> cython.double:
    """The product of kt over every crossing of an exact surface (of those in the masks) along
    o + t d, 0 < t < t_max (0 as soon as an opaque one is crossed)."""
    factor: cython.double = 1.0
    s: cython.Py_ssize_t
    q: cython.Py_ssize_t
    roots: tuple[cython.double, cython.double]
    for s in range(S.n_spheres):
        if not _tested(spheres_mask, s):
            continue
        roots = sphere_roots(o, d, S, s)
        if 0.0 < roots[0] < t_max:
            factor *= S.sphere_kt[s]
        if 0.0 < roots[1] < t_max:
            factor *= S.sphere_kt[s]
        if factor == 0.0:
            return 0.0
    for q in range(S.n_planes):
        if _tested(planes_mask, q) and plane_t(o, d, S, q, t_max) < t_max:
            factor *= S.plane_kt[q]
            if factor == 0.0:
                return 0.0
    return factor


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def shape_visibility(p: vec3, N: vec3, G: vec3, lights: cython.double[:, ::1], bounds: cython.double[:, ::1],
                     S: cython.pointer(tables_t), vis: cython.double[:, ::1], k: cython.Py_ssize_t) -> cython.void:
    """vis[k, i] for every light row i: the light let through by the exact shapes on the shadow
    ray from p (shading normal N, geometric G) towards the row's position (along -direction
    for a directional light).

    A row the surface faces away from (N.L <= 0) or outside its spot cone sends no light, so it
    needs no shadow ray: its vis is 0. bounds (K, 7): per row, a capsule holding the samples of
    its light, the points within a radius of the segment from a to b (b = a: a ball), as a (3),
    radius, b (3); radius -1 for none (and then only columns 0-3 are read). The shapes that
    cannot shadow a point from any point of the capsule are passed over for all the light's
    rows, and a point with the whole capsule in front of it and no shape between, or the whole
    capsule behind it, is settled for all of them at once (1 or 0, what each row would give)."""
    i: cython.Py_ssize_t
    light: incident_t
    owner: cython.double = -1.0
    settled: tuple[cython.double, cython.longlong, cython.longlong] = (-1.0, -1, -1)
    for i in range(lights.shape[0]):
        if lights[i, OWNER] != owner:
            owner = lights[i, OWNER]
            settled = _light_masks(p, N, G, bounds, i, S)
        if settled[0] >= 0.0:
            vis[k, i] = settled[0]
            continue
        light = incident(lights, i, p)
        if N[0] * light[0][0] + N[1] * light[0][1] + N[2] * light[0][2] <= 0.0 or light[3] == 0.0:
            vis[k, i] = 0.0
            continue
        vis[k, i] = _transmittance(offset_origin(p, G, light[0]), light[0], light[1], S, settled[1], settled[2])
