"""The explorer's state without a browser: the scene it opens on, its edits (patched into the
packed arrays or packed again), their caps and errors, lights added and removed, what the page
shows, and the files it may open."""

import dataclasses
import json

import numpy as np
import pytest

import shadelab
from shadelab.cli import main
from shadelab.explore import views
from shadelab.explore.display import Display
from shadelab.explore.lessons import default_scene
from shadelab.explore.protocol import parse_message
from shadelab.explore.state import ExplorerState, named_materials
from shadelab.image import encode

from explore_scene import decoded, same_arrays, small_default, state  # noqa: F401


# --- the default scene ------------------------------------------------------------------------

def test_default_scene_is_slide_14_first_row():
    scene = default_scene()
    assert [(m.ka, m.ks, m.n) for m in scene.materials.values()] == [(0.4, 0.8, 20), (0.4, 0.8, 5), (0.4, 0.8, 40)]
    assert np.all(scene.ambient == 0.5)
    (light,) = scene.lights
    assert np.all(light.position == 2) and np.all(light.intensity == 0.8)
    assert len(scene.objects) == 3


def test_the_default_spheres_are_coarse_enough_to_show_facets_when_shaded_flat():
    from shadelab.rendering import visibility

    scene = default_scene()
    assert [obj.triangle_count() for obj in scene.objects] == [320] * 3
    ids = visibility(shadelab.pack(scene), scene.render.width, scene.render.height).ids
    seen, pixels = np.unique(ids[ids >= 0], return_counts=True)
    assert np.median(pixels) >= 50, "a facet is large enough to see"
    for mode, colours in (("flat", len(seen)), ("phong", 10 * len(seen))):
        image = encode(shadelab.render(dataclasses.replace(scene, render=dataclasses.replace(scene.render,
                                                                                             shading=mode))))
        pairs = np.unique(np.c_[ids[ids >= 0], image[ids >= 0]], axis=0)
        assert (len(pairs) == colours) if mode == "flat" else (len(pairs) > colours), mode


def test_inline_materials_get_names_the_page_can_address():
    material = shadelab.Material(ks=0.5)
    scene = shadelab.Scene(objects=[shadelab.Sphere(material=material), shadelab.Sphere(material=material)])
    named = named_materials(scene)
    assert named.materials == {"object0": material}
    assert [o.material for o in named.objects] == ["object0", "object0"]
    assert same_arrays(shadelab.pack(named), shadelab.pack(scene))


# --- edits ---------------------------------------------------------------------------------

def test_material_edit_patches_the_packed_arrays(state):
    state.packed_arrays()
    state.set("materials.center.ks", 0.3)
    assert state.scene.materials["center"].ks == 0.3
    assert state.packed is not None, "a material edit must not re-pack"
    assert same_arrays(state.packed, shadelab.pack(state.scene))


def test_light_and_ambient_edits_patch_the_packed_arrays(state):
    state.packed_arrays()
    state.set("lights[0].position", [-1, 3, 2])
    state.set("lights[0].attenuation", [1, 0.2, 0])
    state.set("ambient.intensity", [0.2, 0.3, 0.4])
    assert state.packed is not None
    assert same_arrays(state.packed, shadelab.pack(state.scene))


def test_geometry_edit_packs_again(state):
    state.packed_arrays()
    state.set("objects[1].subdivisions", 4)
    assert state.packed is None
    assert len(state.packed_arrays().triangles) == 2 * 20 * 4 ** 2 + 20 * 4 ** 4


def test_identical_materials_are_packed_again_rather_than_patched_wrongly(tmp_path):
    twin = dict(ka=0.3, kd=0.5, ks=0.4, n=10)
    scene = shadelab.Scene(materials={"a": shadelab.Material(**twin), "b": shadelab.Material(**twin)},
                           objects=[shadelab.Sphere(material="a"), shadelab.Sphere(center=[2, 0, 0], material="b")])
    state = ExplorerState(scene, tmp_path)
    state.packed_arrays()
    state.set("materials.b.kd", 0.9)
    assert same_arrays(state.packed_arrays(), shadelab.pack(state.scene))


@pytest.mark.parametrize("field, value, message", [
    ("materials.left.ks", 2, "materials.left.ks: must be between 0 and 1, got 2"),
    ("materials.left.ks", "high", "materials.left.ks: expected a number"),
    ("materials.left.shininess", 3, "materials.left.shininess: unknown key"),
    ("materials.nowhere.ks", 0.1, 'materials.nowhere: no material named "nowhere" (known: "left", "center", "right")'),
    ("lights[0].attenuation", [0, 0, 0], "lights[0].attenuation: expected [c1, c2, c3]"),
    ("lights[3].intensity", 1, "lights[3]: no such light (the scene has 1)"),
    ("render.shading", "smooth", "render.shading: expected one of"),
    ("objects[0].material", "gold", 'objects[0].material: unknown material "gold"'),
    ("ambient.intensity", -1, "ambient.intensity: each channel must be at least 0"),
    ("camera.look_at", [0, 0, 6], "camera.look_at: must differ from camera.position"),
    ("lights[0].type", "laser", "lights[0].type: unknown type 'laser'"),
    ("colour", 1, "colour: unknown field"),
])


def test_a_bad_value_is_refused_naming_the_field_and_changes_nothing(state, field, value, message):
    before, version = state.scene, state.version
    with pytest.raises(shadelab.SceneError) as error:
        state.set(field, value)
    assert message in str(error.value)
    assert state.scene is before and state.version == version


@pytest.mark.parametrize("field, value", [
    ("render.width", 4096), ("render.height", 100000), ("objects[0].subdivisions", 8),
    ("render.samples", 65), ("render.max_depth", 9),
])


def test_requests_are_capped(state, field, value):
    with pytest.raises(shadelab.SceneError, match="the explorer allows at most"):
        state.set(field, value)


def test_an_area_light_s_samples_are_capped(state):
    state.set("lights[0].type", "sphere")
    with pytest.raises(shadelab.SceneError, match=r"lights\[0\].samples: the explorer allows at most 64"):
        state.set("lights[0].samples", 1000)
    state.set("lights[0].samples", 8)
    assert len(state.packed_arrays().lights) == 8


def test_changing_a_light_s_kind_keeps_what_the_kinds_share(state):
    assert state.set("lights[0].type", "spot") is True, "the page must rebuild the light's controls"
    light = state.scene.lights[0]
    assert isinstance(light, shadelab.SpotLight)
    assert np.all(light.position == 2) and np.all(light.intensity == 0.8)
    assert np.allclose(light.direction, -np.ones(3) / np.sqrt(3)), "a new spot points at the origin"
    state.set("lights[0].type", "directional")
    assert np.allclose(state.scene.lights[0].direction, -np.ones(3) / np.sqrt(3))


def test_adding_and_removing_lights(state):
    state.handle({"op": "add_light"})
    assert len(state.scene.lights) == 2 and state.packed_arrays().n_lights == 2
    state.set_display(view="diffuse", light=1)
    state.handle({"op": "remove_light", "index": 1})
    assert len(state.scene.lights) == 1 and state.display.light is None
    assert same_arrays(state.packed_arrays(), shadelab.pack(state.scene))


def test_display_settings_are_checked(state):
    state.set_display(view="specular", light=0, compare=True, pair=["flat", "phong"], gain=8)
    assert state.display == Display(view="specular", light=0, compare=True, pair=("flat", "phong"), gain=8)
    for change, message in ((dict(view="glossy"), "view: expected one of"), (dict(light=4), "light: no such index"),
                            (dict(pair=["flat"]), "pair: expected two"), (dict(gain=3), "gain: expected one of")):
        with pytest.raises(shadelab.SceneError, match=message):
            state.set_display(**change)


@pytest.mark.parametrize("viewport, message", [
    ([800], 'viewport: expected [width, height] in device pixels, got [800]'),
    ([800.5, 600], 'viewport: expected [width, height] in device pixels, got [800.5, 600]'),
    ([True, 600], 'viewport: expected [width, height] in device pixels, got [true, 600]'),
    ("800x600", 'viewport: expected [width, height] in device pixels, got "800x600"'),
    ([0, 600], "viewport: the width must be between 1 and 65536, got 0"),
    ([800, 65537], "viewport: the height must be between 1 and 65536, got 65537")])


def test_the_viewport_is_checked(state, viewport, message):
    state.handle({"op": "display", "viewport": [3840, 900]})
    assert state.display.viewport == (2048, 900), "clamped to CAPS"
    state.handle({"op": "display", "viewport": [1200, 900]})
    assert state.display.viewport == (1200, 900)
    with pytest.raises(shadelab.SceneError) as error:
        state.handle(parse_message(json.dumps({"op": "display", "viewport": viewport})))
    assert str(error.value) == message and state.display.viewport == (1200, 900)


# --- files ------------------------------------------------------------------------------------

def test_files_outside_the_scene_folder_are_refused(tmp_path):
    folder = tmp_path / "scenes"
    folder.mkdir()
    (tmp_path / "secret.toml").write_text("[render]\nwidth = 10\n")
    state = ExplorerState(small_default(), folder)
    for path in ("../secret.toml", str(tmp_path / "secret.toml"), "/etc/hostname"):
        with pytest.raises(shadelab.SceneError, match="refused: .* is outside the scene folder"):
            state.handle({"op": "open", "path": path})
    (folder / "escape.toml").write_text('[[objects]]\ntype = "mesh"\npath = "../bunny.obj"\n')
    with pytest.raises(shadelab.SceneError, match=r'objects\[0\].path: refused: "../bunny.obj" is outside'):
        state.handle({"op": "open", "path": "escape.toml"})


def test_a_mesh_path_outside_the_folder_is_refused(examples_dir, tmp_path):
    state = ExplorerState.from_file(examples_dir / "knot_mesh.toml")
    index = next(i for i, o in enumerate(state.scene.objects) if isinstance(o, shadelab.MeshObject))
    with pytest.raises(shadelab.SceneError, match=rf"objects\[{index}\].path: refused"):
        state.set(f"objects[{index}].path", "../../secret.obj")


def test_a_mesh_path_is_read_in_the_folder_and_only_a_mesh_has_one(examples_dir, tmp_path):
    (tmp_path / "meshes").mkdir()
    for name in ("knot.obj", "knot.mtl"):
        (tmp_path / "meshes" / name).write_bytes((examples_dir / "meshes" / name).read_bytes())
    state = ExplorerState(shadelab.load_scene(examples_dir / "knot_mesh.toml"), tmp_path)
    index = next(i for i, o in enumerate(state.scene.objects) if isinstance(o, shadelab.MeshObject))
    state.packed_arrays()
    assert state.set(f"objects[{index}].path", "meshes/knot.obj") is False
    assert state.scene.objects[index].path == str(tmp_path.resolve() / "meshes" / "knot.obj") and state.packed is None
    opened = shadelab.pack(shadelab.load_scene(examples_dir / "knot_mesh.toml"))
    assert len(state.packed_arrays().triangles) == len(opened.triangles), "the same mesh, read from the root folder"
    plane = next(i for i, o in enumerate(state.scene.objects) if isinstance(o, shadelab.Plane))
    for field, value, text in (
            (f"objects[{index}].path", 3, f"objects[{index}].path: expected the path of a mesh file, got 3"),
            (f"objects[{plane}].path", "meshes/knot.obj", f"objects[{plane}].path: unknown key "
             "(expected one of material, translate, rotate, scale, point, normal, size, subdivisions)")):
        before = state.scene
        with pytest.raises(shadelab.SceneError) as error:
            state.set(field, value)
        assert str(error.value) == text and state.scene is before


def test_a_mesh_s_own_materials_get_controls_edits_links_and_the_probe_s_name(examples_dir):
    from shadelab.explore import link
    from shadelab.explore.controls import controls
    from shadelab.explore.probe import probe
    from shadelab.raster import rasterize

    state = ExplorerState.from_file(examples_dir / "knot_mesh.toml")
    state.set("render.width", 96)
    state.set("render.height", 72)
    k = next(i for i, o in enumerate(state.scene.objects) if isinstance(o, shadelab.MeshObject))
    groups = {g["title"]: [c["field"] for c in g["controls"]] for g in controls(state)}
    for i, name in enumerate(("ivory", "copper")):
        fields = groups[f"Material \u201c{name}\u201d (object {k}: mesh, from its file)"]
        assert {f"objects[{k}].materials[{i}].{key}" for key in ("ka", "kd", "ks", "n", "color")} <= set(fields)
    before = shadelab.render(state.scene)
    assert state.set(f"objects[{k}].materials[1].kd", 0.2) is False
    copper = state.scene.objects[k].mesh.materials[1]
    assert copper.kd == 0.2 and state.scene.objects[k].mesh.materials[0].kd != 0.2
    assert not np.array_equal(shadelab.render(state.scene), before), "the edit reaches the picture"

    query = link.query(state)
    assert query == f"render.width=96&render.height=72&objects[{k}].materials[1].kd=0.2"
    other = ExplorerState.from_file(examples_dir / "knot_mesh.toml")
    link.restore(other, query)
    assert other.scene.objects[k].mesh.materials[1].kd == 0.2

    packed = state.packed_arrays()
    buffer = rasterize(packed, 96, 72)
    row = next(r for r in range(len(packed.materials)) if np.array_equal(packed.materials[r],
                                                                         shadelab.packed.material_row(copper)))
    ids = buffer.ids
    y, x = np.argwhere((ids >= 0) & (packed.material_ids[np.maximum(ids, 0)] == row))[0]
    material = probe(state.scene, packed, int(x), int(y))["material"]
    assert (material["name"], material["part"], material["kd"]) == ("copper", f"objects[{k}].materials[1]", 0.2)

    plane = next(i for i, o in enumerate(state.scene.objects) if isinstance(o, shadelab.Plane))
    for field, value, text in (
            (f"objects[{k}].materials[2].kd", 0.5, f"objects[{k}].materials[2].kd: object {k} has no material 2 of "
             "its own (a mesh file's)"),
            (f"objects[{plane}].materials[0].kd", 0.5, f"objects[{plane}].materials[0].kd: object {plane} has no "
             "material 0 of its own (a mesh file's)"),
            (f"objects[{k}].materials[0].kd", 2, f"objects[{k}].materials[0].kd: must be between 0 and 1, got 2"),
            (f"objects[{k}].materials[0].bogus", 1, f"objects[{k}].materials[0].bogus: unknown key (expected one of ")):
        before = state.scene
        with pytest.raises(shadelab.SceneError) as error:
            state.set(field, value)
        assert str(error.value).startswith(text) and state.scene is before


def test_a_material_named_as_toml_quotes_it_is_edited_and_patched(tmp_path):
    scene = shadelab.Scene(materials={"a b": shadelab.Material(ks=0.2)}, objects=[shadelab.Sphere(material="a b")])
    state = ExplorerState(scene, tmp_path)
    state.packed_arrays()
    state.set('materials."a b".ks', 0.6)
    assert state.scene.materials["a b"].ks == 0.6 and state.packed is not None, "patched, not packed again"
    assert same_arrays(state.packed, shadelab.pack(state.scene))


def test_opening_a_scene_file_inside_the_folder(tmp_path):
    (tmp_path / "one.toml").write_text("[render]\nwidth = 32\nheight = 16\n[ambient]\nintensity = 0.3\n")
    state = ExplorerState(small_default(), tmp_path)
    assert state.scene_files() == ["one.toml"]
    state.handle({"op": "open", "path": "one.toml"})
    assert state.scene.render.width == 32 and np.all(state.scene.ambient == 0.3)
    state.set("ambient.intensity", 0.9)
    state.handle({"op": "reset"})
    assert np.all(state.scene.ambient == 0.3)


def test_each_page_has_its_own_state(tmp_path):
    template = ExplorerState(small_default(), tmp_path)
    template.packed_arrays()
    tab_a = ExplorerState(template.initial, template.root, template.packed)
    tab_b = ExplorerState(template.initial, template.root, template.packed)
    tab_a.set("materials.left.ks", 0.1)
    tab_a.set("lights[0].position", [0, 5, 0])
    tab_a.set_display(view="diffuse")
    assert tab_b.scene.materials["left"].ks == 0.8 and np.all(tab_b.scene.lights[0].position == 2)
    assert tab_b.display.view == "image"
    assert same_arrays(tab_b.packed_arrays(), shadelab.pack(tab_b.scene))


# --- the scene file ---------------------------------------------------------------------------

def test_the_downloaded_scene_renders_the_same_image(state, tmp_path):
    state.set("materials.right.n", 60)
    state.set("lights[0].type", "spot")
    state.set("lights[0].cutoff", 25)
    state.set("render.shading", "gouraud")
    (frame,) = views.frames(state.scene, state.packed_arrays(), state.display)
    path = tmp_path / "downloaded.toml"
    path.write_text(shadelab.dump_scene(state.scene))
    assert main(["render", str(path), "-q", "-o", str(path.with_suffix(".png"))]) == 0
    assert np.array_equal(decoded(path.with_suffix(".png").read_bytes()), decoded(frame.png))
