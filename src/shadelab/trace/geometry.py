"""What rays can hit in one packed scene: closest hits, surface points, and shadow rays.

Spheres and planes are intersected exactly (``shapes``; ``pack(scene, renderer="raytrace")``
keeps them out of the triangles); triangles go through Embree's bounding-volume hierarchy
(``embree``). Every query here is one compiled loop over its rays on every core
(``queries``), the same functions the path tracer calls ray by ray. A shadow ray is filtered
by the transparent surfaces it crosses: the light let through is the product of their kt.
"""

import copy
from typing import NamedTuple

import numpy as np

from .. import packed as pk
from . import queries
from . import rays as rk
from .embree import Triangles
from .tables import Tables

TILE = 1 << 17          # rays handled together (one progress step): fewer Python steps per image
VIS_ENTRIES = 1 << 22   # (ray, light row) visibilities a tile holds at most (32 MB)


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
    exact spheres and planes, and its triangles in an Embree scene (``engine``), behind the
    ``tables`` that the compiled queries take."""

    def __init__(self, packed):
        self.engine = Triangles(packed.triangles)
        self._take_materials(packed)

    def with_materials(self, packed):
        """This geometry for ``packed``, the same shapes with other materials, lights or camera
        (``PackedScene.with_material`` ...): Embree's scene is shared, not built again."""
        other = copy.copy(self)
        other._take_materials(packed)
        return other

    def _take_materials(self, packed):
        self.packed = packed
        kt = packed.materials[:, pk.KT]
        self.tables = Tables(packed, self.engine.address, kt[packed.material_ids], kt[packed.sphere_material_ids],
                             kt[packed.plane_material_ids])
        self._bounds = None     # (the lights given, their sample_bounds) of the last visibility query

    def closest_hit(self, origins, dirs):
        """Rays (P, 3) float64 -> their Hit: the nearest triangle or exact shape."""
        count = len(origins)
        t, prim, b1, b2 = np.empty(count), np.empty(count, np.int64), np.empty(count), np.empty(count)
        queries.closest_hits(self.tables, _rows(origins), _rows(dirs), t, prim, b1, b2)
        return Hit(t, prim, b1, b2)

    def surfaces(self, origins, dirs, hit):
        """The Surface at every hit of the rays (origins, dirs (P, 3)); the rows of misses are
        undefined."""
        count = len(hit.t)
        points, normals, views, geometric = (np.empty((count, 3)) for _ in range(4))
        open_surface, material_ids = np.empty(count, bool), np.empty(count, np.int64)
        rk.hit_surfaces(self.tables, _rows(origins), _rows(dirs), hit.t, hit.prim, hit.b1, hit.b2, points, normals, views,
                        geometric, open_surface.view(np.uint8), material_ids)
        return Surface(points, normals, views, geometric, open_surface, material_ids)

    def sample_bounds(self, lights):
        """``sample_bounds`` of the light rows ``lights``, kept while they are the same array."""
        if self._bounds is None or self._bounds[0] is not lights:
            self._bounds = lights, sample_bounds(_light_rows(lights))
        return self._bounds[1]

    def visibility(self, points, normals, geometric, lights):
        """(P, K): how much of each light row reaches each point, 0 (blocked) to 1 (free), the
        product of kt over the transparent surfaces between; 0 where the surface (normal N)
        faces away from the row or lies outside its spot cone, as no light arrives there."""
        bounds = self.sample_bounds(lights)
        rows = _light_rows(lights)
        vis = np.empty((len(points), len(rows)))
        queries.visibility(self.tables, _rows(points), _rows(normals), _rows(geometric), rows, bounds, vis)
        return vis

    def blocked(self, origins, dirs, t_max):
        """(n,) bool: whether anything, transparent or not, lies on each segment o + t d,
        0 < t < t_max (origins, dirs (n, 3), t_max (n,) float64)."""
        out = np.empty(len(origins), np.uint8)
        queries.blocked_rays(self.tables, _rows(origins), _rows(dirs), np.ascontiguousarray(t_max, dtype=np.float64),
                             out)
        return out.view(bool)


def _rows(a):
    return np.ascontiguousarray(a, dtype=np.float64).reshape(-1, 3)


def _light_rows(lights):
    return np.ascontiguousarray(lights, dtype=np.float64).reshape(-1, pk.LIGHT_COLUMNS)


def sample_bounds(lights):
    """(K, 7): per light row, a capsule holding its light's sample positions (see
    ``shapes.shape_visibility``): the ball about their mean, or where it is smaller, the capsule
    about the segment their principal axis spans (a line light's); radius -1 for a light of
    one row or of other than point rows, whose shadow rays are tested against every shape."""
    bounds = np.full((len(lights), 7), -1.0)
    owners = lights[:, pk.OWNER]
    for owner in sorted(set(owners.tolist())):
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
