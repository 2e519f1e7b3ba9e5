"""Scene: what a user describes (render settings, camera, lights, materials, objects).

Renderers never see the objects, names or degrees of a Scene: ``packed.pack`` flattens it into
the PackedScene they read.
"""

from dataclasses import dataclass, field

import numpy as np

from .camera import Camera
from .fields import SceneError, boolean, choice, integer, length, number, rgb
from .lights import Light
from .objects import SceneObject

SHADING_MODES = ("flat", "gouraud", "phong")
GAMMAS = ("linear", "srgb")
RENDERERS = ("raster", "raytrace", "pathtrace", "radiosity")
TRACERS = ("raytrace", "pathtrace")     # the renderers that follow rays (spheres and planes exact)
MAX_DEPTH = 64        # bounces of reflection and refraction
MAX_SAMPLES = 1 << 16  # rays (paths) per pixel
MAX_SIZE = 16384       # pixels on a side of an image
MAX_HEMICUBE = 1024    # pixels on a side of the hemicube's top face
MAX_SEED = 2 ** 32 - 1  # the largest seed
MAX_SHOTS = 2 ** 31 - 1  # radiosity shots


@dataclass(kw_only=True)
class RenderSettings:
    """Image size, shading mode, background, output encoding, and the renderer.

    ``gamma = "linear"`` writes PNG value = clamp(I, 0, 1) * 255, the lecture's convention;
    ``"srgb"`` applies the sRGB transfer curve first.

    ``renderer = "raytrace"`` ray traces the scene instead of rasterizing it: ``max_depth``
    bounces of mirror reflection and refraction (0 = primary rays only), ``samples`` rays per
    pixel (1 = through the pixel centre; more are jittered within strata, seeded by ``seed``);
    a mirror or refracted ray whose weight in its pixel (the product of the kr and kt on its
    way) falls below ``adc_bailout`` is not traced, as POV-Ray's adc_bailout, so that a tree of
    kr + kt branches stays bounded (the image differs from the whole tree's by less than it).
    ``shadows`` switches shadow rays on or off in either renderer; left out, the ray tracer
    casts them and the rasterizer does not.

    ``renderer = "pathtrace"`` computes diffuse inter-reflection by Monte Carlo: ``samples``
    paths per pixel, light reaching the eye after at most ``max_depth`` + 1 reflections or
    refractions (``denoise = true`` passes its image through Intel Open Image Denoise, the
    ``denoise`` extra). ``renderer = "radiosity"`` solves it on patches (see
    RadiositySettings). In both, a surface emits radiance ki Od and Ia is the radiance of the
    environment.

    Scene file::

        [render]
        width = 640
        height = 480
        shading = "phong"
        background = [0, 0, 0]
        gamma = "linear"
        renderer = "raytrace"
        max_depth = 5
        adc_bailout = 0.0009765625
        samples = 1
        seed = 0
        shadows = true
        denoise = false
    """

    width: int = 640
    height: int = 480
    shading: str = "phong"
    background: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gamma: str = "linear"
    renderer: str = "raster"
    max_depth: int = 5
    adc_bailout: float = 1.0 / 1024
    samples: int = 1
    seed: int = 0
    shadows: bool | None = None
    denoise: bool = False

    def __post_init__(self):
        self.width = integer(self.width, "width", 1, MAX_SIZE)
        self.height = integer(self.height, "height", 1, MAX_SIZE)
        self.shading = choice(self.shading, "shading", SHADING_MODES)
        self.background = rgb(self.background, "background")
        self.gamma = choice(self.gamma, "gamma", GAMMAS)
        self.renderer = choice(self.renderer, "renderer", RENDERERS)
        self.max_depth = integer(self.max_depth, "max_depth", 0, MAX_DEPTH)
        self.adc_bailout = number(self.adc_bailout, "adc_bailout", 0.0, 1.0)
        self.samples = integer(self.samples, "samples", 1, MAX_SAMPLES)
        self.seed = integer(self.seed, "seed", 0, MAX_SEED)
        self.shadows = None if self.shadows is None else boolean(self.shadows, "shadows")
        self.denoise = boolean(self.denoise, "denoise")

    def casts_shadows(self, renderer=None):
        """Whether a render with ``renderer`` (default: this one) casts shadow rays:
        ``shadows``, or when that is left out, the renderer's default."""
        renderer = renderer or self.renderer
        return renderer != "raster" if self.shadows is None else self.shadows


@dataclass(kw_only=True)
class RadiositySettings:
    """Classical radiosity (``renderer = "radiosity"``): surfaces split into patches no larger
    than ``patch_size`` scene units on a side (None: 1/32 of the scene's bounding-box
    diagonal), form factors from hemicubes of ``hemicube`` x ``hemicube`` pixels on the top
    face, progressive refinement until the unshot power is below ``tolerance`` of the emitted
    (or, given ``max_shots``, after that many shots: the solution part of the way).

    Scene file::

        [radiosity]
        patch_size = 0.1
        hemicube = 128
        tolerance = 1e-3
        max_shots = 100
    """

    patch_size: float | None = None
    hemicube: int = 128
    tolerance: float = 1e-3
    max_shots: int | None = None

    def __post_init__(self):
        if self.patch_size is not None:
            self.patch_size = length(self.patch_size, "patch_size")
        self.hemicube = integer(self.hemicube, "hemicube", 8, MAX_HEMICUBE)
        self.tolerance = number(self.tolerance, "tolerance", 0.0, 1.0, low_open=True)
        if self.max_shots is not None:
            self.max_shots = integer(self.max_shots, "max_shots", 0, MAX_SHOTS)


@dataclass(kw_only=True)
class Scene:
    """A whole scene: render settings, camera, ambient light Ia, lights, named materials, objects.

    ``materials`` maps names to Material; an object names one (or holds one). An object with
    none uses its mesh file's own materials, else ``Material()``.
    """

    render: RenderSettings = field(default_factory=RenderSettings)
    radiosity: RadiositySettings = field(default_factory=RadiositySettings)
    camera: Camera = field(default_factory=Camera)
    ambient: np.ndarray = 0.0
    lights: list = field(default_factory=list)
    materials: dict = field(default_factory=dict)
    objects: list = field(default_factory=list)

    def __post_init__(self):
        self.ambient = rgb(self.ambient, "ambient.intensity")
        for index, light in enumerate(self.lights):
            if not isinstance(light, Light):
                raise SceneError(f"expected a light, got {light!r}", f"lights[{index}]")
        for index, obj in enumerate(self.objects):
            if not isinstance(obj, SceneObject):
                raise SceneError(f"expected a scene object, got {obj!r}", f"objects[{index}]")
            if isinstance(obj.material, str) and obj.material not in self.materials:
                known = ", ".join(f'"{m}"' for m in self.materials) or "none are defined"
                raise SceneError(f'unknown material "{obj.material}" (known: {known})',
                                 f"objects[{index}].material")
