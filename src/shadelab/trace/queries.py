"""The ray queries of a packed scene, compiled: the closest hit among its triangles (Embree) and
its exact shapes, the any-hit test along a segment, the light a shadow ray lets through, and a
point's visibility of each light row. Each is a C function that a compiled loop calls for one
ray without the GIL (the path tracer traces whole paths with them, paths.py), and each has a
form over arrays of rays for Python (``Geometry``), its rays spread over the cores.

A hit record is (t, prim, b1, b2) as rays.py defines it: prim < T a triangle (b1, b2 its
barycentrics), then the spheres, then the planes; a miss (inf, -1, 0, 0). A shadow ray is
filtered by the transparent surfaces it crosses: the light let through is the product of their
kt, 0 past MAX_CROSSINGS of them.
"""

from __future__ import annotations

import cython
from cython.cimports.libc.math import sqrt
from cython.cimports.shadelab.model import INF, incident, incident_t
from cython.cimports.shadelab.trace.embree import triangle_blocked, triangle_hit
from cython.cimports.shadelab.trace.rays import offset_origin
from cython.cimports.shadelab.trace.shapes import nearest_shape, shape_blocks, shape_visibility
from cython.cimports.shadelab.trace.tables import Tables, tables_of, tables_t
from cython.cimports.shadelab.vec import dot
from cython.parallel import prange

if not cython.compiled:
    vec3 = hit_t = tuple
    tables_t = object

MAX_CROSSINGS = 16      # transparent surfaces one shadow ray may pass through before it counts as blocked
_CROSSINGS = cython.declare(cython.int, MAX_CROSSINGS)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def closest(S: cython.pointer(tables_t), o: vec3, d: vec3) -> hit_t:
    """The hit record of the nearest surface along o + t d (d unit), t > 0."""
    hit: hit_t = triangle_hit(S.triangles, o, d, INF)
    nearest: tuple[cython.double, cython.longlong] = nearest_shape(o, d, S, S.n_triangles, hit[0], hit[1])
    if nearest[1] != hit[1]:
        return nearest[0], nearest[1], 0.0, 0.0
    return hit


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def blocked(S: cython.pointer(tables_t), o: vec3, d: vec3, t_max: cython.double) -> cython.bint:
    """Whether any surface, transparent or not, lies on o + t d, 0 < t < t_max."""
    return shape_blocks(o, d, S, t_max) or triangle_blocked(S.triangles, o, d, t_max)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def sees(S: cython.pointer(tables_t), p: vec3, G: vec3, y: vec3, margin: cython.double) -> cython.bint:
    """Whether nothing lies between the surface point p (geometric normal G) and the point y
    on another surface, but for the last ``margin`` before y. The ray leaves from p moved off
    its surface and is aimed from there at y, so that it ends short of y's own surface however
    far the offset moved it (aimed from p, a ray whose offset carried it towards y further
    than the margin would meet y's surface and count it as a blocker)."""
    o: vec3 = (y[0] - p[0], y[1] - p[1], y[2] - p[2])
    o = offset_origin(p, G, o)
    d: vec3 = (y[0] - o[0], y[1] - o[1], y[2] - o[2])
    distance: cython.double = sqrt(dot(d, d))
    if distance <= margin:
        return True
    d = (d[0] / distance, d[1] / distance, d[2] / distance)
    return not blocked(S, o, d, distance - margin)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def triangle_transmittance(S: cython.pointer(tables_t), o: vec3, d: vec3, t_max: cython.double) -> cython.double:
    """The product of kt over the triangles o + t d crosses before t_max: 0 where one is opaque
    or more than MAX_CROSSINGS are crossed (one any-hit query where no triangle lets light
    through)."""
    if not S.triangles:
        return 1.0
    if not S.transparent:
        return 0.0 if triangle_blocked(S.triangles, o, d, t_max) else 1.0
    factor: cython.double = 1.0
    crossing: cython.int
    hit: hit_t
    prim: cython.Py_ssize_t
    for crossing in range(_CROSSINGS):
        hit = triangle_hit(S.triangles, o, d, t_max)
        if hit[1] < 0:
            return factor
        prim = hit[1]
        factor *= S.triangle_kt[prim]
        if factor == 0.0:
            return 0.0
        # on past the surface crossed, for the next query
        o = offset_origin((o[0] + hit[0] * d[0], o[1] + hit[0] * d[1], o[2] + hit[0] * d[2]),
                          (S.face_normals[3 * prim], S.face_normals[3 * prim + 1], S.face_normals[3 * prim + 2]), d)
        t_max = t_max - hit[0]
    return 0.0


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def point_visibility(S: cython.pointer(tables_t), p: vec3, N: vec3, G: vec3, lights: cython.double[:, ::1],
                     bounds: cython.double[:, ::1], vis: cython.double[:, ::1], k: cython.Py_ssize_t) -> cython.void:
    """vis[k, i], 0 (blocked) to 1 (free), for every light row i at point p (shading normal N,
    geometric normal G): the exact shapes' share (``shapes.shape_visibility``, with the sample
    bounds ``bounds``) times the triangles' along the same shadow ray."""
    i: cython.Py_ssize_t
    light: incident_t
    shape_visibility(p, N, G, lights, bounds, S, vis, k)
    if not S.triangles:
        return
    for i in range(lights.shape[0]):
        if vis[k, i] > 0.0:
            light = incident(lights, i, p)
            vis[k, i] *= triangle_transmittance(S, offset_origin(p, G, light[0]), light[0], light[1])


def closest_hits(tables: Tables, origins: cython.double[:, ::1], dirs: cython.double[:, ::1], t: cython.double[::1],
                 prim: cython.longlong[::1], b1: cython.double[::1], b2: cython.double[::1]):
    """``closest`` of every ray (P, 3), into the hit record arrays (P,)."""
    S: cython.pointer(tables_t) = tables_of(tables)
    k: cython.Py_ssize_t
    hit: hit_t
    for k in prange(origins.shape[0], nogil=True, schedule="dynamic", chunksize=256):
        hit = closest(S, (origins[k, 0], origins[k, 1], origins[k, 2]), (dirs[k, 0], dirs[k, 1], dirs[k, 2]))
        t[k], prim[k], b1[k], b2[k] = hit[0], hit[1], hit[2], hit[3]


def blocked_rays(tables: Tables, origins: cython.double[:, ::1], dirs: cython.double[:, ::1],
                 t_max: cython.double[::1], out: cython.uchar[::1]):
    """``blocked`` of every segment (P,)."""
    S: cython.pointer(tables_t) = tables_of(tables)
    k: cython.Py_ssize_t
    for k in prange(origins.shape[0], nogil=True, schedule="dynamic", chunksize=256):
        out[k] = blocked(S, (origins[k, 0], origins[k, 1], origins[k, 2]), (dirs[k, 0], dirs[k, 1], dirs[k, 2]),
                         t_max[k])


def visibility(tables: Tables, points: cython.double[:, ::1], normals: cython.double[:, ::1],
               geometric: cython.double[:, ::1], lights: cython.double[:, ::1], bounds: cython.double[:, ::1],
               vis: cython.double[:, ::1]):
    """``point_visibility`` of every point (P, 3) into vis (P, K)."""
    S: cython.pointer(tables_t) = tables_of(tables)
    k: cython.Py_ssize_t
    for k in prange(points.shape[0], nogil=True, schedule="dynamic", chunksize=64):
        point_visibility(S, (points[k, 0], points[k, 1], points[k, 2]), (normals[k, 0], normals[k, 1], normals[k, 2]),
                         (geometric[k, 0], geometric[k, 1], geometric[k, 2]), lights, bounds, vis, k)
