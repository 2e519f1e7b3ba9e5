"""What rays can hit in one packed scene: closest hits, surface points, and shadow rays.

Spheres and planes are intersected exactly (``shapes``; ``pack(scene, renderer="raytrace")``
keeps them out of the triangles); triangles go through Embree's bounding-volume hierarchy (the
``embreex`` package), each query over arrays of float32 rays and split across two threads
(Embree releases the GIL). A shadow ray is filtered by the transparent surfaces it crosses:
the light let through is the product of their kt.
"""

import copy
import os
from typing import NamedTuple

import numpy as np

from .. import packed as pk
from . import rays as rk
from . import shapes

TILE = 1 << 17          # rays handled together (one progress step): fewer Python steps per image
VIS_ENTRIES = 1 << 22   # (ray, light row) visibilities a tile holds at most (32 MB)
THREADS = min(2, os.cpu_count() or 1)   # Embree queries run on this many threads
SPLIT_AT = 4096         # rays below which a query is not worth splitting across threads
MAX_CROSSINGS = 16      # transparent surfaces one shadow ray may pass through before it counts as blocked

_pool = None


def tile_size(light_rows):
    """Rays per tile: TILE, or fewer where each ray holds the visibility of many light rows (an
    area light of thousands of samples), so that a tile's arrays stay within VIS_ENTRIES."""
    return max(1024, min(TILE, VIS_ENTRIES // max(1, light_rows)))


class Hit(NamedTuple):
    """The closest hit of each ray (P,): t (inf for a miss), prim (see ``rays``; -1 for a
    miss) and the barycentrics b1, b2 of a triangle hit."""

    t: np.ndarray
    prim: np.ndarray
    b1: np.ndarray
    b2: np.ndarray

    def take(self, index):
        return Hit(*(np.take(part, index) for part in self))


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


class Geometry:
    """What rays can hit in one packed scene, ready for closest-hit and shadow queries: its
    exact spheres and planes, and its triangles in an Embree scene (float32 vertices)."""

    def __init__(self, packed):
        self._take_materials(packed)
        self.n_triangles = len(packed.triangles)
        self.embree = _embree_scene(packed) if self.n_triangles else None
        if self.n_triangles:
            corners = packed.triangles.reshape(-1, 3)
            low, high = corners.min(axis=0), corners.max(axis=0)
            margin = rk.RAY_OFFSET * (1.0 + np.abs(corners).max())
            self.bounds = low - margin, high + margin

    def with_materials(self, packed):
        """This geometry for ``packed``, the same shapes with other materials, lights or camera
        (``PackedScene.with_material`` ...): Embree's scene is shared, not built again."""
        other = copy.copy(self)
        other._take_materials(packed)
        return other

    def _take_materials(self, packed):
        self.packed = packed
        kt = packed.materials[:, pk.KT]
        self.triangle_kt = kt[packed.material_ids]
        self.sphere_kt = kt[packed.sphere_material_ids]
        self.plane_kt = kt[packed.plane_material_ids]
        self._bounds = None     # (the lights given, their _sample_bounds) of the last visibility query

    def closest_hit(self, origins, dirs):
        """Rays (P, 3) float64 -> their Hit: Embree's nearest triangle, then any nearer exact shape."""
        count = len(origins)
        t, prim = np.full(count, np.inf), np.full(count, -1, np.int64)
        b1, b2 = np.zeros(count), np.zeros(count)
        if self.embree is not None:
            index = self._near_triangles(origins, dirs)
            found = self._query(np.take(origins, index, axis=0), np.take(dirs, index, axis=0), None, "INTERSECT",
                                output=True)
            rk.take_mesh_hits(index, found["geomID"], found["primID"], found["u"], found["v"], found["tfar"],
                              t, prim, b1, b2)
        packed = self.packed
        shapes.intersect_shapes(origins, dirs, packed.spheres, packed.planes, self.n_triangles, t, prim)
        return Hit(t, prim, b1, b2)

    def surfaces(self, rays, hit):
        """The Surface at every hit of ``rays`` (origins, dirs); the rows of misses are undefined."""
        count = len(hit.t)
        points, normals, views, geometric = (np.empty((count, 3)) for _ in range(4))
        open_surface, material_ids = np.empty(count, bool), np.empty(count, np.int64)
        p = self.packed
        rk.hit_surfaces(rays.origins, rays.dirs, hit.t, hit.prim, hit.b1, hit.b2, p.triangles, p.vertex_normals,
                        p.face_normals, p.two_sided.view(np.uint8), p.material_ids, p.spheres,
                        p.sphere_material_ids, p.planes, p.plane_material_ids,
                        points, normals, views, geometric, open_surface.view(np.uint8), material_ids)
        return Surface(points, normals, views, geometric, open_surface, material_ids)

    def visibility(self, points, normals, geometric, lights):
        """(P, K): how much of each light row reaches each point, 0 (blocked) to 1 (free), the
        product of kt over the transparent surfaces between; 0 where the surface (normal N)
        faces away from the row or lies outside its spot cone, as no light arrives there."""
        packed = self.packed
        given = lights
        lights = np.ascontiguousarray(lights, dtype=np.float64).reshape(-1, pk.LIGHT_COLUMNS)
        points, normals, geometric = (np.ascontiguousarray(a, dtype=np.float64) for a in (points, normals, geometric))
        if self._bounds is None or self._bounds[0] is not given:
            self._bounds = given, _sample_bounds(lights)
        vis = np.empty((len(points), len(lights)))
        shapes.shadow_shapes(points, normals, geometric, lights, self._bounds[1], packed.spheres,
                             self.sphere_kt, packed.planes, self.plane_kt, vis)
        if self.embree is None:
            return vis
        for i in range(len(lights)):
            index = np.flatnonzero(vis[:, i] > 0.0)
            if index.size == 0:
                continue
            origins, dirs = np.empty((index.size, 3), np.float32), np.empty((index.size, 3), np.float32)
            t_max = np.empty(index.size, np.float32)
            rk.shadow_rays(index, points, geometric, lights, i, origins, dirs, t_max)
            near = self._near_triangles(origins, dirs, t_max)
            if near.size:
                vis[index[near], i] *= self.transmittance(np.take(origins, near, axis=0), np.take(dirs, near, axis=0),
                                                           t_max[near])
        return vis

    def blocked(self, origins, dirs, t_max):
        """(n,) bool: whether anything, transparent or not, lies on each segment o + t d,
        0 < t < t_max (origins, dirs (n, 3), t_max (n,) float64)."""
        count = len(origins)
        t, prim = t_max.copy(), np.full(count, -1, np.int64)
        shapes.intersect_shapes(origins, dirs, self.packed.spheres, self.packed.planes, self.n_triangles, t, prim)
        hit = prim >= 0
        if self.embree is not None:
            index = np.flatnonzero(~hit)
            near = index[self._near_triangles(origins[index], dirs[index], t_max[index])]
            if near.size:
                hit[near] = self._query(origins[near], dirs[near], t_max[near], "OCCLUDED") >= 0
        return hit

    def _near_triangles(self, origins, dirs, t_max=None):
        """The indices of the rays (float64, or float32 with t_max) that pass through the
        bounding box of the triangles before t_max (None: no end)."""
        meets = np.empty(len(origins), np.uint8)
        shapes.meet_box(origins, dirs, np.zeros(0, origins.dtype) if t_max is None else t_max, *self.bounds, meets)
        return np.flatnonzero(meets)

    def transmittance(self, origins, dirs, t_max):
        """(n,): the product of kt over the triangles each ray crosses before t_max (float32
        rays); 0 where one is opaque or more than MAX_CROSSINGS are crossed."""
        if not np.any(self.triangle_kt > 0.0):
            return (self._query(origins, dirs, t_max, "OCCLUDED") < 0).astype(np.float64)
        factor = np.ones(len(origins))
        active = np.arange(len(origins))
        origins, t_max = origins.copy(), t_max.copy()
        for _ in range(MAX_CROSSINGS):
            found = self._query(np.take(origins, active, axis=0), np.take(dirs, active, axis=0), t_max[active],
                                "INTERSECT", output=True)
            hit = found["geomID"] >= 0
            crossed = active[hit]
            prim = found["primID"][hit].astype(np.int64)
            factor[crossed] *= self.triangle_kt[prim]
            through = self.triangle_kt[prim] > 0.0
            active, prim, t = crossed[through], prim[through], found["tfar"][hit][through]
            if active.size == 0:
                return factor
            moved_origins, moved_t_max = np.take(origins, active, axis=0), t_max[active]
            rk.cross_surfaces(moved_origins, np.take(dirs, active, axis=0), moved_t_max, t, self.packed.face_normals,
                              prim)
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


def _sample_bounds(lights):
    """(K, 7): per light row, a capsule holding its light's sample positions (see
    ``shapes.shadow_shapes``): the ball about their mean, or where it is smaller, the capsule
    about the segment their principal axis spans (a line light's); radius -1 for a light of
    one row or of other than point rows, whose shadow rays are tested against every shape."""
    bounds = np.full((len(lights), 7), -1.0)
    owners = lights[:, pk.OWNER]
    for owner in np.unique(owners):
        rows = np.flatnonzero(owners == owner)
        if len(rows) < 2 or np.any(lights[rows, pk.KIND] != pk.POINT):
            continue
        positions = lights[rows, pk.POS:pk.POS + 3]
        centre = positions.mean(axis=0)
        offsets = positions - centre
        radius = np.sqrt((offsets ** 2).sum(axis=1).max())
        axis = np.linalg.svd(offsets, full_matrices=False)[2][0]
        along = offsets @ axis
        across = np.sqrt(((offsets - along[:, None] * axis) ** 2).sum(axis=1).max())
        length = along.max() - along.min()
        if across ** 2 * (length + 4 / 3 * across) < 4 / 3 * radius ** 3:     # the smaller volume
            bounds[rows] = np.r_[centre + along.min() * axis, across, centre + along.max() * axis]
        else:
            bounds[rows] = np.r_[centre, radius, centre]
    return bounds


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
    triangles, vertex_ids = packed.triangles, packed.vertex_ids
    if vertex_ids.shape == (len(triangles), 3):
        vertices = np.zeros((int(vertex_ids.max()) + 1, 3), np.float32)
        vertices[vertex_ids.ravel()] = triangles.reshape(-1, 3)
        TriangleMesh(scene, vertices, np.ascontiguousarray(vertex_ids, dtype=np.int32))
    else:
        TriangleMesh(scene, np.ascontiguousarray(triangles, dtype=np.float32))
    return scene


def _threads():
    global _pool
    if _pool is None:
        from concurrent.futures import ThreadPoolExecutor

        _pool = ThreadPoolExecutor(THREADS, thread_name_prefix="shadelab-embree")
    return _pool
