"""The radiosity equation and its solution by progressive refinement (Cohen et al. 1988).

Per patch i and colour channel:

    B_i = E_i + rho_i sum_j F_ij B_j + rho_i sky_i Ia

with rho = kd Od (the diffuse albedo), E = ki Od + the lecture's direct diffuse term of each
scene light at the patch's centre (``model.shade`` on a copy of the materials without ka and
ks, Ia = 0, with shadow rays when asked for) and sky_i Ia the environment's radiance Ia
arriving from the share sky_i of the hemisphere where the hemicube sees no patch.

Progressive refinement keeps every patch's unshot radiosity dB (at first its source
S = E + rho sky Ia). A shot from patch j adds rho_i F_ij dB_j to every patch i's unshot
radiosity and moves dB_j into j's shot radiosity; the patch shot next is the one of most unshot
power dB A (its three channels summed). B = shot + unshot, and the solution satisfies the
equation above exactly once nothing is left unshot (the gathering form F_ij is used, not
F_ji A_j / A_i by reciprocity, which holds only to the hemicube's error: so a closed furnace
comes out exact). Each shot reads one row of the transposed form factors, ``FT[j]`` (n,),
what j gives every patch. The shots stop when the unshot power sum_i dB_i A_i falls to
``tolerance`` of the source power sum_i S_i A_i or less (summed every CHECK shots).

A patch gathers through its one hemicube, on the side its normal faces: light from other
patches, the lights' direct term and the environment all arrive on that side, for an open
(two-sided) surface too. Its radiosity leaves both sides: the hemicubes of other patches see
every patch from either side, and the display shows B on both sides of an open surface.
"""

from __future__ import annotations

import cython
import numpy as np

from .. import model
from .. import packed as pk
from .hemicube import BLOCK

MAX_SWEEPS = 100      # without a cap, at most this many shots per patch (a lossless box never converges)
CHECK = cython.declare(cython.longlong, 32)      # shots between two sums of the unshot power


class Solution:
    """A radiosity solution in progress, for n patches.

    ``B`` (n, 3) the radiosity so far, ``unshot`` (n, 3) the radiosity left to shoot, ``shot``
    (n, 3) the radiosity shot,
    ``shots`` the shots taken, ``converged`` whether the unshot power is at most
    ``tolerance`` of the source power. ``intrinsic`` (n, 3) ki Od, ``direct`` (n, 3) the
    lights' direct diffuse term, ``E`` their sum, ``source`` E + rho sky Ia, ``rho`` (n, 3)
    kd Od. ``advance`` shoots on.
    """

    def __init__(self, form_factors, areas, rho, intrinsic, direct, environment, tolerance):
        self.form_factors, self.areas = form_factors, np.ascontiguousarray(areas, dtype=np.float64)
        self.rho, self.intrinsic, self.direct = rho, intrinsic, direct
        self.E = intrinsic + direct
        self.source = self.E + environment
        self.tolerance = tolerance
        self._unshot = np.ascontiguousarray(self.source * self.areas[:, None])     # powers (n, 3)
        self._shot = np.zeros_like(self._unshot)
        self._w = np.ascontiguousarray(rho * self.areas[:, None])
        self.source_power = float(self._unshot.sum())
        self.unshot_power = self.source_power
        self.shots = 0

    @property
    def B(self):
        return (self._shot + self._unshot) / self.areas[:, None]

    @property
    def unshot(self):
        return self._unshot / self.areas[:, None]

    @property
    def shot(self):
        """(n, 3): the radiosity each patch has shot so far."""
        return self._shot / self.areas[:, None]

    @property
    def converged(self):
        return self.unshot_power <= self.tolerance * self.source_power

    def advance(self, shots=None):
        """Shoot up to ``shots`` more times (None: until converged, at most MAX_SWEEPS shots
        per patch), fewer once converged; returns self."""
        n = len(self.areas)
        limit = MAX_SWEEPS * max(n, 1) if shots is None else int(shots)
        if n == 0 or limit <= 0:
            return self
        done, self.unshot_power = _shoot(self.form_factors.FT, self.form_factors.blocks, self.areas, self._w,
                                         self._unshot, self._shot, BLOCK, limit, self.tolerance * self.source_power)
        self.shots += done
        return self


def solve(packed, patches, form_factors, tolerance=1e-3, shadows=True, geometry=None, max_shots=None):
    """The Solution of ``patches`` (of ``packed``) with their FormFactors, shot until
    converged to ``tolerance`` or ``max_shots``; ``geometry``: a ``trace.Geometry`` of
    packed's triangles for the shadow rays (built when needed and None)."""
    material_ids = np.ascontiguousarray(packed.material_ids[patches.source])
    rho = model.albedo_arrays(packed.materials, material_ids)
    intrinsic, direct = emission(packed, patches, material_ids, shadows, geometry)
    environment = rho * form_factors.sky[:, None] * np.asarray(packed.ambient, dtype=np.float64)
    return Solution(form_factors, patches.areas, rho, intrinsic, direct, environment, tolerance).advance(max_shots)


def emission(packed, patches, material_ids, shadows=True, geometry=None):
    """(n, 3), (n, 3): ki Od and the direct diffuse term of packed's lights at each patch
    centre, by ``model.shade`` with those terms ``only`` and Ia = 0 (shadowed with ``shadows``)."""
    materials = model.only(packed.materials, "intrinsic", "diffuse")
    n, lights = len(patches.areas), packed.lights
    vis = None
    if shadows and len(lights) and n:
        if geometry is None:
            from ..trace.geometry import Geometry

            geometry = Geometry(opaque(packed))
        vis = geometry.visibility(patches.centers, patches.normals, patches.normals, lights)
    terms, _ = model.shade(patches.centers, patches.normals, patches.normals, material_ids, materials, np.zeros(3),
                           lights, packed.n_lights, vis=vis, split=True)
    direct = np.zeros((n, 3))
    for j in range(packed.n_lights):
        direct += terms[:, model.term_slot(model.TERM["diffuse"], j)]
    return np.ascontiguousarray(terms[:, model.TERM["intrinsic"].slot]), direct


def opaque(packed):
    """``packed`` with kr = kt = 0 everywhere: radiosity's surfaces neither mirror nor let
    light through, so neither do its shadows."""
    materials = packed.materials.copy()
    materials[:, [pk.KR, pk.KT]] = 0.0
    return packed._replace(materials=materials)


def _shoot(FT: cython.float[:, ::1], blocks: cython.uchar[:, ::1], areas: cython.double[::1],
           w: cython.double[:, ::1], unshot: cython.double[:, ::1], shot: cython.double[:, ::1],
           block: cython.Py_ssize_t, max_shots: cython.longlong, threshold: cython.double):
    """Up to max_shots shots (see the module) on the unshot and shot powers (n, 3), with
    w = A rho (n, 3), while the unshot power exceeds threshold (checked every CHECK shots).
    blocks (n, ceil(n / block)): whether FT[j] has a nonzero entry in each block of ``block``
    patches; a shot updates only those blocks, and each block keeps its patch of most unshot
    power. Returns (shots taken, unshot power left)."""
    n: cython.Py_ssize_t = areas.shape[0]
    n_blocks: cython.Py_ssize_t = blocks.shape[1]
    i: cython.Py_ssize_t
    j: cython.Py_ssize_t
    b: cython.Py_ssize_t
    own: cython.Py_ssize_t
    top: cython.Py_ssize_t
    pick: cython.Py_ssize_t = 0
    shots: cython.longlong = 0
    f: cython.double
    s0: cython.double
    s1: cython.double
    s2: cython.double
    u0: cython.double
    u1: cython.double
    u2: cython.double
    p: cython.double
    best: cython.double
    total: cython.double = 0.0
    block_best = np.full(n_blocks, -1.0)
    block_pick = np.zeros(n_blocks, np.int64)
    most: cython.double[::1] = block_best
    where: cython.longlong[::1] = block_pick
    with cython.nogil:
        for i in range(n):
            p = unshot[i, 0] + unshot[i, 1] + unshot[i, 2]
            if p > most[i // block]:
                most[i // block], where[i // block] = p, i
        while shots < max_shots:
            if shots % CHECK == 0:
                total = 0.0
                for i in range(n):
                    total += unshot[i, 0] + unshot[i, 1] + unshot[i, 2]
                if total <= threshold:
                    break
            best = -1.0
            for b in range(n_blocks):
                if most[b] > best:
                    best, pick = most[b], where[b]
            j = pick
            own = j // block
            # radiosity dB_j = power / A_j leaves j; patch i gains rho_i F_ij dB_j, power A_i rho_i F_ij dB_j
            s0, s1, s2 = unshot[j, 0] / areas[j], unshot[j, 1] / areas[j], unshot[j, 2] / areas[j]
            shot[j, 0] += unshot[j, 0]
            shot[j, 1] += unshot[j, 1]
            shot[j, 2] += unshot[j, 2]
            unshot[j, 0], unshot[j, 1], unshot[j, 2] = 0.0, 0.0, 0.0
            most[own] = -1.0
            for b in range(n_blocks):
                if not blocks[j, b] and b != own:
                    continue
                # powers only grow (but j's): the block's best stays a lower bound of its new best
                best, top = most[b], where[b]
                for i in range(b * block, min(n, b * block + block)):
                    f = FT[j, i]
                    u0 = unshot[i, 0] + w[i, 0] * f * s0
                    u1 = unshot[i, 1] + w[i, 1] * f * s1
                    u2 = unshot[i, 2] + w[i, 2] * f * s2
                    unshot[i, 0], unshot[i, 1], unshot[i, 2] = u0, u1, u2
                    p = u0 + u1 + u2
                    if p > best:
                        best, top = p, i
                most[b], where[b] = best, top
            shots += 1
        total = 0.0
        for i in range(n):
            total += unshot[i, 0] + unshot[i, 1] + unshot[i, 2]
    return shots, total
