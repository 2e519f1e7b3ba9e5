"""The lecture's figures as scenes, and ``write_figures``, which renders them with captions.

Every figure is rows of panels; a panel is a Scene and the captions printed under points of it
(the slide's parameters under each sphere). The three-sphere slides use the lecture's light:
Ia = 0.5, IL = 0.8 at (2, 2, 2), spheres of radius 0.5 at x = -1.2, 0, 1.2 seen from (0, 0, 6).
"""

import dataclasses
import functools
import math
import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import reflectance
from .image import Image, aov_picture, contact_sheet, save_image, to_pil
from .model import TERM, incident_arrays
from .packed import light_rows, pack, repack
from .rendering import render, visibility
from .scene.camera import Camera
from .scene.lights import DirectionalLight, LineLight, PointLight, SphereLight, SpotLight
from .scene.material import Material
from .scene.objects import Box, Plane, Sphere
from .scene.file import dump_scene
from .scene.scene import RadiositySettings, RenderSettings, Scene
from .process import set_threads

PANEL = (640, 300)
SPHERE_X = (-1.2, 0.0, 1.2)
LECTURE_LIGHT = dict(position=[2, 2, 2], intensity=0.8)


GEOMETRIC_AOVS = ("normal", "depth", "coverage", "clipped")     # pictures of geometry, not of light


@dataclass
class Panel:
    scene: Scene
    labels: list = field(default_factory=list)   # (world point, caption text)
    shading: str | None = None
    term: str | None = None                      # show this term of the model (an AOV) alone
    minus: Scene | None = None                   # show 0.5 + gain (image - the image of this scene)
    gain: float = 1.0
    picture: Callable | None = None              # show this drawing, (H, W, 3) float, instead of the scene

    def image(self, packed=None, buffer=None, renders=None):
        """The panel's picture: its scene rendered, or the term it shows, or its difference;
        ``packed`` and ``buffer`` as for ``render``; ``renders`` (a Renders) shares the
        images of scenes that several panels show."""
        if self.picture is not None:
            return Image(self.picture(), "linear")
        renders = renders or Renders()
        if self.minus is not None:
            difference = renders.image(self.scene, packed=packed) - renders.image(self.minus)
            return Image(0.5 + self.gain * difference, "linear")
        if self.term is None:
            return renders.image(self.scene, shading=self.shading, packed=packed, buffer=buffer)
        terms = renders.terms(self.scene, shading=self.shading, packed=packed, buffer=buffer)
        picture = aov_picture(terms[self.term], self.term)
        return picture if self.term in GEOMETRIC_AOVS else Image(picture, self.scene.render.gamma)


class Renders:
    """Each scene's image rendered once, however many panels (of however many figures) show
    it or its terms, the scene known by its file's text; safe to share between threads (a
    second asker waits for the first one's render). ``with_terms``: the panels that show a
    term, whose scenes are rendered with their AOVs the first time, for every panel of them."""

    def __init__(self, with_terms=()):
        self._images, self._lock = {}, threading.Lock()
        self._with_terms = {_render_key(panel.scene, panel.shading) for panel in with_terms}

    def image(self, scene, shading=None, **options):
        return self._rendered(scene, shading, options)["image"]

    def terms(self, scene, shading=None, **options):
        """The AOVs of ``scene`` (its terms, as ``render(..., aovs=True)`` gives them)."""
        return self._rendered(scene, shading, options, terms=True)["terms"]

    def _rendered(self, scene, shading, options, terms=False):
        key = _render_key(scene, shading)
        with self._lock:
            entry = self._images.setdefault(key, {"lock": threading.Lock()})
        with entry["lock"]:
            if "terms" not in entry and (terms or key in self._with_terms):
                entry["image"], entry["terms"] = render(scene, shading=shading, aovs=True, progress=False,
                                                        **options)
            elif "image" not in entry:
                entry["image"] = render(scene, shading=shading, progress=False, **options)
        return entry


def _render_key(scene, shading):
    return dump_scene(scene), shading


@dataclass
class Figure:
    """A figure: its title (the slide's caption), rows of Panels, and the fields its panels
    vary, as the explorer names them (``materials.left.n``; ``view`` for a term shown alone):
    the controls a lesson of it (``explore/lessons.py``) points to."""

    title: str
    rows: list
    varies: tuple = ()


def _each(key, names=("left", "center", "right")):
    """The fields ``key`` of the three spheres' materials."""
    return tuple(f"materials.{name}.{key}" for name in names)


def _three_spheres(materials, Ia, lights, captions, shading="phong", subdivisions=5):
    names = ("left", "center", "right")
    spheres = [Sphere(center=[x, 0, 0], radius=0.5, material=name, subdivisions=subdivisions)
               for x, name in zip(SPHERE_X, names)]
    scene = Scene(render=RenderSettings(width=PANEL[0], height=PANEL[1], shading=shading),
                  camera=Camera(position=[0, 0, 6], fov=20), ambient=Ia, lights=lights,
                  materials=dict(zip(names, materials)), objects=spheres)
    return Panel(scene, [([x, -0.5, 0], text) for x, text in zip(SPHERE_X, captions)])


def _single(scene_objects, lights, caption, Ia=0.2, camera=None, shading="phong"):
    scene = Scene(render=RenderSettings(width=300, height=300, shading=shading),
                  camera=camera or Camera(position=[0, 0, 4], fov=25), ambient=Ia, lights=lights,
                  objects=scene_objects)
    return Panel(scene, [(None, caption)])


def slide08_ambient():
    kas = (0.4, 0.8, 0.6)
    materials = [Material(ka=ka, kd=0, ks=0) for ka in kas]
    return Figure("Slide 8: ambient light only, I = Ia ka (Ia = 1)",
                  [[_three_spheres(materials, 1.0, [], [f"ka = {ka}" for ka in kas])]], _each("ka"))


def slide11_diffuse():
    rows = []
    for pairs in (((0.4, 0.4), (0.8, 0.4), (0.6, 0.4)), ((0.4, 0.4), (0.4, 0.8), (0.4, 0.6))):
        materials = [Material(ka=ka, kd=kd, ks=0) for ka, kd in pairs]
        rows.append([_three_spheres(materials, 0.5, [PointLight(**LECTURE_LIGHT)],
                                    [f"ka = {ka}, kd = {kd}" for ka, kd in pairs])])
    return Figure("Slide 11: ambient + Lambert diffuse, I = Ia ka + IL kd (N.L)  "
                  "(Ia = 0.5, IL = 0.8 at (2, 2, 2))", rows, _each("ka") + _each("kd"))


def slide14_specular():
    rows = []
    for triples in (((0.4, 0.8, 20), (0.4, 0.8, 5), (0.4, 0.8, 40)), ((0.4, 0.4, 5), (0.4, 0.8, 5), (0.4, 0.6, 5))):
        materials = [Material(ka=ka, kd=0.4, ks=ks, n=n) for ka, ks, n in triples]
        rows.append([_three_spheres(materials, 0.5, [PointLight(**LECTURE_LIGHT)],
                                    [f"ka = {ka}, ks = {ks}, n = {n}" for ka, ks, n in triples])])
    return Figure("Slide 14: Phong specular, I = Ia ka + IL (kd (N.L) + ks (R.V)^n)  "
                  "(Ia = 0.5, IL = 0.8 at (2, 2, 2); kd = 0.4, which the slide leaves open)", rows,
                  _each("n") + _each("ks"))


# --- the reflection itself (reflectance): drawings, each beside the lit ball it opens as --------

REFLECTANCE_PANEL = (420, 270)
SLIDE14 = dict(kd=0.4, ks=0.8)          # slide 14's first row


def _reflection_panel(material, theta_l, caption, draw, size=REFLECTANCE_PANEL):
    """A panel showing ``draw(material, theta_l, size)``; its scene (the lesson's) is the material
    on a ball lit by IL = 1 from theta_l (radians) off the view axis, to the right."""
    L = [math.sin(theta_l), 0.0, math.cos(theta_l)]
    scene = Scene(render=RenderSettings(width=size[0], height=size[1]), camera=Camera(position=[0, 0, 4], fov=30),
                  ambient=0.0, lights=[DirectionalLight(direction=[-c for c in L], intensity=1.0)],
                  materials={"ball": material}, objects=[Sphere(center=[0, 0, 0], radius=0.8, material="ball",
                                                                subdivisions=5)])
    return Panel(scene, [(None, caption)], picture=functools.partial(draw, material, theta_l, size))


def _polar(models):
    def draw(material, theta_l, size):
        return reflectance.polar_image(material, theta_l, models, size)
    return draw


def reflectance_lobes():
    theta_l = math.radians(45)
    rows = [[_reflection_panel(Material(**SLIDE14, n=n), theta_l, f"n = {n}, {caption}", _polar((model,)))
             for n in (1, 10, 100)] for model, caption in (("phong", "the lecture"), ("phong_energy", "normalized"))]
    rows.append([_reflection_panel(Material(**SLIDE14, n=n), theta_l, f"n = {n}, the lecture's lobe in 3D", _lobe)
                 for n in (1, 10, 100)])
    return Figure("Reflectance: the Phong lobe in the plane of incidence, I / IL = kd (N.L) + ks (R.V)^n against the "
                  "view angle, light at 45 degrees (kd = 0.4, ks = 0.8); below, energy-normalized (kd / pi, "
                  "ks (n + 2) / (2 pi)): the narrower lobe grows taller; last, the lecture's lobe over the whole "
                  "hemisphere, rendered by the rasterizer", rows, ("materials.ball.n",))


def _lobe(material, theta_l, size):
    return np.asarray(reflectance.lobe_image(material, theta_l, size=size))


def reflectance_grazing():
    theta_l = math.radians(80)
    panels = [_reflection_panel(Material(**SLIDE14, n=n), theta_l, f"n = {n}, light at 80 degrees",
                                _polar(("phong", "blinn"))) for n in (10, 100)]
    return Figure("Reflectance: Phong's (R.V)^n against Blinn's (N.H)^n at grazing light; in the plane of incidence "
                  "the angle from N to H is half the angle from R to V, so Blinn's lobe is wider for the same n",
                  [panels], ("materials.ball.n",))


def _albedo(material, theta_l, size):
    return reflectance.albedo_image(material, size=size)


def reflectance_albedo():
    panels = [_reflection_panel(Material(**SLIDE14, n=n), 0.0, f"n = {n}", _albedo) for n in (1, 10, 100)]
    return Figure("Reflectance: the albedo, the part of the light from theta_i that leaves in any direction, "
                  "diffuse and specular; the lecture's highlight returns ks 2 pi / (n + 2) at normal incidence, "
                  "the normalized one ks", [panels], ("materials.ball.n",))


def _furnace(material, theta_l, size):
    return reflectance.furnace_image(material, size=size)


def white_furnace():
    panels = [_reflection_panel(Material(kd=kd, ks=ks, n=20), 0.0, f"kd = {kd}, ks = {ks}", _furnace)
              for kd, ks in ((0.0, 1.0), (0.4, 0.6))]
    return Figure('Reflectance: the white furnace, the light a surface sends along N when lit by IL = 1 from '
                  'every direction, against n, for normalization = "none" (the lecture) and "energy"',
                  [panels], ("materials.ball.kd", "materials.ball.ks"))


def section93_colour():
    colours = ([1, 0.2, 0.2], [0.2, 1, 0.2], [0.2, 0.2, 1])
    names = ("red", "green", "blue")
    rows = []
    for light_colour, light_name in (([1, 1, 1], "white"), ([1, 1, 0], "yellow"), ([0.3, 0.6, 1], "sky blue")):
        materials = [Material(color=c, ka=0.3, kd=0.6, ks=0.5, n=30) for c in colours]
        light = PointLight(position=[2, 2, 2], intensity=light_colour)
        rows.append([_three_spheres(materials, np.multiply(0.3, light_colour), [light],
                                    [f"Od = {n} {c}\nIL = {light_name} {light_colour}" for n, c in zip(names, colours)])])
    return Figure("Section 9.3: light and surface colours, I = IL Od channel by channel "
                  "(Ia = 0.3 IL; ka = 0.3, kd = 0.6, ks = 0.5, n = 30)", rows,
                  ("lights[0].intensity", *_each("color"), "ambient.intensity"))


def section94_lights():
    lights = [PointLight(position=[-3, 2, 3], intensity=[0.9, 0.2, 0.2]),
              DirectionalLight(direction=[0, -1, -0.6], intensity=[0.2, 0.8, 0.2]),
              SpotLight(position=[3, 1, 4], direction=[-3, -1, -4], cutoff=15, exponent=20, intensity=[0.3, 0.4, 1.0])]
    names = ("red point light at (-3, 2, 3)", "green directional light along (0, -1, -0.6)",
             "blue spot at (3, 1, 4), cutoff 15, p = 20")
    material = Material(ka=0.2, kd=0.7, ks=0.6, n=40)
    rows = [[_three_spheres([material] * 3, 0.1, [light], ["", name, ""]) for light, name in zip(lights, names)],
            [_three_spheres([material] * 3, 0.1, lights, ["", "all three lights: the sum of the panels above", ""])]]
    return Figure("Section 9.4: several lights, I = Ia ka + sum over lights of fatt IL (kd (N.L) + ks (R.V)^n)", rows,
                  ("lights[0].type", "lights[0].intensity"))


def section95_shading():
    material = Material(color=[0.9, 0.75, 0.3], ka=0.2, kd=0.6, ks=0.9, n=60)
    light = [PointLight(position=[1.5, 2.5, 4], intensity=1.0)]
    sphere = [Sphere(radius=1, subdivisions=1, material=material)]
    camera = Camera(position=[0, 0, 4.2], fov=35)
    panels = [_single(sphere, light, f"{mode}", Ia=0.3, camera=camera, shading=mode)
              for mode in ("flat", "gouraud", "phong")]
    for panel, text in zip(panels, ("flat: the model once per triangle, at its centroid",
                                    "Gouraud: at the corners, intensities interpolated",
                                    "Phong: normals interpolated, the model at every pixel")):
        panel.labels = [(None, text)]
    return Figure("Section 9.5: one 80-triangle sphere shaded flat, Gouraud and Phong "
                  "(Gouraud misses the highlight inside large triangles and shows Mach bands)", [panels],
                  ("render.shading", "objects[0].subdivisions"))


def attenuation():
    material = Material(ka=0.1, kd=0.8, ks=0.4, n=30)
    direction = np.array([2.0, 2.0, 3.0]) / np.linalg.norm([2.0, 2.0, 3.0])
    rows = []
    for cs, distances in ((((1, 0, 0), (1, 0.25, 0), (1, 0.5, 0), (1, 0, 0.1), (1, 0, 0.3)), (4.0,) * 5),
                          (((1, 0, 0.1),) * 5, (1.5, 2.5, 4.0, 6.0, 9.0))):
        row = []
        for c, distance in zip(cs, distances):
            light = PointLight(position=distance * direction, intensity=1.0, attenuation=c)
            nearest = 0.8 * direction                   # the sphere point facing the light
            _, d, fatt, _ = incident_arrays(light_rows(light), nearest[None])
            d, fatt = d[0, 0], fatt[0, 0]
            row.append(_single([Sphere(radius=0.8, material=material)], [light],
                               f"c1, c2, c3 = {c[0]}, {c[1]}, {c[2]}\nfatt = {fatt:.2f} at d = {d:.2f}", Ia=0.2))
        rows.append(row)
    return Figure("Distance attenuation: fatt = min(1, 1 / (c1 + c2 d + c3 d^2)); first row varies c2 and c3, "
                  "second row the light's distance d (to the nearest point of the sphere)", rows,
                  ("lights[0].attenuation", "lights[0].position"))


def spot():
    material = Material(color=[0.9, 0.9, 0.9], ka=0.1, kd=0.8, ks=0.3, n=20)
    camera = Camera(position=[0, 3, 5.5], look_at=[0, 0, 0], fov=35)
    objects = [Sphere(center=[0, 0.5, 0], radius=0.5, material=material), Plane(size=8, material=material)]
    rows = []
    for values, label in ((((15, 5), (25, 5), (35, 5), (50, 5)), "cutoff"), (((40, 0), (40, 5), (40, 30), (40, 120)), "exponent")):
        row = []
        for cutoff, exponent in values:
            light = SpotLight(position=[0, 4, 0], direction=[0, -1, 0], cutoff=cutoff, exponent=exponent, intensity=1.2)
            row.append(_single(objects, [light], f"cutoff = {cutoff} deg, p = {exponent}", Ia=0.15, camera=camera))
        rows.append(row)
    return Figure("Spot light (Warn): spot = (-L.D)^p inside the cone of half-angle cutoff, 0 outside; "
                  "first row varies the cutoff, second the exponent", rows, ("lights[0].cutoff", "lights[0].exponent"))


def terms():
    materials = [Material(ka=0.4, kd=0.4, ks=0.8, n=n) for n in (20, 5, 40)]
    captions = [f"n = {n}" for n in (20, 5, 40)]
    rows = []
    shown = [(name, f"{name}: {TERM[name].notation}") for name in ("ambient", "diffuse", "specular")]
    for term, text in shown + [(None, "the sum I, as displayed"),
                               ("clipped", "clipped: where I > 1 before the PNG clamps it")]:
        panel = _three_spheres(materials, 0.5, [PointLight(**LECTURE_LIGHT)],
                               [captions[0], f"{captions[1]}\n{text}", captions[2]])
        panel.term = term
        rows.append([panel])
    return Figure("Each term of the equation on its own: I = Ia ka Od + fatt IL (kd Od (N.L) + ks Os (R.V)^n), "
                  "slide 14's first row (ka = 0.4, kd = 0.4, ks = 0.8)", rows, ("view",))


# --- shadows and inter-reflection (ray traced) ------------------------------------------------

TRACE_PANEL = (560, 315)
FLOOR_Y = -0.5


def _floor_scene(materials, lights, renderer="raytrace", shadows=None, floor=None, samples=1, extra=()):
    """The lecture's three spheres (``materials``) resting on a floor, seen from above the front."""
    spheres = [Sphere(center=[x, 0, 0], radius=0.5, material=m, subdivisions=5) for x, m in zip(SPHERE_X, materials)]
    floor = floor or [Plane(point=[0, FLOOR_Y, 0], size=14, material=Material(color=[0.85, 0.85, 0.8], ka=0.4, kd=0.6, ks=0))]
    return Scene(render=RenderSettings(width=TRACE_PANEL[0], height=TRACE_PANEL[1], renderer=renderer, shadows=shadows,
                                       samples=samples, background=[0.05, 0.07, 0.12]),
                 camera=Camera(position=[0, 1.4, 6], look_at=[0, -0.1, 0], fov=30), ambient=0.3,
                 lights=lights, objects=spheres + floor + list(extra))


def _matte(color):
    return Material(color=color, ka=0.4, kd=0.6, ks=0.5, n=30)


SPHERE_COLOURS = ([0.9, 0.3, 0.25], [0.9, 0.85, 0.3], [0.25, 0.45, 0.9])


def _beside_raster(materials, lights, caption, floor=None, samples=1):
    """A row: the scene rasterized without shadows, and ray traced."""
    return [Panel(_floor_scene(materials, lights, "raster", False, floor), [(None, "rasterized, no shadows")]),
            Panel(_floor_scene(materials, lights, "raytrace", True, floor, samples), [(None, caption)])]


def shadows_hard():
    materials = [_matte(c) for c in SPHERE_COLOURS]
    return Figure("Hard shadows: a shadow ray from every visible point to the point light (IL = 0.8 at (2, 2, 2), "
                  "Ia = 0.3); where it is blocked, only Ia ka Od remains",
                  [_beside_raster(materials, [PointLight(**LECTURE_LIGHT)], "ray traced: hard shadows")],
                  ("render.renderer", "render.shadows"))


AREA_SAMPLES = 16       # point lights per area light, drawn anew for each ray of a pixel
RAYS_PER_PIXEL = 4


def shadows_soft():
    materials = [_matte(c) for c in SPHERE_COLOURS]
    sphere = SphereLight(position=[2, 2, 2], radius=0.5, intensity=0.8, samples=AREA_SAMPLES)
    line = LineLight(start=[0, 2.2, 2], end=[4, 1.8, 2], intensity=0.8, samples=AREA_SAMPLES)
    row = [Panel(_floor_scene(materials, [PointLight(**LECTURE_LIGHT)]), [(None, "point light: hard shadows")]),
           Panel(_floor_scene(materials, [sphere], samples=RAYS_PER_PIXEL), [(None, "spherical light, radius 0.5")]),
           Panel(_floor_scene(materials, [line], samples=RAYS_PER_PIXEL),
                 [(None, "linear light, (0, 2.2, 2) to (4, 1.8, 2)")])]
    return Figure(f"Soft shadows: an area light is {AREA_SAMPLES} point lights over its extent, each "
                  f"IL / {AREA_SAMPLES} with its own shadow ray, drawn anew for each of the {RAYS_PER_PIXEL} rays "
                  f"per pixel ({AREA_SAMPLES * RAYS_PER_PIXEL} points per pixel); the penumbra is where only some "
                  "of them are blocked", [row], ("lights[0].type", "lights[0].radius", "render.samples"))


def mirror():
    materials = [_matte(SPHERE_COLOURS[0]), Material(color=0.9, ka=0.05, kd=0.1, ks=0.8, n=80, kr=0.8),
                 _matte(SPHERE_COLOURS[2])]
    return Figure("Inter-reflection: the middle sphere is a mirror (kr = 0.8), I = local + kr I(R) with "
                  "R = 2 (N.V) N - V, traced up to 5 bounces",
                  [_beside_raster(materials, [PointLight(**LECTURE_LIGHT)], "ray traced: reflection and shadows")],
                  ("render.renderer", "materials.object1.kr"))


def _checker_floor(tiles=8, size=1.5):
    light, dark = (Material(color=c, ka=0.4, kd=0.6, ks=0) for c in ([0.9, 0.9, 0.85], [0.2, 0.25, 0.35]))
    offset = (tiles - 1) / 2
    return [Plane(point=[(i - offset) * size, FLOOR_Y, (j - offset) * size], size=size,
                  material=light if (i + j) % 2 else dark) for i in range(tiles) for j in range(tiles)]


def glass():
    materials = [_matte(SPHERE_COLOURS[0]), Material(color=1, ka=0.0, kd=0.05, ks=0.8, n=100, kr=0.1, kt=0.85, ior=1.5),
                 _matte(SPHERE_COLOURS[2])]
    return Figure("Refraction: the middle sphere is glass (kt = 0.85, ior = 1.5, kr = 0.1); the floor seen "
                  "through it is bent by Snell's law and turned upside down, and its shadow is lighter (kt per surface)",
                  [_beside_raster(materials, [PointLight(**LECTURE_LIGHT)], "ray traced: refraction",
                                  floor=_checker_floor())],
                  ("render.renderer", "materials.object1.kt", "materials.object1.ior"))




def panel_captions(panel):
    """[(x_pixel, text)] for a panel: each caption under its point, or centred."""
    settings = panel.scene.render
    captions = []
    for point, text in panel.labels:
        if point is None:
            captions.append((settings.width / 2, text))
        else:
            pixels, _ = panel.scene.camera.project(np.array([point], float), settings.width, settings.height)
            captions.append((float(pixels[0, 0]), text))
    return captions


CORNELL_PANEL = (240, 240)
CORNELL_LE, CORNELL_OPENING = 15.0, 0.5     # the ceiling light's radiance ki Od and side
PATHS = 256                                 # paths per pixel of a converged path-traced panel
RADIOSITY = RadiositySettings(patch_size=0.125, hemicube=96)


def _cornell_box(renderer, samples=PATHS, Ia=0.0, radiosity=RADIOSITY):
    """The Cornell box: a white room 2 x 2 x 2, red wall left, green right, two white blocks,
    lit by an emissive quad of radiance CORNELL_LE set into the ceiling. For the local model
    (``Ia`` > 0: the lecture's ambient term, ka = kd), the quad keeps its intrinsic glow and a
    spot light at its centre stands in for the light it sends: a Lambertian quad of radiance
    Le and area A sends Le A cos(theta) / d^2, which is a spot of IL = Le A / pi, exponent 1,
    cutoff 90 with fatt = 1 / d^2 (and kd Od / pi the diffuse BRDF)."""
    half, opening = 1.0, CORNELL_OPENING / 2
    strip = half - opening

    def matte(color, kd):
        return Material(color=color, ka=kd if Ia else 0.0, kd=kd, ks=0)

    materials = {"white": matte(1, 0.75), "red": matte([0.63, 0.065, 0.05], 1.0),
                 "green": matte([0.14, 0.45, 0.091], 1.0),
                 "light": Material(color=1, ki=CORNELL_LE, ka=0, kd=0, ks=0)}
    down = [0, -1, 0]
    objects = [Plane(point=[0, 0, 0], size=2, material="white"),
               Plane(point=[0, 2, -(opening + strip / 2)], normal=down, size=[2, strip], material="white"),
               Plane(point=[0, 2, opening + strip / 2], normal=down, size=[2, strip], material="white"),
               Plane(point=[-(opening + strip / 2), 2, 0], normal=down, size=[strip, 2 * opening], material="white"),
               Plane(point=[opening + strip / 2, 2, 0], normal=down, size=[strip, 2 * opening], material="white"),
               Plane(point=[0, 1, -1], normal=[0, 0, 1], size=2, material="white"),
               Plane(point=[-1, 1, 0], normal=[1, 0, 0], size=2, material="red"),
               Plane(point=[1, 1, 0], normal=[-1, 0, 0], size=2, material="green"),
               Plane(point=[0, 2, 0], normal=down, size=CORNELL_OPENING, material="light"),
               Box(center=[-0.33, 0.6, -0.3], size=[0.6, 1.2, 0.6], rotate=[0, 17, 0], material="white"),
               Box(center=[0.35, 0.3, 0.3], size=[0.6, 0.6, 0.6], rotate=[0, -17, 0], material="white")]
    lights = []
    if Ia:
        lights = [SpotLight(position=[0, 1.999, 0], direction=down, cutoff=90, exponent=1, attenuation=[0, 0, 1],
                            intensity=CORNELL_LE * CORNELL_OPENING ** 2 / np.pi)]
    return Scene(render=RenderSettings(width=CORNELL_PANEL[0], height=CORNELL_PANEL[1], renderer=renderer,
                                       samples=samples, max_depth=5, gamma="srgb", shading="gouraud"),
                 radiosity=radiosity, camera=Camera(position=[0, 1, 3.9], look_at=[0, 1, 0], fov=38), ambient=Ia,
                 lights=lights, materials=materials, objects=objects)


CORNELL_IA = 0.15     # the local model's ambient intensity in the Cornell box


def cornell_box():
    local, radiosity, traced = (_cornell_box("raytrace", 4, Ia=CORNELL_IA), _cornell_box("radiosity"),
                                _cornell_box("pathtrace"))
    return Figure("The Cornell box, lit by the quad in its ceiling: the lecture's local model (a spot light "
                  f"for the quad, and Ia ka Od with Ia = {CORNELL_IA} for all the light it sends around the room), "
                  "radiosity and path tracing, which compute that light: red and green bleed onto the blocks, "
                  "the ceiling is lit, the corners darken",
                  [[Panel(local, [(None, f"local model: Ia ka Od, Ia = {CORNELL_IA}")]),
                    Panel(radiosity, [(None, "radiosity (hemicube form factors)")]),
                    Panel(traced, [(None, f"path traced, {PATHS} paths per pixel")]),
                    Panel(traced, [(None, "(path traced - local) x 3, grey: equal")], minus=local, gain=3.0)]],
                  ("render.renderer", "ambient.intensity"))


def ambient_term():
    scene = _ambient_scene("pathtrace")
    return Figure("What the ambient term stands for: the same environment of radiance Ia = 0.3, as the "
                  "lecture's constant Ia ka Od (ka = kd) and as the light that arrives by the integral: it darkens "
                  "where the environment is hidden (under the spheres, in the corner) and carries the wall's red",
                  [[Panel(_ambient_scene("raytrace"), [(None, "Ia ka Od: the same everywhere")]),
                    Panel(scene, [(None, "path traced")]),
                    Panel(scene, [(None, "what came by the integral (ambient AOV)")], term="ambient")]],
                  ("render.renderer", "view"))


def _ambient_scene(renderer):
    materials = {"floor": Material(color=[0.8, 0.78, 0.72], ka=0.8, kd=0.8, ks=0),
                 "red": Material(color=[0.8, 0.1, 0.08], ka=0.9, kd=0.9, ks=0),
                 "white": Material(color=1, ka=0.8, kd=0.8, ks=0),
                 "blue": Material(color=[0.15, 0.3, 0.85], ka=0.8, kd=0.8, ks=0),
                 "yellow": Material(color=[0.9, 0.75, 0.2], ka=0.8, kd=0.8, ks=0)}
    objects = [Plane(point=[0, 0, 0], size=8, material="floor"),
               Plane(point=[-1.8, 1, -0.5], normal=[1, 0, 0], size=[4, 2], material="red"),
               Sphere(center=[-1.15, 0.5, 0], radius=0.5, material="white"),
               Sphere(center=[0.4, 0.4, 0.6], radius=0.4, material="blue"),
               Sphere(center=[1.3, 0.35, -0.4], radius=0.35, material="yellow"),
               Box(center=[0.2, 0.45, -0.9], size=[0.9, 0.9, 0.9], rotate=[0, 30, 0], material="white")]
    return Scene(render=RenderSettings(width=280, height=210, renderer=renderer, samples=PATHS if renderer ==
                                       "pathtrace" else 4, max_depth=5, background=[0.3, 0.3, 0.3], gamma="srgb"),
                 camera=Camera(position=[0, 1.6, 5.5], look_at=[0, 0.5, 0], fov=35), ambient=0.3,
                 lights=[PointLight(position=[1.5, 3.5, 2], intensity=14, attenuation=[0, 0, 1])],
                 materials=materials, objects=objects)


def radiosity_shots():
    shots = (1, 10, 100, None)
    return Figure("Radiosity by progressive refinement: each shot sends the unshot light of the patch that holds "
                  "the most to all the patches it sees (the form factors): first the quad's 32 patches, then the "
                  "walls they lit, until what is left unshot is below a thousandth of the light emitted",
                  [[Panel(_cornell_box("radiosity", radiosity=dataclasses.replace(RADIOSITY, max_shots=n)),
                          [(None, f"{n} shot{'s' if n > 1 else ''}" if n else "converged")]) for n in shots]],
                  ("radiosity.max_shots",))


def path_samples():
    counts = (1, 16, PATHS)
    return Figure("Path tracing converges as 1 / sqrt(paths): the same Cornell box with 1, 16 and "
                  f"{PATHS} random paths per pixel (next-event estimation and cosine-weighted bounces, "
                  "weighted against each other by the power heuristic)",
                  [[Panel(_cornell_box("pathtrace", n), [(None, f"{n} path{'s' if n > 1 else ''} per pixel")])
                    for n in counts]], ("render.samples",))


FIGURES = {
    "slide08_ambient": slide08_ambient,
    "slide11_diffuse": slide11_diffuse,
    "slide14_specular": slide14_specular,
    "reflectance_lobes": reflectance_lobes,
    "reflectance_grazing": reflectance_grazing,
    "reflectance_albedo": reflectance_albedo,
    "white_furnace": white_furnace,
    "section93_colour": section93_colour,
    "section94_lights": section94_lights,
    "section95_shading": section95_shading,
    "attenuation": attenuation,
    "spot": spot,
    "terms": terms,
    "shadows_hard": shadows_hard,
    "shadows_soft": shadows_soft,
    "mirror": mirror,
    "glass": glass,
    "cornell_box": cornell_box,
    "ambient_term": ambient_term,
    "radiosity_shots": radiosity_shots,
    "path_samples": path_samples,
}


PANEL_THREADS = os.cpu_count() or 1      # panels rendered at once


def write_figures(folder, names=None):
    """Render the named figures (default: all) into ``folder``: one PNG per panel,
    NAME_R_C.png, and a captioned contact sheet NAME.png per figure. Returns the paths.

    The panels are rendered several at a time, one per core, each render's compiled loops on
    every core (a long path-traced panel is not left to one core at the end), so that one
    panel's Python work (packing, PNG encoding) overlaps another's kernels; panels of the same geometry, camera and size share one packing and visibility
    buffer (``Geometries``). The files, and the order of the paths returned, are those of
    rendering the panels one by one.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    figures = [(name, FIGURES[name]()) for name in names or FIGURES]
    geometries = Geometries()
    renders = Renders([panel for _, figure in figures for row in figure.rows for panel in row if panel.term])

    def panel_file(panel, path):
        image = panel.image() if panel.picture else panel.image(*geometries.packing(panel.scene), renders=renders)
        picture = to_pil(image, getattr(image, "gamma", "linear"))
        return picture, save_image(picture, path)

    panels = [(name, r, c, panel) for name, figure in figures for r, row in enumerate(figure.rows)
              for c, panel in enumerate(row)]
    # the traced panels first, the most paths first: they take longest, and the others then even
    # out the cores' ends
    panels.sort(key=lambda job: -_cost(job[3].scene))
    pool = ThreadPoolExecutor(PANEL_THREADS, initializer=set_threads,
                              thread_name_prefix="shadelab-figures")
    try:
        jobs = {(name, r, c): pool.submit(panel_file, panel, folder / f"{name}_{r + 1}_{c + 1}.png")
                for name, r, c, panel in panels}
        written = []
        for name, figure in figures:
            pictures, captions = [], []
            columns = max(len(row) for row in figure.rows)
            for r, row in enumerate(figure.rows):
                for c in range(columns):
                    if c >= len(row):
                        pictures.append(to_pil(np.zeros((pictures[-1].height, pictures[-1].width, 3))))
                        captions.append([])
                        continue
                    picture, path = jobs[name, r, c].result()
                    written.append(path)
                    pictures.append(picture)
                    captions.append(panel_captions(row[c]))
            sheet = contact_sheet(pictures, columns, captions, figure.title)
            written.append(save_image(sheet, folder / f"{name}.png"))
    finally:
        pool.shutdown(cancel_futures=True)
    return written


def _cost(scene):
    """A panel's rough cost, to order the work."""
    settings = scene.render
    return {"raster": 0, "radiosity": 1, "raytrace": 2, "pathtrace": 8}[settings.renderer] * settings.samples


class Geometries:
    """The packings and rasterizer visibility buffers of the scenes seen so far, by all that
    they depend on but the lights and the materials' values: the objects, camera, image size,
    renderer, material names and seed. A scene that matches an earlier one gets that packing
    with its own lights and materials patched in, which is the packing ``pack(scene)`` makes,
    and the same buffer. Safe to share between threads."""

    def __init__(self):
        self._entries = {}
        self._lock = threading.Lock()

    def packing(self, scene):
        """(packed, buffer) for ``scene``; buffer None for a ray-traced scene."""
        with self._lock:
            entry = self._entries.setdefault(_geometry_key(scene), {"lock": threading.Lock()})
        with entry["lock"]:
            if "packed" not in entry:
                settings = scene.render
                entry["scene"] = scene      # keeps the objects whose identities the key holds
                entry["packed"] = pack(scene)
                entry["buffer"] = (visibility(entry["packed"], settings.width, settings.height)
                                   if settings.renderer == "raster" else None)
        return repack(entry["packed"], entry["scene"], scene, same_objects=True), entry["buffer"]


def _geometry_key(scene):
    """What a scene's packing (but its lights and material values) and its visibility buffer
    depend on, hashable."""
    settings = scene.render
    return (_fingerprint(scene.objects), _fingerprint(scene.camera), settings.width, settings.height,
            settings.renderer, tuple(scene.materials), settings.seed)


def _fingerprint(value):
    """A hashable stand-in for a scene part: arrays by their bytes, dataclasses field by field,
    and a material an object holds by its identity (its packed row is shared only with itself)."""
    if isinstance(value, np.ndarray):
        return value.dtype.str, value.shape, value.tobytes()
    if isinstance(value, Material):
        return id(value)
    if dataclasses.is_dataclass(value):
        return (type(value).__name__,) + tuple(_fingerprint(getattr(value, f.name)) for f in dataclasses.fields(value))
    if isinstance(value, (list, tuple)):
        return tuple(_fingerprint(v) for v in value)
    return value


def figure_scenes():
    """{NAME_R_C: Scene} for every panel of every figure (the examples/ folder holds these)."""
    scenes = {}
    for name, build in FIGURES.items():
        for r, row in enumerate(build().rows):
            for c, panel in enumerate(row):
                if panel.shading:
                    panel.scene.render.shading = panel.shading
                scenes[f"{name}_{r + 1}_{c + 1}"] = panel.scene
    return scenes
