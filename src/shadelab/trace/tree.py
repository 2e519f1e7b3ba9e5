"""Whitted's tree of rays, compiled: I = local(vis) + kr I(R) + kt I(T) at every hit, each
pixel's tree followed depth first inside one loop over the pixels of a tile, without the GIL
(``whitted`` drives it over tiles and samples).

The local term is the lecture's model at the hit (``model.shade_point``), each light row
shadowed by ``queries.point_visibility``; the mirror ray leaves along R = reflect(V, N), the
refracted one by Snell's law (``rays.refract``), each weighted by kr or kt times the weight of
its parent, and not traced where that falls below a bailout.
"""

from __future__ import annotations

import cython
from cython.cimports.shadelab.model import MATERIAL_COLUMNS, reflect, shade_point, shade_point_derivs
from cython.cimports.shadelab.trace.embree import hit_t
from cython.cimports.shadelab.trace.queries import closest, point_visibility
from cython.cimports.shadelab.trace.rays import (IOR, KR, KT, PRIMARY, REFLECTED, TRANSMITTED, camera_ray, hit_surface_t,
                                                 offset_origin, refract, surface_at)
from cython.cimports.shadelab.trace.tables import Tables, tables_of, tables_t
from cython.cimports.shadelab.vec import dot, vec3
from cython.parallel import prange

if not cython.compiled:
    vec3 = bounce_t = hit_t = hit_surface_t = tuple
    tables_t = object

# The rays that wait on _trace_tree's stack (origin, direction, weight, branch, depth each): at
# most max_depth + 2, and scene.MAX_DEPTH is 64. (The stack's size, STACK_RAYS * STACK_ENTRY,
# is written out where it is declared.)
STACK_RAYS = 66
STACK_ENTRY = cython.declare(cython.int, 9)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _bounce(S: cython.pointer(tables_t), N: vec3, V: vec3, G: vec3, open_surface: cython.bint, m: cython.Py_ssize_t,
            weight: cython.double, bailout: cython.double) -> bounce_t:
    """The secondary rays of a hit of material row m (shading normal N, view V, geometric normal
    G) by a ray of ``weight``: (R, weight along R, T, weight along T); weight 0 means none. A
    closed surface bends T by Snell's law (entering where G.V > 0, G outward); an open one is a
    thin sheet that lets T through unbent. Total internal reflection sends kt along R. A ray
    whose weight would be below ``bailout`` is none (POV-Ray's adc_bailout)."""
    row: cython.Py_ssize_t = m * MATERIAL_COLUMNS
    wr: cython.double = weight * S.materials[row + KR]
    wt: cython.double = weight * S.materials[row + KT]
    R: vec3 = V
    T: vec3 = (-V[0], -V[1], -V[2])
    bent: tuple[vec3, cython.bint]
    ior: cython.double
    if wr > 0.0 or wt > 0.0:
        R = reflect(V, N)
    if wt > 0.0 and not open_surface:
        ior = S.materials[row + IOR]
        if dot(G, V) > 0.0:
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


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _push(stack: cython.p_double, top: cython.int, o: vec3, d: vec3, weight: cython.double, branch: cython.schar,
          level: cython.int) -> cython.int:
    """A ray onto the stack of ``_trace_tree`` (STACK_ENTRY numbers each); the new top."""
    at: cython.int = top * STACK_ENTRY
    stack[at], stack[at + 1], stack[at + 2] = o[0], o[1], o[2]
    stack[at + 3], stack[at + 4], stack[at + 5] = d[0], d[1], d[2]
    stack[at + 6], stack[at + 7], stack[at + 8] = weight, branch, level
    return top + 1


@cython.cclass
class Tile:
    """One sample of a tile of pixels as ``trace_tile`` traces it: the lights (K, LIGHT_COLUMNS)
    and their ``bounds`` (``geometry.sample_bounds``); vis (P, K), room for the visibilities of
    each pixel's hits, or (0, K) without shadows; what a ray leaving the scene sees
    (``background``), the deepest bounce and the ``bailout`` (a branch whose weight in its pixel
    falls below it is not traced); and the sums over samples each pixel's tree adds to.

    color (P, 3) float32; with AOVs (else empty, 0 rows each): terms (P, T, 3) and factors (P,
    J, FACTORS) the model's terms and factors at the primary hit, secondary (P, 2, 3) the light
    that arrived along the mirror and the refracted branches, normal (P, 3), depth and hits
    (P,) at the primary hits; derivs (P, S, 3) and their rows (``model.derivative_outputs``) the
    model's derivatives at the primary hit (0 rows: none)."""

    materials: cython.double[:, ::1]
    Ia: cython.double[::1]
    lights: cython.double[:, ::1]
    bounds: cython.double[:, ::1]
    vis: cython.double[:, ::1]
    seen: cython.double[:, ::1]
    background: cython.double[::1]
    max_depth: cython.int
    shadows: cython.bint
    bailout: cython.double
    color: cython.float[:, ::1]
    terms: cython.double[:, :, ::1]
    factors: cython.double[:, :, ::1]
    no_terms: cython.double[:, :, ::1]
    no_factors: cython.double[:, :, ::1]
    secondary: cython.double[:, :, ::1]
    normal: cython.double[:, ::1]
    depth: cython.double[::1]
    hits: cython.double[::1]
    derivs: cython.double[:, :, ::1]
    rows: cython.double[::1]
    split: cython.bint
    differentiate: cython.bint

    def __init__(self, materials, Ia, lights, bounds, vis, background, max_depth, shadows, bailout, color, terms,
                 secondary, factors, normal, depth, hits, derivs, rows):
        self.materials, self.Ia, self.lights, self.bounds = materials, Ia, lights, bounds
        self.vis, self.background = vis, background
        self.seen = vis if shadows else vis[:0]          # (0, K): every light visible
        self.max_depth, self.shadows, self.bailout = max_depth, shadows, bailout
        self.color, self.terms, self.secondary, self.factors = color, terms, secondary, factors
        self.normal, self.depth, self.hits = normal, depth, hits
        self.no_terms, self.no_factors = terms[:0], factors[:0]
        self.split = secondary.shape[0] > 0
        self.derivs, self.rows, self.differentiate = derivs, rows, derivs.shape[0] > 0


@cython.cfunc
@cython.exceptval(check=False)
@cython.nogil
def _trace_tree(S: cython.pointer(tables_t), tile: Tile, k: cython.Py_ssize_t, o: vec3, d: vec3, eye: vec3,
                forward: vec3) -> vec3:
    """I along the ray o + t d from the eye, for pixel k of the tile: Whitted's I = local(vis)
    + kr I(R) + kt I(T), the tree of rays followed depth first on a stack (at most max_depth + 2
    rays wait on it), what each ray brings added to the tile's AOVs (eye and forward: the
    camera's, for the depth)."""
    stack = cython.declare(cython.double[594])        # STACK_RAYS * STACK_ENTRY
    top: cython.int = _push(stack, 0, o, d, 1.0, PRIMARY, 0)
    total: vec3 = (0.0, 0.0, 0.0)
    at: cython.int
    level: cython.int
    w: cython.double
    branch: cython.schar
    hit: hit_t
    where: hit_surface_t
    I: vec3
    p: vec3
    N: vec3
    rays: bounce_t
    while top > 0:
        top -= 1
        at = top * STACK_ENTRY
        o = (stack[at], stack[at + 1], stack[at + 2])
        d = (stack[at + 3], stack[at + 4], stack[at + 5])
        w = stack[at + 6]
        branch = cython.cast(cython.schar, stack[at + 7])
        level = cython.cast(cython.int, stack[at + 8])
        hit = closest(S, o, d)
        if hit[1] < 0:
            I = (tile.background[0], tile.background[1], tile.background[2])
        else:
            where = surface_at(S, o, d, hit[0], hit[1], hit[2], hit[3])
            p, N = where[0], where[1]
            if tile.shadows:
                point_visibility(S, p, N, where[3], tile.lights, tile.bounds, tile.vis, k)
            if tile.split and level == 0:
                I = shade_point_derivs(p, N, where[2], tile.materials, where[5], tile.Ia, tile.lights, tile.seen, k,
                                       tile.terms, tile.factors, tile.derivs, tile.rows, tile.differentiate)
                tile.normal[k, 0] += N[0]
                tile.normal[k, 1] += N[1]
                tile.normal[k, 2] += N[2]
                tile.depth[k] += (p[0] - eye[0]) * forward[0] + (p[1] - eye[1]) * forward[1] \
                    + (p[2] - eye[2]) * forward[2]
                tile.hits[k] += 1.0
            else:
                I = shade_point(p, N, where[2], tile.materials, where[5], tile.Ia, tile.lights, tile.seen, k,
                                tile.no_terms, tile.no_factors)
            if level < tile.max_depth:
                rays = _bounce(S, N, where[2], where[3], where[4], where[5], w, tile.bailout)
                if rays[3] > 0.0:
                    top = _push(stack, top, offset_origin(p, where[3], rays[2]), rays[2], rays[3],
                                TRANSMITTED if branch == PRIMARY else branch, level + 1)
                if rays[1] > 0.0:
                    top = _push(stack, top, offset_origin(p, where[3], rays[0]), rays[0], rays[1],
                                REFLECTED if branch == PRIMARY else branch, level + 1)
        total = (total[0] + w * I[0], total[1] + w * I[1], total[2] + w * I[2])
        if tile.split and branch != PRIMARY:
            tile.secondary[k, branch - 1, 0] += w * I[0]
            tile.secondary[k, branch - 1, 1] += w * I[1]
            tile.secondary[k, branch - 1, 2] += w * I[2]
    return total


def trace_tile(first: cython.Py_ssize_t, width: cython.Py_ssize_t, height: cython.Py_ssize_t,
               jitter: cython.double[:, ::1], frame: cython.double[:, ::1], ortho: cython.bint, tables: Tables,
               tile: Tile):
    """One sample of the pixels first, first + 1, ... (row-major; P = tile.color.shape[0])
    added to the tile's sums, each pixel's rays (``_trace_tree``) traced to their end inside
    this loop, pixels in parallel. The primary ray passes through (fx, fy) = jitter[k] in its
    pixel, or its centre where jitter is empty."""
    S: cython.pointer(tables_t) = tables_of(tables)
    k: cython.Py_ssize_t
    fx: cython.double
    fy: cython.double
    ray: tuple[vec3, vec3]
    I: vec3
    jittered: cython.bint = jitter.shape[0] > 0
    color: cython.float[:, ::1] = tile.color
    eye: vec3 = (frame[0, 0], frame[0, 1], frame[0, 2])
    forward: vec3 = (frame[3, 0], frame[3, 1], frame[3, 2])
    for k in prange(color.shape[0], nogil=True, schedule="dynamic", chunksize=64):
        fx, fy = 0.5, 0.5
        if jittered:
            fx, fy = jitter[k, 0], jitter[k, 1]
        ray = camera_ray(first + k, width, height, fx, fy, frame, ortho)
        I = _trace_tree(S, tile, k, ray[0], ray[1], eye, forward)
        color[k, 0] += I[0]
        color[k, 1] += I[1]
        color[k, 2] += I[2]
