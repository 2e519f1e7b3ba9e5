"""The scan-line rasterizer of lecture 9.5: a visibility buffer, then three shading modes over it.

``rasterize`` knows nothing of lighting: it projects, clips at the near plane, culls the back
faces of closed objects and fills a z-buffer scan line by scan line, leaving per pixel the
nearest triangle and its perspective-correct barycentrics (a ``VisibilityBuffer``). ``flat``,
``gouraud`` and ``phong`` differ only in where they evaluate the lighting model: at face
centroids, at the triangles' vertices, or at every pixel. ``sample_points`` names those places,
for a renderer that computes their visibility (shadows) first.
"""

from .buffer import VisibilityBuffer
from .fill import rasterize
from .modes import SHADERS, flat, gouraud, phong, sample_points

__all__ = ["SHADERS", "VisibilityBuffer", "flat", "gouraud", "phong", "rasterize", "sample_points"]
