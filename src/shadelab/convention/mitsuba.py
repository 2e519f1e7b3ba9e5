"""Mitsuba 3: a shadelab scene in Mitsuba's physical units, the path tracer's model.

The path tracer's contract (model.py, "Inter-reflection") maps onto Mitsuba's plugins one to one
(Mitsuba 3's plugin reference, mitsuba.readthedocs.io, "Plugin reference": ``diffuse``,
``area``, ``point``, ``directional``, ``constant``, ``path``):

    kd Od                   -> ``diffuse`` reflectance kd Od (its BRDF kd Od / pi), two-sided
    kr                      -> a ``blendbsdf`` of weight kr: ``diffuse`` kd Od / (1 - kr) and a
                               perfect mirror (``conductor``, material none), where kd Od <= 1 - kr
    ki Od                   -> ``area`` emitter radiance ki Od, on the side the normal faces
    point IL, fatt = 1/d^2  -> ``point`` intensity pi IL (exact where d >= 1, below which the
                               lecture's min(1, ...) binds)
    directional IL          -> ``directional`` irradiance pi IL
    Ia                      -> ``constant`` environment of radiance Ia
    max_depth d             -> ``path`` max_depth d + 2

(the pi: a light the lecture writes as IL gives kd Od IL N.L, which Mitsuba's BRDF kd Od / pi
gives under radiant intensity pi IL). Other attenuations, spots and Phong highlights have no
exact form: see ``convert``'s terms. Mitsuba's emitters are one-sided, shadelab's two-sided;
the two agree where an emitter's back sees nothing that could send its light back.

``description`` is the scene as a plain dict in the shape of ``mitsuba.load_dict``'s (transforms
as {"look_at": ...} or {"matrix": ...}, meshes as arrays), which ``xml`` writes as a scene file
and bench/mitsuba_anchor.py hands to Mitsuba itself.
"""

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from .. import packed as pk
from ..scene.lights import DirectionalLight, LineLight, PointLight, SphereLight, SpotLight
from .terms import (DROPPED, EXACT, Term, inverse_square, light_name, sample_points_term, uniform_cone,
                    used_materials)

TARGET = "Mitsuba 3"
RR_DEPTH = 5        # Mitsuba's default: Russian roulette from the fifth bounce on


def description(scene, width=None, height=None, spp=None, seed=None, emitters=True, sampler="independent"):
    """(dict, terms): ``scene`` as a Mitsuba scene description and its [Term].

    Packed for the path tracer: exact spheres become ``sphere`` shapes, exact planes
    ``rectangle`` shapes (their corner and edges as to_world), the triangles one mesh per
    material ({"type": "triangles", "positions": (3T, 3), "normals": (3T, 3)}). The camera is a
    ``perspective`` sensor of the same position, look-at point, up and vertical fov; the film
    ``width`` x ``height`` (default: the scene's) with a box filter (shadelab jitters uniformly
    in the pixel); a ``sampler`` of ``spp`` (default: the scene's samples) seeded by ``seed``.
    ``emitters=False`` leaves out every emitter and the lights (the geometry alone).
    """
    from ..packed import pack

    settings = scene.render
    width, height = width or settings.width, height or settings.height
    packed = pack(scene, "pathtrace")
    camera = scene.camera
    materials = used_materials(packed)
    terms = [Term("scene", "max_depth", "path max_depth = max_depth + 2", EXACT),
             Term("camera", "projection", "perspective, fov = camera.fov (vertical)", EXACT) if not camera.orthographic
             else Term("camera", "projection", "orthographic: written as perspective of camera.fov", DROPPED)]
    result = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": settings.max_depth + 2, "rr_depth": RR_DEPTH},
        "sensor": {
            "type": "perspective",
            "fov": float(camera.fov),
            "fov_axis": "y",
            "to_world": {"look_at": (camera.position.tolist(), camera.look_at.tolist(), camera.up.tolist())},
            "sampler": {"type": sampler, "sample_count": int(spp or settings.samples), "seed": int(seed or 0)},
            "film": {"type": "hdrfilm", "width": int(width), "height": int(height), "pixel_format": "rgb",
                     "rfilter": {"type": "box"}, "sample_border": False},
        },
    }
    if emitters:
        lights, light_terms = _lights(scene, packed, materials)
        result.update(lights)
        terms += light_terms
    table = packed.materials

    def appearance(m):
        """The BSDF and emitter entries of material row m: kd Od / pi, plus kr times a perfect
        mirror as (1 - kr) (kd Od / (1 - kr)) / pi + kr mirror, a ``blendbsdf`` of weight kr."""
        albedo, kr = table[m, pk.KD] * table[m, pk.OD:pk.OD + 3], table[m, pk.KR]
        surface = {"type": "diffuse", "reflectance": _rgb(albedo / (1 - kr) if _mirror_exact(table[m]) else albedo)}
        if _mirror_exact(table[m]) and kr > 0:
            surface = {"type": "blendbsdf", "weight": float(kr), "bsdf_0": surface,
                       "bsdf_1": {"type": "conductor", "material": "none"}}
        entries = {"bsdf": {"type": "twosided", "bsdf": surface}}
        if emitters and table[m, pk.KI] > 0:
            entries["emitter"] = {"type": "area", "radiance": _rgb(table[m, pk.KI] * table[m, pk.OD:pk.OD + 3])}
        return entries

    for i, (sphere, m) in enumerate(zip(packed.spheres, packed.sphere_material_ids)):
        result[f"sphere_{i}"] = {"type": "sphere", "center": sphere[pk.CENTER:pk.CENTER + 3].tolist(),
                                 "radius": float(sphere[pk.RADIUS]), **appearance(m)}
    for i, (plane, m) in enumerate(zip(packed.planes, packed.plane_material_ids)):
        corner, normal = plane[pk.CORNER:pk.CORNER + 3], plane[pk.NORMAL:pk.NORMAL + 3]
        # the dual axes: [f1; f2; N] e1 = (1, 0, 0) and [f1; f2; N] e2 = (0, 1, 0)
        edges = np.linalg.inv(np.array([plane[pk.AXIS_A:pk.AXIS_A + 3], plane[pk.AXIS_B:pk.AXIS_B + 3], normal]))
        e1, e2 = edges[:, 0], edges[:, 1]
        # Mitsuba's rectangle is [-1, 1]^2 in z = 0 facing +z; its normal is e1 x e2 = N
        to_world = np.eye(4)
        to_world[:3, 0], to_world[:3, 1], to_world[:3, 2] = e1 / 2, e2 / 2, normal
        to_world[:3, 3] = corner + (e1 + e2) / 2
        result[f"rectangle_{i}"] = {"type": "rectangle", "to_world": {"matrix": to_world.tolist()}, **appearance(m)}
    for m in np.unique(packed.material_ids):
        faces = np.flatnonzero(packed.material_ids == m)
        result[f"mesh_{m}"] = {"type": "triangles", "positions": packed.triangles[faces].reshape(-1, 3),
                               "normals": packed.vertex_normals[faces].reshape(-1, 3), **appearance(m)}
    for name, material in materials:
        terms += _material_terms(name, material)
    return result, terms


def convert(scene, file_name):
    """({file name: bytes}, terms): the Mitsuba XML scene ``file_name`` (STEM.xml) and a binary PLY
    file STEM_mesh_M.ply beside it for each mesh."""
    stem = file_name.rsplit(".", 1)[0]
    scene_dict, terms = description(scene)
    files = {}
    for key, value in scene_dict.items():
        if isinstance(value, dict) and value.get("type") == "triangles":
            name = f"{stem}_{key}.ply"
            files[name] = ply(value["positions"], value["normals"])
            scene_dict[key] = {"type": "ply", "filename": name, "face_normals": False,
                               **{k: v for k, v in value.items() if k in ("bsdf", "emitter")}}
    return {file_name: xml(scene_dict).encode(), **files}, terms


def xml(scene_dict):
    """A description (``description``'s form, meshes as ``ply`` shapes) as Mitsuba 3 XML text."""
    lines = ['<scene version="3.0.0">']
    for key, value in scene_dict.items():
        if key != "type":
            lines += _element(key, value, 1, top=True)
    lines.append("</scene>")
    return "\n".join(lines) + "\n"


def ply(positions, normals):
    """Binary little-endian PLY bytes of the triangles (3T, 3) corners with their normals,
    three vertices per triangle."""
    count = len(positions)
    vertices = np.empty(count, dtype=[("p", "<f4", 3), ("n", "<f4", 3)])
    vertices["p"], vertices["n"] = positions, normals
    faces = np.empty(count // 3, dtype=[("k", "u1"), ("v", "<i4", 3)])
    faces["k"], faces["v"] = 3, np.arange(count, dtype=np.int32).reshape(-1, 3)
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {count}\nproperty float x\nproperty float y\n"
              f"property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
              f"element face {count // 3}\nproperty list uchar int vertex_indices\nend_header\n")
    return header.encode() + vertices.tobytes() + faces.tobytes()


_EMITTERS = ("point", "directional", "constant", "spot", "area")
_TAGS = ("integrator", "sensor", "sampler", "film", "rfilter", "bsdf", "emitter")


def _element(key, value, depth, top=False):
    pad = "    " * depth
    if isinstance(value, dict) and "type" in value and value["type"] != "rgb":
        nested = key in _TAGS or key.startswith("bsdf_")
        tag = "bsdf" if key.startswith("bsdf_") else key if key in _TAGS else (
            "emitter" if value["type"] in _EMITTERS else "shape")
        named = "" if nested else f" id={quoteattr(key)}" if top else f" name={quoteattr(key)}"
        lines = [f"{pad}<{tag} type={quoteattr(value['type'])}{named}>"]
        for k, v in value.items():
            if k != "type":
                lines += _element(k, v, depth + 1)
        return lines + [f"{pad}</{tag}>"]
    name = quoteattr(key)
    if isinstance(value, dict) and value.get("type") == "rgb":
        return [f'{pad}<rgb name={name} value="{_numbers(value["value"])}"/>']
    if key == "to_world":
        if "look_at" in value:
            origin, target, up = value["look_at"]
            inner = (f'<lookat origin="{_numbers(origin)}" target="{_numbers(target)}" up="{_numbers(up)}"/>')
        else:
            inner = f'<matrix value="{_numbers(np.ravel(value["matrix"]))}"/>'
        return [f"{pad}<transform name={name}>{inner}</transform>"]
    if isinstance(value, bool):
        return [f'{pad}<boolean name={name} value="{str(value).lower()}"/>']
    if isinstance(value, int):
        return [f'{pad}<integer name={name} value="{value}"/>']
    if isinstance(value, float):
        return [f'{pad}<float name={name} value="{value:.10g}"/>']
    if isinstance(value, str):
        return [f"{pad}<string name={name} value={quoteattr(value)}/>"]
    tag = "vector" if key == "direction" else "point"
    return [f'{pad}<{tag} name={name} value="{_numbers(value)}"/>']


def _numbers(values):
    return ", ".join(f"{float(v):.10g}" for v in values)


def _lights(scene, packed, materials):
    """({name: emitter dict}, terms) of the scene's lights and Ia."""
    emitters, terms = {}, []
    for j, light in enumerate(scene.lights):
        name = light_name(j, light)
        if isinstance(light, DirectionalLight):
            emitters[f"light_{j}"] = {"type": "directional", "direction": (light.direction / np.linalg.norm(
                light.direction)).tolist(), "irradiance": _rgb(math.pi * light.intensity)}
            terms.append(Term(name, "IL", "directional irradiance pi IL", EXACT))
            continue
        scale, fatt = inverse_square(scene, j, light, materials, "point emitter")
        terms.append(fatt)
        rows = packed.lights[packed.lights[:, pk.OWNER] == j]
        if isinstance(light, SpotLight):
            terms.append(uniform_cone(scene, j, light, materials,
                                      "spot emitter, cutoff_angle = beam_width = cutoff: uniform inside the cone"))
            emitters[f"light_{j}"] = {"type": "spot", "intensity": _rgb(math.pi * scale * light.intensity),
                                      "cutoff_angle": float(light.cutoff), "beam_width": float(light.cutoff),
                                      "to_world": {"look_at": (light.position.tolist(),
                                                               (light.position + light.direction).tolist(),
                                                               _perpendicular(light.direction).tolist())}}
            continue
        if isinstance(light, (SphereLight, LineLight)):
            terms.append(sample_points_term(scene, j, light, materials, TARGET))
        elif not isinstance(light, PointLight):
            terms.append(Term(name, "kind", "no mapping", DROPPED))
            continue
        terms.append(Term(name, "IL", "point intensity pi IL", EXACT))
        for s, row in enumerate(rows):
            emitters[f"light_{j}" + (f"_{s}" if len(rows) > 1 else "")] = {
                "type": "point", "position": row[pk.POS:pk.POS + 3].tolist(),
                "intensity": _rgb(math.pi * scale * row[pk.IL:pk.IL + 3])}
    if np.any(packed.ambient > 0):
        emitters["environment"] = {"type": "constant", "radiance": _rgb(packed.ambient)}
    terms.append(Term("scene", "Ia", "constant environment of radiance Ia (what the paths bring)", EXACT))
    same = np.array_equal(np.asarray(scene.ambient, float), np.asarray(scene.render.background, float))
    terms.append(Term("scene", "background", "escaped primary rays see the environment Ia",
                      EXACT if same else DROPPED))
    return emitters, terms


def _material_terms(name, material):
    terms = [Term(name, "kd, Od", "diffuse reflectance kd Od (BRDF kd Od / pi), two-sided", EXACT)]
    if material.ki > 0:
        terms.append(Term(name, "ki", "area emitter radiance ki Od, one-sided (equal where its back is unseen)",
                          EXACT))
    if material.ka > 0:
        terms.append(Term(name, "ka", "not written: the paths bring the environment's light Ia themselves, as "
                          "the path tracer's do", EXACT))
    if material.kr > 0 and _mirror_exact(pk.material_row(material)):
        terms.append(Term(name, "kr", "blendbsdf of weight kr: diffuse kd Od / (1 - kr) and a perfect mirror "
                          "(conductor, material none)", EXACT))
    elif material.kr > 0:
        terms.append(Term(name, "kr", "not written: kd Od / (1 - kr) would exceed 1", DROPPED))
    for term, value, what in (("ks, n", material.ks, "the lecture's highlight (Mitsuba 3 has no Phong BSDF)"),
                              ("kt, ior", material.kt, "refraction")):
        if value > 0:
            terms.append(Term(name, term, f"not written: {what}", DROPPED))
    return terms


def _mirror_exact(row):
    """Whether material row's kr can be a blend weight: kd Od / (1 - kr) at most 1 (kr < 1)."""
    kr = row[pk.KR]
    return kr < 1 and np.all(row[pk.KD] * row[pk.OD:pk.OD + 3] <= 1 - kr)


def _perpendicular(v):
    helper = np.array([0.0, 1.0, 0.0]) if abs(v[1]) < 0.9 * np.linalg.norm(v) else np.array([1.0, 0.0, 0.0])
    return np.cross(v, helper)


def _rgb(c):
    return {"type": "rgb", "value": [float(x) for x in np.broadcast_to(c, 3)]}
