"""The ray tracer: the lecture's lighting model with shadows and inter-reflection ("advanced
models", after 9.5), in the manner of Whitted's classical ray tracer.

At every point a ray hits, the intensity is the same local model the rasterizer evaluates
(``shading.shade``, times a visibility factor per light), plus kr times the intensity seen
along the mirror direction and kt times the intensity seen along the refracted one:

    I = local(vis) + kr I(R) + kt I(T),   R = 2 (N.V) N - V,   T by Snell's law

The visibility of a light row is 1 when nothing lies between the point and the light, 0 behind
an opaque object, and the product of kt over the transparent surfaces crossed (a filtered
shadow). An area light is its packed point samples, each with its own shadow ray.

The work runs as a wavefront: all the rays of a tile of pixels at once, bounce after bounce,
each step one compiled call (``trace_kernels``) or one Embree query over arrays. Python loops
over tiles, samples, bounces and light rows, never over rays. Spheres and planes are
intersected exactly (``Scene.pack(exact=True)`` keeps them out of the triangles); meshes go
through Embree's bounding-volume hierarchy (the ``embreex`` package), two threads at a time.
"""

import math
import os
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np

from . import trace_kernels as tk
from .lights import DIRECTIONAL, KIND, LIGHT_COLUMNS, OWNER, POS
from .material import KT
from .progress import progress_bar
from .shading import FACTORS, shade, term_count
from .surface import surface_arrays

TILE = 1 << 16          # pixels traced together (one progress step)
THREADS = min(2, os.cpu_count() or 1)   # Embree queries run on this many threads
SPLIT_AT = 4096         # rays below which a query is not worth splitting across threads

_pool = None


class Hit(NamedTuple):
    """The closest hit of each ray (P,): t (inf for a miss), prim (see trace_kernels; -1 for a
    miss) and the barycentrics b1, b2 of a triangle hit."""

    t: np.ndarray
    prim: np.ndarray
    b1: np.ndarray
    b2: np.ndarray


class Surface(NamedTuple):
    """Surface points of hits (P, 3) each, world space: ``normals`` N facing the ray, ``views``
    V = -d, ``geometric`` the true (outward) normals; ``open_surface`` (P,) bool and
    ``material_ids`` (P,) int64."""

    points: np.ndarray
    normals: np.ndarray
    views: np.ndarray
    geometric: np.ndarray
    open_surface: np.ndarray
    material_ids: np.ndarray


class Rays(NamedTuple):
    """Rays in flight (P,): origins, unit dirs (P, 3), the weight each carries to its pixel,
    and the branch it belongs to (trace_kernels.PRIMARY, REFLECTED or TRANSMITTED)."""

    origins: np.ndarray
    dirs: np.ndarray
    weights: np.ndarray
    pixels: np.ndarray
    branches: np.ndarray

    def take(self, index):
        return Rays(*(part[index] for part in self))


class Traced(NamedTuple):
    """A traced image, flattened to (H*W, ...) and averaged over the samples of each pixel.

    color (H*W, 3) float32. With AOVs, else None: terms (H*W, T, 3) the primary hits' model terms,
    secondary (H*W, 2, 3) what arrived along the mirror and the refracted branches, factors
    (H*W, J, FACTORS), normal (H*W, 3), depth (H*W,) (inf where no sample hit), coverage (H*W,)
    the fraction of samples that hit a surface.
    """

    color: np.ndarray
    terms: np.ndarray = None
    secondary: np.ndarray = None
    factors: np.ndarray = None
    normal: np.ndarray = None
    depth: np.ndarray = None
    coverage: np.ndarray = None


class Geometry:
    """What rays can hit in one packed scene, ready for closest-hit and shadow queries: its
    exact spheres and planes, and its triangles in an Embree scene (float32 vertices)."""

    def __init__(self, packed):
        self.packed = packed
        self.n_triangles = len(packed.triangles)
        kt = packed.materials[:, KT]
        self.triangle_kt = kt[packed.material_ids]
        self.sphere_kt = kt[packed.sphere_material_ids]
        self.plane_kt = kt[packed.plane_material_ids]
        self.facing = np.ones(self.n_triangles, bool)
        self.embree = _embree_scene(packed) if self.n_triangles else None
        if self.n_triangles:
            corners = packed.triangles.reshape(-1, 3)
            low, high = corners.min(axis=0), corners.max(axis=0)
            margin = tk.RAY_OFFSET * (1.0 + np.abs(corners).max())
            self.bounds = low - margin, high + margin

    def closest_hit(self, origins, dirs):
        """Rays (P, 3) -> their Hit: Embree's nearest triangle, then any nearer exact shape."""
        count = len(origins)
        t, prim = np.full(count, np.inf), np.full(count, -1, np.int64)
        b1, b2 = np.zeros(count), np.zeros(count)
        if self.embree is not None:
            index = self._near_triangles(origins, dirs)
            found = self._query(origins[index], dirs[index], None, "INTERSECT", output=True)
            tk.take_mesh_hits(index, found["geomID"], found["primID"], found["u"], found["v"], found["tfar"],
                              t, prim, b1, b2)
        packed = self.packed
        tk.intersect_shapes(origins, dirs, packed.spheres, packed.planes, self.n_triangles, t, prim)
        return Hit(t, prim, b1, b2)

    def surfaces(self, rays, hit):
        """The Surface at every hit (all of ``hit`` must be hits)."""
        count = len(hit.t)
        points, normals, views, geometric = (np.empty((count, 3)) for _ in range(4))
        open_surface, material_ids = np.empty(count, bool), np.empty(count, np.int64)
        p = self.packed
        tk.hit_surfaces(rays.origins, rays.dirs, hit.t, hit.prim, hit.b1, hit.b2, p.triangles, p.vertex_normals,
                        p.face_normals, p.two_sided, self.facing, p.material_ids, p.spheres,
                        p.sphere_material_ids, p.planes, p.plane_material_ids,
                        points, normals, views, geometric, open_surface, material_ids)
        return Surface(points, normals, views, geometric, open_surface, material_ids)

    def visibility(self, points, normals, geometric, lights):
        """(P, K): how much of each light row reaches each point, 0 (blocked) to 1 (free), the
        product of kt over the transparent surfaces between; 0 where the surface (normal N)
        faces away from the row or lies outside its spot cone, as no light arrives there."""
        packed = self.packed
        lights = np.ascontiguousarray(lights, dtype=np.float64).reshape(-1, LIGHT_COLUMNS)
        vis = np.empty((len(points), len(lights)))
        tk.shadow_shapes(points, normals, geometric, lights, _sample_balls(lights), packed.spheres, self.sphere_kt,
                         packed.planes, self.plane_kt, vis)
        if self.embree is None:
            return vis
        for i in range(len(lights)):
            index = np.flatnonzero(vis[:, i] > 0.0)
            if index.size == 0:
                continue
            origins, dirs = np.empty((index.size, 3), np.float32), np.empty((index.size, 3), np.float32)
            t_max = np.empty(index.size, np.float32)
            tk.shadow_rays(index, points, geometric, lights, i, origins, dirs, t_max)
            near = self._near_triangles(origins, dirs, t_max)
            if near.size:
                vis[index[near], i] *= self.transmittance(origins[near], dirs[near], t_max[near])
        return vis

    def _near_triangles(self, origins, dirs, t_max=np.zeros(0)):
        """The indices of the rays that pass through the bounding box of the triangles."""
        meets = np.empty(len(origins), bool)
        tk.meet_box(origins, dirs, t_max, *self.bounds, meets)
        return np.flatnonzero(meets)

    def transmittance(self, origins, dirs, t_max):
        """(n,): the product of kt over the triangles each ray crosses before t_max (float32
        rays); 0 where one is opaque or more than MAX_CROSSINGS are crossed."""
        if not np.any(self.triangle_kt > 0.0):
            return (self._query(origins, dirs, t_max, "OCCLUDED") < 0).astype(np.float64)
        factor = np.ones(len(origins))
        active = np.arange(len(origins))
        origins, t_max = origins.copy(), t_max.copy()
        for _ in range(tk.MAX_CROSSINGS):
            found = self._query(origins[active], dirs[active], t_max[active].copy(), "INTERSECT", output=True)
            hit = found["geomID"] >= 0
            crossed = active[hit]
            prim = found["primID"][hit].astype(np.int64)
            factor[crossed] *= self.triangle_kt[prim]
            through = self.triangle_kt[prim] > 0.0
            active, prim, t = crossed[through], prim[through], found["tfar"][hit][through]
            if active.size == 0:
                return factor
            moved_origins, moved_t_max = origins[active], t_max[active]
            tk.cross_surfaces(moved_origins, dirs[active], moved_t_max, t, self.packed.face_normals, prim)
            origins[active], t_max[active] = moved_origins, moved_t_max
        factor[active] = 0.0
        return factor

    def _query(self, origins, dirs, t_max, query, output=False):
        """One Embree query over float32 rays, split across THREADS (Embree releases the GIL)."""
        origins = np.ascontiguousarray(origins, dtype=np.float32)
        dirs = np.ascontiguousarray(dirs, dtype=np.float32)
        count = len(origins)

        def run(part):
            dists = None if t_max is None else np.ascontiguousarray(t_max[part], dtype=np.float32)
            return self.embree.run(origins[part], dirs[part], dists, query=query, output=1 if output else None)

        if THREADS < 2 or count < SPLIT_AT:
            return run(slice(0, count))
        bounds = np.linspace(0, count, THREADS + 1).astype(int)
        parts = list(_threads().map(run, [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:])]))
        if not output:
            return np.concatenate(parts)
        return {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}


def trace_image(scene, width, height, *, packed=None, samples=1, max_depth=5, shadows=True, seed=0,
                aovs=False, quiet=False):
    """Ray trace ``scene`` into a Traced (see there) of height x width pixels.

    ``samples`` rays per pixel: 1 through the centre, more jittered in a stratified grid (seeded
    by ``seed``), each sample also with its own draw of the area lights' points. ``max_depth``
    bounces of reflection and refraction; ``shadows`` False treats every light as visible.
    ``packed`` defaults to ``scene.pack(seed, exact=True)``.
    """
    packed = packed if packed is not None else scene.pack(seed, exact=True)
    geometry = Geometry(packed)
    frame = camera_frame(scene.camera, width, height)
    stride = max(1, len(scene.lights))
    light_sets = [packed.lights] + [scene.light_rows(seed + s * stride) for s in range(1, samples)]
    pixels = width * height
    acc = _Accumulators(pixels, packed.n_lights, aovs)
    background = np.asarray(scene.render.background, dtype=np.float64)
    grid = _strata(samples)
    with progress_bar(pixels, "ray tracing", quiet=quiet) as bar:
        for first in range(0, pixels, TILE):
            count = min(TILE, pixels - first)
            for s in range(samples):
                jitter = _jitter(grid, s, seed, first, count) if samples > 1 else np.zeros((0, 2))
                origins, dirs = np.empty((count, 3)), np.empty((count, 3))
                tk.primary_rays(first, width, height, jitter, frame, scene.camera.orthographic, origins, dirs)
                rays = Rays(origins, dirs, np.ones(count), np.arange(first, first + count),
                            np.zeros(count, np.int8))
                _trace_rays(geometry, rays, light_sets[s], max_depth, shadows, background, acc, scene.camera)
            bar.update(count)
    return acc.result(samples)


def _trace_rays(geometry, rays, lights, max_depth, shadows, background, acc, camera):
    """Follow one tile's rays, bounce by bounce, adding what each finds to ``acc``."""
    packed = geometry.packed
    for depth in range(max_depth + 1):
        hit = geometry.closest_hit(rays.origins, rays.dirs)
        missed = hit.prim < 0
        if missed.any():
            tk.add_misses(rays.pixels[missed], rays.weights[missed], rays.branches[missed], background,
                          acc.color, acc.secondary)
            keep = np.flatnonzero(~missed)
            rays, hit = rays.take(keep), Hit(*(part[keep] for part in hit))
        if len(rays.pixels) == 0:
            return
        surface = geometry.surfaces(rays, hit)
        vis = geometry.visibility(surface.points, surface.normals, surface.geometric, lights) if shadows else None
        primary = depth == 0 and acc.aovs
        terms, factors = shade(surface.points, surface.normals, surface.views, surface.material_ids,
                               packed.materials, packed.ambient, lights, packed.n_lights, vis=vis,
                               split=primary, factors=primary)
        tk.add_hits(rays.pixels, rays.weights, rays.branches, terms, acc.color, acc.terms, acc.secondary)
        if primary:
            acc.add_primary(rays.pixels, surface, factors, camera)
        if depth == max_depth:
            return
        rays = _secondary_rays(surface, rays, packed.materials)
        if len(rays.pixels) == 0:
            return


def _secondary_rays(surface, rays, materials):
    """The mirror and refracted rays that the hits at ``surface`` spawn (materials with kr or kt)."""
    counts = np.empty(len(rays.pixels), np.int64)
    tk.count_secondary(surface.points, surface.normals, surface.views, surface.geometric, surface.open_surface,
                       surface.material_ids, materials, rays.weights, counts)
    starts = np.cumsum(counts) - counts
    total = int(counts.sum())
    out = Rays(np.empty((total, 3)), np.empty((total, 3)), np.empty(total), np.empty(total, np.int64),
               np.empty(total, np.int8))
    if total:
        tk.spawn_secondary(surface.points, surface.normals, surface.views, surface.geometric, surface.open_surface,
                           surface.material_ids, materials, rays.weights, rays.pixels, rays.branches, starts, *out)
    return out


class _Accumulators:
    """Per-pixel sums over samples and bounces (see Traced)."""

    def __init__(self, pixels, n_lights, aovs):
        self.aovs = aovs
        self.color = np.zeros((pixels, 3), np.float32)
        size = pixels if aovs else 0
        self.terms = np.zeros((size, term_count(n_lights), 3))
        self.secondary = np.zeros((size, 2, 3))
        if aovs:
            self.factors = np.zeros((pixels, n_lights, FACTORS))
            self.normal, self.depth, self.hits = np.zeros((pixels, 3)), np.zeros(pixels), np.zeros(pixels)

    def add_primary(self, pixels, surface, factors, camera):
        """The geometric AOVs of primary hits (one per pixel and sample)."""
        self.factors[pixels] += factors
        self.normal[pixels] += surface.normals
        self.depth[pixels] += (surface.points - camera.position) @ camera.basis()[2]
        self.hits[pixels] += 1

    def result(self, samples):
        color = self.color
        if samples > 1:
            color /= samples
        if not self.aovs:
            return Traced(color)
        length = np.linalg.norm(self.normal, axis=1, keepdims=True)
        normal = np.divide(self.normal, length, out=np.zeros_like(self.normal), where=length > 0)
        depth = np.divide(self.depth, self.hits, out=np.full_like(self.depth, np.inf), where=self.hits > 0)
        return Traced(color, self.terms / samples, self.secondary / samples, self.factors / samples,
                      normal, depth, self.hits / samples)


def _sample_balls(lights):
    """(K, 4): per light row, the smallest ball about the mean of its light's sample positions
    that holds them all (centre, radius); radius -1 for a light of one row or a directional
    one, whose shadow rays are tested against every shape."""
    balls = np.full((len(lights), 4), -1.0)
    owners = lights[:, OWNER]
    for owner in np.unique(owners):
        rows = np.flatnonzero(owners == owner)
        if len(rows) < 2 or np.any(lights[rows, KIND] == DIRECTIONAL):
            continue
        positions = lights[rows, POS:POS + 3]
        centre = positions.mean(axis=0)
        balls[rows, :3] = centre
        balls[rows, 3] = np.sqrt(((positions - centre) ** 2).sum(axis=1).max())
    return balls


def camera_frame(camera, width, height):
    """(5, 3): the camera as ``trace_kernels.primary_rays`` reads it (see there)."""
    right, up, forward = camera.basis()
    aspect = width / height
    half = camera.ortho_height / 2 if camera.orthographic else math.tan(math.radians(camera.fov) / 2)
    return np.array([camera.position, right, up, forward, [half * aspect, half, 0.0]], dtype=np.float64)


def _strata(samples):
    """(columns, rows) of the sample grid in a pixel: the most nearly square factorization."""
    rows = max(r for r in range(1, int(math.isqrt(samples)) + 1) if samples % r == 0)
    return samples // rows, rows


def _jitter(grid, s, seed, first, count):
    """(count, 2): sample s of each pixel, uniform within its stratum of the pixel; the stream
    is seeded by (seed, s, first pixel), so a tile's offsets never depend on the others."""
    columns, rows = grid
    cell = np.array([s % columns, s // columns], dtype=np.float64)
    return (cell + np.random.default_rng([seed, s, first]).random((count, 2))) / (columns, rows)


def visibility_at(packed, camera, ids, b1, b2, smooth, quiet=False):
    """The rasterizer's shadows: (P, K) visibility of each light row at hits (ids, b1, b2) on
    packed's triangles (ids -1: no point, visibility 0), by shadow rays from those points."""
    geometry = Geometry(packed)
    vis = np.zeros((len(ids), len(packed.lights)))
    hits = np.flatnonzero(ids >= 0)
    with progress_bar(len(hits), "shadow rays", unit="pt", quiet=quiet) as bar:
        for first in range(0, len(hits), TILE):
            index = hits[first:first + TILE]
            points, normals, _ = surface_arrays(ids[index], b1[index], b2[index], packed, camera, smooth)
            vis[index] = geometry.visibility(points, normals, packed.face_normals[ids[index]], packed.lights)
            bar.update(len(index))
    return vis


def _embree_scene(packed):
    """An Embree scene of packed's triangles (float32), triangle t its primitive t. With the
    scene's vertex numbering the corners that share a vertex are given once, which halves
    the time embreex takes to copy them in."""
    try:
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh
    except ImportError as error:   # pragma: no cover - embreex is a dependency
        raise ImportError("ray tracing meshes needs the embreex package (pip install embreex)") from error
    scene = rtcore_scene.EmbreeScene()
    triangles = packed.triangles
    vertex_ids = getattr(packed, "vertex_ids", None)
    if vertex_ids is not None and vertex_ids.shape == (len(triangles), 3):
        vertices = np.zeros((int(vertex_ids.max()) + 1, 3), np.float32)
        vertices[vertex_ids.ravel()] = triangles.reshape(-1, 3)
        TriangleMesh(scene, vertices, np.ascontiguousarray(vertex_ids, dtype=np.int32))
    else:
        TriangleMesh(scene, np.ascontiguousarray(triangles, dtype=np.float32))
    return scene


def _threads():
    global _pool
    if _pool is None:
        _pool = ThreadPoolExecutor(THREADS, thread_name_prefix="shadelab-embree")
    return _pool
