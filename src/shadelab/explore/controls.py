"""The page's controls: one for every field of the scene that its renderer uses, grouped by part
(each material, the ambient light, each light, the shading, each object, the camera, the
renderer and image), the lecture's first, each labelled in the lecture's notation with a hint
and a widget."""

import numpy as np

from ..scene.file import file_fields
from ..scene.lights import LIGHT_TYPES
from ..scene.material import BOUNDS, NORMALIZATIONS, SPECULAR_MODELS
from ..scene.objects import Sphere
from ..scene.scene import GAMMAS, RENDERERS, SHADING_MODES
from .caps import CAPS, SAMPLE_CAPS
from .protocol import jsonable
from .state import ALL_SUBDIVISIONS, mesh_materials


def _slider(name, top=None):
    """(min, max) of a material coefficient's slider: its bounds (material.BOUNDS), at most
    ``top`` where one is given (the typed value may go beyond, up to the bound)."""
    low, high = BOUNDS[name]
    return low, high if top is None else top if high is None else min(high, top)


# How the page shows a field: its label in the lecture's notation, a hint, and its widget.
# Widgets: number (min, max, step), log (the same on a logarithmic track), int (min, max), choice (options), colour (Od, Os in [0, 1]),
# intensity (an RGB light, >= 0: a level and a colour), vector (x, y, z), triple (named numbers),
# optional (a number or, left empty, None: step).
FIELD_LOOK = {
    "ka": ("ka", "ambient reflection coefficient", "number", *_slider("ka"), 0.01),
    "kd": ("kd", "diffuse reflection coefficient", "number", *_slider("kd"), 0.01),
    "ks": ("ks", "specular reflection coefficient", "number", *_slider("ks"), 0.01),
    "ki": ("ki", "intrinsic (emitted) intensity", "number", *_slider("ki", 20.0), 0.01),
    "n": ("n", "specular exponent: larger is a smaller, sharper highlight", "log", *_slider("n", 200), 1),
    "kr": ("kr", "mirror reflection (ray tracer)", "number", *_slider("kr"), 0.01),
    "kt": ("kt", "transmission (ray tracer)", "number", *_slider("kt"), 0.01),
    "ior": ("ior", "index of refraction (ray tracer)", "number", 1, _slider("ior", 3)[1], 0.01),
    "color": ("Od", "diffuse colour of the object", "colour"),
    "specular_color": ("Os", "specular colour of the object", "colour"),
    "specular": ("highlight", "(R.V)^n, the lecture's, or Blinn's (N.H)^n", "choice", SPECULAR_MODELS),
    "normalization": ("normalization", "none: the lecture's kd and ks; energy: kd / pi and ks (n + 2) / (2 pi), "
                      "so that the material returns at most the light it receives", "choice", NORMALIZATIONS),
    "intensity": ("IL", "intensity and colour of the light", "intensity", 0, 2, 0.01),
    "position": ("position", "where the light is", "vector", -10, 10, 0.1),
    "Camera.position": ("position", "where the eye is", "vector", -10, 10, 0.1),
    "direction": ("direction", "the direction the light travels", "vector", -1, 1, 0.01),
    "attenuation": ("c1 c2 c3", "fatt = min(1, 1 / (c1 + c2 d + c3 d^2))", "triple", 0, 2, 0.01),
    "cutoff": ("cutoff", "half-angle of the spot's cone, degrees", "number", 0.5, 90, 0.5),
    "exponent": ("p", "spot exponent: spot = (-L.D)^p inside the cone", "number", 0, 128, 1),
    "radius": ("radius", "", "number", 0.01, 3, 0.01),
    "samples": ("samples", "point lights the source is made of", "int", 1, CAPS["samples"]),
    "start": ("start", "", "vector", -10, 10, 0.1),
    "end": ("end", "", "vector", -10, 10, 0.1),
    "shading": ("shading", "where the model is evaluated: per triangle, per vertex, per pixel", "choice",
                SHADING_MODES),
    "RenderSettings.width": ("width", "of the image", "int", 16, CAPS["width"]),
    "RenderSettings.height": ("height", "of the image", "int", 16, CAPS["height"]),
    "background": ("background", "", "colour"),
    "gamma": ("encoding", "linear is the lecture's: pixel = I * 255", "choice", GAMMAS),
    "fov": ("fov", "vertical field of view, degrees", "number", 1, 120, 0.5),
    "projection": ("projection", "", "choice", ("perspective", "orthographic")),
    "look_at": ("look at", "", "vector", -10, 10, 0.1),
    "up": ("up", "", "vector", -1, 1, 0.01),
    "subdivisions": ("tessellation", "subdivisions of the primitive into triangles", "int", 0, CAPS["subdivisions"]),
    "spheres.subdivisions": ("tessellation", "of every sphere: 20 x 4^k triangles (1: 80, 3: 1,280, 5: 20,480)",
                             "int", 0, CAPS["subdivisions"]),
    "segments": ("segments", "tessellation around the axis", "int", 3, 512),
    "tube_segments": ("tube segments", "tessellation around the tube", "int", 3, 256),
    "center": ("center", "", "vector", -5, 5, 0.05),
    "size": ("size", "", "vector", 0.05, 20, 0.05),
    "point": ("point", "a point of the plane", "vector", -5, 5, 0.05),
    "normal": ("normal", "", "vector", -1, 1, 0.01),
    "translate": ("translate", "", "vector", -5, 5, 0.05),
    "rotate": ("rotate", "degrees about x, y, z", "vector", -180, 180, 1),
    "scale": ("scale", "", "vector", 0.05, 4, 0.05),
    "max_depth": ("depth", "reflection and refraction bounces (ray tracer)", "int", 0, CAPS["max_depth"]),
    "adc_bailout": ("adc bailout", "a mirror or refracted ray that would bring less than this share of its pixel "
                    "is not traced", "number", 0, 0.05, 0.0001),
    "RenderSettings.samples": ("samples", "rays per pixel (ray tracer)", "int", 1, SAMPLE_CAPS["raytrace"]),
    "renderer": ("renderer", ("raster: scan-line; raytrace: shadows and mirrors; pathtrace and radiosity: "
                              "the light other surfaces send"), "choice", RENDERERS),
    "shadows": ("shadows", "shadow rays", "choice", (None, True, False),
                ("the renderer's default", "on", "off")),
    "seed": ("seed", "of the jittered samples", "int", 0, 1000),
    "patch_size": ("patch size", "largest side of a patch, scene units (empty: 1/32 of the scene's diagonal)",
                   "optional", 0.001),
    "hemicube": ("hemicube", "pixels on a side of the hemicube's top face", "int", 8, CAPS["hemicube"]),
    "tolerance": ("tolerance", "shoot until the unshot power is below this share of the emitted", "number"),
    "max_shots": ("max shots", "stop after this many shots (empty: when converged)", "optional", 1),
    "denoise": ("denoise", "Intel Open Image Denoise, guided by the albedo and the normals", "bool"),
}
# The unit shown after a field's number boxes.
UNITS = {"cutoff": "\u00b0", "fov": "\u00b0", "rotate": "\u00b0", "RenderSettings.width": "px",
         "RenderSettings.height": "px", "radius": "scene units", "patch_size": "scene units"}
# How the path tracer and radiosity show a field where it means something else there.
LOOK_IN = {
    ("pathtrace", "RenderSettings.samples"): ("samples", "paths per pixel: the image refines up to this many",
                                              "int", 1, SAMPLE_CAPS["pathtrace"]),
    ("pathtrace", "max_depth"): ("depth", "light reaches the eye after at most depth + 1 reflections",
                                 "int", 0, CAPS["max_depth"]),
    ("pathtrace", "ki"): ("ki", "emission: the surface sends out radiance ki Od", "number", *_slider("ki", 20.0),
                          0.01),
    ("radiosity", "ki"): ("ki", "emission: the surface sends out radiance ki Od", "number", *_slider("ki", 20.0),
                          0.01),
    ("pathtrace", "ambient.intensity"): ("Ia", "radiance of the environment (what an escaping path sees)"),
    ("radiosity", "ambient.intensity"): ("Ia", "radiance of the environment (where a hemicube sees nothing)"),
}
# The word shown beside a lecture symbol.
SHORT = {"ka": "ambient", "kd": "diffuse", "ks": "specular", "ki": "intrinsic", "n": "exponent", "kr": "mirror",
         "kt": "transmission", "ior": "refraction", "color": "diffuse colour", "specular_color": "specular colour",
         "intensity": "light", "attenuation": "attenuation", "exponent": "spot exponent", "ambient.intensity": "ambient"}
SHORT_IN = {("pathtrace", "ki"): "emission", ("radiosity", "ki"): "emission",
            ("pathtrace", "ambient.intensity"): "environment", ("radiosity", "ambient.intensity"): "environment"}
HIDDEN = {"near", "far", "ortho_height", "mesh"}
TRACERS = ("raytrace", "pathtrace")
# The controls that only some renderers use, and which: the others do not show them. The path
# tracer and radiosity compute what Ia ka Od stands for (ka has no part there); the ray tracers
# evaluate the model where a ray hits, whatever the shading mode.
USED_BY = {"Material.kr": TRACERS, "Material.kt": TRACERS, "Material.ior": TRACERS,
           "Material.ka": ("raster", "raytrace"), "RenderSettings.shading": ("raster", "radiosity"),
           "RenderSettings.max_depth": TRACERS, "RenderSettings.adc_bailout": ("raytrace",),
           "RenderSettings.samples": TRACERS, "RenderSettings.seed": TRACERS, "RenderSettings.denoise": ("pathtrace",)}
# Controls in the lecture's order: the coefficients before the colours, the shading before the
# image size, an object's material and tessellation before its placement.
FIRST = ("ka", "kd", "ks", "n", "color", "specular_color", "specular", "position", "direction", "intensity",
         "shading", "renderer", "shadows", "material", "subdivisions", "segments", "tube_segments")


SHADING_ROWS = ("render.shading", ALL_SUBDIVISIONS)      # the lecture's switch, with the triangles it shows


def controls(state):
    """The page's controls, grouped: [{"title", "controls": [{"field", "label", "hint",
    "widget", "value", ...}], "closed" (folded at first)}], built from the scene's own fields so
    every parameter has one (those the scene's renderer uses, see ``USED_BY``). The lecture
    first: each material (ka, kd, ks, n, Od, Os), the ambient light and each light (IL, position,
    c1 c2 c3), the shading mode; then the objects and the camera, and the renderer's and the
    image's settings last, folded."""
    scene = state.scene
    renderer = scene.render.renderer
    settings = _part_controls(scene.render, "render", renderer)
    spheres = [obj for obj in scene.objects if isinstance(obj, Sphere)]
    after = [i for i, control in enumerate(settings) if control["field"] == "render.shading"]
    if spheres and after:         # what flat and Gouraud shading look like depends on the triangles
        settings.insert(after[0] + 1, _control(ALL_SUBDIVISIONS, "subdivisions", spheres[0].subdivisions, renderer,
                                               part_kind="spheres"))
    groups = []
    for name, material in scene.materials.items():
        users = [f"{type(o).__name__.lower()} {i}" for i, o in enumerate(scene.objects) if o.material == name]
        groups.append({"title": f"Material \u201c{name}\u201d" + (f" ({', '.join(users)})" if users else ""),
                       "controls": _part_controls(material, f"materials.{name}", renderer)})
    for k, i, material, name in mesh_materials(scene):
        groups.append({"title": f"Material \u201c{name}\u201d (object {k}: mesh, from its file)",
                       "controls": _part_controls(material, f"objects[{k}].materials[{i}]", renderer)})
    groups.append({"title": "Ambient light", "controls": [
        _control("ambient.intensity", "intensity", scene.ambient, renderer, label="Ia",
                 hint="intensity of the environment light")]})
    kinds = {cls: kind for kind, cls in LIGHT_TYPES.items()}
    for j, light in enumerate(scene.lights):
        kind = _control(f"lights[{j}].type", "type", kinds[type(light)], renderer, label="kind",
                        options=tuple(LIGHT_TYPES))
        groups.append({"title": f"Light {j}", "light": j,
                       "controls": [kind] + _part_controls(light, f"lights[{j}]", renderer)})
    shading = [control for control in settings if control["field"] in SHADING_ROWS]
    if shading:
        groups.append({"title": "Shading", "controls": shading})
    if renderer == "radiosity":
        groups.append({"title": "Radiosity", "controls": _part_controls(scene.radiosity, "radiosity", renderer)})
    for i, obj in enumerate(scene.objects):
        rows = _part_controls(obj, f"objects[{i}]", renderer, options={"material": tuple(scene.materials)})
        groups.append({"title": f"Object {i}: {type(obj).__name__.lower()}", "closed": True, "controls": rows})
    groups.append({"title": "Camera", "closed": True, "controls": _part_controls(scene.camera, "camera", renderer)})
    groups.append({"title": "Renderer and image", "closed": True,
                   "controls": [control for control in settings if control["field"] not in SHADING_ROWS]})
    return groups


def _part_controls(part, where, renderer, options=None):
    rows = []
    for f in sorted(file_fields(type(part)), key=lambda f: FIRST.index(f.name) if f.name in FIRST else len(FIRST)):
        if f.name in HIDDEN or renderer not in USED_BY.get(f"{type(part).__name__}.{f.name}", (renderer,)):
            continue
        value = getattr(part, f.name)
        choices = (options or {}).get(f.name)
        if f.name == "material" and value is None:
            continue
        rows.append(_control(f"{where}.{f.name}", f.name, value, renderer, options=choices,
                             part_kind=type(part).__name__))
    return rows


def _control(field, name, value, renderer, label=None, hint=None, options=None, part_kind=""):
    look = next((LOOK_IN[renderer, key] for key in (f"{part_kind}.{name}", name, field) if (renderer, key) in LOOK_IN),
                None)
    if look is not None and len(look) == 2:         # a label and hint of its own, the widget as elsewhere
        label, hint, look = look[0], look[1], None
    look = look or FIELD_LOOK.get(f"{part_kind}.{name}", FIELD_LOOK.get(name))
    if look and not options:
        label, hint = label or look[0], hint or look[1]
        widget, extra = look[2], look[3:]
    else:
        label, hint, extra = label or name.replace("_", " "), hint or "", ()
        widget = "choice" if options else _widget_of(value)
    short = next((table[key] for table, key in ((SHORT_IN, (renderer, field)), (SHORT_IN, (renderer, name)),
                                                 (SHORT, field), (SHORT, name)) if key in table), "")
    control = {"field": field, "label": label, "short": short if look else "",
               "hint": hint, "widget": widget, "value": jsonable(value)}
    if widget in ("number", "log", "intensity", "vector", "triple"):
        control.update(zip(("min", "max", "step"), extra))
    elif widget == "int":
        control.update(zip(("min", "max"), extra))
    elif widget == "optional":
        control.update(step=extra[0], integer=isinstance(extra[0], int))
    elif widget == "choice":
        control["options"] = list(options or extra[0])
        if not options and len(extra) > 1:
            control["labels"] = list(extra[1])
    if widget == "triple":
        control["names"] = ["c1", "c2", "c3"]
    unit = UNITS.get(f"{part_kind}.{name}", UNITS.get(name))
    if unit is not None:
        control["unit"] = unit
    return control


def _widget_of(value):
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, np.integer)):
        return "int"
    if isinstance(value, (float, np.floating)):
        return "number"
    if isinstance(value, np.ndarray) and value.ndim == 1:
        return "vector"
    return "text"
