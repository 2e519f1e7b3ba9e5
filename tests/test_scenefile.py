"""Scene files: every bad input gets one line naming the file and the field; round trips."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

import shadelab
from shadelab.scene.fields import key, quoted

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
     "scene.toml: lights[0].cutoff: must be greater than 0 and at most 90, got 120"),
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


# --- hostile input: deep nesting, control characters, values beyond floating point -----------

NESTED = [
    ("[camera]\nfov = " + "[" * 1000 + "]" * 1000, "camera.fov"),
    ("[camera]\nfov = " + "[" * 496 + "]" * 496, "camera.fov"),
    ("[camera]\nfov = " + "{a = " * 331 + "1" + "}" * 331, "camera.fov"),
    ('[[objects]]\ntype = "sphere"\n[[objects]]\ncenter = [[[' + "[{b = [" * 20 + "]}" * 20 + "]]]",
     "objects[1].center"),
    ("[materials.m]\nka = [\n  # ]]]\n  " + "[" * 40 + "]" * 40 + "]", "materials.m.ka"),
    ("ambient = " + "[" * 33 + "]" * 33, "ambient"),
]


@pytest.mark.parametrize("text, field", NESTED, ids=range(len(NESTED)))
def test_deep_nesting_is_refused_naming_the_field_before_tomllib_recurses(text, field):
    with pytest.raises(shadelab.SceneError) as error:
        _near_the_recursion_limit(shadelab.parse_scene, text, source="scene.toml")
    assert str(error.value) == f"scene.toml: {field}: arrays and inline tables nested more than 32 deep"


def _near_the_recursion_limit(function, *args, headroom=150, **kwargs):
    """function(*args, **kwargs) called with only ``headroom`` frames left before RecursionError."""
    import sys

    depth = 0
    frame = sys._getframe()
    while frame:
        depth, frame = depth + 1, frame.f_back

    def descend(level):
        return descend(level - 1) if level > 0 else function(*args, **kwargs)
    return descend(sys.getrecursionlimit() - depth - headroom)


def test_brackets_in_strings_and_comments_are_not_nesting():
    scene = shadelab.parse_scene('[materials."[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[["]\n# ' + "[" * 40 + "\n"
                                 "ka = 0.5 # {{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{{\n"
                                 '[[objects]]\ntype = "sphere"\nmaterial = """' + "[" * 36 + '"""\n'
                                 "[materials.'" + "{" * 40 + "']\n")
    assert scene.materials["[" * 36].ka == 0.5 and scene.objects[0].material == "[" * 36


HOSTILE = (st.text(st.characters(codec="utf-8"), max_size=12)
           | st.text(st.sampled_from("a\n\r\t\x00\x1b[31m\x7f\u2028\u202e\"\\'"), max_size=12))


@settings(derandomize=True, database=None, max_examples=150, deadline=None)
@given(text=HOSTILE, place=st.sampled_from(["value", "key", "material", "type", "path", "reference"]))
def test_any_text_in_an_error_is_quoted_on_one_line(text, place):
    scene = {
        "value": f"[render]\nshading = {quoted(text)}",
        "key": f"[render]\n{key(text)} = 1",
        "material": f"[materials.{key(text)}]\nka = 2",
        "type": f"[[lights]]\ntype = {quoted(text)}",
        "path": f'[[objects]]\ntype = "mesh"\npath = {quoted(text)}',
        "reference": f'[[objects]]\ntype = "sphere"\nmaterial = {quoted(text)}',
    }[place]
    try:
        shadelab.parse_scene(scene, source=text)
    except shadelab.SceneError as error:
        assert str(error).isprintable(), str(error)    # one line, no control character, no escape sequence
    else:
        assert place in ("value", "key")   # a shading mode, or a key of [render] that takes 1


@settings(derandomize=True, database=None, max_examples=100, deadline=None)
@given(reason=HOSTILE, field=HOSTILE, source=HOSTILE)
def test_a_scene_error_is_one_printable_line_whatever_it_quotes(reason, field, source):
    error = shadelab.SceneError(reason, field, source).within(field).in_file(source)
    assert str(error).isprintable()


def test_quoted_text_reads_back_as_toml():
    import tomllib

    text = 'a\nb\x1b[31m\t"q"\\\u202e\U0001F600\x00'
    assert quoted(text) == '"a\\nb\\u001B[31m\\t\\"q\\"\\\\\\u202E\U0001F600\\u0000"'
    assert tomllib.loads(f"x = {quoted(text)}")["x"] == text
    scene = shadelab.parse_scene(f'[materials.{key(text)}]\nka = 0.5\n'
                                 f'[[objects]]\ntype = "sphere"\nmaterial = {quoted(text)}')
    again = shadelab.parse_scene(shadelab.dump_scene(scene))
    assert list(again.materials) == [text] and again.objects[0].material == text


OUT_OF_RANGE = [
    ("[camera]\nposition = [0, 0, 1e308]",
     "camera.position: each coordinate must be between -1000000000 and 1000000000, got [0, 0, 1e+308]"),
    ("[camera]\nposition = [0, 0, 1e-300]\nlook_at = [0, 0, 0]",
     ("camera.look_at: must differ from camera.position by at least 1e-09 in some coordinate "
      "(the view direction cannot be computed)")),
    ("[camera]\nup = [0, 1e-300, 0]",
     ("camera.up: is too short to give a direction (some coordinate must be at least 1e-09 in size), "
      "got [0, 1e-300, 0]")),
    ("[camera]\nfov = 1e-300", "camera.fov: must be between 0.001 and 179, got 1e-300"),
    ("[camera]\nfar = 1e300", "camera.far: must be greater than 0.01 and at most 1000000000, got 1e+300"),
    ('[[lights]]\ntype = "point"\nposition = [0, 0, 0]\nintensity = 1e39',
     "lights[0].intensity: each channel must be at most 1000000, got 1e+39"),
    ('[[lights]]\ntype = "point"\nposition = [0, 0, 0]\nintensity = [1, 1e308, 1]',
     "lights[0].intensity: each channel must be at most 1000000, got [1, 1e+308, 1]"),
    ("[ambient]\nintensity = 1e308", "ambient.intensity: each channel must be at most 1000000, got 1e+308"),
    ("[render]\nbackground = 1e308", "render.background: each channel must be at most 1000000, got 1e+308"),
    ("[materials.m]\nki = 1e7", "materials.m.ki: must be between 0 and 1000000, got 10000000"),
    ("[materials.m]\nn = 1e308", "materials.m.n: must be between 0 and 1000000, got 1e+308"),
    ("[camera]\nfov = " + "9" * 400, "camera.fov: expected a finite number, got an integer of about 400 digits"),
    ("[render]\nwidth = " + "9" * 400,
     "render.width: must be between 1 and 16384, got an integer of about 400 digits"),
    ('[[objects]]\ntype = "sphere"\nradius = 1e-300', "objects[0].radius: must be at least 1e-09, got 1e-300"),
    ('[[objects]]\ntype = "plane"\nsize = [1, 1e10]',
     "objects[0].size: must be at most 1000000000, got 10000000000"),
    ('[[objects]]\ntype = "box"\nsize = [1, 1e-12, 1]',
     "objects[0].size: each side must be at least 1e-09, got [1, 1e-12, 1]"),
    ('[[objects]]\ntype = "torus"\nscale = 1e-300',
     "objects[0].scale: must be at least 1e-09 in size in each axis, got [1e-300, 1e-300, 1e-300]"),
    ('[[objects]]\ntype = "torus"\nscale = 1e300',
     "objects[0].scale: must be between -1000000000 and 1000000000, got 1e+300"),
    ('[[lights]]\ntype = "sphere"\nposition = [0, 0, 0]\nradius = 1e-300',
     "lights[0].radius: must be 0 or at least 1e-09, got 1e-300"),
    ('[[lights]]\ntype = "spot"\nposition = [0, 0, 0]\ndirection = [0, -1, 0]\nexponent = 1e300',
     "lights[0].exponent: must be between 0 and 1000000, got 1e+300"),
    ("[camera]\nposition = [[0], [0], [1]]",
     "camera.position: expected a list of 3 numbers, got [[...], [...], [...]]"),
]


@pytest.mark.parametrize("text, message", OUT_OF_RANGE)
def test_values_beyond_what_floating_point_computes_are_refused_naming_the_field(text, message):
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.parse_scene(text, source="scene.toml")
    assert str(error.value) == f"scene.toml: {message}"


def test_the_bounds_leave_room_for_bright_emitters_and_large_scenes():
    scene = shadelab.parse_scene('''
        [ambient]
        intensity = 1e6
        [camera]
        position = [0, 0, 1e9]
        far = 1e9
        [materials.lamp]
        ki = 1e6
        [[objects]]
        type = "sphere"
        radius = 1e8
        material = "lamp"
    ''')
    for renderer in ("raster", "raytrace"):
        image = shadelab.render(scene, width=8, height=6, renderer=renderer, progress=False)
        assert np.all(np.isfinite(image)) and image.max() > 1e5


@pytest.mark.parametrize("text", ["[camera]\nfov = " + "[" * 1000 + "]" * 1000,
                                  '[render]\nshading = "\\u001b[31mred\\nsecond line"',
                                  '[materials."\\u001b[2J\\n"]\nka = 5'])
def test_the_command_line_refuses_hostile_scenes_in_one_line_with_exit_2(tmp_path, capsys, text):
    from shadelab.cli import main

    scene = tmp_path / "scene.toml"
    scene.write_text(text)
    assert main(["render", str(scene), "-o", str(tmp_path / "out.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"shadelab: {scene}: ") and err.endswith("\n") and err[:-1].isprintable()
