"""The ray tracer's compiled inner loops: primary rays, exact ray-sphere and ray-plane
intersection, hit records to surface points, shadow rays, mirror and refracted rays, and the
sums of each bounce into its pixels.

A ray is an origin o and a unit direction d, its points o + t d for t > 0. A hit record is
(t, prim, b1, b2) as in the rasterizer's buffer, over one id space for all a ray can hit:
prim < T is triangle prim (b1, b2 its barycentrics), T <= prim < T + S sphere prim - T, and
the planes after the spheres; a miss is prim = -1, t = inf.

Directions follow the package's convention (vec.py): N, V, L, R and T all point away from the
surface, V towards where the ray came from, so a ray arriving along d has V = -d.
"""

import math

from numba import njit, prange

from . import lights as lt
from . import material as mt
from .scene import AXIS_A, AXIS_B, CENTER, CORNER, NORMAL, RADIUS
from .surface import surface_point
from .vec import dot, normalize

# Shadow acne, and a mirror that sees itself: a ray leaving a surface point computed in finite
# precision can hit that same surface at t ~ 0. Every ray that leaves a surface starts
# RAY_OFFSET * (1 + |p|_max) away from it, along the geometric normal, on the side it travels.
# The error of a hit point grows with its coordinates (Embree stores vertices in float32, 6e-8
# relative), so the offset does too.
RAY_OFFSET = 1e-4
# Transparent surfaces one shadow ray may pass through before it counts as blocked.
MAX_CROSSINGS = 16

# Where a ray's weight goes, by the first bounce it took (for the reflected/transmitted AOVs).
PRIMARY, REFLECTED, TRANSMITTED = 0, 1, 2


@njit(cache=True, parallel=True)
def primary_rays(first, width, height, jitter, frame, ortho, origins, dirs):
    """Rays through pixels first, first + 1, ... (row-major), the compiled form of
    ``Camera.rays`` (the reference that tests compare it with).

    jitter : (P, 2) offsets in [0, 1) within each pixel, or empty for the pixel centres.
    frame : (5, 3) the eye position, the right, up and forward unit vectors, and (sx, sy, 0),
    the half-width and half-height of the image at unit distance (perspective) or in scene
    units (orthographic). Writes origins, dirs (P, 3).
    """
    for k in prange(origins.shape[0]):
        pixel = first + k
        col, row = pixel % width, pixel // width
        fx, fy = (jitter[k, 0], jitter[k, 1]) if jitter.shape[0] > 0 else (0.5, 0.5)
        x_ndc = 2.0 * (col + fx) / width - 1.0
        y_ndc = 1.0 - 2.0 * (row + fy) / height
        a, b = x_ndc * frame[4, 0], y_ndc * frame[4, 1]
        if ortho:
            for c in range(3):
                origins[k, c] = frame[0, c] + a * frame[1, c] + b * frame[2, c]
                dirs[k, c] = frame[3, c]
        else:
            d = normalize((frame[3, 0] + a * frame[1, 0] + b * frame[2, 0],
                           frame[3, 1] + a * frame[1, 1] + b * frame[2, 1],
                           frame[3, 2] + a * frame[1, 2] + b * frame[2, 2]))
            for c in range(3):
                origins[k, c] = frame[0, c]
                dirs[k, c] = d[c]


@njit(cache=True, inline="always")
def sphere_roots(o, d, spheres, s):
    """Both t of |o + t d - c| = r (d unit) for sphere s of the table, in increasing order, or
    (inf, inf) for a miss. (Tables and indices, not row views, in every hot loop here: a view
    takes a reference on its table, which the parallel threads then contend for.)"""
    ox, oy, oz = o[0] - spheres[s, CENTER], o[1] - spheres[s, CENTER + 1], o[2] - spheres[s, CENTER + 2]
    b = ox * d[0] + oy * d[1] + oz * d[2]
    c = ox * ox + oy * oy + oz * oz - spheres[s, RADIUS] * spheres[s, RADIUS]
    disc = b * b - c
    if disc < 0.0:
        return math.inf, math.inf
    # q = -(b + sign(b) sqrt(disc)) and c / q: the two roots without cancellation
    q = -(b + math.copysign(math.sqrt(disc), b))
    if q == 0.0:
        return 0.0, 0.0
    t0, t1 = q, c / q
    return (t0, t1) if t0 <= t1 else (t1, t0)


@njit(cache=True, inline="always")
def plane_t(o, d, planes, q):
    """t where the ray meets rectangle q of the table, or inf."""
    denominator = d[0] * planes[q, NORMAL] + d[1] * planes[q, NORMAL + 1] + d[2] * planes[q, NORMAL + 2]
    if denominator == 0.0:
        return math.inf
    qx, qy, qz = planes[q, CORNER] - o[0], planes[q, CORNER + 1] - o[1], planes[q, CORNER + 2] - o[2]
    t = (qx * planes[q, NORMAL] + qy * planes[q, NORMAL + 1] + qz * planes[q, NORMAL + 2]) / denominator
    if not t > 0.0:
        return math.inf
    hx, hy, hz = t * d[0] - qx, t * d[1] - qy, t * d[2] - qz     # hit point minus corner
    a = hx * planes[q, AXIS_A] + hy * planes[q, AXIS_A + 1] + hz * planes[q, AXIS_A + 2]
    b = hx * planes[q, AXIS_B] + hy * planes[q, AXIS_B + 1] + hz * planes[q, AXIS_B + 2]
    return t if 0.0 <= a <= 1.0 and 0.0 <= b <= 1.0 else math.inf


@njit(cache=True, parallel=True)
def intersect_shapes(origins, dirs, spheres, planes, first_id, t, prim):
    """Closest hit against the exact spheres and planes, where nearer than the hit already in
    (t, prim) (the meshes' hit, or inf and -1). Sphere s gets id first_id + s."""
    for k in prange(origins.shape[0]):
        o = (origins[k, 0], origins[k, 1], origins[k, 2])
        d = (dirs[k, 0], dirs[k, 1], dirs[k, 2])
        for s in range(spheres.shape[0]):
            t0, t1 = sphere_roots(o, d, spheres, s)
            root = t0 if t0 > 0.0 else t1
            if 0.0 < root < t[k]:
                t[k], prim[k] = root, first_id + s
        for q in range(planes.shape[0]):
            tq = plane_t(o, d, planes, q)
            if tq < t[k]:
                t[k], prim[k] = tq, first_id + spheres.shape[0] + q


@njit(cache=True, parallel=True)
def meet_box(origins, dirs, t_max, low, high, meets):
    """meets (P,) bool: whether each ray, over 0 < t < t_max (t_max empty: no end), passes
    through the box [low, high] (the slab test); a ray that misses the box of all triangles
    need not be asked of Embree."""
    for k in prange(origins.shape[0]):
        near, far = 0.0, t_max[k] if t_max.shape[0] > 0 else math.inf
        for c in range(3):
            if dirs[k, c] == 0.0:
                if origins[k, c] < low[c] or origins[k, c] > high[c]:
                    far = -1.0
                continue
            ta = (low[c] - origins[k, c]) / dirs[k, c]
            tb = (high[c] - origins[k, c]) / dirs[k, c]
            near, far = max(near, min(ta, tb)), min(far, max(ta, tb))
        meets[k] = near <= far


@njit(cache=True, parallel=True)
def take_mesh_hits(index, geom, mesh_prim, u, v, t_far, t, prim, b1, b2):
    """Write Embree's hits of the rays ``index`` (geom >= 0) into the hit record (t, prim, b1, b2):
    Embree's (u, v) are the barycentrics b1, b2 of the triangle's corners 1 and 2."""
    for j in prange(index.shape[0]):
        if geom[j] >= 0:
            k = index[j]
            t[k], prim[k], b1[k], b2[k] = t_far[j], mesh_prim[j], u[j], v[j]


@njit(cache=True, parallel=True)
def hit_surfaces(origins, dirs, t, prim, b1, b2, triangles, vertex_normals, face_normals, two_sided,
                 facing, triangle_materials, spheres, sphere_materials, planes, plane_materials,
                 points, normals, views, geometric, open_surface, material_ids):
    """Hit records (all hits) -> surface points, shading normals N (turned to face V), views
    V = -d, geometric normals (outward on closed surfaces), open-surface flags, material ids.

    Triangles go through ``surface.surface_point``, with ``facing`` (all True) as its two-sided
    flags so that N faces the ray on every surface, and the ray's direction in the place of an
    orthographic camera's forward, so that V = -d."""
    n_triangles, n_spheres = triangles.shape[0], spheres.shape[0]
    for k in prange(prim.shape[0]):
        i = prim[k]
        o = (origins[k, 0], origins[k, 1], origins[k, 2])
        if i < n_triangles:
            d = (dirs[k, 0], dirs[k, 1], dirs[k, 2])
            p, N, V = surface_point(i, b1[k], b2[k], True, triangles, vertex_normals, face_normals,
                                    facing, o, d, True)
            G = (face_normals[i, 0], face_normals[i, 1], face_normals[i, 2])
            open_surface[k] = two_sided[i]
            material_ids[k] = triangle_materials[i]
        else:
            V = (-dirs[k, 0], -dirs[k, 1], -dirs[k, 2])
            h = (o[0] - t[k] * V[0], o[1] - t[k] * V[1], o[2] - t[k] * V[2])
            if i < n_triangles + n_spheres:
                s = i - n_triangles
                centre = (spheres[s, CENTER], spheres[s, CENTER + 1], spheres[s, CENTER + 2])
                G = normalize((h[0] - centre[0], h[1] - centre[1], h[2] - centre[2]))
                r = spheres[s, RADIUS]
                p = (centre[0] + r * G[0], centre[1] + r * G[1], centre[2] + r * G[2])
                open_surface[k] = False
                material_ids[k] = sphere_materials[i - n_triangles]
            else:
                q = i - n_triangles - n_spheres
                G = (planes[q, NORMAL], planes[q, NORMAL + 1], planes[q, NORMAL + 2])
                above = ((h[0] - planes[q, CORNER]) * G[0] + (h[1] - planes[q, CORNER + 1]) * G[1]
                         + (h[2] - planes[q, CORNER + 2]) * G[2])
                p = (h[0] - above * G[0], h[1] - above * G[1], h[2] - above * G[2])
                open_surface[k] = True
                material_ids[k] = plane_materials[i - n_triangles - n_spheres]
            N = G if dot(G, V) >= 0.0 else (-G[0], -G[1], -G[2])
        for c in range(3):
            points[k, c], normals[k, c], views[k, c], geometric[k, c] = p[c], N[c], V[c], G[c]


@njit(cache=True, inline="always")
def offset_origin(p, G, d):
    """p moved off its surface (geometric normal G) to the side that direction d goes."""
    eps = RAY_OFFSET * (1.0 + max(abs(p[0]), abs(p[1]), abs(p[2])))
    if dot(d, G) < 0.0:
        eps = -eps
    return (p[0] + eps * G[0], p[1] + eps * G[1], p[2] + eps * G[2])


@njit(cache=True, inline="always")
def reflect(V, N):
    """The mirror direction R = 2 (N.V) N - V (N, V unit, away from the surface)."""
    n_dot_v = dot(N, V)
    return normalize((2.0 * n_dot_v * N[0] - V[0], 2.0 * n_dot_v * N[1] - V[1], 2.0 * n_dot_v * N[2] - V[2]))


@njit(cache=True, inline="always")
def refract(V, N, eta):
    """Snell's law: the transmitted direction T for a ray arriving along -V at a surface with
    normal N on V's side, eta = n_incident / n_transmitted; (T, False) on total internal
    reflection (sin of the transmitted angle over 1), T then the mirror direction.

        T = -eta V + (eta cos_i - cos_t) N,  cos_i = N.V,  cos_t = sqrt(1 - eta^2 (1 - cos_i^2))
    """
    cos_i = dot(N, V)
    sin2_t = eta * eta * max(0.0, 1.0 - cos_i * cos_i)
    if sin2_t > 1.0:
        return reflect(V, N), False
    scale = eta * cos_i - math.sqrt(1.0 - sin2_t)
    return normalize((-eta * V[0] + scale * N[0], -eta * V[1] + scale * N[1], -eta * V[2] + scale * N[2])), True


@njit(cache=True, inline="always")
def _tested(mask, i):
    """Whether shape i is in a bit mask from _may_block (shapes past the 63rd always are)."""
    return i >= 63 or (mask >> i) & 1 == 1


@njit(cache=True, inline="always")
def _may_block(p, ball, spheres, planes):
    """Bit masks of the spheres and the planes that may lie between p and some point of the
    ball (centre, radius) holding an area light's samples; all bits where radius < 0.

    A sphere further than r + radius from the segment from p to the centre misses every
    segment from p into the ball; a plane with p and the whole ball on one side is crossed by
    none of them."""
    if ball[3] < 0.0:
        return -1, -1
    spheres_mask, planes_mask = 0, 0
    ax, ay, az = ball[0] - p[0], ball[1] - p[1], ball[2] - p[2]
    length2 = ax * ax + ay * ay + az * az
    for s in range(min(spheres.shape[0], 63)):
        cx, cy, cz = spheres[s, CENTER] - p[0], spheres[s, CENTER + 1] - p[1], spheres[s, CENTER + 2] - p[2]
        t = min(1.0, max(0.0, (cx * ax + cy * ay + cz * az) / length2)) if length2 > 0.0 else 0.0
        dx, dy, dz = cx - t * ax, cy - t * ay, cz - t * az
        reach = spheres[s, RADIUS] + ball[3]
        if dx * dx + dy * dy + dz * dz <= reach * reach:
            spheres_mask |= 1 << s
    for q in range(min(planes.shape[0], 63)):
        n = (planes[q, NORMAL], planes[q, NORMAL + 1], planes[q, NORMAL + 2])
        side_p = (p[0] - planes[q, CORNER]) * n[0] + (p[1] - planes[q, CORNER + 1]) * n[1] + (p[2] - planes[q, CORNER + 2]) * n[2]
        side_c = ((ball[0] - planes[q, CORNER]) * n[0] + (ball[1] - planes[q, CORNER + 1]) * n[1]
                  + (ball[2] - planes[q, CORNER + 2]) * n[2])
        if side_p * side_c < 0.0 or abs(side_c) <= ball[3]:
            planes_mask |= 1 << q
    return spheres_mask, planes_mask


@njit(cache=True, inline="always")
def _transmittance_shapes(o, d, t_max, spheres, sphere_kt, planes, plane_kt, spheres_mask, planes_mask):
    """The product of kt over every crossing of an exact surface (of those in the masks) along
    o + t d, 0 < t < t_max (0 as soon as an opaque one is crossed)."""
    factor = 1.0
    for s in range(spheres.shape[0]):
        if not _tested(spheres_mask, s):
            continue
        t0, t1 = sphere_roots(o, d, spheres, s)
        if 0.0 < t0 < t_max:
            factor *= sphere_kt[s]
        if 0.0 < t1 < t_max:
            factor *= sphere_kt[s]
        if factor == 0.0:
            return 0.0
    for q in range(planes.shape[0]):
        if _tested(planes_mask, q) and plane_t(o, d, planes, q) < t_max:
            factor *= plane_kt[q]
            if factor == 0.0:
                return 0.0
    return factor


@njit(cache=True, parallel=True)
def shadow_shapes(points, normals, geometric, lights, balls, spheres, sphere_kt, planes, plane_kt, vis):
    """vis (P, K): per point and light row, the light let through by the exact shapes on the
    shadow ray towards the row's position (along -direction for a directional light).

    A row the surface faces away from (N.L <= 0) or outside its spot cone sends no light, so it
    needs no shadow ray: its vis is 0. balls (K, 4): the ball holding the samples of each row's
    light (radius -1 for none), so that the shapes that cannot shadow a point from any of an
    area light's samples are passed over for all of them."""
    for k in prange(points.shape[0]):
        p = (points[k, 0], points[k, 1], points[k, 2])
        N = (normals[k, 0], normals[k, 1], normals[k, 2])
        G = (geometric[k, 0], geometric[k, 1], geometric[k, 2])
        owner, spheres_mask, planes_mask = -1.0, -1, -1
        for i in range(lights.shape[0]):
            L, d, fatt, spot = lt.incident(lights, i, p)
            if dot(N, L) <= 0.0 or spot == 0.0:
                vis[k, i] = 0.0
                continue
            if lights[i, lt.OWNER] != owner:
                owner = lights[i, lt.OWNER]
                spheres_mask, planes_mask = _may_block(p, balls[i], spheres, planes)
            vis[k, i] = _transmittance_shapes(offset_origin(p, G, L), L, d, spheres, sphere_kt, planes, plane_kt,
                                              spheres_mask, planes_mask)


@njit(cache=True, parallel=True)
def shadow_rays(index, points, geometric, lights, i, origins, dirs, t_max):
    """The shadow rays of points[index] towards packed light row i: origins, dirs (n, 3) and
    t_max (n,) float32, the distance to the light (inf for a directional one)."""
    for j in prange(index.shape[0]):
        k = index[j]
        p = (points[k, 0], points[k, 1], points[k, 2])
        L, d, fatt, spot = lt.incident(lights, i, p)
        o = offset_origin(p, (geometric[k, 0], geometric[k, 1], geometric[k, 2]), L)
        for c in range(3):
            origins[j, c], dirs[j, c] = o[c], L[c]
        t_max[j] = d


@njit(cache=True, parallel=True)
def cross_surfaces(origins, dirs, t_max, t, face_normals, prim):
    """Move shadow rays just past the triangles they hit at t (prim), for the next query."""
    for k in prange(origins.shape[0]):
        d = (dirs[k, 0], dirs[k, 1], dirs[k, 2])
        h = (origins[k, 0] + t[k] * d[0], origins[k, 1] + t[k] * d[1], origins[k, 2] + t[k] * d[2])
        o = offset_origin(h, (face_normals[prim[k], 0], face_normals[prim[k], 1], face_normals[prim[k], 2]), d)
        for c in range(3):
            origins[k, c] = o[c]
        t_max[k] = t_max[k] - t[k]


@njit(cache=True, inline="always")
def _bounce(k, points, normals, views, geometric, open_surface, material_ids, materials, weights):
    """The secondary rays of hit k: (R, weight along R, T, weight along T); weight 0 means none.
    A closed surface bends T by Snell's law (entering where G.V > 0, G outward); an open one is
    a thin sheet that lets T through unbent. Total internal reflection sends kt along R."""
    m = material_ids[k]
    w = weights[k]
    wr, wt = w * materials[m, mt.KR], w * materials[m, mt.KT]
    N = (normals[k, 0], normals[k, 1], normals[k, 2])
    V = (views[k, 0], views[k, 1], views[k, 2])
    R = reflect(V, N) if wr > 0.0 or wt > 0.0 else V
    T = (-V[0], -V[1], -V[2])
    if wt > 0.0 and not open_surface[k]:
        entering = geometric[k, 0] * V[0] + geometric[k, 1] * V[1] + geometric[k, 2] * V[2] > 0.0
        ior = materials[m, mt.IOR]
        T, ok = refract(V, N, 1.0 / ior if entering else ior)
        if not ok:
            wr, wt = wr + wt, 0.0
    return R, wr, T, wt


@njit(cache=True, parallel=True)
def count_secondary(points, normals, views, geometric, open_surface, material_ids, materials, weights, counts):
    """counts (P,): how many secondary rays (0, 1 or 2) each hit spawns."""
    for k in prange(points.shape[0]):
        R, wr, T, wt = _bounce(k, points, normals, views, geometric, open_surface, material_ids, materials, weights)
        counts[k] = (wr > 0.0) + (wt > 0.0)


@njit(cache=True, parallel=True)
def spawn_secondary(points, normals, views, geometric, open_surface, material_ids, materials, weights,
                    pixels, branches, starts, origins, dirs, out_weights, out_pixels, out_branches):
    """Write the secondary rays of every hit from row starts[k]: origins offset off the surface,
    unit directions, weights (the parent's times kr or kt), pixels and branches (a primary
    ray's children take REFLECTED or TRANSMITTED, later rays keep their parent's)."""
    for k in prange(points.shape[0]):
        R, wr, T, wt = _bounce(k, points, normals, views, geometric, open_surface, material_ids, materials, weights)
        p = (points[k, 0], points[k, 1], points[k, 2])
        G = (geometric[k, 0], geometric[k, 1], geometric[k, 2])
        j = starts[k]
        for direction, w, branch in ((R, wr, REFLECTED), (T, wt, TRANSMITTED)):
            if w > 0.0:
                o = offset_origin(p, G, direction)
                for c in range(3):
                    origins[j, c], dirs[j, c] = o[c], direction[c]
                out_weights[j] = w
                out_pixels[j] = pixels[k]
                out_branches[j] = branch if branches[k] == PRIMARY else branches[k]
                j += 1


@njit(cache=True)
def add_hits(pixels, weights, branches, terms, color, split_terms, secondary):
    """color[pixel] += weight * (sum of the terms) for each hit; with the AOV arrays (non-empty)
    a primary hit's terms also go to split_terms[pixel], a later hit's weighted sum to
    secondary[pixel, branch - 1]. Serial: several rays may add to one pixel."""
    for k in range(pixels.shape[0]):
        pixel, w = pixels[k], weights[k]
        for c in range(3):
            total = 0.0
            for term in range(terms.shape[1]):
                total += terms[k, term, c]
            color[pixel, c] += w * total
            if split_terms.shape[0] > 0:
                if branches[k] == PRIMARY:
                    for term in range(terms.shape[1]):
                        split_terms[pixel, term, c] += terms[k, term, c]
                else:
                    secondary[pixel, branches[k] - 1, c] += w * total


@njit(cache=True)
def add_misses(pixels, weights, branches, background, color, secondary):
    """color[pixel] += weight * background for each ray that left the scene (and, with the AOV
    array, to secondary[pixel, branch - 1] for a secondary ray)."""
    for k in range(pixels.shape[0]):
        for c in range(3):
            color[pixels[k], c] += weights[k] * background[c]
            if secondary.shape[0] > 0 and branches[k] != PRIMARY:
                secondary[pixels[k], branches[k] - 1, c] += weights[k] * background[c]
