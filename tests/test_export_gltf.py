"""The glTF 2.0 export and import: trimesh loads the export with the triangles and base colours
written; the lights are KHR_lights_punctual's in the physical units; .gltf and .glb hold the same
document; reading it back gives the scene wherever glTF holds the value; every bad file is one
line naming the file and the field."""

import base64
import dataclasses
import json
import math
import struct
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shadelab
from shadelab import packed as pk
from shadelab.convention import gltf, import_scene
from shadelab.packed import pack

from conftest import run

trimesh = pytest.importorskip("trimesh")


def scene():
    red = shadelab.Material(color=[0.9, 0.3, 0.2], ka=0.0, kd=0.7, ks=0.0, ki=2.0)
    grey = shadelab.Material(color=[0.5, 0.6, 0.7], ka=0.0, kd=0.8, ks=0.0)
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=40, height=30),
        lights=[shadelab.PointLight(position=[2, 3, 4], intensity=[0.5, 0.4, 0.2], attenuation=[0, 0, 1]),
                shadelab.DirectionalLight(direction=[-1, -2, -3], intensity=0.7),
                shadelab.SpotLight(position=[0, 3, 0], direction=[0, -1, 0], cutoff=30, exponent=0,
                                   attenuation=[0, 0, 1], intensity=1.5)],
        materials={"red": red, "grey": grey},
        objects=[shadelab.Sphere(center=[-0.6, 0, 0], radius=0.5, subdivisions=2, material="red"),
                 shadelab.Box(center=[0.7, 0, 0], size=[0.6, 0.8, 0.5], material="grey")])


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_trimesh_loads_the_triangles_and_the_base_colours(tmp_path, suffix):
    the_scene = scene()
    written = shadelab.export(the_scene, tmp_path / f"scene{suffix}")
    assert {t.status for t in written.terms} == {"exact"}, [t.line() for t in written.terms if t.status != "exact"]
    loaded = trimesh.load(str(tmp_path / f"scene{suffix}"), force="scene", process=False)
    packed = pack(the_scene, "raster")
    colours = {tuple(np.round(255 * row[0:3] * row[8]).astype(int)) for row in packed.materials[1:]}   # kd Od
    geometry = list(loaded.geometry.values())
    assert {tuple(g.visual.material.baseColorFactor[:3].astype(int)) for g in geometry} == colours
    positions = np.concatenate([g.vertices for g in geometry])
    assert_allclose(np.sort(positions, axis=0), np.sort(packed.triangles.reshape(-1, 3), axis=0), atol=1e-6)


def test_the_binary_container_holds_the_same_document(tmp_path):
    text, _ = gltf.convert(scene(), "a.gltf")
    binary, _ = gltf.convert(scene(), "a.glb")
    document = json.loads(text["a.gltf"])
    data = binary["a.glb"]
    magic, version, length = struct.unpack("<III", data[:12])
    json_length, json_type = struct.unpack("<II", data[12:20])
    assert (magic, version, length, json_type) == (0x46546C67, 2, len(data), 0x4E4F534A)
    inside = json.loads(data[20:20 + json_length])
    uri = document["buffers"][0].pop("uri")
    assert inside == document and uri.startswith("data:application/octet-stream;base64,")


def test_lights_are_punctual_in_physical_units():
    document, _, terms = gltf.document(scene())
    point, directional, spot = document["extensions"]["KHR_lights_punctual"]["lights"]
    # the lecture's IL is pi IL candela (lux), colour IL / max(IL)
    assert point["intensity"] == pytest.approx(0.5 * math.pi) and point["color"] == pytest.approx([1, 0.8, 0.4])
    assert directional["intensity"] == pytest.approx(0.7 * math.pi)
    assert spot["spot"]["outerConeAngle"] == pytest.approx(math.radians(30))
    nodes = [n for n in document["nodes"] if "extensions" in n]
    matrices = [np.array(n["matrix"]).reshape(4, 4).T for n in nodes]
    assert_allclose(matrices[0][:3, 3], [2, 3, 4])
    # a directional or spot light shines along its node's -z
    assert_allclose(-matrices[1][:3, 2], np.array([-1, -2, -3]) / np.sqrt(14), atol=1e-12)
    assert_allclose(-matrices[2][:3, 2], [0, -1, 0], atol=1e-12)
    assert_allclose(matrices[1][:3, :3] @ matrices[1][:3, :3].T, np.eye(3), atol=1e-12)


def test_the_spot_cone_is_uniform_but_for_its_edge():
    # KHR_lights_punctual's spot factor t^2, t = clamp((cos - cos outer) / (cos inner - cos outer), 0, 1)
    outer = math.radians(30)
    inner = outer - gltf.CONE_EDGE
    angles = np.linspace(0, math.radians(40), 4001)
    t = np.clip((np.cos(angles) - math.cos(outer)) / (math.cos(inner) - math.cos(outer)), 0, 1)
    assert np.all(t[angles <= inner] ** 2 == 1) and np.all(t[angles >= outer] == 0)


def test_the_highlight_and_the_ambient_are_dropped_and_other_attenuations_measured():
    the_scene = scene()
    the_scene.materials["grey"].ks = 0.3
    the_scene.ambient = np.full(3, 0.2)
    the_scene.lights[0].attenuation = np.array([1.0, 0.0, 0.0])
    _, _, terms = gltf.document(the_scene)
    status = {(t.part, t.term): t for t in terms}
    assert status[('material "grey"', "ks, n")].status == "dropped"
    assert status[("scene", "Ia")].status == "dropped"
    fatt = status[("lights[0] (point)", "fatt")]
    assert fatt.status == "approximate" and fatt.error > 1


def round_trip(tmp_path, the_scene, suffix):
    shadelab.export(the_scene, tmp_path / f"scene{suffix}")
    with warnings.catch_warnings():
        warnings.simplefilter("error")          # the export's own values need no warning
        return import_scene(tmp_path / f"scene{suffix}")


def sorted_faces(packed):
    """(T, 3, 3) corners, (T, 3, 3) normals, (T, 3) kd Od, (T, 3) ki Od, (T,) two-sided, by corners."""
    rows = packed.materials[packed.material_ids]
    albedo = rows[:, pk.KD, None] * rows[:, pk.OD:pk.OD + 3]
    glow = rows[:, pk.KI, None] * rows[:, pk.OD:pk.OD + 3]
    order = np.lexsort(np.round(packed.triangles.reshape(-1, 9), 5).T)
    return (packed.triangles[order], packed.vertex_normals[order], albedo[order], glow[order],
            packed.two_sided[order])


@pytest.mark.parametrize("suffix", [".gltf", ".glb"])
def test_round_trip_gives_back_what_gltf_holds(tmp_path, suffix):
    the_scene = scene()
    the_scene.objects.append(shadelab.Plane(point=[0, -0.6, 0], size=3, material="grey"))     # an open surface
    back = round_trip(tmp_path, the_scene, suffix)
    before, after = sorted_faces(pack(the_scene, "raster")), sorted_faces(pack(back, "raster"))
    for mine, theirs in zip(before[:2], after[:2]):                # float32 corners and normals
        assert_allclose(theirs, mine, atol=1e-6)
    for mine, theirs in zip(before[2:], after[2:]):                # kd Od, ki Od, the sides exactly
        assert_allclose(theirs, mine, rtol=1e-12)
    assert [type(light) for light in back.lights] == [type(light) for light in the_scene.lights]
    for mine, theirs in zip(the_scene.lights, back.lights):
        assert_allclose(theirs.intensity, mine.intensity, rtol=1e-12)
        for key in ("position", "attenuation", "cutoff", "exponent"):
            if hasattr(mine, key):
                assert_allclose(getattr(theirs, key), getattr(mine, key), rtol=1e-12, atol=1e-12)
        if hasattr(mine, "direction"):
            assert_allclose(theirs.direction, mine.direction / np.linalg.norm(mine.direction), atol=1e-12)
    camera = the_scene.camera
    assert_allclose(back.camera.position, camera.position, atol=1e-12)
    assert_allclose(back.camera.basis(), camera.basis(), atol=1e-12)
    assert back.camera.fov == pytest.approx(camera.fov, rel=1e-12)
    assert back.render.width / back.render.height == the_scene.render.width / the_scene.render.height


def test_the_round_trip_renders_the_same_image(tmp_path):
    the_scene = scene()         # ka = ks = 0, Ia = 0 and inverse-square lights: all glTF holds
    back = round_trip(tmp_path, the_scene, ".glb")
    back = dataclasses.replace(back, render=the_scene.render)
    difference = np.abs(np.asarray(shadelab.render(back, progress=False), dtype=np.float64)
                        - np.asarray(shadelab.render(the_scene, progress=False), dtype=np.float64))
    assert difference.max() < 1e-4


def minimal(tmp_path, **changes):
    """A one-triangle glTF file with a point light, with top-level entries changed."""
    blob = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    document = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0, 1]}],
                "nodes": [{"mesh": 0}, {"translation": [0, 0, 2], "extensions": {"KHR_lights_punctual": {"light": 0}}}],
                "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
                "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
                "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": len(blob)}],
                "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64,"
                             + base64.b64encode(blob).decode()}],
                "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": math.pi}]}}}
    document.update(changes)
    (tmp_path / "a.gltf").write_text(json.dumps(document))
    return tmp_path / "a.gltf"


def test_a_minimal_file_reads_as_the_specification_says(tmp_path):
    read = import_scene(minimal(tmp_path))
    (light,) = read.lights
    assert_allclose(light.position, [0, 0, 2]) and assert_allclose(light.intensity, [1, 1, 1])
    (obj,) = read.objects
    assert_allclose(obj.mesh.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert read.materials["glTF default"].kd == 1.0 and obj.mesh.closed      # doubleSided false: culled


def test_trs_nodes_compose_as_the_specification_says(tmp_path):
    # a parent turned 90 degrees about z, a child moved by x: the child is at y in the world
    quarter = [0, 0, math.sin(math.pi / 4), math.cos(math.pi / 4)]
    path = minimal(tmp_path, scenes=[{"nodes": [0]}], nodes=[
        {"rotation": quarter, "children": [1]},
        {"translation": [1, 0, 0], "scale": [2, 2, 2], "mesh": 0}])
    (obj,) = import_scene(path).objects
    assert_allclose(obj.mesh.vertices, [[0, 1, 0], [0, 3, 0], [-2, 1, 0]], atol=1e-12)


def test_an_emission_that_is_not_a_multiple_of_the_base_colour_is_a_warning_line(tmp_path):
    path = minimal(tmp_path, materials=[{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.25, 1]},
                                         "emissiveFactor": [0.1, 0.2, 0.3]}])
    document = json.loads(path.read_text())
    document["meshes"][0]["primitives"][0]["material"] = 0
    path.write_text(json.dumps(document))
    with pytest.warns(UserWarning) as caught:
        import_scene(path)
    assert [str(w.message) for w in caught] == [
        f"{path}: materials[0].emissiveFactor: the emission [0.1, 0.2, 0.3] is not a multiple of the base colour "
        "[0.5, 0.5, 0.25]; taken as 0.3 times Od = [0.3, 0.3, 0.15]"]


BAD = {
    "not JSON": (lambda p: p.write_text("nope"), "not glTF: not JSON (Expecting value: line 1 column 1 (char 0))"),
    "glTF 1": (lambda p: p.write_text('{"asset": {"version": "1.0"}}'), "asset.version: not glTF 2.0: no "
               "asset.version 2.0"),
    "a light type": ({"extensions": {"KHR_lights_punctual": {"lights": [{"type": "area"}]}}},
                     'extensions.KHR_lights_punctual.lights[0].type: "area" is not a KHR_lights_punctual light type '
                     "(use point, spot, directional)"),
    "lines": ({"meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": 1}]}]},
              "meshes[0].primitives[0].mode: mode 1: only triangles (mode 4) are read"),
    "a short view": ({"bufferViews": [{"buffer": 0, "byteLength": 24}]},
                     "accessors[0]: 3 elements from byte 0 reach past its bufferView"),
    "a missing buffer file": ({"buffers": [{"byteLength": 36, "uri": "missing.bin"}]},
                              'buffers[0].uri: cannot read "{folder}/missing.bin": no such file or directory'),
    "a light index": ({"nodes": [{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 3}}}]},
                      "nodes[1].extensions.KHR_lights_punctual.light: light 3 is not one of the 1 lights"),
    "a spot too wide": ({"extensions": {"KHR_lights_punctual": {"lights": [
        {"type": "spot", "spot": {"outerConeAngle": 2.0, "innerConeAngle": 2.0}}]}}},
        "extensions.KHR_lights_punctual.lights[0].cutoff: must be greater than 0 and at most 90, got 114.592"),
}


@pytest.mark.parametrize("name", BAD)
def test_bad_gltf_is_one_line_naming_the_file_and_the_field(capsys, tmp_path, name):
    change, message = BAD[name]
    path = tmp_path / "a.gltf"
    if callable(change):
        change(path)
    else:
        minimal(tmp_path, **change)
    status, out, err = run(capsys, "export", path, "-o", tmp_path / "out.pov")
    assert (status, out) == (2, "")
    assert err == f"shadelab: {path}: {message.format(folder=tmp_path)}\n"
    assert not (tmp_path / "out.pov").exists()


def test_a_glb_that_is_not_glTF_2(capsys, tmp_path):
    (tmp_path / "a.glb").write_bytes(struct.pack("<IIIII", 0x46546C67, 1, 20, 0, 0))
    status, _, err = run(capsys, "export", tmp_path / "a.glb", "-o", tmp_path / "out.pov")
    assert status == 2
    assert err == (f"shadelab: {tmp_path / 'a.glb'}: not a glTF 2.0 binary: version 1, first chunk 0x0 of 0 bytes "
                   "in 20\n")


def test_a_range_and_a_soft_cone_edge_are_warning_lines(tmp_path):
    path = minimal(tmp_path, nodes=[{"mesh": 0}, {"extensions": {"KHR_lights_punctual": {"light": 0}}}],
                   extensions={"KHR_lights_punctual": {"lights": [
                       {"type": "spot", "range": 5.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}}]}})
    with pytest.warns(UserWarning) as caught:
        (light,) = import_scene(path).lights
    field = f"{path}: extensions.KHR_lights_punctual.lights[0]"
    assert [str(w.message) for w in caught] == [
        f"{field}.range: not read: the lecture's lights reach everywhere",
        f"{field}.spot.innerConeAngle: not read: the lecture's spot cone has a sharp edge (here within 0.001 rad of "
        "outerConeAngle)"]
    assert light.cutoff == pytest.approx(math.degrees(0.5)) and light.exponent == 0
    assert_allclose(light.direction, [0, 0, -1])            # a light node shines along its -z


def test_an_orthographic_camera_round_trips(tmp_path):
    the_scene = scene()
    the_scene.camera = shadelab.Camera(position=[1, 2, 6], look_at=[0, 0, 0], projection="orthographic",
                                       ortho_height=3.0)
    back = round_trip(tmp_path, the_scene, ".gltf")
    assert back.camera.orthographic and back.camera.ortho_height == pytest.approx(3.0, rel=1e-12)
    assert_allclose(back.camera.basis(), the_scene.camera.basis(), atol=1e-12)
    assert back.render.width / back.render.height == pytest.approx(40 / 30, rel=1e-12)
