"""One field of a Scene replaced by its path: through the part's constructor, errors naming the field."""

import numpy as np
import pytest

import shadelab
from shadelab.scene.edit import field_value, with_field


@pytest.fixture
def scene(examples_dir):
    return shadelab.load_scene(examples_dir / "slide14_specular_n.toml")


def test_each_kind_of_path_reaches_its_field(scene):
    edits = {"ambient.intensity": 0.25, "render.shading": "gouraud", "radiosity.hemicube": 64,
             "camera.position": [0, 1, 6], "materials.left.ks": 0.3, "lights[0].intensity": [1, 0.5, 0.25],
             "objects[2].center": [1.5, 0, 0]}
    edited = scene
    for field, value in edits.items():
        edited = with_field(edited, field, value)
    for field, value in edits.items():
        stored = field_value(edited, field)             # an RGB value given as one number is three
        assert np.array_equal(stored, np.broadcast_to(value, np.shape(stored)))
    assert field_value(scene, "materials.left.ks") == 0.8          # the scene given is left as it was
    assert field_value(edited, "materials.center.ks") == 0.8


def test_a_quoted_material_name(scene):
    scene = shadelab.Scene(materials={"a b": shadelab.Material()})
    assert field_value(with_field(scene, 'materials."a b".kd', 0.1), 'materials."a b".kd') == 0.1


def test_a_mesh_path_is_relative_to_the_base_folder(examples_dir):
    scene = shadelab.load_scene(examples_dir / "knot_mesh.toml")
    moved = with_field(scene, "objects[0].path", "meshes/knot.obj", base=examples_dir)
    assert moved.objects[0].path == str(examples_dir / "meshes/knot.obj")
    assert moved.objects[0].mesh is not scene.objects[0].mesh            # read again from the file


BAD = [
    ("materials.left.nn", 1,
     "materials.left.nn: unknown key (expected one of color, specular_color, ki, ka, kd, ks, n, specular, normalization, "
     "kr, kt, ior)"),
    ("materials.shiny.n", 1, 'materials.shiny: no material named "shiny" (known: "left", "center", "right")'),
    ("lights[3].intensity", 1, "lights[3]: no such light (the scene has 1)"),
    ("objects[9].center", [0, 0, 0], "objects[9]: no such object (the scene has 3)"),
    ("shading", "flat", "shading: unknown field (expected one of ambient.intensity, render.*, radiosity.*, camera.*, "
                        "materials.NAME.*, lights[J].*, objects[K].*)"),
    ("materials.left.ks", 2, "materials.left.ks: must be between 0 and 1, got 2"),
    ("materials.left.n", "big", 'materials.left.n: expected a number, got the string "big"'),
    ("camera.position", [0, 0], "camera.position: expected a list of 3 numbers, got [0, 0]"),
    ("camera.look_at", [0, 0, 6], "camera.look_at: must differ from camera.position (the camera has no direction)"),
    ("objects[0].material", "glass",
     'objects[0].material: unknown material "glass" (known: "left", "center", "right")'),
    ("objects[0].path", "a.obj", "objects[0].path: unknown key (expected one of material, translate, rotate, scale, "
                                 "center, radius, subdivisions)"),
    ("ambient.intensity", -1, "ambient.intensity: each channel must be at least 0, got -1"),
]


@pytest.mark.parametrize("field, value, message", BAD)
def test_a_bad_edit_names_its_field(scene, field, value, message):
    with pytest.raises(shadelab.SceneError) as error:
        with_field(scene, field, value)
    assert str(error.value) == message


def test_a_check_across_fields_names_the_field_it_blames(scene):
    glass = with_field(scene, "materials.left.kr", 0.6)
    with pytest.raises(shadelab.SceneError) as error:
        with_field(glass, "materials.left.kt", 0.5)
    assert str(error.value) == "materials.left.kt: kr + kt must be at most 1, got 0.6 + 0.5"
