"""Vectors of three: the direction convention, compiled one-point helpers, their array forms.

The direction convention of the whole package: every direction points away from the surface
point it belongs to. L points towards the light, V towards the eye, N outwards, and the mirror
direction of a unit vector A about N is R = 2 (N.A) N - A (lecture 9.2's R with A = L; the
mirror ray with A = V). A light's own ``direction`` (directional and spot lights) is the one
exception, named for what a user means by it: the direction the light travels.

The one-point helpers take and return C 3-tuples (``vec3``) inside compiled loops; ``unit`` and
``reflect_arrays`` are their (..., 3) NumPy forms.
"""

from __future__ import annotations

import cython
import numpy as np
from cython.cimports.libc.math import sqrt

if not cython.compiled:
    vec3 = tuple


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def dot(a: vec3, b: vec3) -> cython.double:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def sub(a: vec3, b: vec3) -> vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def cross(a: vec3, b: vec3) -> vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def normalize(a: vec3) -> vec3:
    """a / |a|; the zero vector stays zero."""
    length: cython.double = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if length == 0.0:
        return (0.0, 0.0, 0.0)
    return (a[0] / length, a[1] / length, a[2] / length)


@cython.cfunc
@cython.exceptval(check=False)
@cython.inline
@cython.nogil
def reflect(A: vec3, N: vec3) -> vec3:
    """The mirror direction of A about the unit normal N: R = 2 (N.A) N - A (A unit, away from
    the surface, so R is unit too)."""
    n_dot_a: cython.double = 2.0 * (N[0] * A[0] + N[1] * A[1] + N[2] * A[2])
    return (n_dot_a * N[0] - A[0], n_dot_a * N[1] - A[1], n_dot_a * N[2] - A[2])


def _reflect_many(A: cython.double[:, ::1], N: cython.double[:, ::1], R: cython.double[:, ::1]):
    k: cython.Py_ssize_t
    r: vec3
    for k in range(A.shape[0]):
        r = reflect((A[k, 0], A[k, 1], A[k, 2]), (N[k, 0], N[k, 1], N[k, 2]))
        R[k, 0], R[k, 1], R[k, 2] = r[0], r[1], r[2]


def reflect_arrays(A, N):
    """(P, 3), (P, 3) -> (P, 3): ``reflect`` at each of P points."""
    A = np.array(A, dtype=np.float64, order="C").reshape(-1, 3)
    N = np.array(np.broadcast_to(N, A.shape), dtype=np.float64, order="C")
    R = np.empty_like(A)
    _reflect_many(A, N, R)
    return R


def unit(vectors):
    """(..., 3) -> (..., 3): each vector divided by its length; zero vectors stay zero."""
    vectors = np.asarray(vectors, dtype=np.float64)
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 0)
