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
the rasterizer's triangles, one primitive per material and sidedness (an open surface's
material ``doubleSided``); ``.glb`` is the binary container of the same document.
``read_scene`` reads a glTF file back into a Scene by the same mapping.
"""

import base64
import json
import math
import struct
from pathlib import Path

import numpy as np

from .. import packed as pk
from ..scene.lights import DirectionalLight, LineLight, PointLight, SphereLight, SpotLight
from .terms import (CONE_EDGE, DROPPED, EXACT, INVERSE_SQUARE, Term, column_major, inverse_square, light_name,
                    material_groups, materials_by_row, sample_points_term, uniform_cone, used_materials)

TARGET = "glTF 2.0"


def document(scene):
    """(glTF JSON dict, binary buffer bytes, terms) of ``scene``."""
    from ..packed import pack

    packed = pack(scene, "raster")
    materials = used_materials(packed)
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

    by_row = materials_by_row(packed)
    names = {row: name for name, row in packed.material_rows.items()}
    primitives, gltf_materials, terms, extensions = [], [], [], set()
    for m, sided, faces in material_groups(packed):     # an open surface's material is doubleSided
        name, material = by_row[m]
        positions = packed.triangles[faces].reshape(-1, 3).astype(np.float32)
        normals = packed.vertex_normals[faces].reshape(-1, 3).astype(np.float32)
        primitives.append({"attributes": {"POSITION": accessor(positions, "VEC3", 5126, 34962),
                                          "NORMAL": accessor(normals, "VEC3", 5126, 34962)},
                           "indices": accessor(np.arange(len(positions), dtype=np.uint32), "SCALAR", 5125, 34963),
                           "material": len(gltf_materials)})
        entry = _material(material, names.get(m, f"material row {m}"), sided)
        extensions.update(entry.get("extensions", {}))
        gltf_materials.append(entry)
    for name, material in (by_row[m] for m in np.unique(packed.material_ids)):
        terms += _material_terms(name, material)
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


def _material(material, name, double_sided):
    """The glTF material entry of a Material: kd Od as the base colour, ki Od as the emission."""
    albedo = material.kd * material.color
    emission = material.ki * material.color
    strength = max(1.0, float(np.max(emission)))
    entry = {"name": name, "pbrMetallicRoughness": {"baseColorFactor": [*map(float, albedo), 1.0],
                                                    "metallicFactor": 0.0, "roughnessFactor": 1.0},
             "emissiveFactor": [float(e) / strength for e in emission], "doubleSided": bool(double_sided),
             "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}}
    if strength > 1:
        entry["extensions"]["KHR_materials_emissive_strength"] = {"emissiveStrength": strength}
    return entry


def _material_terms(name, material):
    terms = [Term(name, "kd, Od", "baseColorFactor = kd Od, metallic 0, specularFactor 0: kd Od / pi", EXACT),
             Term(name, "ki", "emissiveFactor x emissiveStrength = ki Od", EXACT)]
    for term, value, what in (("ka", material.ka, "glTF has no ambient term"),
                              ("ks, n", material.ks, "glTF's highlight is GGX's, not (R.V)^n"),
                              ("kr", material.kr, "no mirror lobe"), ("kt, ior", material.kt, "no refraction")):
        if value > 0:
            terms.append(Term(name, term, f"not written: {what}", DROPPED))
    return terms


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


COMPONENTS = {5120: "i1", 5121: "u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
GLB_MAGIC, GLB_JSON, GLB_BIN = 0x46546C67, 0x4E4F534A, 0x004E4942
LIGHTS_FIELD = "extensions.KHR_lights_punctual.lights"


def read_scene(path):
    """A Scene from a glTF 2.0 file (.gltf, or the binary .glb), as ``convert`` writes one and as
    the specification defines it: the inverse of the mapping above.

    Each triangle primitive becomes a mesh object in world space, closed unless its material is
    ``doubleSided``; a material becomes kd Od = baseColorFactor (kd its largest channel) and
    ki Od = emissiveFactor x emissiveStrength (ka = ks = 0: glTF has no ambient term and its
    GGX highlight is not read); a light of intensity I and colour C is IL = I C / pi with
    fatt = 1/d^2, a spot's cone of outerConeAngle uniform (innerConeAngle and ``range`` are not
    read: each such value is a warning line, as is an emission that is no multiple of the base
    colour). The first camera on the scene's nodes sets the view: its node's -z the forward
    direction, y the up, look_at where the forward axis passes nearest the meshes' centre, the
    image's height the default width / aspectRatio. Ia is 0. Every bad value raises the
    SceneError naming the file and the field."""
    from ..scene.fields import SceneError

    path = Path(path)
    document, binary = _document(path)
    try:
        return _scene(path, document, binary)
    except SceneError as error:
        raise (error if error.source else SceneError(error.reason, error.field, path)) from None


def _document(path):
    """(JSON dict, the GLB's BIN chunk or None) of the file at ``path``."""
    from ..scene.fields import SceneError

    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise SceneError("file not found", source=path) from None
    except OSError as error:
        raise SceneError(f"cannot read the file: {(error.strerror or 'unreadable').lower()}", source=path) from None
    binary = None
    if data[:4] == struct.pack("<I", GLB_MAGIC):
        if len(data) < 20:
            raise SceneError(f"a glTF binary of {len(data)} bytes, shorter than its 20-byte header", source=path)
        _, version, length = struct.unpack("<III", data[:12])
        json_length, json_type = struct.unpack("<II", data[12:20])
        if version != 2 or json_type != GLB_JSON or 20 + json_length > len(data):
            raise SceneError(f"not a glTF 2.0 binary: version {version}, first chunk {json_type:#x} of "
                             f"{json_length} bytes in {len(data)}", source=path)
        text, rest = data[20:20 + json_length], data[20 + json_length:]
        if len(rest) >= 8 and struct.unpack("<I", rest[4:8])[0] == GLB_BIN:
            binary = rest[8:8 + struct.unpack("<I", rest[:4])[0]]
    else:
        text = data
    try:
        document = json.loads(text)
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise SceneError(f"not glTF: not JSON ({error})", source=path) from None
    if not isinstance(document, dict) or str(document.get("asset", {}).get("version", "")).split(".")[0] != "2":
        raise SceneError("not glTF 2.0: no asset.version 2.0", "asset.version", path)
    return document, binary


def _scene(path, document, binary):
    import warnings

    from ..scene.camera import Camera
    from ..scene.fields import SceneError
    from ..scene.objects import MeshObject
    from ..scene.scene import RenderSettings, Scene

    def warn(field, text):
        warnings.warn(f"{path}: {field}: {text}", stacklevel=4)

    buffers = [_buffer(path, i, entry, binary) for i, entry in enumerate(document.get("buffers", []))]

    def read(index, field):
        return _accessor(document, buffers, index, field)

    materials, named = {}, {}
    for i, entry in enumerate(document.get("materials", [])):
        name = str(entry.get("name") or f"material {i}")
        name = name if name not in materials else f"{name} ({i})"
        materials[name] = _read_material(entry, f"materials[{i}]", warn)
        named[i] = (name, bool(entry.get("doubleSided", False)))
    lights_table = document.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    objects, lights, cameras, centres = [], [], [], []
    for node, world in _nodes(document):
        field = f"nodes[{node}]"
        entry = document["nodes"][node]
        if "mesh" in entry:
            mesh = _item(document, "meshes", entry["mesh"], f"{field}.mesh")
            for k, primitive in enumerate(mesh.get("primitives", [])):
                where = f"meshes[{entry['mesh']}].primitives[{k}]"
                if primitive.get("mode", 4) != 4:
                    raise SceneError(f"mode {primitive['mode']}: only triangles (mode 4) are read", f"{where}.mode")
                attributes = primitive.get("attributes", {})
                if "POSITION" not in attributes:
                    raise SceneError("no POSITION attribute", f"{where}.attributes")
                points = read(attributes["POSITION"], f"{where}.attributes.POSITION")
                faces = (read(primitive["indices"], f"{where}.indices").reshape(-1, 3) if "indices" in primitive
                         else np.arange(len(points)).reshape(-1, 3))
                normals = read(attributes["NORMAL"], f"{where}.attributes.NORMAL") if "NORMAL" in attributes else None
                points = points @ world[:3, :3].T + world[:3, 3]
                if normals is not None:
                    normals = normals @ np.linalg.inv(world[:3, :3])
                if "material" in primitive:
                    _item(document, "materials", primitive["material"], f"{where}.material")
                    name, double = named[primitive["material"]]
                else:
                    name, double = "glTF default", False
                    materials.setdefault(name, _read_material({}, "materials", warn))
                try:
                    objects.append(MeshObject.from_arrays(points, faces, normals, closed=not double, material=name))
                except SceneError as error:
                    raise error.within(where) from None
                centres.append(points.mean(axis=0))
        if "camera" in entry:
            cameras.append((_item(document, "cameras", entry["camera"], f"{field}.camera"), world,
                            f"cameras[{entry['camera']}]"))
        light = entry.get("extensions", {}).get("KHR_lights_punctual")
        if light is not None:
            index = light.get("light")
            if not isinstance(index, int) or not 0 <= index < len(lights_table):
                raise SceneError(f"light {index!r} is not one of the {len(lights_table)} lights",
                                 f"{field}.extensions.KHR_lights_punctual.light")
            try:
                lights.append(_read_light(lights_table[index], world, f"{LIGHTS_FIELD}[{index}]", warn))
            except SceneError as error:
                raise (error if error.field.startswith(LIGHTS_FIELD) else error.within(f"{LIGHTS_FIELD}[{index}]")) \
                    from None
    render, camera = RenderSettings(), Camera()
    if cameras:
        entry, world, field = cameras[0]
        try:
            camera, aspect = _read_camera(entry, world, np.mean(centres, axis=0) if centres else None, field)
        except SceneError as error:
            raise (error if error.field.startswith(field) else error.within(field)) from None
        if aspect:
            render = RenderSettings(height=max(1, round(render.width / aspect)))
    return Scene(render=render, camera=camera, lights=lights, materials=materials, objects=objects)


def _item(document, table, index, field):
    from ..scene.fields import SceneError

    entries = document.get(table, [])
    if not isinstance(index, int) or not 0 <= index < len(entries):
        raise SceneError(f"{index!r} is not one of the {len(entries)} {table}", field)
    return entries[index]


def _buffer(path, i, entry, binary):
    """The bytes of buffers[i]: a data: URI, a file beside ``path``, or the GLB's BIN chunk."""
    from ..scene.fields import SceneError

    field, uri = f"buffers[{i}]", entry.get("uri")
    if uri is None:
        if binary is None or i != 0:
            raise SceneError("no uri, and no binary chunk holds it", field)
        data = binary
    elif uri.startswith("data:"):
        try:
            data = base64.b64decode(uri.split(",", 1)[1], validate=True)
        except (IndexError, ValueError):
            raise SceneError("a data: URI that is not base64", f"{field}.uri") from None
    else:
        from urllib.parse import unquote

        beside = path.parent / unquote(uri)
        try:
            data = beside.read_bytes()
        except OSError as error:
            raise SceneError(f'cannot read "{beside}": {(error.strerror or "unreadable").lower()}',
                             f"{field}.uri") from None
    if len(data) < entry.get("byteLength", 0):
        raise SceneError(f"{len(data)} bytes, fewer than its byteLength {entry['byteLength']}", field)
    return data


def _accessor(document, buffers, index, field):
    """(count, width) float64 (or (count,) int64 for a SCALAR) of accessors[index]."""
    from ..scene.fields import SceneError

    entry = _item(document, "accessors", index, field)
    field = f"accessors[{index}]"
    if "sparse" in entry or "bufferView" not in entry:
        raise SceneError("sparse accessors, and those of no bufferView, are not read", field)
    if entry.get("componentType") not in COMPONENTS or entry.get("type") not in WIDTHS:
        raise SceneError(f"componentType {entry.get('componentType')!r}, type {entry.get('type')!r}: not a glTF "
                         "accessor's", field)
    view = _item(document, "bufferViews", entry["bufferView"], f"{field}.bufferView")
    data = buffers[view.get("buffer", 0)] if view.get("buffer", 0) < len(buffers) else None
    if data is None:
        raise SceneError(f"buffer {view.get('buffer', 0)} is not one of the {len(buffers)} buffers",
                         f"bufferViews[{entry['bufferView']}].buffer")
    dtype, width, count = np.dtype(COMPONENTS[entry["componentType"]]), WIDTHS[entry["type"]], int(entry["count"])
    stride = view.get("byteStride") or dtype.itemsize * width
    start = view.get("byteOffset", 0) + entry.get("byteOffset", 0)
    end = start + stride * (count - 1) + dtype.itemsize * width if count else start
    if end > view.get("byteOffset", 0) + view.get("byteLength", 0) or end > len(data):
        raise SceneError(f"{count} elements from byte {start} reach past its bufferView", field)
    values = np.ndarray((count, width), dtype, buffer=data, offset=start, strides=(stride, dtype.itemsize))
    return values[:, 0].astype(np.int64) if width == 1 else values.astype(np.float64)


def _nodes(document):
    """(node index, world matrix (4, 4)) of every node of the document's scene, parents first."""
    from ..scene.fields import SceneError

    scenes = document.get("scenes", [])
    roots = scenes[document.get("scene", 0)].get("nodes", []) if scenes else range(len(document.get("nodes", [])))
    stack, seen = [(int(r), np.eye(4)) for r in reversed(list(roots))], set()
    while stack:
        node, parent = stack.pop()
        entry = _item(document, "nodes", node, "scenes.nodes")
        if node in seen:
            raise SceneError("a node that is its own ancestor, or has two parents", f"nodes[{node}]")
        seen.add(node)
        world = parent @ _local(entry)
        yield node, world
        stack += [(int(child), world) for child in reversed(entry.get("children", []))]


def _local(entry):
    """(4, 4): a node's matrix, or T R S of its translation, rotation (x, y, z, w) and scale."""
    if "matrix" in entry:
        return np.array(entry["matrix"], dtype=np.float64).reshape(4, 4).T
    x, y, z, w = entry.get("rotation", [0, 0, 0, 1])
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    matrix = np.eye(4)
    matrix[:3, :3] = rotation * np.asarray(entry.get("scale", [1, 1, 1]), dtype=np.float64)
    matrix[:3, 3] = entry.get("translation", [0, 0, 0])
    return matrix


def _read_material(entry, field, warn):
    """The Material of a glTF material entry (see ``read_scene``)."""
    from ..scene.material import Material

    base = np.asarray(entry.get("pbrMetallicRoughness", {}).get("baseColorFactor", [1, 1, 1, 1])[:3], float)
    strength = entry.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
    emission = np.asarray(entry.get("emissiveFactor", [0, 0, 0]), float) * float(strength)
    kd = float(np.max(base))
    color = base / kd if kd > 0 else np.ones(3)
    ki = float(np.max(emission))
    if not np.allclose(ki * color, emission, atol=1e-9):
        warn(f"{field}.emissiveFactor", f"the emission {_listed(emission)} is not a multiple of the base colour "
             f"{_listed(base)}; taken as {ki:g} times Od = {_listed(ki * color)}")
    return Material(color=color, ka=0.0, kd=kd, ks=0.0, ki=ki)


def _read_light(entry, world, field, warn):
    """The scene light of a KHR_lights_punctual entry on a node of matrix ``world``."""
    from ..scene.fields import SceneError

    kind = entry.get("type")
    color = np.asarray(entry.get("color", [1, 1, 1]), dtype=np.float64)
    intensity = float(entry.get("intensity", 1.0)) * color / math.pi
    position, forward = world[:3, 3], -world[:3, 2] / np.linalg.norm(world[:3, 2])
    if "range" in entry:
        warn(f"{field}.range", "not read: the lecture's lights reach everywhere")
    if kind == "directional":
        return DirectionalLight(direction=forward, intensity=intensity)
    if kind == "point":
        return PointLight(position=position, intensity=intensity, attenuation=INVERSE_SQUARE)
    if kind == "spot":
        spot = entry.get("spot", {})
        outer = float(spot.get("outerConeAngle", math.pi / 4))
        if outer - float(spot.get("innerConeAngle", 0.0)) > CONE_EDGE * (1 + 1e-9):
            warn(f"{field}.spot.innerConeAngle", f"not read: the lecture's spot cone has a sharp edge (here within "
                 f"{CONE_EDGE:g} rad of outerConeAngle)")
        return SpotLight(position=position, direction=forward, intensity=intensity, attenuation=INVERSE_SQUARE,
                         cutoff=math.degrees(outer), exponent=0.0)
    raise SceneError(f"{json.dumps(kind)} is not a KHR_lights_punctual light type (use point, spot, directional)",
                     f"{field}.type")


def _read_camera(entry, world, centre, field):
    """(Camera, aspect ratio or None) of a glTF camera on a node of matrix ``world``."""
    from ..scene.camera import Camera
    from ..scene.fields import SceneError

    position, forward, up = world[:3, 3], -world[:3, 2], world[:3, 1]
    forward = forward / np.linalg.norm(forward)
    distance = max(float((centre - position) @ forward) if centre is not None else 1.0, 1e-6)
    look_at = position + distance * forward
    kind = entry.get("type")
    if kind == "perspective":
        values = entry.get("perspective", {})
        far = {"far": float(values["zfar"])} if "zfar" in values else {}
        camera = Camera(position=position, look_at=look_at, up=up, fov=math.degrees(float(values.get("yfov", 0))),
                        near=float(values.get("znear", 0.01)), **far)
        return camera, values.get("aspectRatio")
    if kind == "orthographic":
        values = entry.get("orthographic", {})
        ymag = float(values.get("ymag", 1.0))
        camera = Camera(position=position, look_at=look_at, up=up, projection="orthographic", ortho_height=2 * ymag,
                        near=float(values.get("znear", 0.01)), far=float(values.get("zfar", 1000.0)))
        return camera, float(values.get("xmag", ymag)) / ymag
    raise SceneError(f"{json.dumps(kind)} is not a glTF camera type (use perspective, orthographic)",
                     f"{field}.type")


def _listed(values):
    return "[" + ", ".join(f"{float(v):g}" for v in values) + "]"
