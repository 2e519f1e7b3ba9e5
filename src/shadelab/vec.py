"""Vectors of three: compiled one-point helpers and their (..., 3) array forms.

The direction convention of the whole package: every direction points away from the surface
point it belongs to. L points towards the light, V towards the eye, N outwards, and the mirror
direction is R = 2 (N.L) N - L. A light's own ``direction`` (directional and spot lights) is the
one exception, named for what a user means by it: the direction the light travels.
"""

import math

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True, inline="always")
def normalize(a):
    """a / |a|; the zero vector stays zero."""
    length = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if length == 0.0:
        return (0.0, 0.0, 0.0)
    return (a[0] / length, a[1] / length, a[2] / length)


@njit(cache=True, inline="always")
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(cache=True, inline="always")
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def unit(vectors):
    """(..., 3) -> (..., 3): each vector divided by its length; zero vectors stay zero."""
    vectors = np.asarray(vectors, dtype=np.float64)
    length = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, length, out=np.zeros_like(vectors), where=length > 0)
