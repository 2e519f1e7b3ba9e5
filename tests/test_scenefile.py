"""Scene files: every bad input gets one line naming the file and the field; round trips."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import shadelab

BAD_INPUTS = [
    ("[render\nwidth = 3",
     "scene.toml: invalid TOML: Expected ']' at the end of a table declaration (at line 1, column 8)"),
    ("[rendr]\nwidth = 3",
     "scene.toml: rendr: unknown key (expected one of render, radiosity, camera, ambient, lights, materials, objects)"),
    ("[ambient]\nintensty = 0.5", "scene.toml: ambient.intensty: unknown key (expected one of intensity)"),
    ('[render]\nwidth = "big"', 'scene.toml: render.width: expected a whole number, got the string "big"'),
    ("[render]\nwidth = 3.5", "scene.toml: render.width: expected a whole number, got 3.5"),
    ('[render]\nshading = "toon"',
     'scene.toml: render.shading: expected one of "flat" | "gouraud" | "phong", got the string "toon"'),
    ('[[lights]]\ntype = "point"\nintensity = 1', "scene.toml: lights[0].position: missing required field"),
    ("[[lights]]\nposition = [0, 1, 2]",
     "scene.toml: lights[0].type: missing required field (one of point | directional | spot | sphere | line)"),
    ('[[lights]]\ntype = "laser"',
     'scene.toml: lights[0].type: unknown type "laser" (expected one of point | directional | spot | sphere | line)'),
    ('[[objects]]\ntype = "teapot"',
     'scene.toml: objects[0].type: unknown type "teapot" (expected one of sphere | plane | box | cylinder | torus | mesh)'),
    ('[[objects]]\ntype = "sphere"\nradius = -1', "scene.toml: objects[0].radius: must be greater than 0, got -1"),
    ('[materials.m]\nka = 0.4\n[[objects]]\ntype = "sphere"\nmaterial = "gold"',
     'scene.toml: objects[0].material: unknown material "gold" (known: "m")'),
    ('[[objects]]\ntype = "mesh"\npath = "nope.obj"', 'scene.toml: objects[0].path: mesh file "nope.obj" does not exist'),
    ('[[lights]]\ntype = "point"\nposition = [0, 0, 0]\n[[lights]]\ntype = "directional"\ndirection = [0, 0, 0]',
     "scene.toml: lights[1].direction: must not be the zero vector (it has no direction)"),
    ('[[lights]]\ntype = "spot"\nposition = [0, 0, 0]\ndirection = [0, 0, 0]',
     "scene.toml: lights[0].direction: must not be the zero vector (it has no direction)"),
    ("[camera]\nfov = nan", "scene.toml: camera.fov: expected a finite number, got nan"),
    ('[[lights]]\ntype = "point"\nposition = [0, inf, 0]',
     "scene.toml: lights[0].position: expected finite numbers, got [0, inf, 0]"),
    ("[camera]\nposition = [0, 1]", "scene.toml: camera.position: expected a list of 3 numbers, got [0, 1]"),
    ("[camera]\nposition = [0, 0, 0]",
     "scene.toml: camera.look_at: must differ from camera.position (the camera has no direction)"),
    ("lights = 3", "scene.toml: lights: expected an array of tables ([[lights]]), got int"),
    ("[materials.m]\nka = 1.5", "scene.toml: materials.m.ka: must be between 0 and 1, got 1.5"),
    ("[materials.m]\nkd = true", "scene.toml: materials.m.kd: expected a number, got the boolean true"),
    ("[materials]\nm = 3", "scene.toml: materials.m: expected a table, got int"),
    ("[ambient]\nintensity = -0.5", "scene.toml: ambient.intensity: each channel must be at least 0, got -0.5"),
    ("[ambient]\nintensity = [1, 2]",
     "scene.toml: ambient.intensity: expected a number or a list of 3 numbers [r, g, b], got [1, 2]"),
    ('[[lights]]\ntype = "spot"\nposition = [0, 0, 0]\ndirection = [0, -1, 0]\ncutoff = 120',
     "scene.toml: lights[0].cutoff: must be between 0 and 90, got 120"),
    ('[[objects]]\ntype = "box"\nsize = [1, 0, 1]', "scene.toml: objects[0].size: each side must be greater than 0"),
]


@pytest.mark.parametrize("text, message", BAD_INPUTS)
def test_bad_scene_text_gives_one_line_naming_file_and_field(text, message):
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.parse_scene(text, source="scene.toml")
    assert str(error.value) == message
    assert "\n" not in str(error.value)


def test_unknown_key_lists_the_known_ones():
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.parse_scene("[render]\nwidht = 3", source="scene.toml")
    assert str(error.value).startswith("scene.toml: render.widht: unknown key (expected one of width, height, shading")


def test_missing_scene_file(tmp_path):
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.load_scene(tmp_path / "none.toml")
    assert str(error.value) == f"{tmp_path / 'none.toml'}: file not found"


def test_mesh_paths_are_relative_to_the_scene_file(tmp_path, examples_dir):
    scene = shadelab.load_scene(examples_dir / "knot_mesh.toml")
    assert len(scene.objects[0].mesh.faces) == 7680


def test_scene_file_keys_are_the_constructor_arguments():
    scene = shadelab.parse_scene('''
        [render]
        width = 20
        height = 10
        [camera]
        position = [0, 1, 5]
        [ambient]
        intensity = [0.1, 0.2, 0.3]
        [[lights]]
        type = "spot"
        position = [0, 3, 0]
        direction = [0, -1, 0]
        cutoff = 20
        exponent = 4
        [materials.gold]
        color = [1, 0.8, 0.2]
        ks = 0.9
        specular = "blinn"
        [[objects]]
        type = "torus"
        major_radius = 1.5
        material = "gold"
        rotate = [90, 0, 0]
    ''')
    assert (scene.render.width, scene.render.height) == (20, 10)
    assert_array_equal(scene.ambient, [0.1, 0.2, 0.3])
    assert isinstance(scene.lights[0], shadelab.SpotLight) and scene.lights[0].cutoff == 20
    assert scene.materials["gold"].specular == "blinn"
    assert isinstance(scene.objects[0], shadelab.Torus) and scene.objects[0].major_radius == 1.5


def test_dump_then_load_renders_the_same_image(examples_dir):
    for path in sorted(examples_dir.glob("*.toml")):
        scene = shadelab.load_scene(path)
        again = shadelab.parse_scene(shadelab.dump_scene(scene), source="dumped")
        kwargs = dict(width=64, height=48)
        assert_array_equal(shadelab.render(scene, **kwargs), shadelab.render(again, **kwargs)), path


def test_a_scalar_intensity_means_all_three_channels():
    scene = shadelab.parse_scene('[[lights]]\ntype = "point"\nposition = [1, 2, 3]\nintensity = 0.7')
    assert_array_equal(scene.lights[0].intensity, [0.7, 0.7, 0.7])
    assert np.all(shadelab.parse_scene("[ambient]\nintensity = 0.5").ambient == 0.5)
