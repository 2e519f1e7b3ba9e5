"""The exact shapes of the ray tracer, compiled: spheres and rectangles (planes) met by rays,
the closest hit among them, the slab test against a box, and the light they let through
along shadow rays.

A ray o + t d (d unit) meets the sphere |x - c| = r where t^2 + 2 b t + c' = 0, b = (o - c).d,
c' = |o - c|^2 - r^2, and the rectangle (corner q, unit normal n, dual axes f1, f2) at
t = (q - o).n / d.n where the point's a = (x - q).f1 and b = (x - q).f2 both lie in [0, 1].
The tables are those of ``packed`` (SPHERE_COLUMNS and PLANE_COLUMNS per row).
"""

from __future__ import annotations

import cython
from cython.cimports.libc.math import copysign, sqrt
from cython.cimports.shadelab.model import INF, incident, incident_t
from cython.cimports.shadelab.trace.rays import offset_origin
from cython.cimports.shadelab.vec import vec3
from cython.parallel import prange

from .. import packed as pk

if not cython.compiled:
    vec3 = tuple

CENTER = cython.declare(cython.Py_ssize_t, pk.CENTER)
RADIUS = cython.declare(cython.Py_ssize_t, pk.RADIUS)
CORNER = cython.declare(cython.Py_ssize_t, pk.CORNER)
NORMAL = cython.declare(cython.Py_ssize_t, pk.NORMAL)
AXIS_A = cython.declare(cython.Py_ssize_t, pk.AXIS_A)
AXIS_B = cython.declare(cython.Py_ssize_t, pk.AXIS_B)
OWNER = cython.declare(cython.Py_ssize_t, pk.OWNER)
MASK_BITS = cython.declare(cython.Py_ssize_t, 63)   # shapes a bit mask of _may_block can hold

real = cython.fused_type(cython.float, cython.double)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def sphere_roots(o: vec3, d: vec3, spheres: cython.double[:, ::1],
                 s: cython.Py_ssize_t) -> tuple[cython.double, cython.double]:
    """Both t of |o + t d - c| = r (d unit) for sphere s of the table, in increasing order, or
    (inf, inf) where the ray misses the sphere or it lies wholly behind o. (Tables and indices,
    not row views, in every hot loop here: a view per ray costs more than the arithmetic.)"""
    ox: cython.double = o[0] - spheres[s, CENTER]
    oy: cython.double = o[1] - spheres[s, CENTER + 1]
    oz: cython.double = o[2] - spheres[s, CENTER + 2]
    b: cython.double = ox * d[0] + oy * d[1] + oz * d[2]
    c: cython.double = ox * ox + oy * oy + oz * oz - spheres[s, RADIUS] * spheres[s, RADIUS]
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
def plane_t(o: vec3, d: vec3, planes: cython.double[:, ::1], q: cython.Py_ssize_t) -> cython.double:
    """t where the ray meets rectangle q of the table, or inf."""
    denominator: cython.double = d[0] * planes[q, NORMAL] + d[1] * planes[q, NORMAL + 1] + d[2] * planes[q, NORMAL + 2]
    if denominator == 0.0:
        return INF
    qx: cython.double = planes[q, CORNER] - o[0]
    qy: cython.double = planes[q, CORNER + 1] - o[1]
    qz: cython.double = planes[q, CORNER + 2] - o[2]
    numerator: cython.double = qx * planes[q, NORMAL] + qy * planes[q, NORMAL + 1] + qz * planes[q, NORMAL + 2]
    if (numerator > 0.0) != (denominator > 0.0):     # t <= 0, told without dividing
        return INF
    t: cython.double = numerator / denominator
    if not t > 0.0:
        return INF
    # the hit point minus the corner, and its coordinates (a, b) over the rectangle
    hx: cython.double = t * d[0] - qx
    hy: cython.double = t * d[1] - qy
    hz: cython.double = t * d[2] - qz
    a: cython.double = hx * planes[q, AXIS_A] + hy * planes[q, AXIS_A + 1] + hz * planes[q, AXIS_A + 2]
    b: cython.double = hx * planes[q, AXIS_B] + hy * planes[q, AXIS_B + 1] + hz * planes[q, AXIS_B + 2]
    if 0.0 <= a <= 1.0 and 0.0 <= b <= 1.0:
        return t
    return INF


def intersect_shapes(origins: cython.double[:, ::1], dirs: cython.double[:, ::1], spheres: cython.double[:, ::1],
                     planes: cython.double[:, ::1], first_id: cython.Py_ssize_t, t: cython.double[::1],
                     prim: cython.longlong[::1]):
    """Closest hit against the exact spheres and planes, where nearer than the hit already in
    (t, prim) (the meshes' hit, or inf and -1). Sphere s gets id first_id + s, plane q
    first_id + S + q."""
    k: cython.Py_ssize_t
    s: cython.Py_ssize_t
    q: cython.Py_ssize_t
    o: vec3
    d: vec3
    roots: tuple[cython.double, cython.double]
    root: cython.double
    nearest: cython.double
    which: cython.longlong
    n_spheres: cython.Py_ssize_t = spheres.shape[0]
    for k in prange(origins.shape[0], nogil=True):
        o = (origins[k, 0], origins[k, 1], origins[k, 2])
        d = (dirs[k, 0], dirs[k, 1], dirs[k, 2])
        nearest, which = t[k], prim[k]
        for s in range(n_spheres):
            roots = sphere_roots(o, d, spheres, s)
            root = roots[0] if roots[0] > 0.0 else roots[1]
            if 0.0 < root < nearest:
                nearest, which = root, first_id + s
        for q in range(planes.shape[0]):
            root = plane_t(o, d, planes, q)
            if root < nearest:
                nearest, which = root, first_id + n_spheres + q
        t[k], prim[k] = nearest, which


def meet_box(origins: real[:, ::1], dirs: real[:, ::1], t_max: real[::1], low: cython.double[::1],
             high: cython.double[::1], meets: cython.uchar[::1]):
    """meets (P,): whether each ray, over 0 < t < t_max (t_max empty: no end), passes through
    the box [low, high] (the slab test); a ray that misses the box of all triangles need not be
    asked of Embree."""
    k: cython.Py_ssize_t
    c: cython.Py_ssize_t
    near: cython.double
    far: cython.double
    ta: cython.double
    tb: cython.double
    bounded: cython.bint = t_max.shape[0] > 0
    for k in prange(origins.shape[0], nogil=True):
        near, far = 0.0, INF
        if bounded:
            far = t_max[k]
        for c in range(3):
            if dirs[k, c] == 0.0:
                if origins[k, c] < low[c] or origins[k, c] > high[c]:
                    far = -1.0
                continue
            ta = (low[c] - origins[k, c]) / dirs[k, c]
            tb = (high[c] - origins[k, c]) / dirs[k, c]
            near, far = max(near, min(ta, tb)), min(far, max(ta, tb))
        meets[k] = near <= far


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
def _may_block(p: vec3, balls: cython.double[:, ::1], i: cython.Py_ssize_t, spheres: cython.double[:, ::1],
               planes: cython.double[:, ::1]) -> tuple[cython.longlong, cython.longlong]:
    """Bit masks of the spheres and the planes that may lie between p and some point of ball i
    (centre, radius) holding an area light's samples; all bits where its radius < 0.

    A sphere further than r + radius from the segment from p to the centre misses every
    segment from p into the ball; a plane with p and the whole ball on one side is crossed by
    none of them."""
    if balls[i, 3] < 0.0:
        return -1, -1
    one: cython.longlong = 1
    spheres_mask: cython.longlong = 0
    planes_mask: cython.longlong = 0
    s: cython.Py_ssize_t
    q: cython.Py_ssize_t
    ax: cython.double = balls[i, 0] - p[0]
    ay: cython.double = balls[i, 1] - p[1]
    az: cython.double = balls[i, 2] - p[2]
    length2: cython.double = ax * ax + ay * ay + az * az
    cx: cython.double
    cy: cython.double
    cz: cython.double
    t: cython.double
    reach: cython.double
    side_p: cython.double
    side_c: cython.double
    for s in range(min(spheres.shape[0], MASK_BITS)):
        cx = spheres[s, CENTER] - p[0]
        cy = spheres[s, CENTER + 1] - p[1]
        cz = spheres[s, CENTER + 2] - p[2]
        t = min(1.0, max(0.0, (cx * ax + cy * ay + cz * az) / length2)) if length2 > 0.0 else 0.0
        cx, cy, cz = cx - t * ax, cy - t * ay, cz - t * az
        reach = spheres[s, RADIUS] + balls[i, 3]
        if cx * cx + cy * cy + cz * cz <= reach * reach:
            spheres_mask |= one << s
    for q in range(min(planes.shape[0], MASK_BITS)):
        side_p = ((p[0] - planes[q, CORNER]) * planes[q, NORMAL] + (p[1] - planes[q, CORNER + 1]) * planes[q, NORMAL + 1]
                  + (p[2] - planes[q, CORNER + 2]) * planes[q, NORMAL + 2])
        side_c = ((balls[i, 0] - planes[q, CORNER]) * planes[q, NORMAL]
                  + (balls[i, 1] - planes[q, CORNER + 1]) * planes[q, NORMAL + 1]
                  + (balls[i, 2] - planes[q, CORNER + 2]) * planes[q, NORMAL + 2])
        if side_p * side_c < 0.0 or abs(side_c) <= balls[i, 3]:
            planes_mask |= one << q
    return spheres_mask, planes_mask


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _transmittance(o: vec3, d: vec3, t_max: cython.double, spheres: cython.double[:, ::1],
                   sphere_kt: cython.double[::1], planes: cython.double[:, ::1], plane_kt: cython.double[::1],
                   spheres_mask: cython.longlong, planes_mask: cython.longlong) -> cython.double:
    """The product of kt over every crossing of an exact surface (of those in the masks) along
    o + t d, 0 < t < t_max (0 as soon as an opaque one is crossed)."""
    factor: cython.double = 1.0
    s: cython.Py_ssize_t
    q: cython.Py_ssize_t
    roots: tuple[cython.double, cython.double]
    for s in range(spheres.shape[0]):
        if not _tested(spheres_mask, s):
            continue
        roots = sphere_roots(o, d, spheres, s)
        if 0.0 < roots[0] < t_max:
            factor *= sphere_kt[s]
        if 0.0 < roots[1] < t_max:
            factor *= sphere_kt[s]
        if factor == 0.0:
            return 0.0
    for q in range(planes.shape[0]):
        if _tested(planes_mask, q) and plane_t(o, d, planes, q) < t_max:
            factor *= plane_kt[q]
            if factor == 0.0:
                return 0.0
    return factor


def shadow_shapes(points: cython.double[:, ::1], normals: cython.double[:, ::1], geometric: cython.double[:, ::1],
                  lights: cython.double[:, ::1], balls: cython.double[:, ::1], spheres: cython.double[:, ::1],
                  sphere_kt: cython.double[::1], planes: cython.double[:, ::1], plane_kt: cython.double[::1],
                  vis: cython.double[:, ::1]):
    """vis (P, K): per point and light row, the light let through by the exact shapes on the
    shadow ray towards the row's position (along -direction for a directional light).

    A row the surface faces away from (N.L <= 0) or outside its spot cone sends no light, so it
    needs no shadow ray: its vis is 0. balls (K, 4): the ball holding the samples of each row's
    light (radius -1 for none), so that the shapes that cannot shadow a point from any of an
    area light's samples are passed over for all of them."""
    k: cython.Py_ssize_t
    i: cython.Py_ssize_t
    p: vec3
    N: vec3
    G: vec3
    light: incident_t
    owner: cython.double
    masks: tuple[cython.longlong, cython.longlong]
    for k in prange(points.shape[0], nogil=True):
        p = (points[k, 0], points[k, 1], points[k, 2])
        N = (normals[k, 0], normals[k, 1], normals[k, 2])
        G = (geometric[k, 0], geometric[k, 1], geometric[k, 2])
        owner = -1.0
        masks = (-1, -1)
        for i in range(lights.shape[0]):
            light = incident(lights, i, p)
            if N[0] * light[0][0] + N[1] * light[0][1] + N[2] * light[0][2] <= 0.0 or light[3] == 0.0:
                vis[k, i] = 0.0
                continue
            if lights[i, OWNER] != owner:
                owner = lights[i, OWNER]
                masks = _may_block(p, balls, i, spheres, planes)
            vis[k, i] = _transmittance(offset_origin(p, G, light[0]), light[0], light[1], spheres, sphere_kt,
                                       planes, plane_kt, masks[0], masks[1])
