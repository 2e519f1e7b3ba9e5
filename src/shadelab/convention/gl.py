"""OpenGL's fixed-function lighting: the ``glLight*``, ``glMaterial*`` and ``glLightModel*`` values
of a scene, as JSON, with the camera's matrices and the triangles.

The equation is the OpenGL 2.1 specification's (section 2.14.1, "Lighting"), per vertex:

    c = e_cm + a_cm a_cs + sum of lights  att spot (a_cm a_cl + max(n.VP, 0) d_cm d_cl
                                                    + f max(n.h, 0)^s_rm s_cm s_cl)
    att = 1 / (k0 + k1 d + k2 d^2) (1 for a directional light, w = 0), f = 1 where n.VP > 0
    spot = max(-VP.s_dl, 0)^s_rl inside GL_SPOT_CUTOFF, 0 outside (1 for a cutoff of 180)
    h = VP + VP_e, normalized: Blinn's H (GL_LIGHT_MODEL_LOCAL_VIEWER true: VP_e towards the eye)

with GL_SHININESS s_rm and GL_SPOT_EXPONENT s_rl in [0, 128]; the colour is clamped to [0, 1] at
each vertex and (GL_SMOOTH) interpolated across the triangle. So GL_EMISSION = ki Od,
GL_LIGHT_MODEL_AMBIENT = Ia with GL_AMBIENT = ka Od (the lights' GL_AMBIENT 0), GL_DIFFUSE =
kd Od and the light's IL, GL_SPECULAR = ks Os and IL, and Warn's spot are exact; GL_SHININESS
= n is exact for a Blinn highlight of n <= 128 (the lecture's (R.V)^n becomes (N.H)^(4n), as in
MTL); the attenuation k0, k1, k2 = c1, c2, c3 is exact where c1 >= 1 (elsewhere OpenGL has no
min(1, ...)); GL_SMOOTH is the lecture's Gouraud shading. Light positions are world
coordinates: each ``glLightfv(GL_LIGHTi, GL_POSITION, ...)`` is to be called with the
modelview matrix holding ``camera.GL_MODELVIEW`` (OpenGL keeps them in eye space), as are the
spot directions. Matrices are column-major, as ``glLoadMatrixf`` takes them.
"""

import dataclasses
import json

import numpy as np

from .. import packed as pk
from ..scene.lights import DirectionalLight, LineLight, PointLight, SphereLight, SpotLight
from .obj import PHONG_TO_BLINN, blinn_exponent
from .terms import (APPROXIMATE, DROPPED, EXACT, Term, column_major, difference, light_name, material_groups,
                    materials_by_row, reference_radius, reference_sphere, sample_points_term, used_materials, worst)

TARGET = "OpenGL fixed function"
GL_MAX = 128.0          # the largest GL_SHININESS and GL_SPOT_EXPONENT
GL_MAX_LIGHTS = 8       # the lights every implementation has


def convert(scene, file_name):
    """({``file_name``: bytes}, terms): the JSON document of ``scene`` and its [Term]."""
    document, terms = parameters(scene)
    return {file_name: (json.dumps(document, indent=1) + "\n").encode()}, terms


def parameters(scene):
    """(document dict, terms): the OpenGL state and geometry of ``scene``."""
    from ..packed import pack

    packed = pack(scene, "raster")
    materials = used_materials(packed)
    settings, camera = scene.render, scene.camera
    terms = [Term("scene", "Ia", "GL_LIGHT_MODEL_AMBIENT = Ia (the lights' GL_AMBIENT 0)", EXACT),
             Term("scene", "V", "GL_LIGHT_MODEL_LOCAL_VIEWER true: h = VP + VP_e towards the eye", EXACT),
             _shading_term(settings.shading)]
    if settings.casts_shadows("raster"):
        terms.append(Term("scene", "shadows", "not written: fixed-function lighting casts no shadows", DROPPED))
    two_sided = bool(np.any(packed.two_sided))
    document = {
        "glShadeModel": "GL_FLAT" if settings.shading == "flat" else "GL_SMOOTH",
        "glLightModel": {"GL_LIGHT_MODEL_AMBIENT": _rgba(packed.ambient), "GL_LIGHT_MODEL_LOCAL_VIEWER": 1,
                         "GL_LIGHT_MODEL_TWO_SIDE": int(two_sided)},
        "glClearColor": _rgba(settings.background),
        "glViewport": [0, 0, settings.width, settings.height],
        "camera": {"GL_PROJECTION": column_major(camera.projection_matrix(settings.width / settings.height)),
                   "GL_MODELVIEW": column_major(camera.view_matrix())},
        "lights": [], "materials": {}, "meshes": [],
    }
    if two_sided:
        terms.append(Term("scene", "two-sided", "GL_LIGHT_MODEL_TWO_SIDE: a back face takes -n (OpenGL turns it by "
                          "its window orientation, shadelab by its face normal: the same for consistent winding)",
                          EXACT))
    for j, light in enumerate(scene.lights):
        rows = packed.lights[packed.lights[:, pk.OWNER] == j]
        entries, light_terms = _light(scene, j, light, rows, materials)
        document["lights"] += entries
        terms += light_terms
    document["lights"] = [{"light": f"GL_LIGHT{k}", **entry} for k, entry in enumerate(document["lights"])]
    if len(document["lights"]) > GL_MAX_LIGHTS:
        terms.append(Term("scene", "lights", f"{len(document['lights'])} lights: exact where GL_MAX_LIGHTS is at "
                          f"least that (the specification's least is {GL_MAX_LIGHTS})", EXACT))
    by_row = materials_by_row(packed)
    for m, sided, faces in material_groups(packed):
        if f"m{m}" not in document["materials"]:
            name, material = by_row[m]
            document["materials"][f"m{m}"] = material_values(material)
            terms += _material_terms(scene, name, material)
        document["meshes"].append({"material": f"m{m}", "GL_CULL_FACE": not sided,
                                   "positions": np.round(packed.triangles[faces].reshape(-1), 9).tolist(),
                                   "normals": np.round(packed.vertex_normals[faces].reshape(-1), 9).tolist()})
    return document, terms


def shininess(material):
    """GL_SHININESS for a Material: n, or PHONG_TO_BLINN n for (R.V)^n, at most GL_MAX."""
    return min(GL_MAX, blinn_exponent(material))


def material_values(material):
    """The glMaterialfv values (GL_FRONT_AND_BACK) of a Material."""
    return {"GL_EMISSION": _rgba(material.ki * material.color), "GL_AMBIENT": _rgba(material.ka * material.color),
            "GL_DIFFUSE": _rgba(material.kd * material.color),
            "GL_SPECULAR": _rgba(material.ks * material.specular_color), "GL_SHININESS": shininess(material)}


def _shading_term(shading):
    if shading == "gouraud":
        return Term("scene", "shading", "GL_SMOOTH: the model at each vertex, interpolated (OpenGL clamps each "
                    "vertex's colour to [0, 1] first: exact where no vertex's I exceeds 1)", EXACT)
    if shading == "flat":
        return Term("scene", "shading", "not written: GL_FLAT colours a triangle by its last vertex, not by the "
                    "model at its centroid", DROPPED)
    return Term("scene", "shading", "not written: fixed-function OpenGL lights per vertex (GL_SMOOTH is the "
                "lecture's Gouraud), not per pixel", DROPPED)


def _material_terms(scene, name, material):
    terms = [Term(name, "ki", "GL_EMISSION = ki Od", EXACT), Term(name, "ka", "GL_AMBIENT = ka Od", EXACT),
             Term(name, "kd", "GL_DIFFUSE = kd Od", EXACT), Term(name, "ks, Os", "GL_SPECULAR = ks Os", EXACT)]
    wanted = blinn_exponent(material)
    if material.ks == 0:
        terms.append(Term(name, "n", f"GL_SHININESS = {shininess(material):.6g} (no highlight: ks = 0)", EXACT))
    elif material.specular == "blinn" and wanted <= GL_MAX:
        terms.append(Term(name, "n", f"GL_SHININESS = {shininess(material):.6g}: (N.H)^n", EXACT))
    else:
        target = dataclasses.replace(material, specular="blinn", n=shininess(material))
        error = difference(scene.camera, (material, scene.lights, scene.ambient), (target, scene.lights, scene.ambient))
        how = f"(N.H)^({PHONG_TO_BLINN:g} n) for (R.V)^n" if material.specular == "phong" else "(N.H)^n"
        cap = f", capped at {GL_MAX:g}" if wanted > GL_MAX else ""
        terms.append(Term(name, "n", f"GL_SHININESS = {shininess(material):.6g}: {how}{cap}", APPROXIMATE, error))
    for term, value, what in (("kr", material.kr, "no mirror rays"), ("kt, ior", material.kt, "no refraction")):
        if value > 0:
            terms.append(Term(name, term, f"not written: {what}", DROPPED))
    return terms


def uncapped(light, points):
    """``light`` with OpenGL's attenuation 1 / (c1 + c2 d + c3 d^2), no min(1, ...), in the
    lecture's terms at ``points`` (P, 3): intensity K IL and attenuation K c, K = 1 / the least
    c1 + c2 d + c3 d^2 there where that is below 1 (so that the lecture's cap never binds)."""
    d = np.linalg.norm(points[:, None, :] - _positions(light)[None], axis=-1)
    c1, c2, c3 = light.attenuation
    least = float(np.min(c1 + c2 * d + c3 * d * d, initial=np.inf))
    k = 1.0 / least if 0 < least < 1 else 1.0
    return dataclasses.replace(light, intensity=k * light.intensity, attenuation=k * np.asarray(light.attenuation))


def _positions(light):
    rows = pk.light_rows(light)
    return rows[:, pk.POS:pk.POS + 3]


def _light(scene, j, light, rows, materials):
    """([glLight values], terms) of scene light j (rows: its packed rows)."""
    name = light_name(j, light)
    if isinstance(light, DirectionalLight):
        row = rows[0]
        return ([_light_values(row, [*(-row[pk.DIR:pk.DIR + 3]), 0.0])],
                [Term(name, "L", "GL_POSITION = (-direction, 0): a directional light, att = 1", EXACT),
                 Term(name, "IL", "GL_DIFFUSE = GL_SPECULAR = IL", EXACT)])
    if not isinstance(light, (PointLight, SpotLight, SphereLight, LineLight)):
        return [], [Term(name, "kind", "no mapping", DROPPED)]
    terms = [Term(name, "IL", "GL_DIFFUSE = GL_SPECULAR = IL", EXACT)]
    mapping = "GL_CONSTANT, GL_LINEAR, GL_QUADRATIC_ATTENUATION = c1, c2, c3: 1 / (c1 + c2 d + c3 d^2)"
    if light.attenuation[0] >= 1:
        terms.append(Term(name, "fatt", mapping + " (c1 >= 1: the lecture's min(1, ...) never binds)", EXACT))
    else:
        points = reference_sphere(scene.camera, reference_radius(scene.camera, [light]))[0]
        error = worst(scene.camera, [m for _, m in materials], [light], [uncapped(light, points)], scene.ambient)
        terms.append(Term(name, "fatt", mapping + ", no min(1, ...)", APPROXIMATE, error))
    spot = {}
    if isinstance(light, SpotLight):
        spot = {"GL_SPOT_DIRECTION": (light.direction / np.linalg.norm(light.direction)).tolist(),
                "GL_SPOT_CUTOFF": float(light.cutoff), "GL_SPOT_EXPONENT": min(GL_MAX, float(light.exponent))}
        mapping = "GL_SPOT_CUTOFF = cutoff, GL_SPOT_EXPONENT = exponent: max(-L.D, 0)^p inside the cone"
        if light.exponent <= GL_MAX:
            terms.append(Term(name, "spot", mapping, EXACT))
        else:
            capped = dataclasses.replace(light, exponent=GL_MAX)
            terms.append(Term(name, "spot", mapping + f", capped at {GL_MAX:g}", APPROXIMATE,
                              worst(scene.camera, [m for _, m in materials], [light], [capped], scene.ambient)))
    if isinstance(light, (SphereLight, LineLight)):
        terms.append(sample_points_term(scene, j, light, materials, TARGET))
    return [_light_values(row, [*row[pk.POS:pk.POS + 3], 1.0], row[pk.ATT:pk.ATT + 3], spot) for row in rows], terms


def _light_values(row, position, attenuation=(1.0, 0.0, 0.0), spot=None):
    """The glLightfv values of light row ``row``."""
    k0, k1, k2 = (float(c) for c in attenuation)
    return {"GL_POSITION": [float(x) for x in position], "GL_AMBIENT": [0.0, 0.0, 0.0, 1.0],
            "GL_DIFFUSE": _rgba(row[pk.IL:pk.IL + 3]), "GL_SPECULAR": _rgba(row[pk.IL:pk.IL + 3]),
            "GL_CONSTANT_ATTENUATION": k0, "GL_LINEAR_ATTENUATION": k1, "GL_QUADRATIC_ATTENUATION": k2,
            **(spot or {"GL_SPOT_CUTOFF": 180.0})}


def _rgba(c):
    return [*(float(x) for x in np.broadcast_to(np.asarray(c, dtype=np.float64), 3)), 1.0]
