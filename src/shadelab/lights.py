"""The light sources of lecture 9.1: point, at infinity, focalized (spot), spherical and linear.

A light answers one question: what reaches a point p, and from where. ``incident`` gives the unit
vector L from p towards the light, the distance d, the distance attenuation
fatt = min(1, 1 / (c1 + c2 d + c3 d^2)) and the spot factor (Warn's model: (-L.D)^p inside the
cone, 0 outside), so the light arriving is E = IL * fatt * spot. Shadows are not the light's
business: a renderer multiplies in its own visibility factor.

Packed, every light is one or more rows of ``LIGHT_COLUMNS`` floats. An area light (sphere,
line) is ``samples`` rows: small point lights spread over its extent, each carrying
IL / samples, so the rasterizer and the ray tracer see only point, directional and spot rows.
"""

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit, prange

from .errors import SceneError, integer, number, rgb, vector3
from .vec import unit

# Column layout of a packed light row.
KIND = 0
POS = 1            # position (3)
DIR = 4            # unit direction the light travels (3)
IL = 7             # intensity, RGB (3)
ATT = 10           # c1, c2, c3
COS_CUTOFF = 13    # cosine of the spot's half-angle
SPOT_EXP = 14      # spot exponent p
OWNER = 15         # index of the scene light this row belongs to
WEIGHT = 16        # 1 / (rows of that light)
LIGHT_COLUMNS = 17

POINT, DIRECTIONAL, SPOT = 0.0, 1.0, 2.0

GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


@njit(cache=True, inline="always")
def incident(lights, i, p):
    """What packed light row i of ``lights`` (K, LIGHT_COLUMNS) sends to point p (a 3-tuple,
    world space). (The table and an index, not a row view: a view per call would take a
    reference on the table, which parallel threads then fight over.)

    Returns (L, d, fatt, spot): L the unit 3-tuple from p towards the light, d the distance
    (inf for a directional light), fatt the distance attenuation, spot the spot factor.
    """
    if lights[i, KIND] == DIRECTIONAL:
        return (-lights[i, DIR], -lights[i, DIR + 1], -lights[i, DIR + 2]), math.inf, 1.0, 1.0
    lx, ly, lz = lights[i, POS] - p[0], lights[i, POS + 1] - p[1], lights[i, POS + 2] - p[2]
    d = math.sqrt(lx * lx + ly * ly + lz * lz)
    if d == 0.0:
        return (0.0, 0.0, 0.0), 0.0, 1.0, 1.0
    L = (lx / d, ly / d, lz / d)
    # lecture 9.2: fatt = min(1, 1 / (c1 + c2 d + c3 d^2))
    denominator = lights[i, ATT] + lights[i, ATT + 1] * d + lights[i, ATT + 2] * d * d
    fatt = 1.0 if denominator <= 1.0 else 1.0 / denominator
    spot = 1.0
    if lights[i, KIND] == SPOT:
        # Warn's spot: cos of the angle between the spot axis D and the ray towards p, -L.D
        cos_angle = -(L[0] * lights[i, DIR] + L[1] * lights[i, DIR + 1] + L[2] * lights[i, DIR + 2])
        spot = cos_angle ** lights[i, SPOT_EXP] if cos_angle >= lights[i, COS_CUTOFF] and cos_angle > 0.0 else 0.0
    return L, d, fatt, spot


@njit(cache=True, parallel=True)
def _incident_many(rows, points, L, d, fatt, spot):
    for k in prange(points.shape[0]):
        p = (points[k, 0], points[k, 1], points[k, 2])
        for s in range(rows.shape[0]):
            Ls, ds, fs, ss = incident(rows, s, p)
            L[s, k, 0], L[s, k, 1], L[s, k, 2] = Ls
            d[s, k], fatt[s, k], spot[s, k] = ds, fs, ss


def incident_arrays(rows, points):
    """Packed rows (S, LIGHT_COLUMNS), points (P, 3) -> L (S, P, 3), d, fatt, spot (S, P) each."""
    points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    shape = (len(rows), len(points))
    L, d, fatt, spot = np.zeros(shape + (3,)), np.zeros(shape), np.zeros(shape), np.zeros(shape)
    _incident_many(np.ascontiguousarray(rows, dtype=np.float64), points, L, d, fatt, spot)
    return L, d, fatt, spot


def _attenuation(value, name="attenuation"):
    att = vector3(value, name)
    if np.any(att < 0) or not np.any(att):
        raise SceneError("expected [c1, c2, c3], each at least 0 and not all 0", name)
    return att


def _row(kind, intensity, position=(0, 0, 0), direction=(0, 0, -1), attenuation=(1, 0, 0),
         cos_cutoff=-1.0, exponent=0.0):
    row = np.zeros(LIGHT_COLUMNS)
    row[KIND] = kind
    row[POS:POS + 3], row[DIR:DIR + 3] = position, direction
    row[IL:IL + 3], row[ATT:ATT + 3] = intensity, attenuation
    row[COS_CUTOFF], row[SPOT_EXP], row[WEIGHT] = cos_cutoff, exponent, 1.0
    return row


class Light:
    """What every light kind shares: ``rows`` packs it, ``incident`` asks what reaches points."""

    def rows(self, seed=0):
        """(S, LIGHT_COLUMNS) float64: this light as S packed rows (OWNER left 0)."""
        raise NotImplementedError

    def incident(self, points, seed=0):
        """What reaches each point: L (S, P, 3) unit vectors towards the light, E (S, P, 3) the
        RGB light arriving (IL * fatt * spot), d (S, P) the distances; S is 1 but for area lights.
        """
        rows = self.rows(seed)
        L, d, fatt, spot = incident_arrays(rows, points)
        E = (fatt * spot)[..., None] * rows[:, None, IL:IL + 3]
        return L, E, d


@dataclass(kw_only=True)
class PointLight(Light):
    """A point source at ``position`` radiating ``intensity`` (IL) equally in all directions.

    Scene file::

        [[lights]]
        type = "point"
        position = [2, 2, 2]
        intensity = 0.8
        attenuation = [1, 0, 0]
    """

    position: np.ndarray
    intensity: np.ndarray = 1.0
    attenuation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))

    def __post_init__(self):
        self.position = vector3(self.position, "position")
        self.intensity = rgb(self.intensity, "intensity")
        self.attenuation = _attenuation(self.attenuation)

    def rows(self, seed=0):
        return _row(POINT, self.intensity, self.position, attenuation=self.attenuation)[None]


@dataclass(kw_only=True)
class DirectionalLight(Light):
    """A light at infinity travelling along ``direction``: L = -direction everywhere, fatt = 1.

    Scene file::

        [[lights]]
        type = "directional"
        direction = [-1, -1, -1]
        intensity = 0.8
    """

    direction: np.ndarray
    intensity: np.ndarray = 1.0

    def __post_init__(self):
        self.direction = vector3(self.direction, "direction", nonzero=True)
        self.intensity = rgb(self.intensity, "intensity")

    def rows(self, seed=0):
        return _row(DIRECTIONAL, self.intensity, direction=unit(self.direction))[None]


@dataclass(kw_only=True)
class SpotLight(Light):
    """A focalized point source: spot = (-L.D)^exponent inside the cone of half-angle
    ``cutoff`` degrees about ``direction`` D, and 0 outside (Warn's model).

    Scene file::

        [[lights]]
        type = "spot"
        position = [0, 4, 0]
        direction = [0, -1, 0]
        cutoff = 30
        exponent = 10
    """

    position: np.ndarray
    direction: np.ndarray
    cutoff: float = 30.0
    exponent: float = 10.0
    intensity: np.ndarray = 1.0
    attenuation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))

    def __post_init__(self):
        self.position = vector3(self.position, "position")
        self.direction = vector3(self.direction, "direction", nonzero=True)
        self.cutoff = number(self.cutoff, "cutoff", 0.0, 90.0, low_open=True)
        self.exponent = number(self.exponent, "exponent", 0.0)
        self.intensity = rgb(self.intensity, "intensity")
        self.attenuation = _attenuation(self.attenuation)

    def rows(self, seed=0):
        return _row(SPOT, self.intensity, self.position, unit(self.direction), self.attenuation,
                    math.cos(math.radians(self.cutoff)), self.exponent)[None]


def _area_rows(light, seed):
    """An area light's packed rows: one point light per sample point, each carrying IL / samples."""
    rows = np.array([_row(POINT, light.intensity / light.samples, p, attenuation=light.attenuation)
                     for p in light.sample_points(seed)])
    rows[:, WEIGHT] = 1.0 / light.samples
    return rows


def _check_samples(value):
    return integer(value, "samples", 1, 4096)


@dataclass(kw_only=True)
class SphereLight(Light):
    """A spherical source of ``radius`` about ``position``: ``samples`` point lights spread evenly
    over its surface (a Fibonacci lattice turned by ``seed``), each carrying IL / samples.

    Scene file::

        [[lights]]
        type = "sphere"
        position = [2, 3, 2]
        radius = 0.3
        samples = 16
    """

    position: np.ndarray
    radius: float
    intensity: np.ndarray = 1.0
    attenuation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    samples: int = 16

    def __post_init__(self):
        self.position = vector3(self.position, "position")
        self.radius = number(self.radius, "radius", 0.0)
        self.intensity = rgb(self.intensity, "intensity")
        self.attenuation = _attenuation(self.attenuation)
        self.samples = _check_samples(self.samples)

    def sample_points(self, seed=0):
        """(samples, 3): the sample positions, stratified in z and spread in azimuth."""
        count = self.samples
        rng = np.random.default_rng(seed)
        z = 1 - (2 * np.arange(count) + rng.random(count)) / count
        phi = np.arange(count) * GOLDEN_ANGLE + rng.random() * 2 * math.pi
        ring = np.sqrt(np.maximum(0.0, 1 - z * z))
        return self.position + self.radius * np.c_[ring * np.cos(phi), ring * np.sin(phi), z]

    def rows(self, seed=0):
        return _area_rows(self, seed)


@dataclass(kw_only=True)
class LineLight(Light):
    """A linear source from ``start`` to ``end``: ``samples`` point lights, one jittered in each
    of ``samples`` equal stretches of the segment, each carrying IL / samples.

    Scene file::

        [[lights]]
        type = "line"
        start = [-1, 3, 0]
        end = [1, 3, 0]
        samples = 16
    """

    start: np.ndarray
    end: np.ndarray
    intensity: np.ndarray = 1.0
    attenuation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    samples: int = 16

    def __post_init__(self):
        self.start = vector3(self.start, "start")
        self.end = vector3(self.end, "end")
        if not np.any(self.end - self.start):
            raise SceneError("must differ from start (a line light needs a length)", "end")
        self.intensity = rgb(self.intensity, "intensity")
        self.attenuation = _attenuation(self.attenuation)
        self.samples = _check_samples(self.samples)

    def sample_points(self, seed=0):
        """(samples, 3): one point jittered within each equal stretch of the segment."""
        rng = np.random.default_rng(seed)
        t = (np.arange(self.samples) + rng.random(self.samples)) / self.samples
        return self.start + t[:, None] * (self.end - self.start)

    def rows(self, seed=0):
        return _area_rows(self, seed)


LIGHT_TYPES = {
    "point": PointLight,
    "directional": DirectionalLight,
    "spot": SpotLight,
    "sphere": SphereLight,
    "line": LineLight,
}
