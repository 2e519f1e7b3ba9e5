"""PackedScene: what pack() decides, and the edits that need no packing of the geometry."""

import dataclasses

import numpy as np
import pytest

import shadelab
from numpy.testing import assert_allclose

from shadelab import packed as pk
from shadelab.scene.lights import Light


def scene_of(**changes):
    scene = shadelab.Scene(
        ambient=0.2,
        lights=[shadelab.PointLight(position=[2, 2, 2]),
                shadelab.SphereLight(position=[-2, 2, 1], radius=0.4, samples=8)],
        materials={"red": shadelab.Material(color=[1, 0, 0]), "blue": shadelab.Material(color=[0, 0, 1], kr=0.5)},
        objects=[shadelab.Sphere(radius=0.5, material="red"), shadelab.Plane(point=[0, -0.5, 0], material="blue")])
    return dataclasses.replace(scene, **changes)


def same_arrays(a, b):
    return all(np.array_equal(x, y) for x, y in zip(a, b) if isinstance(x, np.ndarray))


def test_the_packing_decides_exact_shapes_and_the_seed_in_one_place():
    scene = scene_of()
    assert pk.packing(scene) == (False, 0)
    assert pk.packing(scene, "raytrace", 5) == (True, 5)
    raster, traced = pk.pack(scene), pk.pack(scene, "raytrace")
    assert len(raster.spheres) == 0 and len(raster.triangles) > 100
    assert len(traced.spheres) == 1 and len(traced.planes) == 1 and len(traced.triangles) == 0

def test_the_packing_holds_no_scene_object():
    """The camera and the area lights are packed as arrays: the packed camera gives the
    scene camera's matrix and depths, an AreaLight draws the light's own sample points."""
    scene = scene_of()
    packed = pk.pack(scene)
    scene_parts = (shadelab.Camera, shadelab.Material, Light, shadelab.Sphere, shadelab.Plane)
    held = [packed.camera, *packed.camera, *packed.areas, *(v for area in packed.areas for v in area)]
    assert not any(isinstance(part, scene_parts) for part in [*packed, *held])
    for camera in (scene.camera, shadelab.Camera(position=[1, 2, 5], projection="orthographic", ortho_height=3)):
        seen = packed.with_camera(camera).camera
        for width, height in ((64, 48), (30, 70)):
            assert np.array_equal(seen.world_to_clip(width, height), camera.world_to_clip(width, height))
        points = np.random.default_rng(2).normal(size=(5, 3))
        assert_allclose(seen.depth(points), (points - camera.position) @ camera.basis()[2], rtol=1e-12)
    (area,) = [light for light in scene.lights if isinstance(light, shadelab.SphereLight)]
    (packed_area,) = packed.areas
    assert np.array_equal(packed_area.points(7), area.sample_points(7))


def test_material_and_light_edits_equal_packing_the_edited_scene():
    scene = scene_of()
    packed = pk.pack(scene)
    shiny = shadelab.Material(color=[0, 1, 0], ks=0.9, n=50)
    edited = dataclasses.replace(scene, materials={**scene.materials, "red": shiny})
    assert same_arrays(packed.with_material("red", shiny), pk.pack(edited))
    lights = [shadelab.SpotLight(position=[0, 3, 0], direction=[0, -1, 0])]
    assert same_arrays(packed.with_lights(lights, [0.1, 0.2, 0.3]),
                       pk.pack(dataclasses.replace(scene, lights=lights, ambient=[0.1, 0.2, 0.3])))
    assert packed.with_lights(lights, 0.1).ambient.shape == (3,)
    camera = shadelab.Camera(position=[1, 2, 5])
    assert same_arrays(packed.with_camera(camera).camera, pk.pack(dataclasses.replace(scene, camera=camera)).camera)
    assert packed.with_material("red", shiny).triangles is packed.triangles, "the geometry is not packed again"


def test_each_sample_pass_draws_the_area_lights_afresh():
    scene = scene_of()
    packed = pk.pack(scene)
    assert packed.light_pass(0) is packed.lights
    first, second = packed.light_pass(1), packed.light_pass(2)
    point = first[:, pk.OWNER] == 0
    assert np.array_equal(first[point], packed.lights[point]), "a point light has nothing to draw"
    assert not np.array_equal(first[~point, pk.POS:pk.POS + 3], packed.lights[~point, pk.POS:pk.POS + 3])
    assert not np.array_equal(first, second)
    assert np.array_equal(first, pk.light_table(scene.lights, packed.seed, 1))


def test_no_two_seeds_or_passes_share_an_area_light_draw():
    scene = scene_of()
    area = pk.pack(scene).lights[:, pk.OWNER] != 0        # light 0 is a point light
    draws = [pk.pack(scene, seed=seed).light_pass(s)[area, pk.POS:pk.POS + 3] for seed in range(4) for s in range(4)]
    for i, a in enumerate(draws):
        for b in draws[i + 1:]:
            assert not np.any(np.all(a == b, axis=1)), "a sample point repeats across seeds or passes"


def test_light_rows_pack_degrees_into_cosines_and_area_lights_into_points():
    (spot,) = pk.light_rows(shadelab.SpotLight(position=[0, 3, 0], direction=[0, -2, 0], cutoff=60))
    assert spot[pk.KIND] == pk.SPOT and np.isclose(spot[pk.COS_CUTOFF], 0.5)
    assert np.allclose(spot[pk.DIR:pk.DIR + 3], [0, -1, 0])
    rows = pk.light_rows(shadelab.LineLight(start=[0, 0, 0], end=[1, 0, 0], intensity=0.8, samples=4))
    assert rows.shape == (4, pk.LIGHT_COLUMNS) and np.allclose(rows[:, pk.IL:pk.IL + 3], 0.2)
    assert np.allclose(rows[:, pk.WEIGHT], 0.25) and np.all(rows[:, pk.KIND] == pk.POINT)
    with pytest.raises(TypeError, match="not a light"):
        pk.light_table([object()])


def test_repack_patches_an_edit_as_packing_it_would_and_refuses_another_geometry():
    scene = scene_of()
    packed = pk.pack(scene)
    edited = dataclasses.replace(scene, materials={**scene.materials, "red": shadelab.Material(ks=0.9)},
                                 lights=[shadelab.LineLight(start=[0, 2, 0], end=[1, 2, 0], samples=4)], ambient=0.4,
                                 camera=shadelab.Camera(position=[1, 2, 5]))
    repacked, fresh = pk.repack(packed, scene, edited), pk.pack(edited)
    assert repacked.triangles is packed.triangles, "the geometry is not packed again"
    assert same_arrays(repacked, fresh) and same_arrays(repacked.camera, fresh.camera)
    assert np.array_equal(repacked.light_pass(3), fresh.light_pass(3))
    assert pk.repack(packed, scene, scene) is packed
    assert pk.repack(packed, scene, dataclasses.replace(scene, objects=list(scene.objects))) is None
    assert pk.repack(packed, scene, dataclasses.replace(scene, materials={**scene.materials,
                                                                         "green": shadelab.Material()})) is None
    assert pk.repack(packed, scene, dataclasses.replace(scene, render=shadelab.RenderSettings(seed=4))) is None
