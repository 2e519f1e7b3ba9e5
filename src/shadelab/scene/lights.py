"""The light sources of lecture 9.1: point, at infinity, focalized (spot), spherical and linear.

A light answers one question: what reaches a point p, and from where. ``model.incident`` gives the unit
vector L from p towards the light, the distance d, the distance attenuation
fatt = min(1, 1 / (c1 + c2 d + c3 d^2)) and the spot factor (Warn's model: (-L.D)^p inside the
cone, 0 outside), so the light arriving is E = IL * fatt * spot. Shadows are not the light's
business: a renderer multiplies in its own visibility factor.

An area light (sphere, line) is ``samples`` small point lights spread over its extent, each
carrying IL / samples (``sample_points`` places them; packing makes them light rows).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from .fields import EXPONENT, SceneError, integer, length, number, rgb, vector3

GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def _attenuation(value, name="attenuation"):
    att = vector3(value, name)
    if np.any(att < 0) or not np.any(att):
        raise SceneError("expected [c1, c2, c3], each at least 0 and not all 0", name)
    return att


class Light:
    """What every light kind shares; ``packed.light_rows`` turns one into the rows renderers read."""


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
        self.exponent = number(self.exponent, "exponent", 0.0, EXPONENT)
        self.intensity = rgb(self.intensity, "intensity")
        self.attenuation = _attenuation(self.attenuation)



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
        self.radius = length(self.radius, "radius", zero=True)
        self.intensity = rgb(self.intensity, "intensity")
        self.attenuation = _attenuation(self.attenuation)
        self.samples = _check_samples(self.samples)

    def sample_points(self, seed=0):
        """(samples, 3): the sample positions (``sphere_points``)."""
        return sphere_points(self.position, self.radius, self.samples, seed)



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
        """(samples, 3): the sample positions (``line_points``)."""
        return line_points(self.start, self.end, self.samples, seed)


def sphere_points(position, radius, count, seed=0):
    """(count, 3): points on the sphere of ``radius`` about ``position``, stratified in z and
    spread in azimuth (a Fibonacci lattice turned by ``seed``)."""
    rng = np.random.default_rng(seed)
    z = 1 - (2 * np.arange(count) + rng.random(count)) / count
    phi = np.arange(count) * GOLDEN_ANGLE + rng.random() * 2 * math.pi
    ring = np.sqrt(np.maximum(0.0, 1 - z * z))
    return position + radius * np.c_[ring * np.cos(phi), ring * np.sin(phi), z]


def line_points(start, end, count, seed=0):
    """(count, 3): one point jittered within each of ``count`` equal stretches of the segment
    from ``start`` to ``end``."""
    rng = np.random.default_rng(seed)
    t = (np.arange(count) + rng.random(count)) / count
    return start + t[:, None] * (end - start)



LIGHT_TYPES = {
    "point": PointLight,
    "directional": DirectionalLight,
    "spot": SpotLight,
    "sphere": SphereLight,
    "line": LineLight,
}
