"""The glTF 2.0 export: trimesh loads it with the triangles and base colours written; the lights
are KHR_lights_punctual's in the physical units; .gltf and .glb hold the same document."""

import json
import math
import struct

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shadelab
from shadelab.convention import gltf
from shadelab.packed import pack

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
