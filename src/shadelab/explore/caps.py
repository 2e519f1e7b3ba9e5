"""What the explorer lets a page ask for: more would stall the page (and every other tab of the
server). An edit, a scene file the page opens and an upload are held to the same caps."""

import dataclasses

from ..scene.fields import SceneError
from ..scene.file import file_fields
from ..scene.objects import Plane
from ..scene.scene import RenderSettings

CAPS = {"width": 2048, "height": 2048, "samples": 64, "max_depth": 8, "depth": 8,
        "subdivisions": 7, "segments": 2048, "tube_segments": 1024, "hemicube": 512}
CAPS_BY_KIND = {(Plane, "subdivisions"): 512}
MAX_LIGHTS = 16         # lights a page may add up to
SAMPLE_CAPS = {"raytrace": 16, "pathtrace": 4096}       # render.samples by renderer (others: the ray tracer's)
PATH_SAMPLES = 256      # paths per pixel the path tracer refines to, at least, when the page switches to it


def cap(part, key):
    """The most the explorer allows for field ``key`` of ``part`` (None: no cap)."""
    if isinstance(part, RenderSettings) and key == "samples":
        return SAMPLE_CAPS.get(part.renderer, SAMPLE_CAPS["raytrace"])
    return CAPS_BY_KIND.get((type(part), key), CAPS.get(key))


def check_cap(part, key, value, field):
    """SceneError naming ``field`` when ``value`` of the field ``key`` of ``part`` is beyond its
    cap (a key that ``part`` has no field of is left to the part's own checks)."""
    limit = cap(part, key) if key in [f.name for f in file_fields(type(part))] else None
    if limit is not None and isinstance(value, (int, float)) and not isinstance(value, bool) and value > limit:
        raise SceneError(f"the explorer allows at most {limit}, got {value:g} (more would take too long to render)",
                         field)


def check_caps(scene):
    """SceneError naming the first field of ``scene`` (a scene file the page opens) beyond what
    the explorer allows (``CAPS``, ``MAX_LIGHTS``)."""
    if len(scene.lights) > MAX_LIGHTS:
        raise SceneError(f"the explorer allows at most {MAX_LIGHTS} lights, got {len(scene.lights)}", "lights")
    parts = [(scene.render, "render"), (scene.radiosity, "radiosity")]
    parts += [(part, f"{many}[{i}]") for many in ("lights", "objects") for i, part in enumerate(getattr(scene, many))]
    for part, where in parts:
        for f in file_fields(type(part)):
            check_cap(part, f.name, getattr(part, f.name), f"{where}.{f.name}")


def samples_for(settings):
    """``settings`` (of a renderer just chosen) with samples within its cap, and at least
    PATH_SAMPLES for the path tracer."""
    samples = min(settings.samples, cap(settings, "samples"))
    if settings.renderer == "pathtrace":
        samples = max(samples, PATH_SAMPLES)
    return dataclasses.replace(settings, samples=samples)
