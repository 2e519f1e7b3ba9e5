"""The lecture's lighting model (sections 9.2 to 9.4), written once, and where it is evaluated.

    I = ki Od + Ia ka Od + sum over lights of  vis fatt spot IL (kd Od max(N.L, 0) + ks Os max(R.V, 0)^n)
    R = 2 (N.L) N - L            (the specular term is 0 where N.L <= 0)

Products of colours are channel by channel (9.3). With ``specular = "blinn"`` the highlight is
max(N.H, 0)^n with H = (L + V) / |L + V| (N.H taken as 0 where L = -V). ``vis`` is the renderer's visibility factor for the
light (1 without shadows). A material of ``normalization = "energy"`` has kd / pi for kd and
ks (n + 2) / (2 pi) for ks, ks (n + 8) / (8 pi) with Blinn's highlight (``reflectance``).

What arrives from a light row (``incident``): the unit vector L towards it, the distance d (inf
for a light at infinity), fatt = min(1, 1 / (c1 + c2 d + c3 d^2)) and Warn's spot factor
(-L.D)^p inside the cone, 0 outside; the light arriving is E = IL fatt spot.

The mirror direction (``reflect``): R = 2 (N.A) N - A for a unit A away from the surface (A = L
for the specular R; the ray tracer's mirror ray takes A = V).

Where (``surface_point``): a hit record (triangle t, barycentrics b1, b2, b0 = 1 - b1 - b2) is
the point p = b0 v0 + b1 v1 + b2 v2 with the face normal or, ``smooth``, the renormalized
interpolated vertex normal; V points from p to the eye (-forward under an orthographic camera);
on a two-sided triangle seen from behind N is turned towards the viewer.

Inter-reflection (the path tracer and radiosity) extends the model by the light other surfaces
send, which the ambient term Ia ka Od stands in for:

    I = ki Od + sum over lights (...) + kd Od (1/pi) integral over the hemisphere of I_in(w) max(N.w, 0) dw

so a surface emits radiance ``emitted`` = ki Od and reflects diffusely with albedo ``albedo`` =
kd Od (its BRDF kd Od / pi); kr and kt weigh the mirror and refracted rays as in the ray tracer.

``shade_point`` evaluates the equation at one point inside a compiled loop; ``shade`` applies it
to arrays of points and ``shade_hits`` to hit records. Every renderer and every shading mode
calls one of these, and nothing else computes ka, kd, ks, n or R.V.

Each returns the sum I and, asked for, the terms separately, ``terms[k, slot, rgb]``: slot
``INTRINSIC`` holds ki Od, ``AMBIENT`` Ia ka Od, and for scene light j slot ``diffuse_slot(j)``
its diffuse and ``diffuse_slot(j) + 1`` its specular part. ``TERMS`` names them (with their
AOVs, slots and notation); ``FACTOR_NAMES`` are the per-light factors recorded beside them.
Asked for, the same evaluation gives the forward derivatives dI/dp of the sum by the
material's and each light's parameters (``deriv_names``), from the same intermediate values
(``shade_point_derivs``, ``light_derivs``).
"""

from __future__ import annotations

import collections
import math

import cython
import numpy as np
from cython.cimports.libc.math import floor, log, pow, sqrt
from cython.cimports.shadelab.pointers import table, table3
from cython.parallel import prange

from . import packed as pk

if not cython.compiled:        # C types that model.pxd declares for the compiler
    vec3 = incident_t = surface_t = tuple

INTRINSIC, AMBIENT = 0, 1
FACTOR_NAMES = ("n_dot_l", "r_dot_v", "fatt", "spot")   # per light: max(N.L, 0), max(R.V, 0), fatt, spot
FACTORS = len(FACTOR_NAMES)


# --- the terms: one row each, read by every renderer, the probe, the figures and the page ---------
# A new AOV of the model (a derivative image, say) is one more row; ``shade_point`` fills its slot.

class Term(collections.namedtuple("Term", "name slot per_light notation columns inter_reflected")):
    """A term of the model. ``name``: its AOV (a per-light term also has one per scene light j,
    name_j). ``slot``: where ``terms[k, slot, rgb]`` holds it; for a per-light term its place
    among a light's slots (light j's is ``diffuse_slot(j) + slot``); None for the ray tracer's
    secondary rays, which the model does not compute. ``notation``: the lecture's, N.L for
    N dot L. ``columns``: the material columns it is proportional to (zero leaves it out,
    ``only``). ``inter_reflected``: renderer -> what the path tracer and radiosity put in its
    place."""

    def aov(self, j=None):
        """The AOV name: ``name``, or for scene light j ``name_j``."""
        return self.name if j is None else f"{self.name}_{j}"

    def written(self, renderer=None):
        """Its notation under ``renderer``."""
        return self.inter_reflected.get(renderer, self.notation)


TERMS = (
    Term("intrinsic", INTRINSIC, False, "ki Od", (pk.KI,), {}),
    Term("ambient", AMBIENT, False, "Ia ka Od", (pk.KA,),
         {"pathtrace": "kd Od (1/\u03c0) \u222b I(w) (N\u00b7w) dw", "radiosity": "\u03c1 \u03a3 F B (B \u2212 E)"}),
    Term("diffuse", 0, True, "fatt spot IL kd Od (N.L)", (pk.KD,), {}),
    Term("specular", 1, True, "fatt spot IL ks Os (R.V)^n", (pk.KS,), {}),
    Term("reflected", None, False, "kr I(R)", (pk.KR,), {}),
    Term("transmitted", None, False, "kt I(T)", (pk.KT,), {}),
)
TERM = {term.name: term for term in TERMS}
LIGHT_SLOTS = sum(1 for term in TERMS if term.per_light)      # slots per scene light
LIGHT_STRIDE = LIGHT_SLOTS                                    # the same, as a C constant


def term_slot(term, j=0):
    """The slot of ``term`` (a row of TERMS with a slot), for a per-light term scene light j's."""
    return diffuse_slot(j) + term.slot if term.per_light else term.slot


def term_at(slot):
    """(term, j): the row of TERMS that slot ``slot`` holds, and its scene light (None for a
    term of no light)."""
    for term in TERMS:
        if not term.per_light and term.slot == slot:
            return term, None
    j, offset = divmod(slot - diffuse_slot(0), LIGHT_SLOTS)
    return next(term for term in TERMS if term.per_light and term.slot == offset), j


def only(materials, *names):
    """A copy of the material table (M, MATERIAL_COLUMNS) with the columns of every term but
    ``names`` zero, so that the model gives those terms alone."""
    table = np.array(materials, dtype=np.float64)
    for term in TERMS:
        if term.name not in names:
            table[:, list(term.columns)] = 0.0
    return table


# the packed tables' columns, as C constants of this module
KIND, POS, DIR, IL, ATT = pk.KIND, pk.POS, pk.DIR, pk.IL, pk.ATT
COS_CUTOFF, SPOT_EXP, OWNER, WEIGHT = pk.COS_CUTOFF, pk.SPOT_EXP, pk.OWNER, pk.WEIGHT
DIRECTIONAL, SPOT = pk.DIRECTIONAL, pk.SPOT
OD, OS, KI, KA, KD, KS, N_EXP, MODEL = pk.OD, pk.OS, pk.KI, pk.KA, pk.KD, pk.KS, pk.N_EXP, pk.MODEL
MATERIAL_COLUMNS = pk.MATERIAL_COLUMNS
NORMALIZATION = pk.NORMALIZATION
INF, PI = math.inf, math.pi
INTRINSIC_SLOT, AMBIENT_SLOT = INTRINSIC, AMBIENT

# Forward derivatives dI/dp (``shade(..., derivs=True)``), RGB each: of the material's ka, kd,
# ks, n, of Ia, Od and Os channel by channel (dI_c / dIa_c), then from slot ``deriv_slot(j)``
# those of scene light j: its IL channel by channel, c1, c2, c3, the spot exponent and the
# position's x, y, z (named IL_j, c1_j, ..., position_x_j). A derivative is that of the model
# where it is smooth: 0 across a gate (N.L = 0, R.V = 0, the spot's edge, fatt's clamp at 1).
DERIV_NAMES = ("ka", "kd", "ks", "n", "Ia", "Od", "Os")
D_KA, D_KD, D_KS, D_N, D_IA, D_OD, D_OS = range(7)
DERIV_LIGHT_NAMES = ("IL", "c1", "c2", "c3", "exponent", "position_x", "position_y", "position_z")
LIGHT_DERIVS = len(DERIV_LIGHT_NAMES)


@cython.ccall
@cython.exceptval(check=False)
@cython.nogil
def diffuse_slot(j: cython.Py_ssize_t) -> cython.Py_ssize_t:
    """The term slot of scene light j's diffuse part, the first of its LIGHT_SLOTS (its
    specular part is the next one)."""
    return 2 + LIGHT_STRIDE * j


@cython.ccall
@cython.exceptval(check=False)
@cython.nogil
def deriv_slot(j: cython.Py_ssize_t) -> cython.Py_ssize_t:
    """The first derivative slot of scene light j: dI/dIL, then c1, c2, c3, p, P (DERIV_LIGHT_NAMES)."""
    return D_OS + 1 + LIGHT_DERIVS * j


def deriv_count(n_lights):
    """Derivative slots for ``n_lights`` scene lights."""
    return deriv_slot(n_lights)


def deriv_names(n_lights):
    """The AOV name of each derivative slot: d_ka, ..., d_Os, then d_IL_0, d_c1_0, ..., d_IL_1, ..."""
    return [f"d_{name}" for name in DERIV_NAMES] + [f"d_{name}_{j}" for j in range(n_lights)
                                                      for name in DERIV_LIGHT_NAMES]


def term_count(n_lights):
    """Term slots for ``n_lights`` scene lights: intrinsic, ambient, then diffuse and specular."""
    return diffuse_slot(n_lights)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def power(x: cython.double, n: cython.double) -> cython.double:
    """x^n for x > 0, n >= 0: by repeated squaring where n is a whole number below 4096 (the
    usual exponents: a few products instead of pow, within a few ulps of it), else pow."""
    k: cython.int
    result: cython.double = 1.0
    if n != floor(n) or n >= 4096.0:
        return pow(x, n)
    k = cython.cast(cython.int, n)
    while k:
        if k & 1:
            result *= x
        x *= x
        k >>= 1
    return result


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def reflect(A: vec3, N: vec3) -> vec3:
    """The mirror direction of A about the unit normal N: R = 2 (N.A) N - A (A unit, away from
    the surface, so R is unit too)."""
    n_dot_a: cython.double = 2.0 * (N[0] * A[0] + N[1] * A[1] + N[2] * A[2])
    return (n_dot_a * N[0] - A[0], n_dot_a * N[1] - A[1], n_dot_a * N[2] - A[2])


def _reflect_many(A: cython.double[:, ::1], N: cython.double[:, ::1], R: cython.double[:, ::1]):
    k: cython.Py_ssize_t
    r: vec3
    for k in range(A.shape[0]):
        r = reflect((A[k, 0], A[k, 1], A[k, 2]), (N[k, 0], N[k, 1], N[k, 2]))
        R[k, 0], R[k, 1], R[k, 2] = r[0], r[1], r[2]


def reflect_arrays(A, N):
    """(P, 3), (P, 3) -> (P, 3): ``reflect`` at each of P points."""
    A = np.array(A, dtype=np.float64, order="C").reshape(-1, 3)
    N = np.array(np.broadcast_to(N, A.shape), dtype=np.float64, order="C")
    R = np.empty_like(A)
    _reflect_many(A, N, R)
    return R


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def emitted(materials: cython.p_const_double, m: cython.Py_ssize_t) -> vec3:
    """The radiance that a surface of material row m emits, on both sides: ki Od (RGB).
    ``materials``: the material table (``pointers.table``)."""
    row: cython.Py_ssize_t = m * MATERIAL_COLUMNS
    ki: cython.double = materials[row + KI]
    return ki * materials[row + OD], ki * materials[row + OD + 1], ki * materials[row + OD + 2]


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def albedo(materials: cython.p_const_double, m: cython.Py_ssize_t) -> vec3:
    """The diffuse albedo of material row m: kd Od (RGB), its BRDF being kd Od / pi."""
    row: cython.Py_ssize_t = m * MATERIAL_COLUMNS
    kd: cython.double = materials[row + KD]
    return kd * materials[row + OD], kd * materials[row + OD + 1], kd * materials[row + OD + 2]


def albedo_arrays(materials, ids):
    """(P, 3): ``albedo`` of the material rows ids (P,)."""
    ids = np.ascontiguousarray(ids, dtype=np.int64).reshape(-1)
    out = np.empty((len(ids), 3))
    _albedo_many(np.ascontiguousarray(materials, dtype=np.float64), ids, out)
    return out


def _albedo_many(materials: cython.double[:, ::1], ids: cython.longlong[::1], out: cython.double[:, ::1]):
    k: cython.Py_ssize_t
    a: vec3
    rows: cython.p_const_double = table(materials)
    for k in prange(ids.shape[0], nogil=True):
        a = albedo(rows, ids[k])
        out[k, 0], out[k, 1], out[k, 2] = a[0], a[1], a[2]


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def attenuation_denominator(lights: cython.double[:, ::1], i: cython.Py_ssize_t, d: cython.double) -> cython.double:
    """c1 + c2 d + c3 d^2 of light row i at distance d (lecture 9.2: fatt = min(1, 1 / that))."""
    return lights[i, ATT] + lights[i, ATT + 1] * d + lights[i, ATT + 2] * d * d


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def spot_cosine(lights: cython.double[:, ::1], i: cython.Py_ssize_t, L: vec3) -> cython.double:
    """Warn's spot: -L.D, the cosine of the angle between the spot axis D of row i and the ray
    towards the point (L towards the light)."""
    return -(L[0] * lights[i, DIR] + L[1] * lights[i, DIR + 1] + L[2] * lights[i, DIR + 2])


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def incident(lights: cython.double[:, ::1], i: cython.Py_ssize_t, p: vec3) -> incident_t:
    """What light row i of ``lights`` (K, LIGHT_COLUMNS) sends to point p (world space):
    (L, d, fatt, spot), L a unit vec3. (Tables and indices, not row views, in every compiled
    loop: a view per point costs more than the arithmetic.)"""
    kind: cython.int = cython.cast(cython.int, lights[i, KIND])
    if kind == DIRECTIONAL:
        return (-lights[i, DIR], -lights[i, DIR + 1], -lights[i, DIR + 2]), INF, 1.0, 1.0
    lx: cython.double = lights[i, POS] - p[0]
    ly: cython.double = lights[i, POS + 1] - p[1]
    lz: cython.double = lights[i, POS + 2] - p[2]
    d: cython.double = sqrt(lx * lx + ly * ly + lz * lz)
    if d == 0.0:
        return (0.0, 0.0, 0.0), 0.0, 1.0, 1.0
    inverse: cython.double = 1.0 / d          # one division, three products
    L: vec3 = (lx * inverse, ly * inverse, lz * inverse)
    # lecture 9.2: fatt = min(1, 1 / (c1 + c2 d + c3 d^2))
    denominator: cython.double = attenuation_denominator(lights, i, d)
    fatt: cython.double = 1.0 if denominator <= 1.0 else 1.0 / denominator
    spot: cython.double = 1.0
    cos_angle: cython.double
    if kind == SPOT:
        cos_angle = spot_cosine(lights, i, L)
        if cos_angle >= lights[i, COS_CUTOFF] and cos_angle > 0.0:
            spot = power(cos_angle, lights[i, SPOT_EXP])
        else:
            spot = 0.0
    return L, d, fatt, spot


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def surface_point(t: cython.Py_ssize_t, b1: cython.double, b2: cython.double, smooth: cython.bint,
                  triangles: cython.p_const_double, vertex_normals: cython.p_const_double,
                  face_normals: cython.p_const_double, two_sided: cython.bint, eye: vec3, forward: vec3,
                  ortho: cython.bint) -> surface_t:
    """(p, N, V) for hit (t, b1, b2); see the module docstring. The tables (``pointers``): the
    corners and vertex normals (T, 3, 3) and the face normals (T, 3); ``two_sided``: triangle
    t's flag."""
    b0: cython.double = 1.0 - b1 - b2
    c: cython.Py_ssize_t = 9 * t
    f: cython.Py_ssize_t = 3 * t
    p: vec3 = (b0 * triangles[c] + b1 * triangles[c + 3] + b2 * triangles[c + 6],
               b0 * triangles[c + 1] + b1 * triangles[c + 4] + b2 * triangles[c + 7],
               b0 * triangles[c + 2] + b1 * triangles[c + 5] + b2 * triangles[c + 8])
    nx: cython.double
    ny: cython.double
    nz: cython.double
    if smooth:
        nx = b0 * vertex_normals[c] + b1 * vertex_normals[c + 3] + b2 * vertex_normals[c + 6]
        ny = b0 * vertex_normals[c + 1] + b1 * vertex_normals[c + 4] + b2 * vertex_normals[c + 7]
        nz = b0 * vertex_normals[c + 2] + b1 * vertex_normals[c + 5] + b2 * vertex_normals[c + 8]
    else:
        nx, ny, nz = face_normals[f], face_normals[f + 1], face_normals[f + 2]
    length: cython.double = sqrt(nx * nx + ny * ny + nz * nz)
    if length > 0.0:
        length = 1.0 / length
        nx, ny, nz = nx * length, ny * length, nz * length
    V: vec3 = (-forward[0], -forward[1], -forward[2])
    vx: cython.double
    vy: cython.double
    vz: cython.double
    if not ortho:
        vx, vy, vz = eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]
        length = sqrt(vx * vx + vy * vy + vz * vz)
        if length > 0.0:
            length = 1.0 / length
            V = (vx * length, vy * length, vz * length)
    if two_sided and face_normals[f] * V[0] + face_normals[f + 1] * V[1] + face_normals[f + 2] * V[2] < 0.0:
        nx, ny, nz = -nx, -ny, -nz
    return p, (nx, ny, nz), V


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def add_deriv(derivs: cython.double[:, :, ::1], rows: cython.double[::1], k: cython.Py_ssize_t,
              s: cython.Py_ssize_t, c: cython.Py_ssize_t, value: cython.double) -> cython.void:
    """derivs[k, rows[s], c] += value, where derivative slot s is asked for (rows[s] >= 0)."""
    r: cython.Py_ssize_t = cython.cast(cython.Py_ssize_t, rows[s])
    if r >= 0:
        derivs[k, r, c] += value


@cython.cfunc
@cython.exceptval(check=False)
@cython.nogil
def light_derivs(N: vec3, V: vec3, L: vec3, d: cython.double, lights: cython.double[:, ::1], i: cython.Py_ssize_t,
                 materials: cython.double[:, ::1], m: cython.Py_ssize_t, kd_scaled: cython.double,
                 ks_scaled: cython.double, n: cython.double, blinn: cython.bint, n_dot_l: cython.double,
                 x: cython.double, highlight: cython.double, derivs: cython.double[:, :, ::1],
                 rows: cython.double[::1], k: cython.Py_ssize_t, slot: cython.Py_ssize_t) -> cython.void:
    """Adds to derivs (see ``add_deriv``) at slots slot + 1 ... the derivatives of point k's I by light row i's c1, c2,
    c3, spot exponent p and position P, where the light (L, d) falls at N.L = n_dot_l > 0 and
    the highlight's cosine is x (R.V or N.H, highlight = x^n). kd_scaled and ks_scaled: the
    (normalized) kd and ks times vis fatt spot. With I_c = vis fatt spot IL_c A_c:

        dI/dc_k = -I d^(k-1) / den (den = c1 + c2 d + c3 d^2 > 1, else 0), dI/dp = I ln(-L.D),
        dI/dP = I grad ln(fatt spot) + vis fatt spot IL (kd Od grad(N.L) + ks Os n x^(n-1) grad x)

    with grad L = (1 - L L^T) / d, grad d = L. (Not inlined: it would make ``shade_point``
    too large for the compiler to inline it where no derivative is asked for.)"""
    c: cython.Py_ssize_t
    contribution: cython.double
    diffuse: cython.double
    specular: cython.double
    den: cython.double = attenuation_denominator(lights, i, d)
    g: cython.double = -1.0 / den if den > 1.0 else 0.0
    q: cython.double = g * (lights[i, ATT + 1] + 2.0 * lights[i, ATT + 2] * d)      # d ln fatt / dd
    grad_log: vec3 = (q * L[0], q * L[1], q * L[2])                                  # grad ln(fatt spot)
    grad_ndl: vec3 = ((N[0] - n_dot_l * L[0]) / d, (N[1] - n_dot_l * L[1]) / d, (N[2] - n_dot_l * L[2]) / d)
    log_spot: cython.double = 0.0
    cos_angle: cython.double
    along: cython.double
    w: cython.double
    length: cython.double
    u: vec3
    x_power: cython.double = 0.0
    if x > 0.0 and n != 0.0:
        x_power = n * highlight / x            # n x^(n-1)
    if lights[i, KIND] == SPOT:
        cos_angle = spot_cosine(lights, i, L)
        log_spot = log(cos_angle)
        along = lights[i, DIR] * L[0] + lights[i, DIR + 1] * L[1] + lights[i, DIR + 2] * L[2]
        w = lights[i, SPOT_EXP] / (cos_angle * d)     # grad ln (-L.D)^p = -p (D - (D.L) L) / (d (-L.D))
        grad_log = (grad_log[0] - w * (lights[i, DIR] - along * L[0]),
                    grad_log[1] - w * (lights[i, DIR + 1] - along * L[1]),
                    grad_log[2] - w * (lights[i, DIR + 2] - along * L[2]))
    if blinn:
        u = (L[0] + V[0], L[1] + V[1], L[2] + V[2])
        length = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
        if length > 0.0:       # grad over L of N.H: (N - x H) / |L + V|
            u = ((N[0] - x * u[0] / length) / length, (N[1] - x * u[1] / length) / length,
                 (N[2] - x * u[2] / length) / length)
    else:
        w = 2.0 * (N[0] * V[0] + N[1] * V[1] + N[2] * V[2])     # grad over L of R.V = 2 (N.L)(N.V) - L.V
        u = (w * N[0] - V[0], w * N[1] - V[1], w * N[2] - V[2])
    along = u[0] * L[0] + u[1] * L[1] + u[2] * L[2]
    u = ((u[0] - along * L[0]) / d, (u[1] - along * L[1]) / d, (u[2] - along * L[2]) / d)     # grad x over P
    for c in range(3):
        contribution = lights[i, IL + c] * (kd_scaled * n_dot_l * materials[m, OD + c]
                                            + ks_scaled * highlight * materials[m, OS + c])
        add_deriv(derivs, rows, k, slot + 1, c, contribution * g)
        add_deriv(derivs, rows, k, slot + 2, c, contribution * g * d)
        add_deriv(derivs, rows, k, slot + 3, c, contribution * g * d * d)
        add_deriv(derivs, rows, k, slot + 4, c, contribution * log_spot)
        diffuse = lights[i, IL + c] * kd_scaled * materials[m, OD + c]
        specular = lights[i, IL + c] * ks_scaled * x_power * materials[m, OS + c]
        add_deriv(derivs, rows, k, slot + 5, c, contribution * grad_log[0] + diffuse * grad_ndl[0] + specular * u[0])
        add_deriv(derivs, rows, k, slot + 6, c, contribution * grad_log[1] + diffuse * grad_ndl[1] + specular * u[1])
        add_deriv(derivs, rows, k, slot + 7, c, contribution * grad_log[2] + diffuse * grad_ndl[2] + specular * u[2])


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def shade_point(p: vec3, N: vec3, V: vec3, materials: cython.double[:, ::1], m: cython.Py_ssize_t,
                Ia: cython.double[::1], lights: cython.double[:, ::1], vis: cython.double[:, ::1],
                k: cython.Py_ssize_t, terms: cython.double[:, :, ::1], factors: cython.double[:, :, ::1]) -> vec3:
    """The model's intensity I (RGB) at point k: ``shade_point_derivs`` without derivatives."""
    return shade_point_derivs(p, N, V, materials, m, Ia, lights, vis, k, terms, factors, terms, Ia, False)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def shade_point_derivs(p: vec3, N: vec3, V: vec3, materials: cython.double[:, ::1], m: cython.Py_ssize_t,
                       Ia: cython.double[::1], lights: cython.double[:, ::1], vis: cython.double[:, ::1],
                       k: cython.Py_ssize_t, terms: cython.double[:, :, ::1], factors: cython.double[:, :, ::1],
                       derivs: cython.double[:, :, ::1], rows: cython.double[::1],
                       differentiate: cython.bint) -> vec3:
    """The model's intensity I (RGB) at point k and, with ``differentiate``, its derivatives.

    p, N, V : vec3, world space; N and V unit, N outward, V towards the eye. materials :
    (M, MATERIAL_COLUMNS), m the point's row; Ia : (3,). lights : (K, LIGHT_COLUMNS); vis :
    (P, K) visibility of each row at each point, or (0, K) for all 1. terms : (P, T, 3),
    T = term_count(J), receiving each term at point k, or empty; factors : (P, J, FACTORS) or
    empty, receiving per scene light the weighted max(N.L, 0), max(R.V, 0), fatt and spot.
    derivs : (P, S, 3) and rows : (deriv_count(J),), read only with ``differentiate``: derivs
    receives dI/dp in row rows[s] for each derivative slot s (see ``deriv_slot``) with
    rows[s] >= 0; the others are not computed.
    """
    split: cython.bint = terms.shape[0] > 0
    record: cython.bint = factors.shape[0] > 0
    ki: cython.double = materials[m, KI]
    ka: cython.double = materials[m, KA]
    kd: cython.double = materials[m, KD]
    ks: cython.double = materials[m, KS]
    n: cython.double = materials[m, N_EXP]
    blinn: cython.bint = materials[m, MODEL] != 0.0
    # energy normalization: kd / pi, ks (n + 2) / (2 pi) (Phong) or (n + 8) / (8 pi) (Blinn)
    kd_norm: cython.double = 1.0
    ks_norm: cython.double = 1.0
    ks_norm_dn: cython.double = 0.0
    if materials[m, NORMALIZATION] != 0.0:
        kd_norm = 1.0 / PI
        ks_norm_dn = 1.0 / (8.0 * PI) if blinn else 1.0 / (2.0 * PI)
        ks_norm = (n + 8.0) * ks_norm_dn if blinn else (n + 2.0) * ks_norm_dn
    c: cython.Py_ssize_t
    i: cython.Py_ssize_t
    j: cython.Py_ssize_t
    slot: cython.Py_ssize_t
    r: cython.double
    g: cython.double
    b: cython.double
    light: incident_t
    L: vec3
    R: vec3
    n_dot_l: cython.double
    cosine: cython.double
    length: cython.double
    scale: cython.double
    diffuse: cython.double
    specular: cython.double
    w: cython.double
    highlight: cython.double
    dn: cython.double
    # lecture 9.2: I = ki (intrinsic) and Ia ka (ambient), coloured by Od (9.3)
    r = (ki + Ia[0] * ka) * materials[m, OD]
    g = (ki + Ia[1] * ka) * materials[m, OD + 1]
    b = (ki + Ia[2] * ka) * materials[m, OD + 2]
    for c in range(3):
        if split:
            terms[k, INTRINSIC_SLOT, c] += ki * materials[m, OD + c]
            terms[k, AMBIENT_SLOT, c] += Ia[c] * ka * materials[m, OD + c]
        if differentiate:
            add_deriv(derivs, rows, k, D_KA, c, Ia[c] * materials[m, OD + c])
            add_deriv(derivs, rows, k, D_IA, c, ka * materials[m, OD + c])
            add_deriv(derivs, rows, k, D_OD, c, ki + Ia[c] * ka)
    if kd != 0.0 or ks != 0.0 or record or differentiate:
        for i in range(lights.shape[0]):
            light = incident(lights, i, p)
            L = light[0]
            n_dot_l = N[0] * L[0] + N[1] * L[1] + N[2] * L[2]
            cosine = 0.0
            if n_dot_l > 0.0:
                if blinn:
                    R = (L[0] + V[0], L[1] + V[1], L[2] + V[2])    # H, unnormalized
                    length = sqrt(R[0] * R[0] + R[1] * R[1] + R[2] * R[2])
                    if length > 0.0:
                        cosine = (N[0] * R[0] + N[1] * R[1] + N[2] * R[2]) / length
                else:
                    # lecture 9.2: R = 2 (N.L) N - L, Phong's cos(alpha) = R.V
                    R = reflect(L, N)
                    cosine = R[0] * V[0] + R[1] * V[1] + R[2] * V[2]
                cosine = max(cosine, 0.0)
            else:
                n_dot_l = 0.0
            j = cython.cast(cython.Py_ssize_t, lights[i, OWNER])
            if record:
                w = lights[i, WEIGHT]
                factors[k, j, 0] += w * n_dot_l
                factors[k, j, 1] += w * cosine
                factors[k, j, 2] += w * light[2]
                factors[k, j, 3] += w * light[3]
            scale = light[2] * light[3] * (vis[k, i] if vis.shape[0] > 0 else 1.0)
            if scale == 0.0 or n_dot_l == 0.0:
                continue
            # lecture 9.2: fatt IL (kd (N.L) + ks (R.V)^n), colours channel by channel (9.3);
            # max(R.V, 0)^n with 0^0 = 1, the power skipped where it is plainly 0
            diffuse = scale * kd * kd_norm * n_dot_l
            if cosine > 0.0 and (ks != 0.0 or differentiate):
                highlight = power(cosine, n)
            elif n == 0.0:
                highlight = 1.0
            else:
                highlight = 0.0
            specular = scale * ks * ks_norm * highlight
            if split:
                slot = diffuse_slot(j)
                for c in range(3):
                    terms[k, slot, c] += diffuse * lights[i, IL + c] * materials[m, OD + c]
                    terms[k, slot + 1, c] += specular * lights[i, IL + c] * materials[m, OS + c]
            if differentiate:
                # d/dn of ks norm(n) x^n = ks (norm'(n) + norm(n) ln x) x^n
                dn = scale * ks * (ks_norm_dn + ks_norm * log(cosine)) * highlight if cosine > 0.0 else 0.0
                slot = deriv_slot(j)
                for c in range(3):
                    add_deriv(derivs, rows, k, D_KD, c,
                              scale * kd_norm * n_dot_l * lights[i, IL + c] * materials[m, OD + c])
                    add_deriv(derivs, rows, k, D_KS, c,
                              scale * ks_norm * highlight * lights[i, IL + c] * materials[m, OS + c])
                    add_deriv(derivs, rows, k, D_N, c, dn * lights[i, IL + c] * materials[m, OS + c])
                    add_deriv(derivs, rows, k, D_OD, c, diffuse * lights[i, IL + c])
                    add_deriv(derivs, rows, k, D_OS, c, specular * lights[i, IL + c])
                    add_deriv(derivs, rows, k, slot, c, (diffuse * materials[m, OD + c]
                                                         + specular * materials[m, OS + c]) * lights[i, WEIGHT])
                if lights[i, KIND] != DIRECTIONAL:
                    light_derivs(N, V, L, light[1], lights, i, materials, m, kd * kd_norm * scale,
                                 ks * ks_norm * scale, n, blinn, n_dot_l, cosine, highlight, derivs, rows, k, slot)
            r += lights[i, IL] * (diffuse * materials[m, OD] + specular * materials[m, OS])
            g += lights[i, IL + 1] * (diffuse * materials[m, OD + 1] + specular * materials[m, OS + 1])
            b += lights[i, IL + 2] * (diffuse * materials[m, OD + 2] + specular * materials[m, OS + 2])
    return (r, g, b)


def _shade_points(points: cython.double[:, ::1], normals: cython.double[:, ::1], views: cython.double[:, ::1],
                  mat_ids: cython.longlong[::1], materials: cython.double[:, ::1], Ia: cython.double[::1],
                  lights: cython.double[:, ::1], vis: cython.double[:, ::1], image: cython.double[:, ::1],
                  terms: cython.double[:, :, ::1], factors: cython.double[:, :, ::1],
                  derivs: cython.double[:, :, ::1], rows: cython.double[::1]):
    k: cython.Py_ssize_t
    I: vec3
    differentiate: cython.bint = derivs.shape[0] > 0
    for k in prange(points.shape[0], nogil=True):
        I = shade_point_derivs((points[k, 0], points[k, 1], points[k, 2]),
                               (normals[k, 0], normals[k, 1], normals[k, 2]), (views[k, 0], views[k, 1], views[k, 2]),
                               materials, mat_ids[k], Ia, lights, vis, k, terms, factors, derivs, rows,
                               differentiate)
        image[k, 0], image[k, 1], image[k, 2] = I[0], I[1], I[2]


def _shade_hits(ids: cython.int[::1], b1: cython.double[::1], b2: cython.double[::1], smooth: cython.bint,
                triangles: cython.double[:, :, ::1], vertex_normals: cython.double[:, :, ::1],
                face_normals: cython.double[:, ::1], two_sided: cython.uchar[::1], material_ids: cython.longlong[::1],
                materials: cython.double[:, ::1], Ia: cython.double[::1], lights: cython.double[:, ::1],
                eye: cython.double[::1], forward: cython.double[::1], ortho: cython.bint,
                vis: cython.double[:, ::1], background: cython.double[::1], image: cython.float[:, ::1],
                terms: cython.double[:, :, ::1], factors: cython.double[:, :, ::1], derivs: cython.double[:, :, ::1],
                rows: cython.double[::1]):
    k: cython.Py_ssize_t
    t: cython.Py_ssize_t
    where: surface_t
    I: vec3
    corners: cython.p_const_double = table3(triangles)
    smooth_normals: cython.p_const_double = table3(vertex_normals)
    flat_normals: cython.p_const_double = table(face_normals)
    differentiate: cython.bint = derivs.shape[0] > 0
    for k in prange(ids.shape[0], nogil=True, schedule="static", chunksize=4096):
        t = ids[k]
        if t < 0:
            image[k, 0], image[k, 1], image[k, 2] = background[0], background[1], background[2]
            continue
        where = surface_point(t, b1[k], b2[k], smooth, corners, smooth_normals, flat_normals, two_sided[t],
                              (eye[0], eye[1], eye[2]), (forward[0], forward[1], forward[2]), ortho)
        I = shade_point_derivs(where[0], where[1], where[2], materials, material_ids[t], Ia, lights, vis, k, terms,
                               factors, derivs, rows, differentiate)
        image[k, 0], image[k, 1], image[k, 2] = I[0], I[1], I[2]


def _lights_and_vis(lights, vis, count):
    lights = np.ascontiguousarray(lights, dtype=np.float64).reshape(-1, pk.LIGHT_COLUMNS)
    vis = np.ones((0, len(lights))) if vis is None else np.ascontiguousarray(vis, dtype=np.float64)
    return lights, vis


def _outputs(count, n_lights, split, factors):
    """Empty (0, ...) arrays stand for outputs not asked for."""
    terms = np.zeros((count if split else 0, term_count(n_lights), 3))
    return terms, np.zeros((count if factors else 0, n_lights, FACTORS))


def derivative_outputs(count, n_lights, derivs):
    """(derivs (P, S, 3) zeros, or (0, 1, 3) for none; rows (deriv_count(n_lights),)), see
    ``shade_point_derivs``; an unknown name is a ValueError naming the known ones."""
    names = deriv_names(n_lights)
    wanted = names if derivs is True else list(derivs or ())
    rows = np.full(len(names), -1.0)
    for r, name in enumerate(wanted):
        if name not in names:
            raise ValueError(f"derivs: no derivative {name!r} (known: {', '.join(names)})")
        rows[names.index(name)] = r
    return np.zeros((count if wanted else 0, max(len(wanted), 1), 3)), rows


def shade(points, normals, views, mat_ids, materials, Ia, lights, n_lights, vis=None, split=False, factors=False,
          derivs=False):
    """The model at P points.

    points, normals, views : (P, 3) float, world space (normals, views unit).
    mat_ids : (P,) int indices into materials (M, MATERIAL_COLUMNS); Ia : (3,).
    lights : (K, LIGHT_COLUMNS) rows of ``n_lights`` scene lights; vis : (P, K) or None.
    Returns terms (P, T, 3) float64 (T = 1, the sum, or term_count(n_lights) with ``split``)
    and, with ``factors``, (P, n_lights, FACTORS) per-light N.L, R.V, fatt and spot (else None);
    with ``derivs`` a third array, (P, S, 3) the derivatives dI/dp: all S = deriv_count(n_lights)
    of them, named by ``deriv_names``, for True, else those named in the sequence ``derivs``
    (``d_ks``, ...), in its order, the others not computed.
    """
    count = len(points)
    lights, vis = _lights_and_vis(lights, vis, count)
    terms, fac = _outputs(count, n_lights, split, factors)
    d, rows = derivative_outputs(count, n_lights, derivs)
    image = np.empty((count, 3))
    _shade_points(np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(normals, dtype=np.float64),
                  np.ascontiguousarray(views, dtype=np.float64), np.ascontiguousarray(mat_ids, dtype=np.int64),
                  np.ascontiguousarray(materials, dtype=np.float64), np.ascontiguousarray(Ia, dtype=np.float64),
                  lights, vis, image, terms, fac, d, rows)
    result = (terms if split else image[:, None]), (fac if factors else None)
    return result + (d,) if derivs else result


def shade_hits(ids, b1, b2, packed, smooth=True, lights=None, vis=None, split=False, factors=False,
               background=(0.0, 0.0, 0.0), derivs=False):
    """The model at P hit records on ``packed``'s triangles (ids (P,), -1 for none; b1, b2
    (P,)), seen from packed.camera, with interpolated normals (``smooth``) or face normals.

    ``lights`` defaults to packed.lights. Returns the image (P, 3) float32 (``background``
    where the id is -1), the terms (P, T, 3) float64 with ``split`` (else None; zero where the
    id is -1) and the factors (P, J, FACTORS) or None, and with ``derivs`` the derivatives (see
    ``shade``; zero where the id is -1).
    """
    count = len(ids)
    lights, vis = _lights_and_vis(packed.lights if lights is None else lights, vis, count)
    terms, fac = _outputs(count, packed.n_lights, split, factors)
    d, rows = derivative_outputs(count, packed.n_lights, derivs)
    image = np.empty((count, 3), np.float32)
    camera = packed.camera
    _shade_hits(np.ascontiguousarray(ids, dtype=np.int32).reshape(-1),
                np.ascontiguousarray(b1, dtype=np.float64).reshape(-1),
                np.ascontiguousarray(b2, dtype=np.float64).reshape(-1), smooth, packed.triangles,
                packed.vertex_normals, packed.face_normals, packed.two_sided.view(np.uint8), packed.material_ids,
                packed.materials, np.asarray(packed.ambient, dtype=np.float64), lights,
                camera.eye, camera.forward, camera.orthographic, vis,
                np.asarray(background, dtype=np.float64), image, terms, fac, d, rows)
    result = image, (terms if split else None), (fac if factors else None)
    return result + (d,) if derivs else result


def _surface_many(ids: cython.int[::1], b1: cython.double[::1], b2: cython.double[::1], smooth: cython.bint,
                  triangles: cython.double[:, :, ::1], vertex_normals: cython.double[:, :, ::1],
                  face_normals: cython.double[:, ::1], two_sided: cython.uchar[::1], eye: cython.double[::1],
                  forward: cython.double[::1], ortho: cython.bint, points: cython.double[:, ::1],
                  normals: cython.double[:, ::1], views: cython.double[:, ::1]):
    k: cython.Py_ssize_t
    where: surface_t
    corners: cython.p_const_double = table3(triangles)
    smooth_normals: cython.p_const_double = table3(vertex_normals)
    flat_normals: cython.p_const_double = table(face_normals)
    for k in prange(ids.shape[0], nogil=True):
        if ids[k] < 0:
            continue
        where = surface_point(ids[k], b1[k], b2[k], smooth, corners, smooth_normals, flat_normals,
                              two_sided[ids[k]], (eye[0], eye[1], eye[2]), (forward[0], forward[1], forward[2]),
                              ortho)
        points[k, 0], points[k, 1], points[k, 2] = where[0][0], where[0][1], where[0][2]
        normals[k, 0], normals[k, 1], normals[k, 2] = where[1][0], where[1][1], where[1][2]
        views[k, 0], views[k, 1], views[k, 2] = where[2][0], where[2][1], where[2][2]


def surface_arrays(ids, b1, b2, packed, smooth=True):
    """Hits (P,) triangle ids (-1 = miss) and barycentrics on ``packed``'s triangles -> points,
    normals, views (P, 3) each, world space, seen from packed.camera; misses are left zero."""
    count = len(ids)
    points, normals, views = np.zeros((count, 3)), np.zeros((count, 3)), np.zeros((count, 3))
    camera = packed.camera
    _surface_many(np.ascontiguousarray(ids, dtype=np.int32), np.ascontiguousarray(b1, dtype=np.float64),
                  np.ascontiguousarray(b2, dtype=np.float64), smooth, packed.triangles, packed.vertex_normals,
                  packed.face_normals, packed.two_sided.view(np.uint8), camera.eye, camera.forward,
                  camera.orthographic, points, normals, views)
    return points, normals, views


def _incident_many(rows: cython.double[:, ::1], points: cython.double[:, ::1], L: cython.double[:, :, ::1],
                   d: cython.double[:, ::1], fatt: cython.double[:, ::1], spot: cython.double[:, ::1]):
    k: cython.Py_ssize_t
    s: cython.Py_ssize_t
    light: incident_t
    for k in prange(points.shape[0], nogil=True):
        for s in range(rows.shape[0]):
            light = incident(rows, s, (points[k, 0], points[k, 1], points[k, 2]))
            L[s, k, 0], L[s, k, 1], L[s, k, 2] = light[0][0], light[0][1], light[0][2]
            d[s, k], fatt[s, k], spot[s, k] = light[1], light[2], light[3]


def incident_arrays(rows, points):
    """Light rows (S, LIGHT_COLUMNS), points (P, 3) -> L (S, P, 3), d, fatt, spot (S, P) each."""
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    rows = np.ascontiguousarray(rows, dtype=np.float64).reshape(-1, pk.LIGHT_COLUMNS)
    shape = (len(rows), len(points))
    L, d, fatt, spot = np.zeros(shape + (3,)), np.zeros(shape), np.zeros(shape), np.zeros(shape)
    _incident_many(rows, points, L, d, fatt, spot)
    return L, d, fatt, spot


def light_incident(light, points, seed=0):
    """What one scene light sends to each point: L (S, P, 3) unit vectors towards the light,
    E (S, P, 3) the RGB light arriving (IL fatt spot), d (S, P) the distances; S is 1 but for
    area lights (one row per sample point)."""
    rows = pk.light_rows(light, seed)
    L, d, fatt, spot = incident_arrays(rows, points)
    return L, (fatt * spot)[..., None] * rows[:, None, pk.IL:pk.IL + 3], d
