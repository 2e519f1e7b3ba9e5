"""Paths of the path tracer, compiled: their random numbers, the bounce a path takes at a
surface, emitters sampled by area, and the multiple-importance weights that join the two.

The numbers a path draws depend on (seed, pixel, sample, dimension) alone, whatever the tile,
the order or the thread, so a seed fixes an image bit for bit. Dimensions 0 and 1 place the
sample in its pixel; vertex v of the path (0 is the primary hit) takes the next DIMENSIONS.
Those of the pixel and of the first QMC_VERTICES vertices are stratified across the samples
of a pixel: each pair of dimensions is Sobol's (0, 2)-sequence at the sample's index, shuffled
and scrambled by nested uniform (Owen) scrambling seeded by the pixel and the pair (Burley
2020), so that the first 2^k samples of every pixel fall one in each of 2^k equal boxes of
every such pair, while pixels and pairs stay independent. The others are a hash.

At a surface (model.py: emitted radiance ki Od, diffuse albedo kd Od, mirror kr, transmission
kt) a path goes on along one lobe, chosen with probability proportional to its weight,
w_d = kd mean(Od), w_r = kr, w_t = kt of total w = w_d + w_r + w_t:
- diffuse: a cosine-weighted direction about N (pdf p_d cos / pi, p_d = w_d / w), the
  throughput times kd Od / p_d;
- mirror: R = reflect(V, N), the throughput times kr / p_r = w; transmission: Snell's law
  through a closed surface (R on total internal reflection), straight through an open one,
  times kt / p_t = w.
From vertex ``ROULETTE_FROM`` on, Russian roulette ends a path with probability 1 - q,
q = min(1, max channel of its throughput), and divides the survivors' throughput by q.

Emitters (surfaces with ki Od > 0) are met two ways, weighted by the power heuristic so that
together they count each path once: next-event estimation picks one with probability ``PICK``
and a point on it uniformly by area (pdf in solid angle p_L = PICK / area d^2 / |cos_y|),
weight p_L^2 / (p_L^2 + p_B^2); a diffuse bounce that hits one gets p_B^2 / (p_B^2 + p_L^2),
p_B = p_d cos_x / pi. A path that arrives by a mirror or a refraction, or from the eye, counts
its emission whole.
"""

from __future__ import annotations

import math

import cython
import numpy as np
from cython.cimports.libc.math import cos, fabs, sin, sqrt
from cython.cimports.shadelab.model import AMBIENT_SLOT, INTRINSIC_SLOT, albedo, emitted, reflect, shade_point
from cython.cimports.shadelab.trace.embree import hit_t
from cython.cimports.shadelab.trace.queries import closest, point_visibility, sees
from cython.cimports.shadelab.trace.rays import OFFSET, camera_ray, hit_surface_t, offset_origin, refract, surface_at
from cython.cimports.shadelab.trace.tables import Tables, tables_of, tables_t
from cython.cimports.shadelab.vec import cross, dot, normalize, vec3
from cython.parallel import prange

from .. import packed as pk

if not cython.compiled:
    vec3 = hit_t = hit_surface_t = tuple
    tables_t = object

ROULETTE_FROM = 3       # the first vertex at which Russian roulette may end a path
DIMENSIONS = 8          # numbers per vertex: direction (2), emitter point (2), lobe, emitter, roulette, spare
QMC_VERTICES = 2        # the vertices whose numbers are stratified across a pixel's samples
NONE, DIFFUSE, MIRROR, TRANSMITTED = 0, 1, 2, 3      # the lobe a path leaves a vertex by
# The parts of a path's light beside the image (render's AOVs): beyond the primary hit, by the
# lobe the path left it by (the integral's, the mirror's, the refraction's), and INDIRECT, all
# that came by the integral at any vertex.
INTEGRAL, REFLECTED, TRANSMITTED_PART, INDIRECT = 0, 1, 2, 3
PARTS = 4

# Columns of an emitter row: a triangle (P, P + U, P + V), a rectangle (P + a U + b V, a, b in
# [0, 1]) or a sphere (centre P, radius RADIUS); its area, the probability PICK of choosing it,
# the running sum CDF of PICK up to it, its material row and its prim in the hit-record ids.
EM_KIND, EM_P, EM_U, EM_V, EM_RADIUS, EM_AREA, EM_PICK, EM_CDF, EM_MATERIAL, EM_PRIM = 0, 1, 4, 7, 10, 11, 12, 13, 14, 15
EMITTER_COLUMNS = 16
TRIANGLE, RECTANGLE, SPHERE = 0, 1, 2          # values of EM_KIND

_MASK = cython.declare(cython.ulonglong, 0xFFFFFFFFFFFFFFFF)
_GOLDEN = cython.declare(cython.ulonglong, 0x9E3779B97F4A7C15)
_MIX_A = cython.declare(cython.ulonglong, 0xBF58476D1CE4E5B9)
_MIX_B = cython.declare(cython.ulonglong, 0x94D049BB133111EB)
_UNIT = cython.declare(cython.double, 1.0 / 9007199254740992.0)      # 2^-53
_UNIT32 = cython.declare(cython.double, 1.0 / 4294967296.0)          # 2^-32
_MASK32 = cython.declare(cython.uint, 0xFFFFFFFF)
_LK_A = cython.declare(cython.uint, 0x6C50B47C)
_LK_B = cython.declare(cython.uint, 0xB82F1E52)
_LK_C = cython.declare(cython.uint, 0xC7AFE638)
_LK_D = cython.declare(cython.uint, 0x8D22F6E6)
_PI = cython.declare(cython.double, math.pi)
_DIMS = cython.declare(cython.int, DIMENSIONS)
_QMC = cython.declare(cython.int, 2 + QMC_VERTICES * DIMENSIONS)
_NONE = cython.declare(cython.schar, NONE)
_INTEGRAL = cython.declare(cython.Py_ssize_t, INTEGRAL)
_REFLECTED = cython.declare(cython.Py_ssize_t, REFLECTED)
_TRANSMITTED_PART = cython.declare(cython.Py_ssize_t, TRANSMITTED_PART)
_INDIRECT = cython.declare(cython.Py_ssize_t, INDIRECT)
_DIFFUSE = cython.declare(cython.schar, DIFFUSE)
_MIRROR = cython.declare(cython.schar, MIRROR)
_TRANSMITTED = cython.declare(cython.schar, TRANSMITTED)
_KR = cython.declare(cython.Py_ssize_t, pk.KR)
_KT = cython.declare(cython.Py_ssize_t, pk.KT)
_IOR = cython.declare(cython.Py_ssize_t, pk.IOR)
_MATERIAL_COLUMNS = cython.declare(cython.Py_ssize_t, pk.MATERIAL_COLUMNS)
_ROULETTE = cython.declare(cython.int, ROULETTE_FROM)
_SPHERE = cython.declare(cython.int, SPHERE)
_RECTANGLE = cython.declare(cython.int, RECTANGLE)
_EM_P = cython.declare(cython.Py_ssize_t, EM_P)
_EM_U = cython.declare(cython.Py_ssize_t, EM_U)
_EM_V = cython.declare(cython.Py_ssize_t, EM_V)
_EM_RADIUS = cython.declare(cython.Py_ssize_t, EM_RADIUS)
_EM_AREA = cython.declare(cython.Py_ssize_t, EM_AREA)
_EM_PICK = cython.declare(cython.Py_ssize_t, EM_PICK)
_EM_CDF = cython.declare(cython.Py_ssize_t, EM_CDF)
_EM_MATERIAL = cython.declare(cython.Py_ssize_t, EM_MATERIAL)
_EM_KIND = cython.declare(cython.Py_ssize_t, EM_KIND)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _mix(x: cython.ulonglong) -> cython.ulonglong:
    """SplitMix64's finalizer: a bijection of 64-bit words whose output bits all depend on
    every input bit."""
    x = ((x ^ (x >> 30)) * _MIX_A) & _MASK
    x = ((x ^ (x >> 27)) * _MIX_B) & _MASK
    return x ^ (x >> 31)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _key(seed: cython.ulonglong, pixel: cython.ulonglong) -> cython.ulonglong:
    return _mix((_mix((seed + _GOLDEN) & _MASK) ^ pixel) & _MASK)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _reverse(x: cython.uint) -> cython.uint:
    """x's 32 bits in reverse order."""
    x = ((x >> 1) & 0x55555555) | ((x & 0x55555555) << 1)
    x = ((x >> 2) & 0x33333333) | ((x & 0x33333333) << 2)
    x = ((x >> 4) & 0x0F0F0F0F) | ((x & 0x0F0F0F0F) << 4)
    x = ((x >> 8) & 0x00FF00FF) | ((x & 0x00FF00FF) << 8)
    return ((x >> 16) | (x << 16)) & _MASK32


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _hash(x: cython.uint, seed: cython.uint) -> cython.uint:
    """Laine and Karras's hash as Burley 2020 gives it: each bit of the result flipped or not by
    the bits of x below it only (so, on reversed bits, by the bits above it)."""
    x = (x + seed) & _MASK32
    x ^= (x * _LK_A) & _MASK32
    x ^= (x * _LK_B) & _MASK32
    x ^= (x * _LK_C) & _MASK32
    x ^= (x * _LK_D) & _MASK32
    return x


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _owen(x: cython.uint, seed: cython.uint) -> cython.uint:
    """x's bits scrambled from the top down, each flip depending on the bits above it only
    (nested uniform scrambling)."""
    return _reverse(_hash(_reverse(x), seed))


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _sobol_bits(i: cython.uint, component: cython.int) -> cython.uint:
    """Point i of Sobol's (0, 2)-sequence, component 0 or 1, its bits reversed (bit j the digit
    of 2^-(j + 1)): component 0 is van der Corput's radical inverse, i's bits reversed, so i
    itself. Component 1's generator matrix is Pascal's triangle mod 2: bit j is the sum mod 2
    of the bits k of i with C(k, j) odd, which by Lucas's theorem are the k whose bits hold
    j's. That sum over supersets takes one step per bit of the bit index (five).

    The scrambled point is then _owen(_reverse(bits)) = _reverse(_hash(bits)): two reversals
    fewer."""
    if component == 1:
        i ^= (i >> 1) & 0x55555555
        i ^= (i >> 2) & 0x33333333
        i ^= (i >> 4) & 0x0F0F0F0F
        i ^= (i >> 8) & 0x00FF00FF
        i ^= (i >> 16) & 0x0000FFFF
    return i


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _pair(key: cython.ulonglong, sample: cython.uint, dim: cython.int) -> tuple[cython.double, cython.double]:
    """Two numbers in [0, 1): dimensions dim and dim + 1 (dim even) of sample ``sample`` of
    the pixel with ``key``, a pair of Sobol's (0, 2)-sequence (see the module's docstring) or,
    past the stratified dimensions, hashes."""
    seed: cython.uint
    index: cython.uint
    key = cython.cast(cython.ulonglong, key)        # (uncompiled: a NumPy word to a Python int)
    if dim < _QMC:
        seed = cython.cast(cython.uint, _mix((key + cython.cast(cython.ulonglong, (dim >> 1) + 1) * _GOLDEN) & _MASK)
                           & _MASK32)
        index = _owen(sample, seed)
        return (_reverse(_hash(_sobol_bits(index, 0), _scramble(key, dim))) * _UNIT32,
                _reverse(_hash(_sobol_bits(index, 1), _scramble(key, dim + 1))) * _UNIT32)
    key = _mix((key ^ (cython.cast(cython.ulonglong, sample) * _MIX_B) & _MASK) & _MASK)
    return ((_mix((key + cython.cast(cython.ulonglong, dim + 1) * _GOLDEN) & _MASK) >> 11) * _UNIT,
            (_mix((key + cython.cast(cython.ulonglong, dim + 2) * _GOLDEN) & _MASK) >> 11) * _UNIT)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _scramble(key: cython.ulonglong, dim: cython.int) -> cython.uint:
    """The seed of dimension dim's own Owen scrambling, for the pixel with ``key``."""
    return cython.cast(cython.uint, _mix((key ^ cython.cast(cython.ulonglong, dim + 1) * _MIX_A) & _MASK) & _MASK32)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _uniform(key: cython.ulonglong, sample: cython.uint, dim: cython.int) -> cython.double:
    """A number in [0, 1): dimension dim of sample ``sample`` of the pixel with ``key``."""
    pair: tuple[cython.double, cython.double] = _pair(key, sample, dim & ~1)
    return pair[1] if dim & 1 else pair[0]


def uniforms(seed, pixel, sample, dims):
    """(D,): the numbers in [0, 1) of dimensions 0 .. dims - 1 of path (pixel, sample)."""
    key: cython.ulonglong = _key(seed, pixel)
    return [_uniform(key, sample, d) for d in range(dims)]


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _lobes(materials: cython.p_const_double, m: cython.Py_ssize_t) -> vec3:
    """(w_d, w_r, w_t): the weights of the diffuse, mirror and transmitted lobes of row m."""
    a: vec3 = albedo(materials, m)
    row: cython.Py_ssize_t = m * _MATERIAL_COLUMNS
    return (a[0] + a[1] + a[2]) / 3.0, materials[row + _KR], materials[row + _KT]


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _power_heuristic(chosen: cython.double, other: cython.double) -> cython.double:
    return chosen * chosen / (chosen * chosen + other * other)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _cosine_direction(N: vec3, u1: cython.double, u2: cython.double) -> vec3:
    """A direction about the unit N with pdf cos(theta) / pi (Malley: a uniform point on the
    disc, lifted to the hemisphere)."""
    helper: vec3 = (1.0, 0.0, 0.0) if fabs(N[0]) < 0.5 else (0.0, 1.0, 0.0)
    a: vec3 = normalize(cross(helper, N))
    b: vec3 = cross(N, a)
    r: cython.double = sqrt(u1)
    phi: cython.double = 2.0 * _PI * u2
    x: cython.double = r * cos(phi)
    y: cython.double = r * sin(phi)
    z: cython.double = sqrt(max(0.0, 1.0 - u1))
    return (x * a[0] + y * b[0] + z * N[0], x * a[1] + y * b[1] + z * N[1], x * a[2] + y * b[2] + z * N[2])


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _pick(emitters: cython.double[:, ::1], u: cython.double) -> cython.Py_ssize_t:
    """The emitter whose CDF interval holds u (binary search)."""
    low: cython.Py_ssize_t = 0
    high: cython.Py_ssize_t = emitters.shape[0] - 1
    middle: cython.Py_ssize_t
    while low < high:
        middle = (low + high) // 2
        if emitters[middle, _EM_CDF] <= u:
            low = middle + 1
        else:
            high = middle
    return low


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _emitter_point(emitters: cython.double[:, ::1], e: cython.Py_ssize_t, u1: cython.double,
                   u2: cython.double) -> tuple[vec3, vec3]:
    """A point uniform over emitter e's area and the unit normal there."""
    kind: cython.int = cython.cast(cython.int, emitters[e, _EM_KIND])
    a: cython.double
    b: cython.double
    z: cython.double
    ring: cython.double
    n: vec3
    p: vec3
    if kind == _SPHERE:
        z = 1.0 - 2.0 * u1
        ring = sqrt(max(0.0, 1.0 - z * z))
        n = (ring * cos(2.0 * _PI * u2), ring * sin(2.0 * _PI * u2), z)
        p = (emitters[e, _EM_P] + emitters[e, _EM_RADIUS] * n[0], emitters[e, _EM_P + 1] + emitters[e, _EM_RADIUS] * n[1],
             emitters[e, _EM_P + 2] + emitters[e, _EM_RADIUS] * n[2])
        return p, n
    if kind == _RECTANGLE:
        a, b = u1, u2
    else:
        a = sqrt(u1)                 # uniform in the triangle: (1 - a) P0 + a (1 - u2) P1 + a u2 P2
        a, b = a * (1.0 - u2), a * u2
    p = (emitters[e, _EM_P] + a * emitters[e, _EM_U] + b * emitters[e, _EM_V],
         emitters[e, _EM_P + 1] + a * emitters[e, _EM_U + 1] + b * emitters[e, _EM_V + 1],
         emitters[e, _EM_P + 2] + a * emitters[e, _EM_U + 2] + b * emitters[e, _EM_V + 2])
    n = normalize(cross((emitters[e, _EM_U], emitters[e, _EM_U + 1], emitters[e, _EM_U + 2]),
                        (emitters[e, _EM_V], emitters[e, _EM_V + 1], emitters[e, _EM_V + 2])))
    return p, n


def trace_paths(first: cython.Py_ssize_t, width: cython.Py_ssize_t, height: cython.Py_ssize_t,
                frame: cython.double[:, ::1], ortho: cython.bint, seed: cython.ulonglong, sample_index: cython.uint,
                max_depth: cython.int, shadows: cython.bint, tables: Tables,
                direct_materials: cython.double[:, ::1], Ia: cython.double[::1], background: cython.double[::1],
                lights: cython.double[:, ::1], bounds: cython.double[:, ::1], emitters: cython.double[:, ::1],
                emitter_of: cython.longlong[::1], vis: cython.double[:, ::1], light: cython.double[:, ::1],
                terms: cython.double[:, :, ::1], parts: cython.double[:, :, ::1], factors: cython.double[:, :, ::1],
                normal: cython.double[:, ::1], albedos: cython.double[:, ::1], depth: cython.double[::1],
                hits: cython.double[::1]):
    """Sample ``sample_index`` of pixels first, first + 1, ... (row-major; one path each, P =
    light.shape[0] of them): each path traced to its end inside this loop, its light into
    light[k]. Paths run in parallel, each on one thread, every query through
    ``queries`` on ``tables``; a path's numbers are those of (seed, pixel, sample), whatever the thread.

    At each vertex v (0 the primary hit): a ray that left the scene adds throughput times the
    background (v = 0) or Ia, and ends. A hit adds what its surface emits, weighted against
    next-event estimation where the path arrived by a diffuse bounce. Unless v > max_depth (a
    vertex that only adds what it sees): the scene's lights, shaded by ``model.shade_point``
    with ``direct_materials`` (ki = 0) and Ia = 0, their visibility from ``queries`` unless not
    ``shadows`` (vis (P, K), or (0, K) for all visible); next-event estimation of the emitters
    at a diffuse surface, its shadow ray asked of ``queries.blocked``; then the path goes on
    along one lobe, or ends by Russian roulette.

    With the AOV arrays (non-empty, P rows each): terms (P, T, 3) the model's terms at the
    primary hit (the emission seen there in INTRINSIC, the light by next-event estimation
    there in AMBIENT), parts (P, PARTS, 3) the light beyond it (see pathtrace), and added to
    factors (P, J, FACTORS), normal and albedos (P, 3), depth and hits (P,) at the primary hits.
    """
    k: cython.Py_ssize_t
    m: cython.Py_ssize_t
    e: cython.Py_ssize_t
    vertex: cython.int
    base: cython.int
    key: cython.ulonglong
    ray: tuple[vec3, vec3]
    u2: tuple[cython.double, cython.double]
    direction_u: tuple[cython.double, cython.double]
    point_u: tuple[cython.double, cython.double]
    lobe_u: tuple[cython.double, cython.double]
    hit: hit_t
    where: hit_surface_t
    o: vec3
    d: vec3
    w: vec3
    a: vec3
    Le: vec3
    N: vec3
    V: vec3
    G: vec3
    L: vec3
    p: vec3
    I: vec3
    T: vec3
    total_light: vec3
    added: vec3
    sample: tuple[vec3, vec3]
    bent: tuple[vec3, cython.bint]
    total: cython.double
    weight: cython.double
    cos_x: cython.double
    cos_y: cython.double
    p_light: cython.double
    p_bounce: cython.double
    pdf: cython.double
    distance2: cython.double
    distance: cython.double
    margin: cython.double
    scale: cython.double
    u: cython.double
    survive: cython.double
    lobe: cython.schar
    first_lobe: cython.schar
    diffused: cython.bint
    last: cython.bint
    primary: cython.bint
    split: cython.bint = parts.shape[0] > 0
    S: cython.pointer(tables_t) = tables_of(tables)
    n_rows: cython.Py_ssize_t = lights.shape[0]
    sky_dark: cython.bint = Ia[0] == 0.0 and Ia[1] == 0.0 and Ia[2] == 0.0
    no_terms: cython.double[:, :, ::1] = terms[:0]
    no_factors: cython.double[:, :, ::1] = factors[:0]
    zero: cython.double[::1] = np.zeros(3)         # Ia of the direct light: the paths bring it
    for k in prange(light.shape[0], nogil=True, schedule="dynamic", chunksize=64):
        key = _key(seed, cython.cast(cython.ulonglong, first + k))
        u2 = _pair(key, sample_index, 0)
        ray = camera_ray(first + k, width, height, u2[0], u2[1], frame, ortho)
        o, d = ray[0], ray[1]
        T = (1.0, 1.0, 1.0)
        total_light = (0.0, 0.0, 0.0)
        pdf = 0.0
        first_lobe, diffused = _NONE, False
        for vertex in range(max_depth + 2):
            last = vertex > max_depth
            primary = split and vertex == 0
            base = 2 + vertex * _DIMS
            hit = closest(S, o, d)
            if hit[1] < 0:
                if vertex == 0:
                    added = (T[0] * background[0], T[1] * background[1], T[2] * background[2])
                else:
                    added = (T[0] * Ia[0], T[1] * Ia[1], T[2] * Ia[2])
                total_light = (total_light[0] + added[0], total_light[1] + added[1], total_light[2] + added[2])
                if split and vertex > 0:
                    _route(parts, k, first_lobe, diffused, added)
                break
            where = surface_at(S, o, d, hit[0], hit[1], hit[2], hit[3])
            p, N, V, G, m = where[0], where[1], where[2], where[3], where[5]
            if primary:
                normal[k, 0] += N[0]
                normal[k, 1] += N[1]
                normal[k, 2] += N[2]
                a = albedo(S.materials, m)
                albedos[k, 0] += a[0]
                albedos[k, 1] += a[1]
                albedos[k, 2] += a[2]
                depth[k] += (p[0] - frame[0, 0]) * frame[3, 0] + (p[1] - frame[0, 1]) * frame[3, 1] \
                    + (p[2] - frame[0, 2]) * frame[3, 2]
                hits[k] += 1.0
            # the scene's lights, shaded by the model, shadowed
            if not last and n_rows > 0:
                if shadows:
                    point_visibility(S, p, N, G, lights, bounds, vis, k)
                if primary:
                    I = shade_point(p, N, V, direct_materials, m, zero, lights, vis, k, terms, factors)
                else:
                    I = shade_point(p, N, V, direct_materials, m, zero, lights, vis, k, no_terms, no_factors)
                added = (T[0] * I[0], T[1] * I[1], T[2] * I[2])
                total_light = (total_light[0] + added[0], total_light[1] + added[1], total_light[2] + added[2])
                if split and vertex > 0:
                    _route(parts, k, first_lobe, diffused, added)
            # what the surface emits, Le = ki Od
            Le = emitted(S.materials, m)
            if Le[0] != 0.0 or Le[1] != 0.0 or Le[2] != 0.0:
                weight = 1.0
                e = emitter_of[hit[1]]
                if pdf > 0.0 and e >= 0:
                    cos_y = fabs(dot(G, d))
                    if cos_y > 0.0:
                        p_light = emitters[e, _EM_PICK] / emitters[e, _EM_AREA] * hit[0] * hit[0] / cos_y
                        weight = _power_heuristic(pdf, p_light)
                added = (T[0] * Le[0] * weight, T[1] * Le[1] * weight, T[2] * Le[2] * weight)
                total_light = (total_light[0] + added[0], total_light[1] + added[1], total_light[2] + added[2])
                if primary:
                    _add(terms, k, INTRINSIC_SLOT, added)
                elif split:
                    _route(parts, k, first_lobe, diffused, added)
            if last:
                break
            w = _lobes(S.materials, m)
            total = w[0] + w[1] + w[2]
            if total <= 0.0:
                break
            lobe_u = _pair(key, sample_index, base + 4)           # the lobe, and the emitter to sample
            # next-event estimation of the emitters: a point on one, uniform over its area
            if w[0] > 0.0 and emitters.shape[0] > 0:
                e = _pick(emitters, lobe_u[1])
                point_u = _pair(key, sample_index, base + 2)
                sample = _emitter_point(emitters, e, point_u[0], point_u[1])
                L = (sample[0][0] - p[0], sample[0][1] - p[1], sample[0][2] - p[2])
                distance2 = dot(L, L)
                distance = sqrt(distance2)
                margin = 2.0 * OFFSET * (1.0 + max(fabs(sample[0][0]), fabs(sample[0][1]), fabs(sample[0][2])))
                if distance > 2.0 * margin:
                    L = (L[0] / distance, L[1] / distance, L[2] / distance)
                    cos_x = dot(N, L)
                    cos_y = fabs(dot(sample[1], L))
                    if cos_x > 0.0 and cos_y > 0.0 and sees(S, p, G, sample[0], margin):
                        p_light = emitters[e, _EM_PICK] / emitters[e, _EM_AREA] * distance2 / cos_y
                        p_bounce = w[0] / total * cos_x / _PI
                        Le = emitted(S.materials, cython.cast(cython.Py_ssize_t, emitters[e, _EM_MATERIAL]))
                        a = albedo(S.materials, m)
                        # throughput (kd Od / pi) Le cos_x / p_light, weighted against the bounce
                        scale = cos_x / (_PI * p_light) * _power_heuristic(p_light, p_bounce)
                        added = (T[0] * a[0] * Le[0] * scale, T[1] * a[1] * Le[1] * scale,
                                 T[2] * a[2] * Le[2] * scale)
                        total_light = (total_light[0] + added[0], total_light[1] + added[1],
                                       total_light[2] + added[2])
                        if primary:
                            _add(terms, k, AMBIENT_SLOT, added)
                            _add(parts, k, _INDIRECT, added)
                        elif split:
                            _route(parts, k, first_lobe, True, added)
            if vertex == max_depth and emitters.shape[0] == 0 and sky_dark:
                break                               # what lies beyond adds nothing
            # the bounce: one lobe, chosen by its weight
            pdf = 0.0
            u = lobe_u[0] * total
            if u < w[0]:
                direction_u = _pair(key, sample_index, base)
                L = _cosine_direction(N, direction_u[0], direction_u[1])
                a = albedo(S.materials, m)
                scale = total / w[0]
                T = (T[0] * a[0] * scale, T[1] * a[1] * scale, T[2] * a[2] * scale)
                pdf = w[0] / total * max(dot(N, L), 0.0) / _PI
                lobe = _DIFFUSE
            else:
                if u < w[0] + w[1]:
                    L = reflect(V, N)
                    lobe = _MIRROR
                else:
                    L = (-V[0], -V[1], -V[2])
                    if not where[4]:
                        if dot(G, V) > 0.0:
                            bent = refract(V, N, 1.0 / S.materials[m * _MATERIAL_COLUMNS + _IOR])      # entering
                        else:
                            bent = refract(V, N, S.materials[m * _MATERIAL_COLUMNS + _IOR])
                        L = bent[0]
                    lobe = _TRANSMITTED
                T = (T[0] * total, T[1] * total, T[2] * total)
            if vertex == 0:
                first_lobe = lobe
            if lobe == _DIFFUSE:
                diffused = True
            if vertex >= _ROULETTE:
                survive = min(1.0, max(T[0], T[1], T[2]))
                if survive < 1.0:
                    if _uniform(key, sample_index, base + 6) >= survive:
                        break
                    T = (T[0] / survive, T[1] / survive, T[2] / survive)
            o = offset_origin(p, G, L)
            d = L
        light[k, 0], light[k, 1], light[k, 2] = total_light[0], total_light[1], total_light[2]


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _add(sums: cython.double[:, :, ::1], q: cython.Py_ssize_t, slot: cython.Py_ssize_t, added: vec3) -> cython.void:
    """sums[q, slot] += added."""
    sums[q, slot, 0] += added[0]
    sums[q, slot, 1] += added[1]
    sums[q, slot, 2] += added[2]


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def _route(parts: cython.double[:, :, ::1], q: cython.Py_ssize_t, first: cython.schar, diffused: cython.uchar,
           added: vec3) -> cython.void:
    """Light that reached path q beyond its primary hit: to the part of the lobe it left that
    hit by, and to INDIRECT if it has taken a diffuse bounce."""
    part: cython.Py_ssize_t = _INTEGRAL if first == _DIFFUSE else (_REFLECTED if first == _MIRROR else _TRANSMITTED_PART)
    _add(parts, q, part, added)
    if diffused:
        _add(parts, q, _INDIRECT, added)


def emitter_table(packed):
    """(E, EMITTER_COLUMNS), (T + S + Q,) int64: a row for every surface of ``packed`` that
    emits (ki Od > 0), picked with probability proportional to its power ki mean(Od) area, and
    each hit-record prim's emitter row (-1 for none)."""
    materials = packed.materials
    power = materials[:, pk.KI] * materials[:, pk.OD:pk.OD + 3].mean(axis=1)
    triangles, spheres, planes = packed.triangles, packed.spheres, packed.planes
    n_triangles, n_spheres = len(triangles), len(spheres)
    rows = []
    lit = np.flatnonzero(power[packed.material_ids] > 0)
    if lit.size:
        corners = triangles[lit]
        part = np.zeros((lit.size, EMITTER_COLUMNS))
        part[:, EM_KIND] = TRIANGLE
        part[:, EM_P:EM_P + 3] = corners[:, 0]
        part[:, EM_U:EM_U + 3] = corners[:, 1] - corners[:, 0]
        part[:, EM_V:EM_V + 3] = corners[:, 2] - corners[:, 0]
        part[:, EM_AREA] = 0.5 * np.linalg.norm(np.cross(part[:, EM_U:EM_U + 3], part[:, EM_V:EM_V + 3]), axis=1)
        part[:, EM_MATERIAL], part[:, EM_PRIM] = packed.material_ids[lit], lit
        rows.append(part)
    lit = np.flatnonzero(power[packed.sphere_material_ids] > 0)
    if lit.size:
        part = np.zeros((lit.size, EMITTER_COLUMNS))
        part[:, EM_KIND] = SPHERE
        part[:, EM_P:EM_P + 3] = spheres[lit, pk.CENTER:pk.CENTER + 3]
        part[:, EM_RADIUS] = spheres[lit, pk.RADIUS]
        part[:, EM_AREA] = 4 * np.pi * spheres[lit, pk.RADIUS] ** 2
        part[:, EM_MATERIAL], part[:, EM_PRIM] = packed.sphere_material_ids[lit], n_triangles + lit
        rows.append(part)
    lit = np.flatnonzero(power[packed.plane_material_ids] > 0)
    if lit.size:
        # the edges back from the dual axes: e1 = A (f2 x n), e2 = A (n x f1), A = 1 / |f1 x f2|
        normal, f1, f2 = (planes[lit, c:c + 3] for c in (pk.NORMAL, pk.AXIS_A, pk.AXIS_B))
        area = 1.0 / np.linalg.norm(np.cross(f1, f2), axis=1)
        part = np.zeros((lit.size, EMITTER_COLUMNS))
        part[:, EM_KIND] = RECTANGLE
        part[:, EM_P:EM_P + 3] = planes[lit, pk.CORNER:pk.CORNER + 3]
        part[:, EM_U:EM_U + 3] = area[:, None] * np.cross(f2, normal)
        part[:, EM_V:EM_V + 3] = area[:, None] * np.cross(normal, f1)
        part[:, EM_AREA] = area
        part[:, EM_MATERIAL], part[:, EM_PRIM] = packed.plane_material_ids[lit], n_triangles + n_spheres + lit
        rows.append(part)
    table = np.concatenate(rows) if rows else np.zeros((0, EMITTER_COLUMNS))
    emitter_of = np.full(n_triangles + n_spheres + len(planes), -1, np.int64)
    if len(table):
        weight = power[table[:, EM_MATERIAL].astype(np.int64)] * table[:, EM_AREA]
        table[:, EM_PICK] = weight / weight.sum()
        table[:, EM_CDF] = np.cumsum(table[:, EM_PICK])
        table[-1, EM_CDF] = 1.0
        emitter_of[table[:, EM_PRIM].astype(np.int64)] = np.arange(len(table))
    return np.ascontiguousarray(table), emitter_of
