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

The wavefront goes as the ray tracer's: one sample pass over a tile of pixels at a time, every
step one compiled call, one Embree query or a few NumPy operations over all its paths.
"""

from typing import NamedTuple

import numpy as np

from .. import packed as pk
from ..model import AMBIENT, FACTORS, albedo_arrays, shade, term_count
from ..packed import camera_frame
from ..progress import progress_bar
from . import paths
from . import rays as rk
from .geometry import Geometry, Surface, tile_size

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
        self.direct_materials = packed.materials.copy()
        self.direct_materials[:, pk.KI] = 0.0
        self.emitters, self.emitter_of = paths.emitter_table(packed)
        self.samples, self.bad, self.first_bad = 0, 0, -1
        pixels = end - self.offset
        self.sum, self.square = np.zeros((pixels, 3)), np.zeros((pixels, 3))
        if aovs:
            self.terms = np.zeros((pixels, term_count(packed.n_lights), 3))
            self.parts = np.zeros((pixels, paths.PARTS, 3))
            self.factors = np.zeros((pixels, packed.n_lights, FACTORS))
            self.normal, self.albedo = np.zeros((pixels, 3)), np.zeros((pixels, 3))
            self.depth, self.hits = np.zeros(pixels), np.zeros(pixels)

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
        """Sample pass s of the sums' pixels first .. first + size - 1: one path each, to the end."""
        packed, geometry, aovs, max_depth = self.packed, self.geometry, self.aovs, self.max_depth
        pixels = np.arange(first, first + size)
        keys, jitter = np.empty(size, np.uint64), np.empty((size, 2))
        paths.path_keys(packed.seed, s, pixels + self.offset, keys, jitter)
        origins, dirs = np.empty((size, 3)), np.empty((size, 3))
        rk.primary_rays(self.offset + first, self.width, self.height, jitter, self.frame, packed.camera.orthographic,
                        origins, dirs)
        tile = _Tile(size, packed.n_lights, aovs)
        path = np.arange(size)                      # each ray's path, in the tile
        throughput, pdfs = np.ones((size, 3)), np.zeros(size)
        Ia = np.asarray(packed.ambient, dtype=np.float64)
        emitters = len(self.emitters) > 0
        for vertex in range(max_depth + 2):
            last = vertex > max_depth
            hit = geometry.closest_hit(origins, dirs)
            surface = geometry.surfaces(_Rays(origins, dirs), hit)
            if not last and (len(lights) or (aovs and vertex == 0)):
                hits = np.flatnonzero(hit.prim >= 0)
                at = surface if hits.size == path.size else Surface(*(np.take(a, hits, axis=0) for a in surface))
                if aovs and vertex == 0:
                    self._primary(pixels[hits], at)
                if len(lights):
                    self._lights(tile, path[hits], hits, vertex, at, lights, throughput[hits], first)
            count = path.size
            lobes, shadow_t = np.empty(count, np.int8), np.empty(count)
            shadow_origins, shadow_dirs, shadow_light = np.empty((count, 3)), np.empty((count, 3)), np.empty((count, 3))
            paths.step(vertex, last, self.background if vertex == 0 else Ia, s, keys, path, hit.prim, hit.t,
                       surface.points, surface.normals, surface.views, surface.geometric,
                       surface.open_surface.view(np.uint8), surface.material_ids, packed.materials, self.emitters,
                       self.emitter_of, throughput, pdfs, origins, dirs, lobes, tile.light, shadow_origins,
                       shadow_dirs, shadow_t, shadow_light, tile.terms, tile.parts, tile.first_lobe,
                       tile.diffused.view(np.uint8))
            if emitters and not last:
                rows = np.flatnonzero(shadow_t > 0)
                if rows.size:
                    free = rows[~geometry.blocked(shadow_origins[rows], shadow_dirs[rows], shadow_t[rows])]
                    tile.add(path[free], shadow_light[free], vertex, free, integral=True)
            if last or (vertex == max_depth and not emitters and not Ia.any()):
                break                               # what lies beyond adds nothing
            keep = np.flatnonzero(lobes != paths.NONE)
            if keep.size == 0:
                break
            if keep.size < count:
                path, keys, throughput, pdfs = path[keep], keys[keep], throughput[keep], pdfs[keep]
                origins, dirs = origins[keep], dirs[keep]
                tile.keep(keep)
        self._add_tile(pixels, tile)

    def _lights(self, tile, path, rows, vertex, surface, lights, throughput, first):
        """The scene's lights at the paths' vertices (the rays ``rows`` of this step),
        shaded by the model, shadowed; the tile starts at pixel ``first``."""
        packed = self.packed
        vis = (self.geometry.visibility(surface.points, surface.normals, surface.geometric, lights)
               if self.shadows else None)
        primary = self.aovs and vertex == 0
        terms, factors = shade(surface.points, surface.normals, surface.views, surface.material_ids,
                               self.direct_materials, np.zeros(3), lights, packed.n_lights, vis=vis,
                               split=primary, factors=primary)
        if primary:
            tile.terms[path] += terms
            tile.add(path, throughput * terms.sum(axis=1), vertex, rows, slot=None)
            self.factors[first + path] += factors
        else:
            tile.add(path, throughput * terms[:, 0], vertex, rows)

    def _primary(self, pixels, surface):
        """The geometric AOVs of primary hits."""
        self.normal[pixels] += surface.normals
        self.depth[pixels] += self.packed.camera.depth(surface.points)
        self.albedo[pixels] += albedo_arrays(self.packed.materials, surface.material_ids)
        self.hits[pixels] += 1

    def _add_tile(self, pixels, tile):
        light = tile.light
        bad = ~np.isfinite(light).all(axis=1)
        if bad.any():
            if self.first_bad < 0:
                self.first_bad = self.offset + int(pixels[np.argmax(bad)])
            self.bad += int(bad.sum())
            light[bad] = 0.0
        self.sum[pixels] += light
        self.square[pixels] += light * light
        if self.aovs:
            tile.terms[bad], tile.parts[bad] = 0.0, 0.0
            self.terms[pixels] += tile.terms
            self.parts[pixels] += tile.parts


class _Rays(NamedTuple):
    origins: np.ndarray
    dirs: np.ndarray


class _Tile:
    """The light of one tile's paths (one per pixel), and with AOVs its terms at the primary
    hits and its parts (paths.PARTS); the lobe each ray's path left its primary hit by and
    whether it has taken a diffuse bounce travel with the rays (``keep`` follows them)."""

    def __init__(self, size, n_lights, aovs):
        self.aovs = aovs
        self.light = np.zeros((size, 3))
        count = size if aovs else 0
        self.terms = np.zeros((count, term_count(n_lights), 3))
        self.parts = np.zeros((count, paths.PARTS, 3))
        self.first_lobe, self.diffused = np.zeros(count, np.int8), np.zeros(count, bool)

    def keep(self, index):
        if self.aovs:
            self.first_lobe, self.diffused = self.first_lobe[index], self.diffused[index]

    def add(self, path, light, vertex, rows, slot=AMBIENT, integral=False):
        """Add light (n, 3) to the paths ``path`` (n,), the rays ``rows`` of this step. At
        the primary vertex it goes to term ``slot`` (None: the caller keeps the terms), later
        to the part of the lobe the path first took; ``integral``: it came by the integral."""
        self.light[path] += light
        if not self.aovs:
            return
        if vertex == 0:
            if slot is not None:
                self.terms[path, slot] += light
            if integral:
                self.parts[path, paths.INDIRECT] += light
            return
        paths.route(self.parts, path, np.ascontiguousarray(self.first_lobe[rows]),
                    np.ascontiguousarray(self.diffused[rows]).view(np.uint8), np.ascontiguousarray(light), integral)
