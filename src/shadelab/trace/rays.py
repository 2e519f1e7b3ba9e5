"""Rays of the ray tracers, compiled: primary rays, hit records to surface points, the offset off
a surface, and refracted rays.

A ray is an origin o and a unit direction d, its points o + t d for t > 0. A hit record is
(t, prim, b1, b2) as in the rasterizer's buffer, over one id space for all a ray can hit:
prim < T is triangle prim (b1, b2 its barycentrics), T <= prim < T + S sphere prim - T, and
the planes after the spheres; a miss is prim = -1, t = inf.

Directions follow the package's convention (vec.py): N, V, L, R and T all point away from the
surface, V towards where the ray came from, so a ray arriving along d has V = -d, and the
mirror ray leaves along R = model.reflect(V, N).
"""

from __future__ import annotations

import cython
from cython.cimports.libc.math import fabs, sqrt
from cython.cimports.shadelab.model import reflect, surface_point, surface_t
from cython.cimports.shadelab.trace.tables import PLANE_COLUMNS, SPHERE_COLUMNS, Tables, tables_of, tables_t
from cython.cimports.shadelab.vec import dot, normalize
from cython.parallel import prange

from .. import packed as pk

if not cython.compiled:        # C types that rays.pxd declares for the compiler
    vec3 = hit_surface_t = tuple
    tables_t = object

# Shadow acne, and a mirror that sees itself: a ray leaving a surface point computed in finite
# precision can hit that same surface at t ~ 0. Every ray that leaves a surface starts
# RAY_OFFSET * (1 + |p|_max) away from it, along the geometric normal, on the side it travels.
# The error of a hit point grows with its coordinates (Embree stores vertices in float32, 6e-8
# relative), so the offset does too.
RAY_OFFSET = 1e-4
OFFSET = RAY_OFFSET          # the same, as a C constant

# Where a ray's weight goes, by the first bounce it took (for the reflected/transmitted AOVs).
PRIMARY, REFLECTED, TRANSMITTED = 0, 1, 2

# the packed tables' columns, as C constants of this module
CENTER, RADIUS, CORNER, NORMAL = pk.CENTER, pk.RADIUS, pk.CORNER, pk.NORMAL
KR, KT, IOR = pk.KR, pk.KT, pk.IOR


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def camera_ray(pixel: cython.Py_ssize_t, width: cython.Py_ssize_t, height: cython.Py_ssize_t, fx: cython.double,
               fy: cython.double, frame: cython.double[:, ::1], ortho: cython.bint) -> tuple[vec3, vec3]:
    """(o, d): the ray through (fx, fy) in [0, 1)^2 within pixel ``pixel`` (row-major), the
    compiled form of ``Camera.rays``. frame : (5, 3) from ``packed.camera_frame``: the eye
    position, the right, up and forward unit vectors, and (sx, sy, 0), the half-width and
    half-height of the image at unit distance (perspective) or in scene units (orthographic)."""
    a: cython.double = (2.0 * (pixel % width + fx) / width - 1.0) * frame[4, 0]
    b: cython.double = (1.0 - 2.0 * (pixel // width + fy) / height) * frame[4, 1]
    if ortho:
        return ((frame[0, 0] + a * frame[1, 0] + b * frame[2, 0], frame[0, 1] + a * frame[1, 1] + b * frame[2, 1],
                 frame[0, 2] + a * frame[1, 2] + b * frame[2, 2]), (frame[3, 0], frame[3, 1], frame[3, 2]))
    return ((frame[0, 0], frame[0, 1], frame[0, 2]),
            normalize((frame[3, 0] + a * frame[1, 0] + b * frame[2, 0], frame[3, 1] + a * frame[1, 1] + b * frame[2, 1],
                       frame[3, 2] + a * frame[1, 2] + b * frame[2, 2])))


def primary_rays(first: cython.Py_ssize_t, width: cython.Py_ssize_t, height: cython.Py_ssize_t,
                 jitter: cython.double[:, ::1], frame: cython.double[:, ::1], ortho: cython.bint,
                 origins: cython.double[:, ::1], dirs: cython.double[:, ::1]):
    """``camera_ray`` through pixels first, first + 1, ... (row-major) into origins, dirs (P, 3),
    at jitter (P, 2) within each pixel, or at the pixel centres where jitter is empty."""
    k: cython.Py_ssize_t
    fx: cython.double
    fy: cython.double
    ray: tuple[vec3, vec3]
    jittered: cython.bint = jitter.shape[0] > 0
    for k in prange(origins.shape[0], nogil=True):
        fx, fy = 0.5, 0.5
        if jittered:
            fx, fy = jitter[k, 0], jitter[k, 1]
        ray = camera_ray(first + k, width, height, fx, fy, frame, ortho)
        origins[k, 0], origins[k, 1], origins[k, 2] = ray[0][0], ray[0][1], ray[0][2]
        dirs[k, 0], dirs[k, 1], dirs[k, 2] = ray[1][0], ray[1][1], ray[1][2]


@cython.ccall
@cython.exceptval(check=False)
@cython.nogil
def offset_origin(p: vec3, G: vec3, d: vec3) -> vec3:
    """p moved off its surface (geometric normal G) to the side that direction d goes."""
    eps: cython.double = OFFSET * (1.0 + max(fabs(p[0]), fabs(p[1]), fabs(p[2])))
    if d[0] * G[0] + d[1] * G[1] + d[2] * G[2] < 0.0:
        eps = -eps
    return (p[0] + eps * G[0], p[1] + eps * G[1], p[2] + eps * G[2])


@cython.ccall
@cython.exceptval(check=False)
@cython.nogil
def refract(V: vec3, N: vec3, eta: cython.double) -> tuple[vec3, cython.bint]:
    """Snell's law: the transmitted direction T for a ray arriving along -V at a surface with
    normal N on V's side, eta = n_incident / n_transmitted; (T, False) on total internal
    reflection (sin of the transmitted angle over 1), T then the mirror direction R.

        T = -eta V + (eta cos_i - cos_t) N,  cos_i = N.V,  cos_t = sqrt(1 - eta^2 (1 - cos_i^2))
    """
    cos_i: cython.double = dot(N, V)
    sin2_t: cython.double = eta * eta * max(0.0, 1.0 - cos_i * cos_i)
    if sin2_t > 1.0:
        return reflect(V, N), False
    scale: cython.double = eta * cos_i - sqrt(1.0 - sin2_t)
    return normalize((-eta * V[0] + scale * N[0], -eta * V[1] + scale * N[1], -eta * V[2] + scale * N[2])), True


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def surface_at(S: cython.pointer(tables_t), o: vec3, d: vec3, t: cython.double, i: cython.Py_ssize_t, b1: cython.double,
               b2: cython.double) -> hit_surface_t:
    """The surface at hit (t, prim i, b1, b2) of the ray o + t d: (p, N, V, G, open, material),
    the shading normal N turned to face V = -d, G the geometric normal (outward on closed
    surfaces), whether the surface is open, and its material row.

    Triangles go through ``model.surface_point``, every one taken as two-sided so that N faces
    the ray, and with the ray's direction in the place of an orthographic camera's forward, so
    that V = -d."""
    s: cython.Py_ssize_t
    q: cython.Py_ssize_t
    at: cython.Py_ssize_t
    where: surface_t
    p: vec3
    N: vec3
    V: vec3
    G: vec3
    h: vec3
    r: cython.double
    above: cython.double
    row: cython.p_const_double
    if i < S.n_triangles:
        where = surface_point(i, b1, b2, True, S.corners, S.vertex_normals, S.face_normals, True, o, d, True)
        return (where[0], where[1], where[2], (S.face_normals[3 * i], S.face_normals[3 * i + 1],
                                               S.face_normals[3 * i + 2]), S.two_sided[i] != 0,
                S.triangle_materials[i])
    V = (-d[0], -d[1], -d[2])
    h = (o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2])
    if i < S.n_triangles + S.n_spheres:
        # the point back on the sphere, along the outward normal G from its centre
        s = i - S.n_triangles
        row = S.spheres
        at = s * SPHERE_COLUMNS
        G = normalize((h[0] - row[at + CENTER], h[1] - row[at + CENTER + 1], h[2] - row[at + CENTER + 2]))
        r = row[at + RADIUS]
        p = (row[at + CENTER] + r * G[0], row[at + CENTER + 1] + r * G[1], row[at + CENTER + 2] + r * G[2])
        N = G
        if dot(G, V) < 0.0:
            N = (-G[0], -G[1], -G[2])
        return p, N, V, G, False, S.sphere_materials[s]
    # the point back in the rectangle's plane
    q = i - S.n_triangles - S.n_spheres
    row = S.planes
    at = q * PLANE_COLUMNS
    G = (row[at + NORMAL], row[at + NORMAL + 1], row[at + NORMAL + 2])
    above = (h[0] - row[at + CORNER]) * G[0] + (h[1] - row[at + CORNER + 1]) * G[1] + (h[2] - row[at + CORNER + 2]) * G[2]
    p = (h[0] - above * G[0], h[1] - above * G[1], h[2] - above * G[2])
    N = G
    if dot(G, V) < 0.0:
        N = (-G[0], -G[1], -G[2])
    return p, N, V, G, True, S.plane_materials[q]


def hit_surfaces(tables: Tables, origins: cython.double[:, ::1], dirs: cython.double[:, ::1], t: cython.double[::1],
                 prim: cython.longlong[::1], b1: cython.double[::1], b2: cython.double[::1],
                 points: cython.double[:, ::1], normals: cython.double[:, ::1], views: cython.double[:, ::1],
                 geometric: cython.double[:, ::1], open_surface: cython.uchar[::1],
                 material_ids: cython.longlong[::1]):
    """``surface_at`` of every hit record into points, normals, views, geometric normals,
    open-surface flags and material ids; the rows of misses (prim -1) are left as they are."""
    S: cython.pointer(tables_t) = tables_of(tables)
    k: cython.Py_ssize_t
    where: hit_surface_t
    for k in prange(prim.shape[0], nogil=True):
        if prim[k] < 0:
            continue
        where = surface_at(S, (origins[k, 0], origins[k, 1], origins[k, 2]), (dirs[k, 0], dirs[k, 1], dirs[k, 2]), t[k],
                           prim[k], b1[k], b2[k])
        points[k, 0], points[k, 1], points[k, 2] = where[0][0], where[0][1], where[0][2]
        normals[k, 0], normals[k, 1], normals[k, 2] = where[1][0], where[1][1], where[1][2]
        views[k, 0], views[k, 1], views[k, 2] = where[2][0], where[2][1], where[2][2]
        geometric[k, 0], geometric[k, 1], geometric[k, 2] = where[3][0], where[3][1], where[3][2]
        open_surface[k] = where[4]
        material_ids[k] = where[5]
