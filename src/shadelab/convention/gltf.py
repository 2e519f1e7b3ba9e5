"""glTF 2.0 with KHR_lights_punctual, KHR_materials_specular and KHR_materials_emissive_strength.

The formulas are the specification's (the glTF 2.0 specification, registry.khronos.org/glTF,
appendix B "BRDF implementation", and the extensions' READMEs in KhronosGroup/glTF):

    f = (1 - specular F) baseColor / pi + specular F f_GGX     (metallic 0)
    point, spot: intensity in candela, E = intensity cos / d^2 (no range: never cut off)
    directional: intensity in lux, E = intensity cos
    spot factor: t^2, t = clamp((cos - cos outer) / (cos inner - cos outer), 0, 1)

So with ``specularFactor`` 0 the surface is the path tracer's diffuse kd Od / pi (baseColor =
kd Od) and, in the same units as Mitsuba's, a lecture light of IL is pi IL candela or lux (exact
for fatt = 1/d^2, where d >= 1); ki Od is the emission (``emissiveFactor`` times
``emissiveStrength``). The lecture's highlight, Ia, kr and kt have no place there. Meshes are
the rasterizer's triangles, one primitive per material; ``.glb`` is the binary container of
the same document.
"""

import base64
import json
import math
import struct

import numpy as np

from .. import packed as pk
from ..scene.lights import DirectionalLight, LineLight, PointLight, SphereLight, SpotLight
from .terms import (CONE_EDGE, DROPPED, EXACT, Term, column_major, inverse_square, light_name, sample_points_term,
                    uniform_cone, used_materials)

TARGET = "glTF 2.0"


def document(scene):
    """(glTF JSON dict, binary buffer bytes, terms) of ``scene``."""
    from ..packed import pack

    packed = pack(scene, "raster")
    materials = used_materials(packed)
    rows = np.unique(packed.material_ids)
    blob, views, accessors = bytearray(), [], []

    def accessor(array, kind, component, target=None):
        data = np.ascontiguousarray(array).tobytes()
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data),
                      **({"target": target} if target else {})})
        blob.extend(data + b"\0" * (-len(data) % 4))
        entry = {"bufferView": len(views) - 1, "componentType": component, "count": len(array), "type": kind}
        if kind == "VEC3":
            entry["min"], entry["max"] = np.min(array, axis=0).tolist(), np.max(array, axis=0).tolist()
        accessors.append(entry)
        return len(accessors) - 1

    primitives = []
    for index, m in enumerate(rows):
        faces = np.flatnonzero(packed.material_ids == m)
        positions = packed.triangles[faces].reshape(-1, 3).astype(np.float32)
        normals = packed.vertex_normals[faces].reshape(-1, 3).astype(np.float32)
        primitives.append({"attributes": {"POSITION": accessor(positions, "VEC3", 5126, 34962),
                                          "NORMAL": accessor(normals, "VEC3", 5126, 34962)},
                           "indices": accessor(np.arange(len(positions), dtype=np.uint32), "SCALAR", 5125, 34963),
                           "material": index})
    gltf_materials, terms, extensions = [], [], set()
    by_row = dict(zip(np.unique(np.concatenate([packed.material_ids, packed.sphere_material_ids,
                                                packed.plane_material_ids])), materials))
    for m in rows:
        name, material = by_row[m]
        entry, material_terms = _material(name, material)
        extensions.update(entry.get("extensions", {}))
        gltf_materials.append(entry)
        terms += material_terms
    nodes = [{"mesh": 0}] if primitives else []
    camera, camera_terms = _camera(scene)
    nodes.append({"camera": 0, "matrix": column_major(np.linalg.inv(scene.camera.view_matrix()))})
    terms += camera_terms
    lights = []
    for j, light in enumerate(scene.lights):
        light_rows = packed.lights[packed.lights[:, pk.OWNER] == j]
        for entry, matrix in _lights(scene, j, light, light_rows, materials, terms):
            lights.append(entry)
            nodes.append({"matrix": column_major(matrix),
                          "extensions": {"KHR_lights_punctual": {"light": len(lights) - 1}}})
    if lights:
        extensions.add("KHR_lights_punctual")
    if np.any(scene.ambient > 0):
        terms.append(Term("scene", "Ia", "not written: glTF has no ambient light", DROPPED))
    result = {"asset": {"version": "2.0", "generator": "shadelab"}, "scene": 0,
              "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes, "cameras": [camera],
              "materials": gltf_materials, "accessors": accessors, "bufferViews": views,
              "buffers": [{"byteLength": len(blob)}]}
    if primitives:
        result["meshes"] = [{"primitives": primitives}]
    if lights:
        result["extensions"] = {"KHR_lights_punctual": {"lights": lights}}
    if extensions:
        result["extensionsUsed"] = sorted(extensions)
    return result, bytes(blob), terms


def convert(scene, file_name):
    """({``file_name``: bytes}, terms): a .gltf file (the buffer inside, base64) or, for a ``file_name``
    ending in .glb, the binary container (a JSON chunk and a BIN chunk)."""
    result, blob, terms = document(scene)
    if not file_name.lower().endswith(".glb"):
        result["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
        return {file_name: json.dumps(result, indent=1).encode()}, terms
    text = json.dumps(result).encode()
    text += b" " * (-len(text) % 4)
    chunks = struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(blob), 0x004E4942) + blob
    return {file_name: struct.pack("<III", 0x46546C67, 2, 12 + len(chunks)) + chunks}, terms


def _material(name, material):
    albedo = material.kd * material.color
    emission = material.ki * material.color
    strength = max(1.0, float(np.max(emission)))
    entry = {"pbrMetallicRoughness": {"baseColorFactor": [*map(float, albedo), 1.0], "metallicFactor": 0.0,
                                      "roughnessFactor": 1.0},
             "emissiveFactor": [float(e) / strength for e in emission], "doubleSided": True,
             "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}}
    if strength > 1:
        entry["extensions"]["KHR_materials_emissive_strength"] = {"emissiveStrength": strength}
    terms = [Term(name, "kd, Od", "baseColorFactor = kd Od, metallic 0, specularFactor 0: kd Od / pi", EXACT),
             Term(name, "ki", "emissiveFactor x emissiveStrength = ki Od", EXACT)]
    for term, value, what in (("ka", material.ka, "glTF has no ambient term"),
                              ("ks, n", material.ks, "glTF's highlight is GGX's, not (R.V)^n"),
                              ("kr", material.kr, "no mirror lobe"), ("kt, ior", material.kt, "no refraction")):
        if value > 0:
            terms.append(Term(name, term, f"not written: {what}", DROPPED))
    return entry, terms


def _camera(scene):
    camera = scene.camera
    aspect = scene.render.width / scene.render.height
    if camera.orthographic:
        half = camera.ortho_height / 2
        entry = {"type": "orthographic", "orthographic": {"xmag": half * aspect, "ymag": half, "znear": camera.near,
                                                          "zfar": camera.far}}
        return entry, [Term("camera", "projection", "orthographic, ymag = ortho_height / 2", EXACT)]
    entry = {"type": "perspective", "perspective": {"yfov": math.radians(camera.fov), "aspectRatio": aspect,
                                                    "znear": camera.near, "zfar": camera.far}}
    return entry, [Term("camera", "projection", "perspective, yfov = fov (radians), the node the camera's frame",
                        EXACT)]


def _lights(scene, j, light, rows, materials, terms):
    """[(KHR_lights_punctual light, node matrix (4, 4))] of scene light j, its terms appended."""
    name = light_name(j, light)
    if isinstance(light, DirectionalLight):
        terms.append(Term(name, "IL", "directional, intensity pi IL lux", EXACT))
        return [({"type": "directional"} | _colour(light.intensity),
                 _frame(np.zeros(3), light.direction))]
    scale, fatt = inverse_square(scene, j, light, materials, "punctual light")
    terms.append(fatt)
    if isinstance(light, SpotLight):
        terms.append(uniform_cone(scene, j, light, materials, f"spot, outerConeAngle = cutoff, innerConeAngle "
                                  f"{CONE_EDGE:g} rad less: uniform inside the cone (its edge smoothed over those "
                                  "radians)"))
        outer = math.radians(light.cutoff)
        spot = {"spot": {"innerConeAngle": max(outer - CONE_EDGE, 0.0), "outerConeAngle": outer}}
        return [({"type": "spot", **spot} | _colour(scale * light.intensity), _frame(light.position, light.direction))]
    if isinstance(light, (SphereLight, LineLight)):
        terms.append(sample_points_term(scene, j, light, materials, TARGET))
    elif not isinstance(light, PointLight):
        terms.append(Term(name, "kind", "no mapping", DROPPED))
        return []
    terms.append(Term(name, "IL", "point, intensity pi IL candela", EXACT))
    return [({"type": "point"} | _colour(scale * row[pk.IL:pk.IL + 3]), _frame(row[pk.POS:pk.POS + 3], None))
            for row in rows]


def _colour(intensity):
    """KHR_lights_punctual colour and intensity of the lecture's IL: pi max(IL) times IL / max(IL)."""
    intensity = np.broadcast_to(np.asarray(intensity, dtype=np.float64), 3)
    peak = float(np.max(intensity))
    color = intensity / peak if peak > 0 else np.ones(3)
    return {"color": [float(c) for c in color], "intensity": math.pi * peak}


def _frame(position, direction):
    """(4, 4): a node at ``position`` whose -z is ``direction`` (the way glTF's lights shine)."""
    matrix = np.eye(4)
    matrix[:3, 3] = position
    if direction is not None:
        back = -np.asarray(direction, dtype=np.float64) / np.linalg.norm(direction)
        helper = np.array([0.0, 1.0, 0.0]) if abs(back[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        right = np.cross(helper, back)
        right /= np.linalg.norm(right)
        matrix[:3, 0], matrix[:3, 1], matrix[:3, 2] = right, np.cross(back, right), back
    return matrix
