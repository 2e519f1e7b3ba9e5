"""The ray tracer: the lecture's lighting model with shadows and inter-reflection ("advanced
models", after 9.5), in the manner of Whitted's classical ray tracer.

At every point a ray hits, the intensity is the local model the rasterizer evaluates, with a
visibility factor per light (vis: 1 where nothing lies between the point and the light, 0
behind an opaque object, the product of kt over the transparent surfaces crossed), plus kr
times the intensity seen along the mirror direction and kt times that along the refracted one:

    I = local(vis) + kr I(R) + kt I(T),   R = 2 (N.V) N - V,   T by Snell's law

``shapes`` intersects the exact spheres and planes, ``queries`` answers closest-hit and shadow
queries (meshes through Embree) from compiled loops, ``geometry`` over arrays of rays, ``rays``
makes the rays and their surface points, ``tree`` follows each pixel's tree of rays and
``whitted`` drives it over tiles and samples.
"""

from .geometry import Geometry
from .whitted import Traced, trace_image, trace_tiles

__all__ = ["Geometry", "Traced", "trace_image", "trace_tiles"]
