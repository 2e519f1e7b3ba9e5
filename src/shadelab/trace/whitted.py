"""Whitted's ray tracer: I = local(vis) + kr I(R) + kt I(T), over tiles of pixels and samples.

Each tile of pixels is one compiled loop (``tree.trace_tile``) in which every pixel's tree of
rays is traced to its end; Python loops over tiles and samples, never over rays or bounces.
Each sample of a pixel has its own draw of the area lights' points (``PackedScene.light_pass``).
"""

import math
from typing import NamedTuple

import numpy as np

from ..model import FACTORS, derivative_outputs, term_count
from ..packed import camera_frame
from ..progress import progress_bar
from . import tree
from .geometry import Geometry, tile_size


class Traced(NamedTuple):
    """A traced image, flattened to (H*W, ...) and averaged over the samples of each pixel.

    color (H*W, 3) float32. With AOVs, else None: terms (H*W, T, 3) the primary hits' model terms,
    secondary (H*W, 2, 3) what arrived along the mirror and the refracted branches, factors
    (H*W, J, FACTORS), normal (H*W, 3), depth (H*W,) (inf where no sample hit), coverage (H*W,)
    the fraction of samples that hit a surface; with ``derivs``, derivs (H*W, S, 3) the model's
    derivatives dI/dp at the primary hits (those ``model.shade`` names for the same ``derivs``).
    """

    color: np.ndarray
    terms: np.ndarray = None
    secondary: np.ndarray = None
    factors: np.ndarray = None
    normal: np.ndarray = None
    depth: np.ndarray = None
    coverage: np.ndarray = None
    derivs: np.ndarray = None


def trace_image(packed, width, height, *, samples=1, max_depth=5, shadows=True, background=(0.0, 0.0, 0.0),
                aovs=False, quiet=False, bailout=1.0 / 1024, span=None, derivs=False):
    """Ray trace ``packed`` (from ``pack(scene, renderer="raytrace")``), seen from
    packed.camera, into a Traced (see there) of height x width pixels.

    ``samples`` rays per pixel: 1 through the centre, more jittered in a stratified grid (seeded
    by packed.seed), sample s lit by the light rows of ``packed.light_pass(s)``. ``max_depth``
    bounces of reflection and refraction, a branch whose weight in its pixel falls below
    ``bailout`` not traced; ``shadows`` False treats every light as visible; ``background``
    (RGB) is what a ray leaving the scene sees. Samples are summed as they come: memory does
    not grow with their number. ``span`` (first, end): only those pixels (see ``trace_tiles``).
    ``derivs``, with ``aovs``: True or the names of the derivatives to compute at the primary
    hits (``model.deriv_names``).
    """
    steps = trace_tiles(packed, width, height, samples=samples, max_depth=max_depth, shadows=shadows,
                        background=background, aovs=aovs, bailout=bailout, span=span, derivs=derivs)
    first, end = span or (0, width * height)
    with progress_bar((end - first) * samples, "ray tracing", quiet=quiet) as bar:
        while True:
            try:
                bar.update(next(steps))
            except StopIteration as finished:
                return finished.value


def trace_tiles(packed, width, height, *, samples=1, max_depth=5, shadows=True, background=(0.0, 0.0, 0.0),
                aovs=False, bailout=1.0 / 1024, tile=None, pixel=None, span=None, derivs=False):
    """``trace_image``'s work as a generator: after each tile of at most ``tile`` rays (default
    as large as the lights allow) it yields the pixels the tile held, where its caller may do
    other work, or stop; it returns the Traced. With ``span`` (first, end) only the pixels
    first .. end - 1 (row * W + col) are traced, each as in the whole image (its rays those of
    the whole image's tiles, cut at the span, with the same jitter), and the Traced has their
    rows; ``pixel`` is the span of that one pixel."""
    geometry = Geometry(packed)
    frame = camera_frame(packed.camera, width, height)
    pixels = width * height
    start, end = (pixel, pixel + 1) if pixel is not None else span or (0, pixels)
    acc = _Accumulators(end - start, packed.n_lights, aovs, derivs)
    background = np.asarray(background, dtype=np.float64)
    ambient = np.asarray(packed.ambient, dtype=np.float64)
    grid = _strata(samples)
    tile = min(tile or pixels, tile_size(len(packed.lights)))
    for s in range(samples):
        lights = np.ascontiguousarray(packed.light_pass(s), dtype=np.float64)
        bounds = geometry.sample_bounds(lights)
        for whole in range(start - start % tile, end, tile):     # the first pixel of a tile of the whole image
            first, last = max(start, whole), min(end, whole + tile)
            jitter = (_jitter(grid, s, packed.seed, whole, last - whole)[first - whole:] if samples > 1
                      else np.zeros((0, 2)))
            rows = slice(first - start, last - start)
            vis = np.empty((last - first if shadows else 0, len(lights)))
            sums = tree.Tile(packed.materials, ambient, lights, bounds, vis, background, max_depth, shadows, bailout,
                             acc.color[rows], *acc.rows(rows))
            tree.trace_tile(first, width, height, jitter, frame, packed.camera.orthographic, geometry.tables, sums)
            yield last - first
    return acc.result(samples)


class _Accumulators:
    """Per-pixel sums over samples and bounces (see Traced)."""

    def __init__(self, pixels, n_lights, aovs, derivs=False):
        self.aovs = aovs
        self.derivs, self.deriv_rows = derivative_outputs(pixels if aovs else 0, n_lights, derivs if aovs else False)
        self.color = np.zeros((pixels, 3), np.float32)
        size = pixels if aovs else 0
        self.terms = np.zeros((size, term_count(n_lights), 3))
        self.secondary = np.zeros((size, 2, 3))
        if aovs:
            self.factors = np.zeros((pixels, n_lights, FACTORS))
            self.normal, self.depth, self.hits = np.zeros((pixels, 3)), np.zeros(pixels), np.zeros(pixels)

    def rows(self, rows):
        """The AOV sums of pixels ``rows`` (a slice), as ``tree.Tile`` takes them (empty without
        AOVs): terms, secondary, factors, normal, depth, hits, derivs and their rows."""
        derivs = self.derivs[rows] if len(self.derivs) else self.derivs
        if not self.aovs:
            return (self.terms, self.secondary, np.zeros((0, 0, FACTORS)), np.zeros((0, 3)), np.zeros(0), np.zeros(0),
                    derivs, self.deriv_rows)
        return (self.terms[rows], self.secondary[rows], self.factors[rows], self.normal[rows], self.depth[rows],
                self.hits[rows], derivs, self.deriv_rows)

    def result(self, samples):
        color = self.color
        if samples > 1:
            color /= samples
        if not self.aovs:
            return Traced(color)
        length = np.linalg.norm(self.normal, axis=1, keepdims=True)
        normal = np.divide(self.normal, length, out=np.zeros_like(self.normal), where=length > 0)
        depth = np.divide(self.depth, self.hits, out=np.full_like(self.depth, np.inf), where=self.hits > 0)
        return Traced(color, self.terms / samples, self.secondary / samples, self.factors / samples,
                      normal, depth, self.hits / samples, self.derivs / samples if len(self.derivs) else None)


def _strata(samples):
    """(columns, rows) of the sample grid in a pixel: the most nearly square factorization."""
    rows = max(r for r in range(1, int(math.isqrt(samples)) + 1) if samples % r == 0)
    return samples // rows, rows


def _jitter(grid, s, seed, first, count):
    """(count, 2): sample s of each pixel, uniform within its stratum of the pixel; the stream
    is seeded by (seed, s, first pixel), so a tile's offsets never depend on the others."""
    columns, rows = grid
    cell = np.array([s % columns, s // columns], dtype=np.float64)
    return (cell + np.random.default_rng([seed, s, first]).random((count, 2))) / (columns, rows)
