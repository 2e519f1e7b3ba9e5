"""The probe: everything the lighting model used at one pixel, in the lecture's notation.

The terms and factors are the renderer's own at that pixel (what ``render(scene, aovs=True)``
gives there), so they sum to the pixel's intensity, and only that pixel is evaluated: the
rasterizer's shading mode at that pixel of the visibility buffer (the page's kept one,
``views.kept_buffer``), the ray tracer's rays of that pixel. The geometry comes from the hit
record: the point p, N and V from ``model.surface_arrays``, L and d from
``model.incident_arrays``, for each point where the shading mode evaluates the model (the pixel
for Phong, the triangle's centroid for flat, its three corners for Gouraud, whose intensities
the pixel interpolates with weights b0, b1, b2; each corner's terms come from ``model.shade``,
with the renderer's shadow rays when it casts them). Under the ray tracers the point is found
on the tessellated surface the rasterizer sees. The path tracer's and radiosity's terms are
those of the picture as the page's refinement has it (``progressive.py``): the path tracer's
ambient term is the light that came by the integral, radiosity's the light of the other
patches (B - E).
"""

import numpy as np

from .. import packed as pk
from ..image import encode
from ..model import FACTOR_NAMES, TERMS, incident_arrays, reflect_arrays, shade, surface_arrays, term_slot
from ..packed import pack
from ..raster import SHADERS, rasterize, sample_points
from ..raster.shadows import visibility_at
from ..scene.fields import SceneError
from ..scene.lights import LIGHT_TYPES
from ..scene.material import SPECULAR_MODELS
from .progressive import PROGRESSIVE, refinement
from .state import mesh_materials
from .display import Display
from .protocol import jsonable
from .views import RAY_TILE, finished, kept_buffer

def probe(scene, packed, x, y, shading=None, refined=None, buffers=None):
    """A dict (JSON-ready) of what made pixel (x, y) of ``scene`` at its render size (row 0 at
    the top; the page's frames are of ``views.shown_scene``); ``refined``: the page's
    progressive.Refinement of this scene, whose picture so far the path tracer's and
    radiosity's terms come from; ``buffers``: the page's kept visibility buffers.

    The dict: x, y, width, height, shading, renderer, pixel (RGB, the pixel's intensity),
    clipped, encoded (its 8-bit value), Ia, hit; where nothing is hit background, else terms
    [{name, aov, light, value}] (the model's terms, which sum to pixel), sum, lights [{light,
    kind, IL, n_dot_l, r_dot_v, fatt, spot}], material {name, part (of a mesh's own material,
    its fields' prefix objects[K].materials[I], else None), Od, Os, ki, ka, kd, ks, n, specular},
    samples [{where, weight, point, N, V, I, lights [{light, L, R, d, samples}]}]
    (where the model was evaluated), and for a refining picture ``refined`` (its samples or
    shots)."""
    settings = scene.render
    width, height = settings.width, settings.height
    mode = shading or settings.shading
    for name, value, size in (("x", x, width), ("y", y, height)):
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < size:
            raise SceneError(f"expected a pixel between 0 and {size - 1}, got {value!r}", name)
    progressive = settings.renderer in PROGRESSIVE
    if len(packed.spheres) or len(packed.planes):   # the ray tracer's exact ones: the point on their tessellation
        geometry = pack(scene, "raster")
        buffer = rasterize(geometry, width, height)
    else:
        geometry = packed
        buffer = rasterize(packed, width, height) if buffers is None else kept_buffer(buffers, packed, width, height)
    if progressive:
        image, aovs, count = (refined or refinement(scene, packed, Display())).rendered()
        pixel, at = image[y, x], {name: aov[y, x] for name, aov in aovs.items()}
    elif settings.renderer == "raytrace":
        pixel, at = _traced_pixel(scene, packed, y * width + x)
    else:
        pixel, at = _shaded_pixel(scene, packed, mode, buffer, y * width + x)
    pixel = np.asarray(pixel, dtype=np.float64)
    result = {"x": x, "y": y, "width": width, "height": height, "shading": mode, "pixel": pixel,
              "clipped": bool(np.any(pixel > 1)), "encoded": encode(pixel[None, None], settings.gamma)[0, 0],
              "Ia": packed.ambient}
    if progressive:
        result["refined"] = count
    t = int(buffer.ids[y, x])
    result["hit"] = t >= 0
    if t < 0:
        result["background"] = settings.background
        return jsonable(result)
    kinds = {cls: kind for kind, cls in LIGHT_TYPES.items()}
    per_light = [term for term in TERMS if term.per_light]
    terms = [(term.written(settings.renderer), term.name, None) for term in TERMS
             if term.slot is not None and not term.per_light]
    if any(term.aov(0) in at for term in per_light) or not packed.n_lights:
        terms += [(term.notation, term.aov(j), j) for j in range(packed.n_lights) for term in per_light]
    else:                       # radiosity: the lights' terms summed
        terms += [("\u03a3 " + term.notation, term.name, None) for term in per_light]
    terms += [(term.notation, term.name, None) for term in TERMS if term.slot is None and term.name in at]
    result["terms"] = [{"name": name, "aov": aov, "light": j, "value": at[aov]} for name, aov, j in terms]
    result["sum"] = np.sum([np.asarray(at[aov], dtype=np.float64) for _, aov, _ in terms], axis=0)
    result["lights"] = [{"light": j, "kind": kinds[type(light)], "IL": light.intensity,
                         **{name: float(at[f"{name}_{j}"]) for name in FACTOR_NAMES}}
                        for j, light in enumerate(scene.lights) if f"{FACTOR_NAMES[0]}_{j}" in at]
    m = int(geometry.material_ids[t])
    row = geometry.materials[m]
    names = [name for name, r in geometry.material_rows.items() if r == m]
    own = [(name, f"objects[{k}].materials[{i}]") for k, i, material, name in mesh_materials(scene)
           if np.array_equal(pk.material_row(material), row)] if not names else []
    result["material"] = {"name": names[0] if len(names) == 1 else own[0][0] if own else None,
                          "part": own[0][1] if own else None, "Od": row[pk.OD:pk.OD + 3],
                          "Os": row[pk.OS:pk.OS + 3], "ki": row[pk.KI], "ka": row[pk.KA], "kd": row[pk.KD],
                          "ks": row[pk.KS], "n": row[pk.N_EXP], "specular": SPECULAR_MODELS[int(row[pk.MODEL])]}
    traced = settings.renderer in ("raytrace", "pathtrace")
    result["renderer"] = settings.renderer
    if settings.renderer == "radiosity":          # B comes from the patches, not from a point's model
        result["samples"] = []
        return jsonable(result)
    if settings.renderer == "pathtrace":          # the integral stands where Ia ka Od was
        geometry = geometry._replace(ambient=np.zeros(3))
    result["samples"] = _samples(geometry, "phong" if traced else mode, t, float(buffer.b1[y, x]),
                                 float(buffer.b2[y, x]), settings.casts_shadows())
    if traced:
        result["samples"][0]["where"] = "the primary ray's hit"
    return jsonable(result)


def _shaded_pixel(scene, packed, mode, buffer, k):
    """(pixel (3,) float32, {AOV name: value}) of the rasterizer's pixel k (row * W + col) of
    ``buffer`` shaded with ``mode``: what ``render`` and ``render(aovs=True)`` give there."""
    settings = scene.render
    pixels = np.array([k])
    vis = None
    if settings.casts_shadows() and len(packed.lights):
        vis = visibility_at(packed, *sample_points(buffer, packed, mode, pixels=pixels), quiet=True)
    shader = SHADERS[mode]
    pixel = shader(buffer, packed, settings.background, vis=vis, pixels=pixels)[0][0, 0]
    terms, factors = shader(buffer, packed, settings.background, split=True, factors=True, vis=vis, pixels=pixels)
    terms, factors = terms[0].astype(np.float32), factors[0].astype(np.float32)
    at = {term.name: terms[term.slot] for term in TERMS if term.slot is not None and not term.per_light}
    for j in range(packed.n_lights):
        at.update({term.aov(j): terms[term_slot(term, j)] for term in TERMS if term.per_light})
        at.update({f"{name}_{j}": factors[j, f] for f, name in enumerate(FACTOR_NAMES)})
    return pixel, at


def _traced_pixel(scene, packed, k):
    """(pixel (3,) float32, {AOV name: value}) of the ray tracer's pixel k (row * W + col), its
    rays traced as in the page's frames: what ``render`` and ``render(aovs=True)`` give there."""
    from ..rendering import ray_traced_image
    from ..trace import trace_tiles

    settings = scene.render
    options = dict(samples=settings.samples, max_depth=settings.max_depth, shadows=settings.casts_shadows(),
                   background=settings.background, bailout=settings.adc_bailout, tile=RAY_TILE, pixel=k)
    color = finished(trace_tiles(packed, settings.width, settings.height, **options)).color
    _, aovs = ray_traced_image(finished(trace_tiles(packed, settings.width, settings.height, aovs=True, **options)),
                               1, 1, settings, True)
    return color[0], {name: aov[0, 0] for name, aov in aovs.items()}


def _samples(packed, mode, t, b1, b2, shadows):
    """Where ``mode`` evaluated the model for a pixel of triangle t at barycentrics (b1, b2),
    with the renderer's shadow rays when it casts them."""
    if mode == "phong":
        where, weights, bary = ["the pixel"], [1.0], [(b1, b2)]
    elif mode == "flat":
        where, weights, bary = ["the triangle's centroid"], [1.0], [(1 / 3, 1 / 3)]
    else:
        where, weights, bary = ["corner 0", "corner 1", "corner 2"], [1.0 - b1 - b2, b1, b2], [(0, 0), (1, 0), (0, 1)]
    ids = np.full(len(bary), t)
    sb1, sb2 = (np.array(column, dtype=np.float64) for column in zip(*bary))
    smooth = mode != "flat"
    points, normals, views = surface_arrays(ids, sb1, sb2, packed, smooth=smooth)
    vis = visibility_at(packed, ids, sb1, sb2, smooth, quiet=True) if shadows and len(packed.lights) else None
    terms, _ = shade(points, normals, views, packed.material_ids[ids], packed.materials, packed.ambient,
                     packed.lights, packed.n_lights, vis=vis, split=True)
    L, d, _, _ = incident_arrays(packed.lights, points)
    owners = packed.lights[:, pk.OWNER].astype(int)
    samples = []
    for k in range(len(bary)):
        N = normals[k]
        per_light = []
        for j in range(packed.n_lights):
            rows = owners == j
            towards = L[rows, k].mean(axis=0)          # an area light: the mean over its samples
            towards = towards / (np.linalg.norm(towards) or 1.0)
            per_light.append({"light": j, "L": towards, "R": reflect_arrays(towards, N)[0],
                              "d": float(np.mean(d[rows, k])),
                              "samples": int(rows.sum())})
        samples.append({"where": where[k], "weight": weights[k], "point": points[k], "N": N, "V": views[k],
                        "lights": per_light, "I": terms[k].sum(axis=0)})
    return samples
