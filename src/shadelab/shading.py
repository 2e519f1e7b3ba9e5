"""The lecture's lighting model (sections 9.2 to 9.4), written once.

    I = ki Od + Ia ka Od + sum over lights of  vis fatt spot IL (kd Od max(N.L, 0) + ks Os max(R.V, 0)^n)
    R = 2 (N.L) N - L            (the specular term is 0 where N.L <= 0)

Products of colours are channel by channel (9.3). With ``specular = "blinn"`` the highlight is
max(N.H, 0)^n with H = (L + V) / |L + V|. ``vis`` is the renderer's visibility factor for the
light (1 without shadows). ``shade_point`` evaluates the model at one point inside a compiled
loop; ``shade`` applies it to arrays of points. Every renderer and every shading mode calls one
of the two, and nothing else computes ka, kd, ks, n or R.V.

The terms are read out separately into ``out[k, term, rgb]``: with one term slot everything is
summed into slot 0; otherwise slot ``INTRINSIC`` holds ki Od, ``AMBIENT`` Ia ka Od, and for
scene light j slot ``diffuse_slot(j)`` its diffuse and ``diffuse_slot(j) + 1`` its specular part.
"""

import math

import numpy as np
from numba import njit, prange

from . import lights as lt
from . import material as mt

INTRINSIC, AMBIENT = 0, 1
FACTORS = 4   # per light: max(N.L, 0), the highlight cosine max(R.V, 0), fatt, spot


@njit(cache=True, inline="always")
def diffuse_slot(j):
    return 2 + 2 * j


def term_count(n_lights):
    """Term slots for ``n_lights`` scene lights: intrinsic, ambient, then diffuse and specular."""
    return 2 + 2 * n_lights


@njit(cache=True, inline="always")
def shade_point(p, N, V, materials, m, Ia, lights, vis, out, k, factors):
    """Add the model's terms at point k to ``out[k]``.

    p, N, V : 3-tuples, world space; N and V unit, N outward, V towards the eye.
    materials : (M, MATERIAL_COLUMNS) packed materials, m the point's row; Ia : (3,) ambient.
    lights : (K, LIGHT_COLUMNS) packed light rows; vis : (P, K) visibility of each row at each
    point, or empty (0, K) for all 1. out : (P, T, 3), T = 1 (the sum) or term_count(J);
    factors : (P, J, FACTORS) or empty, receiving per scene light the weighted N.L, R.V, fatt
    and spot. Tables and indices are passed rather than row views: a view per point takes a
    reference on its table, and parallel threads contending for it cost more than the model.
    """
    split = out.shape[1] > 1
    record = factors.shape[0] > 0
    ki, ka, kd, ks, n = (materials[m, mt.KI], materials[m, mt.KA], materials[m, mt.KD], materials[m, mt.KS],
                         materials[m, mt.N_EXP])
    Od = (materials[m, mt.OD], materials[m, mt.OD + 1], materials[m, mt.OD + 2])
    Os = (materials[m, mt.OS], materials[m, mt.OS + 1], materials[m, mt.OS + 2])
    blinn = materials[m, mt.MODEL] != 0.0
    # lecture 9.2: I = ki (intrinsic) and Ia ka (ambient), coloured by Od (9.3)
    r = (ki + Ia[0] * ka) * Od[0]
    g = (ki + Ia[1] * ka) * Od[1]
    b = (ki + Ia[2] * ka) * Od[2]
    if split:
        for c in range(3):
            out[k, INTRINSIC, c] += ki * Od[c]
            out[k, AMBIENT, c] += Ia[c] * ka * Od[c]
    if kd != 0.0 or ks != 0.0 or record:
        for i in range(lights.shape[0]):
            L, d, fatt, spot = lt.incident(lights, i, p)
            n_dot_l = N[0] * L[0] + N[1] * L[1] + N[2] * L[2]
            cosine = 0.0
            if n_dot_l > 0.0:
                if blinn:
                    H = (L[0] + V[0], L[1] + V[1], L[2] + V[2])
                    length = math.sqrt(H[0] * H[0] + H[1] * H[1] + H[2] * H[2])
                    cosine = (N[0] * H[0] + N[1] * H[1] + N[2] * H[2]) / length if length > 0 else 0.0
                else:
                    # lecture 9.2: R = 2 (N.L) N - L, Phong's cos(alpha) = R.V
                    R = (2 * n_dot_l * N[0] - L[0], 2 * n_dot_l * N[1] - L[1], 2 * n_dot_l * N[2] - L[2])
                    cosine = R[0] * V[0] + R[1] * V[1] + R[2] * V[2]
                cosine = max(cosine, 0.0)
            else:
                n_dot_l = 0.0
            j = int(lights[i, lt.OWNER])
            if record:
                w = lights[i, lt.WEIGHT]
                factors[k, j, 0] += w * n_dot_l
                factors[k, j, 1] += w * cosine
                factors[k, j, 2] += w * fatt
                factors[k, j, 3] += w * spot
            scale = fatt * spot * (vis[k, i] if vis.shape[0] > 0 else 1.0)
            if scale == 0.0 or n_dot_l == 0.0:
                continue
            # lecture 9.2: fatt IL (kd (N.L) + ks (R.V)^n), colours channel by channel (9.3);
            # max(R.V, 0)^n with 0^0 = 1, the power skipped where it is plainly 0
            diffuse = scale * kd * n_dot_l
            if cosine > 0.0 and ks != 0.0:
                specular = scale * ks * cosine ** n
            else:
                specular = scale * ks if n == 0.0 else 0.0
            IL = (lights[i, lt.IL], lights[i, lt.IL + 1], lights[i, lt.IL + 2])
            if split:
                slot = diffuse_slot(j)
                for c in range(3):
                    out[k, slot, c] += diffuse * IL[c] * Od[c]
                    out[k, slot + 1, c] += specular * IL[c] * Os[c]
            else:
                r += IL[0] * (diffuse * Od[0] + specular * Os[0])
                g += IL[1] * (diffuse * Od[1] + specular * Os[1])
                b += IL[2] * (diffuse * Od[2] + specular * Os[2])
    if not split:
        out[k, 0, 0] += r
        out[k, 0, 1] += g
        out[k, 0, 2] += b


@njit(cache=True, parallel=True)
def _shade_many(points, normals, views, mat_ids, materials, Ia, lights, vis, out, factors):
    for k in prange(points.shape[0]):
        p = (points[k, 0], points[k, 1], points[k, 2])
        N = (normals[k, 0], normals[k, 1], normals[k, 2])
        V = (views[k, 0], views[k, 1], views[k, 2])
        shade_point(p, N, V, materials, mat_ids[k], Ia, lights, vis, out, k, factors)


def shade(points, normals, views, mat_ids, materials, Ia, lights, n_lights, vis=None,
          split=False, factors=False):
    """The model at P points.

    points, normals, views : (P, 3) float, world space (normals, views unit).
    mat_ids : (P,) int indices into materials (M, MATERIAL_COLUMNS); Ia : (3,).
    lights : (K, LIGHT_COLUMNS) packed rows of ``n_lights`` scene lights; vis : (P, K) or None.
    Returns terms (P, T, 3) float64 (T = 1, or term_count(n_lights) with ``split``) and, with
    ``factors``, (P, n_lights, FACTORS) per-light N.L, R.V, fatt and spot (else None).
    """
    count = len(points)
    out = np.zeros((count, term_count(n_lights) if split else 1, 3))
    fac = np.zeros((count if factors else 0, n_lights, FACTORS))
    vis = np.ones((0, len(lights))) if vis is None else np.ascontiguousarray(vis, dtype=np.float64)
    _shade_many(np.ascontiguousarray(points, dtype=np.float64), np.ascontiguousarray(normals, dtype=np.float64),
                np.ascontiguousarray(views, dtype=np.float64), np.ascontiguousarray(mat_ids, dtype=np.int64),
                np.ascontiguousarray(materials, dtype=np.float64), np.asarray(Ia, dtype=np.float64),
                np.ascontiguousarray(lights, dtype=np.float64).reshape(-1, lt.LIGHT_COLUMNS), vis, out, fac)
    return out, (fac if factors else None)
