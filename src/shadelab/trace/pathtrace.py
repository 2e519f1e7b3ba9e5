"""The path tracer: the lecture's model with the light other surfaces send computed, not
approximated by the ambient term (model.py, "Inter-reflection"):

    I(x) = ki Od + sum over lights vis fatt spot IL (kd Od max(N.L, 0) + ks Os max(R.V, 0)^n)
         + kd Od (1/pi) integral of I_in(w) max(N.w, 0) dw + kr I(R) + kt I(T)

estimated by ``samples`` random paths per pixel. At each vertex of a path, the scene's lights
are shaded by ``model.shade`` with shadow rays, exactly as the ray tracer does (Ia = 0 and ki
left to the emitters: the path brings both); emitters are sampled by area and met by the
bounce, weighted against each other (``paths``); then the path goes on along one lobe.

A secondary ray that leaves the scene sees the environment's radiance Ia; a primary ray sees
the background. ``max_depth`` d bounds a path: light reaches the eye after at most d + 1
reflections or refractions, so vertices 0 .. d are shaded and vertex d + 1 only adds what it
emits.

A sample pass goes over a tile of pixels at a time, and each path of a tile lives its whole life
in one compiled loop (``paths.trace_paths``): the camera ray, the hits, emission, the lights and
next-event estimation with their shadow rays, the bounce and Russian roulette, on every core
without the GIL, the ray queries asked of Embree from inside the loop (``queries``).
"""

from typing import NamedTuple

import numpy as np

from ..model import AMBIENT, FACTORS, only, term_count
from ..packed import camera_frame
from ..progress import progress_bar
from . import paths
from .geometry import Geometry, tile_size

class PathTraced(NamedTuple):
    """A path-traced image, flattened to (H*W, ...), each value the mean over the samples.

    color (H*W, 3) float32; samples, the paths per pixel; bad, the paths whose light was not a
    finite number (left out of the image), and first_bad, the first pixel of one (-1 if none).
    With AOVs, else None: terms (H*W, T, 3) the model's terms at the primary hits, its AMBIENT
    slot the light that arrived there by the integral and its INTRINSIC slot the emission seen
    there; secondary (H*W, 2, 3) what arrived along the mirror and the refracted branches;
    indirect (H*W, 3) the share of the image that came by the integral at any vertex; variance
    (H*W, 3) the sample variance of the paths' light; factors (H*W, J, FACTORS), normal, albedo
    (H*W, 3) (kd Od), depth (H*W,) (inf where no sample hit), coverage (H*W,).
    """

    color: np.ndarray
    samples: int
    bad: int
    first_bad: int
    terms: np.ndarray = None
    secondary: np.ndarray = None
    indirect: np.ndarray = None
    variance: np.ndarray = None
    factors: np.ndarray = None
    normal: np.ndarray = None
    albedo: np.ndarray = None
    depth: np.ndarray = None
    coverage: np.ndarray = None


class PathTracer:
    """Sums of path-traced samples over one image, which ``trace(count)`` extends by count
    sample passes and ``result()`` reads, so that an image can refine progressively.

    packed : from ``pack(scene, renderer="pathtrace")``, seen from packed.camera. ``max_depth``
    d, ``shadows`` False to treat every light as visible, ``background`` (RGB) for the primary
    rays that leave the scene; ``aovs`` to keep the parts of the light (see PathTraced);
    ``geometry``, the trace.Geometry of packed to reuse; ``tile``, the most paths traced
    together (default: as the ray tracer's tiles), smaller for a render that must answer soon;
    ``span`` (first, end), only the pixels first .. end - 1 (row * W + col), each as in the
    whole image (its paths' numbers are those of its pixel), the sums holding theirs.
    """

    def __init__(self, packed, width, height, *, max_depth=5, shadows=True, background=(0.0, 0.0, 0.0),
                 aovs=False, geometry=None, tile=None, span=None):
        self.packed, self.width, self.height, self.tile = packed, width, height, tile
        self.offset, end = span or (0, width * height)      # offset: the image's pixel of the sums' first
        self.stopped, self.next = False, 0          # next: the first pixel of the next tile of a pass begun
        self.max_depth, self.shadows, self.aovs = max_depth, shadows, aovs
        self.background = np.asarray(background, dtype=np.float64)
        self.geometry = geometry if geometry is not None else Geometry(packed)
        self.frame = camera_frame(packed.camera, width, height)
        # the lights are shaded by the model with Ia = 0 and no emission: the paths bring both
        self.direct_materials = only(packed.materials, "ambient", "diffuse", "specular")
        self.emitters, self.emitter_of = paths.emitter_table(packed)
        self.samples, self.bad, self.first_bad = 0, 0, -1
        pixels = end - self.offset
        self.sum, self.square = np.zeros((pixels, 3)), np.zeros((pixels, 3))
        self.ambient = np.ascontiguousarray(packed.ambient, dtype=np.float64)
        count = pixels if aovs else 0           # the AOVs' sums, (0, ...) without them
        self.terms = np.zeros((count, term_count(packed.n_lights), 3))
        self.parts = np.zeros((count, paths.PARTS, 3))
        self.factors = np.zeros((count, packed.n_lights, FACTORS))
        self.normal, self.albedo = np.zeros((count, 3)), np.zeros((count, 3))
        self.depth, self.hits = np.zeros(count), np.zeros(count)

    def trace(self, count=1, quiet=True, stop=None):
        """Add ``count`` sample passes (each one path per pixel) to the sums. ``stop()``, if
        given, is asked before each tile: when it says True, tracing ends there, ``stopped``
        says so, and the next ``trace`` goes on from that tile (the pixels before it have one
        sample more meanwhile; ``result`` counts each pixel's own)."""
        pixels = len(self.sum)
        self.stopped = False
        with progress_bar(count * pixels - self.next, "path tracing", quiet=quiet) as bar:
            for s in range(self.samples, self.samples + count):
                lights = self.packed.light_pass(s)
                tile = min(self.tile or pixels, tile_size(len(lights)))
                for first in range(self.next, pixels, tile):
                    if stop is not None and stop():
                        self.stopped = True
                        return
                    size = min(tile, pixels - first)
                    self._trace_tile(s, first, size, lights)
                    self.next = first + size
                    bar.update(size)
                self.samples, self.next = self.samples + 1, 0

    def result(self):
        """The PathTraced of the samples so far (``samples`` the whole passes)."""
        n = np.full(len(self.sum), float(max(self.samples, 1)))
        if self.next:
            n[:self.next] = self.samples + 1
        n = n[:, None]
        mean = self.sum / n
        color = mean.astype(np.float32)
        if not self.aovs:
            return PathTraced(color, self.samples, self.bad, self.first_bad)
        variance = np.maximum(self.square - n * mean * mean, 0.0) / np.maximum(n - 1, 1)
        length = np.linalg.norm(self.normal, axis=1, keepdims=True)
        normal = np.divide(self.normal, length, out=np.zeros_like(self.normal), where=length > 0)
        depth = np.divide(self.depth, self.hits, out=np.full_like(self.depth, np.inf), where=self.hits > 0)
        hits = np.maximum(self.hits, 1)[:, None]
        terms = self.terms / n[..., None]
        terms[:, AMBIENT] += self.parts[:, paths.INTEGRAL] / n
        return PathTraced(color, self.samples, self.bad, self.first_bad, terms,
                          self.parts[:, paths.REFLECTED:paths.TRANSMITTED_PART + 1] / n[..., None],
                          self.parts[:, paths.INDIRECT] / n, variance, self.factors / n[..., None], normal,
                          self.albedo / hits, depth, self.hits / n[:, 0])

    def _trace_tile(self, s, first, size, lights):
        """Sample pass s of the sums' pixels first .. first + size - 1: one path each, to the
        end, in one compiled loop (``paths.trace_paths``)."""
        packed, geometry, aovs = self.packed, self.geometry, self.aovs
        tile = _Tile(size, packed.n_lights, aovs)
        rows = slice(first, first + size) if aovs else slice(0)
        vis = np.empty((size if self.shadows else 0, len(lights)))
        paths.trace_paths(self.offset + first, self.width, self.height, self.frame, packed.camera.orthographic,
                          packed.seed, s, self.max_depth, self.shadows, geometry.tables, self.direct_materials,
                          self.ambient, self.background,
                          lights, geometry.sample_bounds(lights), self.emitters, self.emitter_of, vis, tile.light,
                          tile.terms, tile.parts, self.factors[rows], self.normal[rows], self.albedo[rows],
                          self.depth[rows], self.hits[rows])
        self._add_tile(first, size, tile)

    def _add_tile(self, first, size, tile):
        """The finite paths' light (and AOVs) into the sums; the others counted and left out."""
        pixels = slice(first, first + size)
        light = tile.light
        bad = ~np.isfinite(light).all(axis=1)
        if bad.any():
            if self.first_bad < 0:
                self.first_bad = self.offset + first + int(np.argmax(bad))
            self.bad += int(bad.sum())
            light[bad] = 0.0
        self.sum[pixels] += light
        self.square[pixels] += light * light
        if self.aovs:
            tile.terms[bad], tile.parts[bad] = 0.0, 0.0
            self.terms[pixels] += tile.terms
            self.parts[pixels] += tile.parts


class _Tile:
    """The light of one tile's paths (one per pixel), and with AOVs their terms at the primary
    hits and their parts (paths.PARTS), before they join the sums."""

    def __init__(self, size, n_lights, aovs):
        count = size if aovs else 0
        self.light = np.zeros((size, 3))
        self.terms = np.zeros((count, term_count(n_lights), 3))
        self.parts = np.zeros((count, paths.PARTS, 3))
