"""The rasterizer's shadows: shadow rays from the points where a shading mode evaluates the
model (pixels, corners or centroids), through the ray tracer's Geometry."""

import numpy as np

from ..model import surface_arrays
from ..progress import progress_bar
from ..trace.geometry import Geometry, tile_size


def visibility_at(packed, ids, b1, b2, smooth, quiet=False):
    """(P, K) visibility of each light row at hits (ids, b1, b2) (P,) on packed's triangles
    (ids -1: no point, visibility 0), seen from packed.camera, by shadow rays from those points
    (normals interpolated with ``smooth``, else the face normals)."""
    geometry = Geometry(packed)
    vis = np.zeros((len(ids), len(packed.lights)))
    hits = np.flatnonzero(ids >= 0)
    with progress_bar(len(hits), "shadow rays", unit="pt", quiet=quiet) as bar:
        tile = tile_size(len(packed.lights))
        for first in range(0, len(hits), tile):
            index = hits[first:first + tile]
            points, normals, _ = surface_arrays(ids[index], b1[index], b2[index], packed, smooth)
            vis[index] = geometry.visibility(points, normals, np.take(packed.face_normals, ids[index], axis=0),
                                              packed.lights)
            bar.update(len(index))
    return vis
