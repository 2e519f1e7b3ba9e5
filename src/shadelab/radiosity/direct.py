"""The emitters' direct light at every pixel: the first pass of two-pass radiosity.

A pixel's point x (patch normal N, albedo rho = kd Od) receives from each emissive triangle e
(radiance K_e = ki Od, both sides)

    D(x) = rho sum_e K_e F(x -> e) V(x, e)

F the point-to-polygon form factor of e clipped to x's hemisphere (Lambert's formula, exact
for an unoccluded polygon with corners r_k = v_k - x):

    F = 1 / (2 pi) |sum_k angle(r_k, r_k+1) N . (r_k x r_k+1) / |r_k x r_k+1||

and V the share of e seen from x: 1 or 0 where shadow rays to e's centroid and to points near
its three corners all arrive or all are blocked (PROBES), else SAMPLES points on e, each
weighted by what it would send unoccluded (max(N.d, 0) |N_e.d| / |d|^4, d from x to the
point), shadow rays to the visible ones. The points are a stratified pattern shifted by one
random offset per pixel (seeded: the same pixel gets the same points), so a penumbra is smooth,
without the pattern's bands.

The radiosity solution holds the same first bounce on its patches, rho_i sum_e F_ie K_e by the
hemicube (``patch_share``); the display shows D in its place, so that the light next to an
emitter and at a contact is that of the pixel, not that of the patch around it.
"""

import math

import numpy as np

SAMPLES = 16         # points on each emitter triangle (a square number)
MAX_EMITTERS = 64    # more emissive triangles than this: the patches' first bounce is shown
OFFSET = 1e-5        # shadow rays start and stop this far (times the scene's diagonal) off the surfaces
SEED = 0
# first, rays to the centroid and near the corners: where all four agree, V is 1 or 0
PROBES = np.array([[1 / 3, 1 / 3, 1 / 3], [0.98, 0.01, 0.01], [0.01, 0.98, 0.01], [0.01, 0.01, 0.98]])


def emitters(patches, solution):
    """(E,) int64 packed triangles whose patches emit (ki Od > 0), their (E, 3) radiance K_e,
    and the (m,) patches that make them up."""
    emitting = np.flatnonzero(solution.intrinsic.max(axis=1) > 0.0)
    triangles, first = np.unique(patches.source[emitting], return_index=True)
    return triangles, solution.intrinsic[emitting[first]], emitting


def patch_share(form_factors, solution, emitting):
    """(n, 3): rho_i sum_j F_ij K_j over the emitting patches j, the first bounce of their light
    as the solution holds it."""
    if len(emitting) == 0:
        return np.zeros_like(solution.rho)
    FT = form_factors.FT[emitting].astype(np.float64)                 # (m, n): F_ij of the emitters j
    return solution.rho * (FT.T @ solution.intrinsic[emitting])


def point_polygon(x, N, corners):
    """(P,): Lambert's form factor from the points x (P, 3) with unit normals N (P, 3) to the
    triangles corners (P, 3, 3), each clipped to its point's hemisphere N.(y - x) >= 0."""
    r = corners - x[:, None]
    h = np.einsum("pkd,pd->pk", r, N)
    P = len(x)
    polygon, count = np.zeros((P, 4, 3)), np.zeros(P, np.int64)
    rows = np.arange(P)
    for k in range(3):               # Sutherland-Hodgman against h >= 0
        a, b = k, (k + 1) % 3
        keep = h[:, a] >= 0.0
        polygon[rows[keep], count[keep]] = r[keep, a]
        count += keep
        crosses = keep != (h[:, b] >= 0.0)
        t = h[crosses, a] / (h[crosses, a] - h[crosses, b])
        polygon[rows[crosses], count[crosses]] = r[crosses, a] + t[:, None] * (r[crosses, b] - r[crosses, a])
        count += crosses
    total = np.zeros(P)
    for k in range(4):
        valid = count > k
        following = np.where(k + 1 < count, k + 1, 0)
        p, q = polygon[:, k], polygon[rows, following]
        cross = np.cross(p, q)
        size = np.linalg.norm(cross, axis=1)
        angle = np.arctan2(size, np.einsum("pd,pd->p", p, q))
        term = angle * np.einsum("pd,pd->p", cross, N) / np.maximum(size, 1e-300)
        total += np.where(valid & (size > 0.0), term, 0.0)
    return np.abs(total) / (2.0 * math.pi)


def sample_points(corners, offsets):
    """(P, S, 3): SAMPLES stratified points on the triangles corners (P, 3, 3), the pattern
    shifted by offsets (P, 2) in [0, 1) and folded onto the triangle (u + v <= 1 by reflection)."""
    m = int(round(math.sqrt(SAMPLES)))
    grid = (np.stack(np.meshgrid(np.arange(m), np.arange(m), indexing="ij"), axis=-1).reshape(-1, 2) + 0.5) / m
    uv = (grid[None] + offsets[:, None]) % 1.0                                   # (P, S, 2)
    fold = uv.sum(axis=2) > 1.0
    uv[fold] = 1.0 - uv[fold][:, ::-1]
    e1, e2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    return corners[:, None, 0] + uv[..., :1] * e1[:, None] + uv[..., 1:] * e2[:, None]


def blocked_rays(geometry, starts, ends, diagonal):
    """(n,) bool: whether anything lies between starts and ends (n, 3), OFFSET short of the ends."""
    towards = ends - starts
    reach = np.linalg.norm(towards, axis=1)
    return geometry.blocked(starts, towards / np.maximum(reach, 1e-300)[:, None], reach - OFFSET * diagonal)


def emitter_direct(points, normals, rho, triangles, radiance, emitter_normals, geometry, diagonal):
    """(P, 3): D at the points (P, 3) with unit normals (P, 3) and albedos rho (P, 3), from the
    emitting triangles (E, 3, 3) of radiance (E, 3) and unit normals (E, 3), with shadow rays
    through ``geometry`` (a ``trace.Geometry``, opaque)."""
    P = len(points)
    D = np.zeros((P, 3))
    lit = np.flatnonzero(rho.max(axis=1) > 0.0)
    if len(lit) == 0 or len(triangles) == 0:
        return D
    x, N = points[lit], normals[lit]
    offsets = np.random.default_rng(SEED).random((len(lit), 2))
    start = x + OFFSET * diagonal * N
    for e in range(len(triangles)):
        corners = np.broadcast_to(triangles[e], (len(lit), 3, 3))
        F = point_polygon(x, N, corners)
        seen = np.flatnonzero(F > 0.0)
        if len(seen) == 0:
            continue
        start_seen = start[seen]
        probes = PROBES @ triangles[e]                                                   # (4, 3)
        free = ~blocked_rays(geometry, np.repeat(start_seen, len(PROBES), axis=0),
                             np.tile(probes, (len(seen), 1)), diagonal).reshape(len(seen), len(PROBES))
        V = free.all(axis=1).astype(np.float64)
        mixed = np.flatnonzero(free.any(axis=1) & ~free.all(axis=1))          # a penumbra: the full estimate
        if len(mixed):
            at = seen[mixed]
            y = sample_points(corners[at], offsets[at])                                  # (Q, S, 3)
            d = y - x[at, None]
            length = np.linalg.norm(d, axis=2)
            cos_x = np.maximum(np.einsum("qsd,qd->qs", d, N[at]), 0.0) / length
            cos_e = np.abs(d @ emitter_normals[e]) / length
            weight = cos_x * cos_e / np.maximum(length, 1e-300) ** 2
            hidden = blocked_rays(geometry, np.repeat(start[at], SAMPLES, axis=0), y.reshape(-1, 3),
                                  diagonal).reshape(weight.shape)
            total = weight.sum(axis=1)
            V[mixed] = np.where(total > 0.0, (weight * ~hidden).sum(axis=1) / np.maximum(total, 1e-300), 0.0)
        D[lit[seen]] += (F[seen] * V)[:, None] * radiance[e]
    return D * rho
