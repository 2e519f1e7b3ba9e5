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
from cython.cimports.shadelab.trace.shapes import nearest_shape, shape_visibility
from cython.cimports.shadelab.vec import dot
from cython.parallel import prange

if not cython.compiled:
    vec3 = hit_t = tuple

MAX_CROSSINGS = 16      # transparent surfaces one shadow ray may pass through before it counts as blocked
_CROSSINGS = cython.declare(cython.int, MAX_CROSSINGS)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def closest(triangles: cython.size_t, n_triangles: cython.Py_ssize_t, o: vec3, d: vec3,
            spheres: cython.double[:, ::1], planes: cython.double[:, ::1]) -> hit_t:
    """The hit record of the nearest surface along o + t d (d unit), t > 0."""
    hit: hit_t = triangle_hit(triangles, o, d, INF)
    nearest: tuple[cython.double, cython.longlong] = nearest_shape(o, d, spheres, planes, n_triangles, hit[0], hit[1])
    if nearest[1] != hit[1]:
        return nearest[0], nearest[1], 0.0, 0.0
    return hit


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def blocked(triangles: cython.size_t, o: vec3, d: vec3, t_max: cython.double, spheres: cython.double[:, ::1],
            planes: cython.double[:, ::1]) -> cython.bint:
    """Whether any surface, transparent or not, lies on o + t d, 0 < t < t_max."""
    if nearest_shape(o, d, spheres, planes, 0, t_max, -1)[1] >= 0:
        return True
    return triangle_blocked(triangles, o, d, t_max)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def sees(triangles: cython.size_t, p: vec3, G: vec3, y: vec3, margin: cython.double, spheres: cython.double[:, ::1],
         planes: cython.double[:, ::1]) -> cython.bint:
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
    return not blocked(triangles, o, d, distance - margin, spheres, planes)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def triangle_transmittance(triangles: cython.size_t, o: vec3, d: vec3, t_max: cython.double,
                           triangle_kt: cython.double[::1], transparent: cython.bint,
                           face_normals: cython.double[:, ::1]) -> cython.double:
    """The product of kt over the triangles o + t d crosses before t_max: 0 where one is opaque
    or more than MAX_CROSSINGS are crossed. ``transparent``: whether any triangle has kt > 0
    (else one any-hit query answers)."""
    if not triangles:
        return 1.0
    if not transparent:
        return 0.0 if triangle_blocked(triangles, o, d, t_max) else 1.0
    factor: cython.double = 1.0
    crossing: cython.int
    hit: hit_t
    prim: cython.Py_ssize_t
    for crossing in range(_CROSSINGS):
        hit = triangle_hit(triangles, o, d, t_max)
        if hit[1] < 0:
            return factor
        prim = hit[1]
        factor *= triangle_kt[prim]
        if factor == 0.0:
            return 0.0
        # on past the surface crossed, for the next query
        o = offset_origin((o[0] + hit[0] * d[0], o[1] + hit[0] * d[1], o[2] + hit[0] * d[2]),
                          (face_normals[prim, 0], face_normals[prim, 1], face_normals[prim, 2]), d)
        t_max = t_max - hit[0]
    return 0.0


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def point_visibility(triangles: cython.size_t, p: vec3, N: vec3, G: vec3, lights: cython.double[:, ::1],
                     bounds: cython.double[:, ::1], spheres: cython.double[:, ::1], sphere_kt: cython.double[::1],
                     planes: cython.double[:, ::1], plane_kt: cython.double[::1], triangle_kt: cython.double[::1],
                     transparent: cython.bint, face_normals: cython.double[:, ::1], vis: cython.double[:, ::1],
                     k: cython.Py_ssize_t) -> cython.void:
    """vis[k, i], 0 (blocked) to 1 (free), for every light row i at point p (shading normal N,
    geometric normal G): the exact shapes' share (``shapes.shape_visibility``, with the sample
    bounds ``bounds``) times the triangles' along the same shadow ray."""
    i: cython.Py_ssize_t
    light: incident_t
    shape_visibility(p, N, G, lights, bounds, spheres, sphere_kt, planes, plane_kt, vis, k)
    if not triangles:
        return
    for i in range(lights.shape[0]):
        if vis[k, i] > 0.0:
            light = incident(lights, i, p)
            vis[k, i] *= triangle_transmittance(triangles, offset_origin(p, G, light[0]), light[0], light[1],
                                                triangle_kt, transparent, face_normals)


def closest_hits(triangles: cython.size_t, n_triangles: cython.Py_ssize_t, origins: cython.double[:, ::1],
                 dirs: cython.double[:, ::1], spheres: cython.double[:, ::1], planes: cython.double[:, ::1],
                 t: cython.double[::1], prim: cython.longlong[::1], b1: cython.double[::1], b2: cython.double[::1]):
    """``closest`` of every ray (P, 3), into the hit record arrays (P,)."""
    k: cython.Py_ssize_t
    hit: hit_t
    for k in prange(origins.shape[0], nogil=True, schedule="dynamic", chunksize=256):
        hit = closest(triangles, n_triangles, (origins[k, 0], origins[k, 1], origins[k, 2]),
                      (dirs[k, 0], dirs[k, 1], dirs[k, 2]), spheres, planes)
        t[k], prim[k], b1[k], b2[k] = hit[0], hit[1], hit[2], hit[3]


def blocked_rays(triangles: cython.size_t, origins: cython.double[:, ::1], dirs: cython.double[:, ::1],
                 t_max: cython.double[::1], spheres: cython.double[:, ::1], planes: cython.double[:, ::1],
                 out: cython.uchar[::1]):
    """``blocked`` of every segment (P,)."""
    k: cython.Py_ssize_t
    for k in prange(origins.shape[0], nogil=True, schedule="dynamic", chunksize=256):
        out[k] = blocked(triangles, (origins[k, 0], origins[k, 1], origins[k, 2]),
                         (dirs[k, 0], dirs[k, 1], dirs[k, 2]), t_max[k], spheres, planes)


def visibility(triangles: cython.size_t, points: cython.double[:, ::1], normals: cython.double[:, ::1],
               geometric: cython.double[:, ::1], lights: cython.double[:, ::1], bounds: cython.double[:, ::1],
               spheres: cython.double[:, ::1], sphere_kt: cython.double[::1], planes: cython.double[:, ::1],
               plane_kt: cython.double[::1], triangle_kt: cython.double[::1], transparent: cython.bint,
               face_normals: cython.double[:, ::1], vis: cython.double[:, ::1]):
    """``point_visibility`` of every point (P, 3) into vis (P, K)."""
    k: cython.Py_ssize_t
    for k in prange(points.shape[0], nogil=True, schedule="dynamic", chunksize=64):
        point_visibility(triangles, (points[k, 0], points[k, 1], points[k, 2]),
                         (normals[k, 0], normals[k, 1], normals[k, 2]),
                         (geometric[k, 0], geometric[k, 1], geometric[k, 2]), lights, bounds, spheres, sphere_kt,
                         planes, plane_kt, triangle_kt, transparent, face_normals, vis, k)
