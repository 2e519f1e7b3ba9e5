"""Hit records to surface points: one function for the rasterizer's buffer and the ray tracer.

A hit is (triangle t, barycentrics b1, b2) with b0 = 1 - b1 - b2 weighting corner 0. The point
is p = b0 v0 + b1 v1 + b2 v2; the normal is the face normal or, ``smooth``, the renormalized
interpolated vertex normal; V points from p to the eye (-forward under an orthographic camera).
On a two-sided triangle seen from behind, N is turned towards the viewer.
"""

import math

import numpy as np
from numba import njit, prange


@njit(cache=True)
def surface_point(t, b1, b2, smooth, triangles, vertex_normals, face_normals, two_sided, eye, forward, ortho):
    """(p, N, V) as 3-tuples for hit (t, b1, b2); see the module docstring."""
    # scalar indexing throughout: a row view would take a reference on the whole array at
    # every point, and parallel threads contending for that count cost more than the arithmetic
    b0 = 1.0 - b1 - b2
    p = (b0 * triangles[t, 0, 0] + b1 * triangles[t, 1, 0] + b2 * triangles[t, 2, 0],
         b0 * triangles[t, 0, 1] + b1 * triangles[t, 1, 1] + b2 * triangles[t, 2, 1],
         b0 * triangles[t, 0, 2] + b1 * triangles[t, 1, 2] + b2 * triangles[t, 2, 2])
    fn = (face_normals[t, 0], face_normals[t, 1], face_normals[t, 2])
    if smooth:
        nx = b0 * vertex_normals[t, 0, 0] + b1 * vertex_normals[t, 1, 0] + b2 * vertex_normals[t, 2, 0]
        ny = b0 * vertex_normals[t, 0, 1] + b1 * vertex_normals[t, 1, 1] + b2 * vertex_normals[t, 2, 1]
        nz = b0 * vertex_normals[t, 0, 2] + b1 * vertex_normals[t, 1, 2] + b2 * vertex_normals[t, 2, 2]
    else:
        nx, ny, nz = fn
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    if length > 0.0:
        nx, ny, nz = nx / length, ny / length, nz / length
    if ortho:
        V = (-forward[0], -forward[1], -forward[2])
    else:
        vx, vy, vz = eye[0] - p[0], eye[1] - p[1], eye[2] - p[2]
        vlen = math.sqrt(vx * vx + vy * vy + vz * vz)
        V = (vx / vlen, vy / vlen, vz / vlen) if vlen > 0.0 else (-forward[0], -forward[1], -forward[2])
    if two_sided[t] and fn[0] * V[0] + fn[1] * V[1] + fn[2] * V[2] < 0.0:
        nx, ny, nz = -nx, -ny, -nz
    return p, (nx, ny, nz), V


@njit(cache=True, parallel=True)
def _surface_many(ids, b1, b2, smooth, triangles, vertex_normals, face_normals, two_sided, eye, forward, ortho,
                  points, normals, views):
    for k in prange(ids.shape[0]):
        if ids[k] < 0:
            continue
        p, N, V = surface_point(ids[k], b1[k], b2[k], smooth, triangles, vertex_normals, face_normals,
                                two_sided, eye, forward, ortho)
        for c in range(3):
            points[k, c], normals[k, c], views[k, c] = p[c], N[c], V[c]


def surface_arrays(ids, b1, b2, packed, camera, smooth=True):
    """Hits (P,) triangle ids (-1 = miss) and barycentrics -> points, normals, views (P, 3) each,
    world space; misses are left zero."""
    count = len(ids)
    points, normals, views = np.zeros((count, 3)), np.zeros((count, 3)), np.zeros((count, 3))
    _surface_many(np.ascontiguousarray(ids, dtype=np.int64), np.ascontiguousarray(b1, dtype=np.float64),
                  np.ascontiguousarray(b2, dtype=np.float64), smooth, packed.triangles, packed.vertex_normals,
                  packed.face_normals, packed.two_sided, camera.position, camera.basis()[2],
                  camera.orthographic, points, normals, views)
    return points, normals, views
