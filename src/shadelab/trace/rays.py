"""Rays of the ray tracer, compiled: primary rays, hit records to surface points, the offset off
a surface, mirror and refracted rays, and the sums of each bounce into its pixels.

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
    vec3 = bounce_t = hit_surface_t = tuple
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
def _bounce(k: cython.Py_ssize_t, normals: cython.double[:, ::1], views: cython.double[:, ::1],
            geometric: cython.double[:, ::1], open_surface: cython.uchar[::1], material_ids: cython.longlong[::1],
            materials: cython.double[:, ::1], weights: cython.double[::1], bailout: cython.double,
            directions: cython.bint) -> bounce_t:
    """The secondary rays of hit k: (R, weight along R, T, weight along T); weight 0 means none.
    A closed surface bends T by Snell's law (entering where G.V > 0, G outward); an open one is
    a thin sheet that lets T through unbent. Total internal reflection sends kt along R. A ray
    whose weight would be below ``bailout`` is none (POV-Ray's adc_bailout). Without
    ``directions`` only the weights are right (R is left V)."""
    m: cython.Py_ssize_t = material_ids[k]
    wr: cython.double = weights[k] * materials[m, KR]
    wt: cython.double = weights[k] * materials[m, KT]
    N: vec3 = (normals[k, 0], normals[k, 1], normals[k, 2])
    V: vec3 = (views[k, 0], views[k, 1], views[k, 2])
    R: vec3 = V
    T: vec3 = (-V[0], -V[1], -V[2])
    bent: tuple[vec3, cython.bint]
    ior: cython.double
    if directions and (wr > 0.0 or wt > 0.0):
        R = reflect(V, N)
    if wt > 0.0 and not open_surface[k]:
        ior = materials[m, IOR]
        if geometric[k, 0] * V[0] + geometric[k, 1] * V[1] + geometric[k, 2] * V[2] > 0.0:
            bent = refract(V, N, 1.0 / ior)      # entering
        else:
            bent = refract(V, N, ior)
        T = bent[0]
        if not bent[1]:
            wr, wt = wr + wt, 0.0
    if wr < bailout:
        wr = 0.0
    if wt < bailout:
        wt = 0.0
    return R, wr, T, wt


def count_secondary(normals: cython.double[:, ::1], views: cython.double[:, ::1], geometric: cython.double[:, ::1],
                    open_surface: cython.uchar[::1], material_ids: cython.longlong[::1],
                    materials: cython.double[:, ::1], weights: cython.double[::1], bailout: cython.double,
                    starts: cython.longlong[::1]) -> cython.longlong:
    """starts (P,): the row of each hit's first secondary ray among all of them (each spawns 0, 1
    or 2, none of weight below ``bailout``); returns their total."""
    k: cython.Py_ssize_t
    rays: bounce_t
    total: cython.longlong = 0
    count: cython.longlong
    for k in prange(normals.shape[0], nogil=True):
        rays = _bounce(k, normals, views, geometric, open_surface, material_ids, materials, weights, bailout, False)
        starts[k] = cython.cast(cython.int, rays[1] > 0.0) + cython.cast(cython.int, rays[3] > 0.0)
    with cython.nogil:
        for k in range(normals.shape[0]):
            count = starts[k]
            starts[k] = total
            total += count
    return total


def spawn_secondary(points: cython.double[:, ::1], normals: cython.double[:, ::1], views: cython.double[:, ::1],
                    geometric: cython.double[:, ::1], open_surface: cython.uchar[::1],
                    material_ids: cython.longlong[::1], materials: cython.double[:, ::1],
                    weights: cython.double[::1], bailout: cython.double, pixels: cython.longlong[::1],
                    branches: cython.schar[::1], starts: cython.longlong[::1], origins: cython.double[:, ::1],
                    dirs: cython.double[:, ::1],
                    out_weights: cython.double[::1], out_pixels: cython.longlong[::1],
                    out_branches: cython.schar[::1]):
    """Write the secondary rays of every hit from row starts[k] (as ``count_secondary`` counted
    them with the same ``bailout``): origins offset off the surface,
    unit directions, weights (the parent's times kr or kt), pixels and branches (a primary
    ray's children take REFLECTED or TRANSMITTED, later rays keep their parent's)."""
    k: cython.Py_ssize_t
    j: cython.Py_ssize_t
    side: cython.Py_ssize_t
    rays: bounce_t
    p: vec3
    G: vec3
    o: vec3
    direction: vec3
    w: cython.double
    branch: cython.schar
    for k in prange(points.shape[0], nogil=True):
        rays = _bounce(k, normals, views, geometric, open_surface, material_ids, materials, weights, bailout, True)
        p = (points[k, 0], points[k, 1], points[k, 2])
        G = (geometric[k, 0], geometric[k, 1], geometric[k, 2])
        j = starts[k]
        for side in range(2):
            if side == 0:
                direction, w, branch = rays[0], rays[1], REFLECTED
            else:
                direction, w, branch = rays[2], rays[3], TRANSMITTED
            if w > 0.0:
                o = offset_origin(p, G, direction)
                origins[j, 0], origins[j, 1], origins[j, 2] = o[0], o[1], o[2]
                dirs[j, 0], dirs[j, 1], dirs[j, 2] = direction[0], direction[1], direction[2]
                out_weights[j] = w
                out_pixels[j] = pixels[k]
                out_branches[j] = branch if branches[k] == PRIMARY else branches[k]
                j = j + 1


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


def add_hits(pixels: cython.longlong[::1], weights: cython.double[::1], branches: cython.schar[::1],
             terms: cython.double[:, :, ::1], color: cython.float[:, ::1], split_terms: cython.double[:, :, ::1],
             secondary: cython.double[:, :, ::1]):
    """color[pixel] += weight * (sum of the terms) for each hit; with the AOV arrays (non-empty)
    a primary hit's terms also go to split_terms[pixel], a later hit's weighted sum to
    secondary[pixel, branch - 1]. Serial: several rays may add to one pixel."""
    k: cython.Py_ssize_t
    c: cython.Py_ssize_t
    term: cython.Py_ssize_t
    pixel: cython.Py_ssize_t
    total: cython.double
    w: cython.double
    split: cython.bint = split_terms.shape[0] > 0
    with cython.nogil:
        for k in range(pixels.shape[0]):
            pixel, w = pixels[k], weights[k]
            for c in range(3):
                total = 0.0
                for term in range(terms.shape[1]):
                    total += terms[k, term, c]
                color[pixel, c] += w * total
                if split:
                    if branches[k] == PRIMARY:
                        for term in range(terms.shape[1]):
                            split_terms[pixel, term, c] += terms[k, term, c]
                    else:
                        secondary[pixel, branches[k] - 1, c] += w * total


def add_misses(prim: cython.longlong[::1], pixels: cython.longlong[::1], weights: cython.double[::1],
               branches: cython.schar[::1], background: cython.double[::1], color: cython.float[:, ::1],
               secondary: cython.double[:, :, ::1]):
    """color[pixel] += weight * background for each ray that left the scene (prim -1), and, with
    the AOV array (non-empty), secondary[pixel, branch - 1] for a secondary ray. Serial, as
    add_hits."""
    k: cython.Py_ssize_t
    c: cython.Py_ssize_t
    split: cython.bint = secondary.shape[0] > 0
    with cython.nogil:
        for k in range(pixels.shape[0]):
            if prim[k] >= 0:
                continue
            for c in range(3):
                color[pixels[k], c] += weights[k] * background[c]
                if split and branches[k] != PRIMARY:
                    secondary[pixels[k], branches[k] - 1, c] += weights[k] * background[c]
