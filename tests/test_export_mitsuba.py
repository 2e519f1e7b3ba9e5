"""The Mitsuba 3 export: Mitsuba itself, loading the written XML (and its PLY meshes), renders
diffuse and emitter scenes as shadelab's path tracer does, within the noise of the two."""

import dataclasses

import numpy as np
import pytest

import shadelab
from shadelab.convention import mitsuba as target
from shadelab.convention.terms import EXACT

mi = pytest.importorskip("mitsuba", reason="Mitsuba 3 is not installed (pip install mitsuba)")
SIZE, SPP = 16, 256


def small(scene):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=SIZE, height=SIZE, samples=SPP,
                                                                 denoise=False))


def point_lit_room():
    """A closed diffuse box seen from inside, a diffuse cube on its floor (a mesh), one point
    light of the physical 1/d^2 and Ia = 0: every term exact in Mitsuba's units."""
    wall = shadelab.Material(color=[0.8, 0.7, 0.6], ka=0.0, kd=0.7, ks=0.0)
    cube = shadelab.Material(color=[0.3, 0.5, 0.8], ka=0.0, kd=0.9, ks=0.0)
    walls = [shadelab.Plane(point=p, normal=n, size=4, material="wall") for p, n in (
        ([0, 0, 0], [0, 1, 0]), ([0, 4, 0], [0, -1, 0]), ([-2, 2, 0], [1, 0, 0]), ([2, 2, 0], [-1, 0, 0]),
        ([0, 2, -2], [0, 0, 1]), ([0, 2, 2], [0, 0, -1]))]
    # every surface at least 1 from the light, where fatt = min(1, 1/d^2) is 1/d^2
    return shadelab.Scene(
        render=shadelab.RenderSettings(renderer="pathtrace", max_depth=4, seed=3),
        camera=shadelab.Camera(position=[0, 2, 1.9], look_at=[0, 1.6, 0], fov=70),
        lights=[shadelab.PointLight(position=[0.3, 2.5, 0.2], intensity=2.0, attenuation=[0, 0, 1])],
        materials={"wall": wall, "cube": cube},
        objects=walls + [shadelab.Box(center=[0.3, 0.5, -0.6], size=[1, 1, 1], material="cube")])


def mitsuba_image(tmp_path, scene):
    written = shadelab.export(scene, tmp_path / "scene.xml")
    assert {t.status for t in written.terms} == {EXACT}, [t.line() for t in written.terms if t.status != EXACT]
    mi.set_variant("scalar_rgb")
    loaded = mi.load_file(str(tmp_path / "scene.xml"))
    return np.array(mi.render(loaded, spp=SPP, seed=1), dtype=np.float64), written.files


def with_mirror(scene):
    """The scene with a sphere that is half a mirror (kr 0.5) on a diffuse kd 0.4."""
    mirror = shadelab.Material(color=[0.9, 0.9, 0.8], ka=0.0, kd=0.4, ks=0.0, kr=0.5)
    return dataclasses.replace(scene, materials={**scene.materials, "mirror": mirror},
                               objects=scene.objects + [shadelab.Sphere(center=[-0.3, 0.35, 0.2], radius=0.3,
                                                                        material="mirror")])


SCENES = {"Cornell box": lambda root: shadelab.load_scene(root / "examples" / "cornell_box.toml"),
          "Cornell box with a mirror sphere": lambda root: with_mirror(
              shadelab.load_scene(root / "examples" / "cornell_box.toml")),
          "point-lit room with a mesh": lambda root: point_lit_room()}


@pytest.mark.parametrize("name", SCENES)
def test_mitsuba_renders_the_export_as_the_path_tracer_does(tmp_path, examples_dir, name):
    scene = small(SCENES[name](examples_dir.parent))
    theirs, files = mitsuba_image(tmp_path, scene)
    ours, aovs = shadelab.render(scene, progress=False, aovs=True)
    ours = np.asarray(ours, dtype=np.float64)
    # the image mean's standard error, the same for each renderer of SPP paths a pixel
    error = np.sqrt(np.sum(aovs["variance"]) / SPP) / aovs["variance"].size
    assert abs(theirs.mean() - ours.mean()) <= 4 * np.sqrt(2) * error, (theirs.mean(), ours.mean(), error)
    # and pixel by pixel, in 4 x 4 blocks, at the same noise
    blocks = (SIZE // 4, 4, SIZE // 4, 4, 3)
    block_error = np.sqrt(aovs["variance"].reshape(blocks).sum(axis=(1, 3)) / SPP) / 16
    difference = np.abs(theirs.reshape(blocks).mean(axis=(1, 3)) - ours.reshape(blocks).mean(axis=(1, 3)))
    assert np.all(difference <= 5 * np.sqrt(2) * block_error + 1e-3)
    assert ".ply" in [p.suffix for p in files] and all(p.exists() for p in files)     # the boxes, as meshes


def test_the_physical_units():
    scene = point_lit_room()
    description, _ = target.description(scene)
    assert description["light_0"]["intensity"]["value"] == pytest.approx([2.0 * np.pi] * 3)
    assert description["integrator"]["max_depth"] == scene.render.max_depth + 2
    wall = description["rectangle_0"]["bsdf"]["bsdf"]["reflectance"]["value"]
    assert wall == pytest.approx(0.7 * np.array([0.8, 0.7, 0.6]))


def test_other_attenuations_and_highlights_are_marked():
    scene = point_lit_room()
    scene.lights[0].attenuation = np.array([1.0, 0.0, 0.0])
    scene.materials["cube"].ks = 0.4
    _, terms = target.description(scene)
    fatt = [t for t in terms if t.term == "fatt"][0]
    assert fatt.status == "approximate" and fatt.error > 1
    assert [t.status for t in terms if t.term == "ks, n"] == ["dropped"]


def reference_scene(light):
    """The reference sphere alone (radius 1 about look_at) under ``light``, Ia = 0."""
    material = shadelab.Material(color=[0.8, 0.7, 0.5], ka=0.0, kd=0.8, ks=0.0)
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=64, height=64, renderer="raytrace", max_depth=0, shadows=False),
        camera=shadelab.Camera(position=[0, 0, 6], look_at=[0, 0, 0], fov=25), lights=[light],
        materials={"m": material}, objects=[shadelab.Sphere(center=[0, 0, 0], radius=1.0, material="m")])


@pytest.mark.parametrize("term, light", [
    ("fatt", shadelab.PointLight(position=[2, 2, 3], intensity=0.8, attenuation=[1, 0.1, 0])),
    ("spot", shadelab.SpotLight(position=[0.5, 1, 4], direction=[-0.5, -1, -4], cutoff=20, exponent=30,
                                intensity=16.0, attenuation=[0, 0, 1]))])
def test_the_predicted_error_of_an_approximate_light_is_what_mitsuba_shows(tmp_path, term, light):
    scene = reference_scene(light)
    written = shadelab.export(scene, tmp_path / "scene.xml")
    (predicted,) = [t for t in written.terms if t.term == term]
    assert predicted.status == "approximate" and predicted.error > 5
    mi.set_variant("scalar_rgb")
    theirs = np.array(mi.render(mi.load_file(str(tmp_path / "scene.xml")), spp=SPP, seed=1), dtype=np.float64)
    ours = np.asarray(shadelab.render(scene, progress=False), dtype=np.float64)
    difference = 255 * np.abs(np.clip(theirs, 0, 1) - np.clip(ours, 0, 1)).max(axis=-1)
    # inside the outline (Mitsuba's samples spread over each pixel), away from the spot's edge
    hit = ours.max(axis=-1) > 0
    inside = hit & np.roll(hit, 1, 0) & np.roll(hit, -1, 0) & np.roll(hit, 1, 1) & np.roll(hit, -1, 1)
    assert predicted.error - 2 <= difference[inside].max() <= predicted.error + 2
