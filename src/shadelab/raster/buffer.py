"""The visibility buffer: what the rasterizer leaves per pixel for the shading modes to read."""

from typing import NamedTuple

import numpy as np


class VisibilityBuffer(NamedTuple):
    """Per pixel (H, W): ``ids`` the nearest triangle (int32, -1 where none), ``b1``, ``b2`` its
    perspective-correct barycentrics (float64, b0 = 1 - b1 - b2; 0 where none), ``depth`` its
    NDC z (float64, inf where none)."""

    ids: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    depth: np.ndarray
