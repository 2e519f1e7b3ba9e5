"""Vectors of three: the direction convention, compiled one-point helpers, their array forms.

The direction convention of the whole package: every direction points away from the surface
point it belongs to. L points towards the light, V towards the eye, N outwards, and the mirror
direction of a unit vector A about N is R = 2 (N.A) N - A (``model.reflect``: lecture 9.2's R
with A = L, the mirror ray with A = V). A light's own ``direction`` (directional and spot
lights) is the one exception, named for what a user means by it: the direction the light
travels.

The one-point helpers take and return C 3-tuples (``vec3``) inside compiled loops; ``unit`` is
the (..., 3) NumPy form of ``normalize``, ``face_normals`` the unit normals of triangles.
"""

from __future__ import annotations

import math

import cython
import numpy as np
from cython.parallel import prange

if not cython.compiled:       # compiled, vec3 and these three are vec.pxd's, inlined in every module
    vec3 = tuple

    def dot(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    def cross(a, b):
        return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])

    def normalize(a):
        """a / |a|; the zero vector stays zero."""
        length = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        if length == 0.0:
            return (0.0, 0.0, 0.0)
        return (a[0] / length, a[1] / length, a[2] / length)


def _face_normals(triangles: cython.double[:, :, ::1], normals: cython.double[:, ::1]):
    t: cython.Py_ssize_t
    n: vec3
    for t in prange(triangles.shape[0], nogil=True):
        n = normalize(cross((triangles[t, 1, 0] - triangles[t, 0, 0], triangles[t, 1, 1] - triangles[t, 0, 1],
                             triangles[t, 1, 2] - triangles[t, 0, 2]),
                            (triangles[t, 2, 0] - triangles[t, 0, 0], triangles[t, 2, 1] - triangles[t, 0, 1],
                             triangles[t, 2, 2] - triangles[t, 0, 2])))
        normals[t, 0], normals[t, 1], normals[t, 2] = n[0], n[1], n[2]


def face_normals(triangles):
    """(T, 3, 3) triangle corners, counter-clockwise seen from outside -> (T, 3) unit face
    normals (v1 - v0) x (v2 - v0) / |...|; degenerate triangles get zero."""
    triangles = np.ascontiguousarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
    normals = np.empty((len(triangles), 3))
    _face_normals(triangles, normals)
    return normals


def unit(vectors):
    """(..., 3) -> (..., 3): each vector divided by its length; zero vectors stay zero."""
    vectors = np.asarray(vectors, dtype=np.float64)
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 0)
