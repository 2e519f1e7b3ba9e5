"""The explorer without a browser: the edit protocol, its caps and path confinement, one state
per page, the pictures it shows, the probe, and the WebSocket server."""

import dataclasses
import io
import json
import struct
import time

import numpy as np
import pytest
from PIL import Image as PILImage

import shadelab
from shadelab.cli import main
from shadelab.image import aov_picture
from shadelab.explore import progressive, views
from shadelab.explore.probe import probe
from shadelab.explore.controls import controls
from shadelab.explore.display import Display
from shadelab.explore.lessons import default_scene
from shadelab.explore.protocol import parse_message
from shadelab.explore.state import ExplorerState, named_materials
from shadelab.image import encode


def small_default():
    scene = default_scene()
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=160, height=75))


@pytest.fixture
def state(tmp_path):
    return ExplorerState(small_default(), tmp_path)


def decoded(png):
    return np.asarray(PILImage.open(io.BytesIO(png)).convert("RGB"))


def same_arrays(a, b):
    """Two PackedScenes hold the same arrays."""
    return all(np.array_equal(x, y) for x, y in zip(a, b) if isinstance(x, np.ndarray))


# --- the default scene -------------------------------------------------------------------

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


def test_one_control_sets_the_tessellation_of_every_sphere_beside_the_shading(state):
    rows = controls(state)[0]["controls"]
    fields = [control["field"] for control in rows]
    tessellation = rows[fields.index("render.shading") + 1]
    assert tessellation["field"] == "objects[*].subdivisions" and tessellation["label"] == "tessellation"
    assert tessellation["value"] == 2 and (tessellation["min"], tessellation["max"]) == (0, 7)
    assert state.set("objects[*].subdivisions", 3) is False
    assert [obj.subdivisions for obj in state.scene.objects] == [3, 3, 3]
    with pytest.raises(shadelab.SceneError) as error:
        state.set("objects[*].subdivisions", 8)
    assert str(error.value) == ("objects[0].subdivisions: the explorer allows at most 7, got 8 "
                                "(more would take too long to render)")
    assert [obj.subdivisions for obj in state.scene.objects] == [3, 3, 3]


def test_controls_give_their_units(state):
    state.set("lights[0].type", "spot")
    units = {control["field"]: control.get("unit") for group in controls(state) for control in group["controls"]}
    assert units["lights[0].cutoff"] == "\u00b0" and units["camera.fov"] == "\u00b0"
    assert units["objects[0].rotate"] == "\u00b0" and units["objects[0].radius"] == "scene units"
    assert units["render.width"] == units["render.height"] == "px" and units["materials.left.ks"] is None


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


def test_every_parameter_of_the_model_has_a_control(state):
    fields = {c["field"]: c for group in controls(state) for c in group["controls"]}
    for name in ("ka", "kd", "ks", "n", "color", "specular_color", "specular"):
        assert f"materials.left.{name}" in fields
    for name in ("type", "intensity", "position", "attenuation"):
        assert f"lights[0].{name}" in fields
    assert {"ambient.intensity", "render.shading", "objects[0].subdivisions"} <= set(fields)
    assert fields["materials.left.ks"]["label"] == "ks" and fields["ambient.intensity"]["label"] == "Ia"
    assert fields["lights[0].attenuation"]["label"] == "c1 c2 c3"
    state.set("lights[0].type", "spot")
    fields = {c["field"] for group in controls(state) for c in group["controls"]}
    assert {"lights[0].cutoff", "lights[0].exponent", "lights[0].direction"} <= fields
    json.dumps(controls(state))


# --- messages and files ---------------------------------------------------------------------

@pytest.mark.parametrize("text, message", [
    ("{not json", "message: malformed JSON"), ("[1, 2]", 'expected a JSON object with an "op"'),
    ('{"field": "x"}', 'with an "op"'), (b"\x89PNG", "expected a text message"),
    ("{" + " " * 70000 + "}", "too long"),
])
def test_malformed_messages_are_refused(text, message):
    with pytest.raises(shadelab.SceneError, match=message):
        parse_message(text)


def test_unknown_operations_are_refused(state):
    with pytest.raises(shadelab.SceneError, match='op: unknown operation "explode"'):
        state.handle({"op": "explode"})
    with pytest.raises(shadelab.SceneError, match="field: missing"):
        state.handle({"op": "set", "value": 1})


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


# --- what the page shows -----------------------------------------------------------------------

def test_the_image_frame_is_what_render_gives(state):
    state.set("materials.left.ks", 0.35)
    (frame,) = views.frames(state.scene, state.packed_arrays(), state.display)
    assert frame.slot == "main" and (frame.width, frame.height) == (160, 75)
    assert np.array_equal(decoded(frame.png), encode(shadelab.render(state.scene)))


def test_a_term_frame_is_what_render_aovs_gives(state):
    _, aovs = shadelab.render(state.scene, aovs=True)
    for view, name in (("diffuse", "diffuse"), ("specular", "specular"), ("normal", "normal"),
                       ("n_dot_l", "n_dot_l_0"), ("fatt", "fatt_0")):
        state.set_display(view=view)
        (frame,) = views.frames(state.scene, state.packed_arrays(), state.display)
        assert np.array_equal(decoded(frame.png), encode(aov_picture(aovs[name], view))), view


def test_the_clipped_view_marks_pixels_above_1(state):
    state.set("lights[0].intensity", 3.0)
    state.set_display(view="clipped")
    (frame,) = views.frames(state.scene, state.packed_arrays(), state.display)
    image = np.asarray(shadelab.render(state.scene))
    marked = np.all(decoded(frame.png) == [255, 0, 255], axis=2)
    assert marked.any() and np.array_equal(marked, np.any(image > 1, axis=2))


def test_compare_shows_three_modes_and_their_difference(state):
    state.set_display(compare=True, pair=["flat", "phong"], gain=1)
    frames = {f.slot: decoded(f.png) for f in views.frames(state.scene, state.packed_arrays(), state.display)}
    assert list(frames) == ["flat", "gouraud", "phong", "difference"]
    for mode in ("flat", "gouraud", "phong"):
        assert np.array_equal(frames[mode], encode(shadelab.render(state.scene, shading=mode)))
    flat, phong = (np.clip(shadelab.render(state.scene, shading=m), 0, 1).astype(np.float64) for m in ("flat", "phong"))
    assert np.array_equal(frames["difference"], encode(np.abs(flat - phong)))
    assert frames["difference"].any()


def test_a_preview_frame_has_half_the_resolution(state):
    (frame,) = views.frames(state.scene, state.packed_arrays(), state.display, preview=True)
    assert decoded(frame.png).shape == (37, 80, 3)


def test_the_ray_tracer_s_frames_are_what_render_gives(state):
    assert state.set("render.renderer", "raytrace") is True, "its own controls appear"
    assert len(state.packed_arrays().spheres) == 3, "the ray tracer's spheres are exact"
    state.set("materials.center.kr", 0.5)
    assert state.packed is not None and same_arrays(state.packed, shadelab.pack(state.scene, renderer="raytrace"))
    (frame,) = views.frames(state.scene, state.packed_arrays(), state.display)
    assert np.array_equal(decoded(frame.png), encode(shadelab.render(state.scene)))
    fields = {c["field"] for group in controls(state) for c in group["controls"]}
    assert {"materials.left.kr", "render.max_depth", "render.samples"} <= fields
    state.set("render.renderer", "raster")
    assert "materials.left.kr" not in {c["field"] for group in controls(state) for c in group["controls"]}


# --- the renderers that refine: the path tracer and radiosity --------------------------------------

def small_cornell(examples_dir, size=40, **render):
    """The Cornell box at size x size, linear, with the render settings ``render``."""
    scene = shadelab.load_scene(examples_dir / "cornell_box.toml")
    settings = dict(width=size, height=size, gamma="linear", max_depth=3, **render)
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, **settings))


def refined(refinement, until=lambda r: r.done):
    """(info, frames) of each step of ``refinement`` that shows frames, until ``until``."""
    shown = []
    while not until(refinement):
        frames = refinement.step(lambda: False)
        if frames:
            shown.append((refinement.info(), frames))
    return shown


def rms(a, b):
    return float(np.sqrt(np.mean((np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)) ** 2)))


def test_the_path_traced_picture_refines_to_what_render_gives(examples_dir, tmp_path):
    state = ExplorerState(small_cornell(examples_dir, samples=64), tmp_path)
    snap = state.snapshot()
    refinement = progressive.refinement(snap.scene, state.packed_arrays(), snap.display)
    shown = refined(refinement)
    first, _ = shown[0]
    assert first["samples"] == 1 and shown[0][1][0].width == 40 // progressive.PREVIEW_SCALES[-1], \
        "the first picture is one pass at a smaller size"
    full = [(info["samples"], decoded(frames[0].png)) for info, frames in shown[1:]]
    counts = [n for n, _ in full]
    assert counts == sorted(set(counts)) and counts[0] == 1 and counts[-1] == 64, "the sample count grows to the target"
    assert shown[-1][0]["done"]
    reference = encode(shadelab.render(snap.scene, samples=256, progress=False))
    errors = {n: rms(picture, reference) for n, picture in full}
    assert errors[1] > errors[4] > errors[16] > errors[64], errors
    assert np.array_equal(full[-1][1], encode(shadelab.render(snap.scene, progress=False))), \
        "after n passes the picture is render(samples=n), bit for bit"


def test_an_edit_restarts_the_path_tracer_and_a_material_edit_keeps_its_geometry(examples_dir, tmp_path):
    state = ExplorerState(small_cornell(examples_dir, samples=64), tmp_path)
    snap = state.snapshot()
    before = progressive.refinement(snap.scene, state.packed_arrays(), snap.display)
    refined(before, until=lambda r: r.samples >= 8)
    for field, value, kept in (("materials.white.kd", 0.5, True), ("lights", None, True),
                               ("camera.fov", 45, True), ("materials.white.kt", 0.2, True),
                               ("objects[9].size", [0.5, 1.0, 0.5], False)):
        if field == "lights":
            state.handle({"op": "add_light"})
        else:
            state.set(field, value)
        snap = state.snapshot()
        packed = state.packed_arrays()
        assert not before.continues(snap.scene, packed, snap.display), field
        after = progressive.refinement(snap.scene, packed, snap.display, before)
        shown = refined(after, until=lambda r: r.samples >= 2)
        assert [info["samples"] for info, _ in shown] == [1, 2], f"{field}: the count starts again"
        assert (after.geometry.embree is before.geometry.embree) is kept, f"{field}: Embree's scene built again"
        assert np.array_equal(decoded(shown[-1][1][0].png), encode(shadelab.render(snap.scene, samples=2))), field
        before = after


def test_more_samples_go_on_refining_the_same_picture(examples_dir, tmp_path):
    state = ExplorerState(small_cornell(examples_dir, samples=4), tmp_path)
    snap = state.snapshot()
    refinement = progressive.refinement(snap.scene, state.packed_arrays(), snap.display)
    refined(refinement)
    assert refinement.samples == 4 and refinement.done
    state.set("render.samples", 8)
    state.set("render.gamma", "srgb")
    snap = state.snapshot()
    assert refinement.continues(snap.scene, state.packed_arrays(), snap.display)
    refinement.update(snap.scene, snap.display)
    shown = refined(refinement)
    assert shown[-1][0]["samples"] == 8
    assert np.array_equal(decoded(shown[-1][1][0].png), encode(shadelab.render(snap.scene), "srgb"))
    state.set("render.samples", 2)
    snap = state.snapshot()
    assert not refinement.continues(snap.scene, state.packed_arrays(), snap.display), "fewer samples start again"


def test_a_term_view_of_the_path_tracer_is_what_render_aovs_gives(examples_dir, tmp_path):
    state = ExplorerState(small_cornell(examples_dir, samples=2), tmp_path)
    state.set_display(view="ambient")
    snap = state.snapshot()
    refinement = progressive.refinement(snap.scene, state.packed_arrays(), snap.display)
    (_, (frame,)), = refined(refinement)[-1:]
    _, aovs = shadelab.render(snap.scene, aovs=True)
    assert aovs["ambient"].any(), "the light that came by the integral"
    assert np.array_equal(decoded(frame.png), encode(aov_picture(aovs["ambient"], "ambient")))


def test_the_path_traced_probe_sums_to_the_refined_pixel(examples_dir, tmp_path):
    state = ExplorerState(small_cornell(examples_dir, samples=4), tmp_path)
    snap = state.snapshot()
    refinement = progressive.refinement(snap.scene, state.packed_arrays(), snap.display)
    refined(refinement)
    result = probe(snap.scene, state.packed_arrays(), 12, 30, refined=refinement)
    json.dumps(result)
    assert result["hit"] and result["refined"] == {"samples": 1}, "a pass of its own: this one keeps no AOVs"
    assert {t["aov"] for t in result["terms"]} >= {"intrinsic", "ambient", "reflected", "transmitted"}
    image = np.asarray(shadelab.render(snap.scene, samples=1))
    assert np.allclose(result["sum"], image[30, 12], atol=1e-5) and np.allclose(result["pixel"], image[30, 12])
    assert result["samples"][0]["where"] == "the primary ray's hit"


def radiosity_box(examples_dir, tmp_path, size=32):
    scene = small_cornell(examples_dir, size, renderer="radiosity", shading="gouraud")
    return ExplorerState(dataclasses.replace(scene, radiosity=dataclasses.replace(scene.radiosity, patch_size=0.4)),
                         tmp_path)


def test_radiosity_shows_its_shots_as_they_converge(examples_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(progressive, "SLICE_S", 0.0)        # a slice of one batch: this small box converges fast
    state = radiosity_box(examples_dir, tmp_path)
    snap = state.snapshot()
    refinement = progressive.refinement(snap.scene, state.packed_arrays(), snap.display)
    assert "form factors" in refinement.note()
    shown = refined(refinement)
    shots = [info["shots"] for info, _ in shown]
    assert len(shots) > 1 and shots == sorted(set(shots)), shots
    assert shown[-1][0]["converged"] and not shown[0][0]["converged"]
    assert np.array_equal(decoded(shown[-1][1][0].png), encode(shadelab.render(snap.scene, progress=False)))
    state.set("materials.white.kd", 0.5)
    snap = state.snapshot()
    again = progressive.refinement(snap.scene, state.packed_arrays(), snap.display, refinement)
    assert again.note() is not None
    refined(again)
    assert again.geometry is refinement.geometry, "a material edit solves again on the kept form factors"


def test_each_renderer_shows_its_own_controls(state):
    def fields():
        return {c["field"] for group in controls(state) for c in group["controls"]}

    tracer_only = {"materials.left.kr", "materials.left.kt", "materials.left.ior", "render.max_depth",
                   "render.samples", "render.seed"}
    assert not tracer_only & fields() and {"materials.left.ka", "render.shading"} <= fields()
    state.set("render.renderer", "pathtrace")
    assert tracer_only | {"render.denoise"} <= fields()
    assert not {"materials.left.ka", "render.shading", "radiosity.hemicube"} & fields(), \
        "the integral computes Ia ka Od"
    assert state.scene.render.samples == 256, "the path tracer gets samples to refine to"
    look = {c["field"]: c for group in controls(state) for c in group["controls"]}
    assert look["render.samples"]["max"] == 4096 and look["materials.left.ki"]["max"] == 20
    state.set("render.samples", 4096)
    with pytest.raises(shadelab.SceneError, match="the explorer allows at most 4096"):
        state.set("render.samples", 4097)
    state.set("render.renderer", "radiosity")
    groups = {group["title"]: group for group in controls(state)}
    assert [c["field"] for c in groups["Radiosity"]["controls"]][:3] == \
        ["radiosity.patch_size", "radiosity.hemicube", "radiosity.tolerance"]
    assert "render.shading" in fields() and not tracer_only & fields()
    state.set("radiosity.patch_size", 0.2)
    state.set("radiosity.patch_size", None)
    assert state.scene.radiosity.patch_size is None
    state.set("render.renderer", "raytrace")
    assert state.scene.render.samples == 16, "within the ray tracer's cap"
    assert "Radiosity" not in {group["title"] for group in controls(state)}


# --- the probe ---------------------------------------------------------------------------------

def sphere_pixel(scene, index=0, offset=(0.15, 0.2, 0.45)):
    """A pixel near the highlight of sphere ``index`` (a point at ``offset`` from its centre)."""
    centre = np.array(scene.objects[index].center) + offset
    pixels, _ = scene.camera.project(centre[None], scene.render.width, scene.render.height)
    return int(pixels[0, 0]), int(pixels[0, 1])


@pytest.mark.parametrize("mode", ["phong", "gouraud", "flat"])
def test_the_probe_s_terms_sum_to_the_pixel(state, mode):
    state.set("render.shading", mode)
    scene, packed = state.scene, state.packed_arrays()
    x, y = sphere_pixel(scene)
    result = probe(scene, packed, x, y)
    json.dumps(result)
    image = np.asarray(shadelab.render(scene))
    assert result["hit"] and result["shading"] == mode
    terms = np.sum([t["value"] for t in result["terms"]], axis=0)
    assert np.allclose(terms, image[y, x], atol=1e-5) and np.allclose(result["sum"], terms)
    assert result["encoded"] == encode(image)[y, x].tolist()
    assert {t["aov"] for t in result["terms"]} == {"intrinsic", "ambient", "diffuse_0", "specular_0"}
    (light,) = result["lights"]
    assert 0 < light["n_dot_l"] <= 1 and light["fatt"] == 1 and light["spot"] == 1
    assert result["material"]["name"] == "left" and result["material"]["ks"] == 0.8
    samples = result["samples"]
    assert len(samples) == (3 if mode == "gouraud" else 1)
    assert np.isclose(sum(s["weight"] for s in samples), 1)
    interpolated = np.sum([s["weight"] * np.array(s["I"]) for s in samples], axis=0)
    assert np.allclose(interpolated, image[y, x], atol=1e-5), "the evaluation points make the pixel"
    for s in samples:
        (geometry,) = s["lights"]
        L, N, R = (np.array(v) for v in (geometry["L"], s["N"], geometry["R"]))
        assert np.isclose(np.linalg.norm(L), 1) and np.isclose(np.linalg.norm(N), 1)
        assert_mirror(R, L, N)
        assert np.allclose(np.array(s["point"]) + geometry["d"] * L, [2, 2, 2])


def assert_mirror(R, L, N):
    """R is L mirrored about N, checked by geometry rather than by the formula: unit, at the
    same angle to N as L, in the plane of N and L, on the other side of N (R + L along N)."""
    assert np.isclose(np.linalg.norm(R), 1)
    assert np.isclose(R @ N, L @ N), "the angle of reflection is the angle of incidence"
    assert abs(np.cross(N, L) @ R) < 1e-9, "R lies in the plane of N and L"
    assert np.linalg.norm(np.cross(R + L, N)) < 1e-9, "R + L points along N"
    if np.linalg.norm(np.cross(N, L)) > 1e-6:
        assert not np.allclose(R, L)


def test_the_ray_traced_probe_sums_its_reflected_light_too(state):
    state.set("render.renderer", "raytrace")
    state.set("materials.left.kr", 0.6)
    state.set("lights[0].position", [-2, 2, 2])
    scene, packed = state.scene, state.packed_arrays()
    x, y = sphere_pixel(scene, offset=(0.42, 0.0, 0.27))       # its right side, which mirrors the centre sphere
    result = probe(scene, packed, x, y)
    assert {t["aov"] for t in result["terms"]} >= {"reflected", "transmitted"}
    reflected = next(t["value"] for t in result["terms"] if t["aov"] == "reflected")
    assert np.any(np.array(reflected) > 0)
    terms = np.sum([t["value"] for t in result["terms"]], axis=0)
    assert np.allclose(terms, np.asarray(shadelab.render(scene))[y, x], atol=1e-5)
    local = np.sum([t["value"] for t in result["terms"] if t["aov"] not in ("reflected", "transmitted")], axis=0)
    assert result["renderer"] == "raytrace" and result["samples"][0]["where"] == "the primary ray's hit"
    assert np.allclose(result["samples"][0]["I"], local, atol=1e-3), "the hit on the tessellation is close"


def test_the_probe_of_a_raster_render_with_shadows(tmp_path):
    scene = small_default()
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, shadows=True),
                                lights=[shadelab.PointLight(position=[-3, 0.3, 0.6], intensity=0.8)])
    state = ExplorerState(scene, tmp_path)
    x, y = sphere_pixel(scene, index=1, offset=(-0.45, 0.0, 0.2))     # the centre sphere, in the left one's shadow
    result = probe(state.scene, state.packed_arrays(), x, y)
    pixel = np.asarray(shadelab.render(state.scene))[y, x]
    diffuse = next(t["value"] for t in result["terms"] if t["aov"] == "diffuse_0")
    assert np.allclose(diffuse, 0) and result["lights"][0]["n_dot_l"] > 0.5, "lit side, but shadowed"
    assert np.allclose(result["samples"][0]["I"], pixel, atol=1e-5)


def test_the_probe_of_the_background_and_of_a_pixel_outside(state):
    result = probe(state.scene, state.packed_arrays(), 0, 0)
    assert result["hit"] is False and result["background"] == [0, 0, 0]
    with pytest.raises(shadelab.SceneError, match="x: expected a pixel between 0 and 159"):
        probe(state.scene, state.packed_arrays(), 160, 3)


def test_the_probe_with_a_directional_light_is_json(state):
    state.set("lights[0].type", "directional")
    x, y = sphere_pixel(state.scene)
    result = probe(state.scene, state.packed_arrays(), x, y)
    assert result["samples"][0]["lights"][0]["d"] == "inf"
    json.dumps(result)


def test_material_and_light_edits_shade_the_kept_visibility_buffer(state, monkeypatch):
    from shadelab import raster

    calls = []
    rasterize = raster.rasterize
    monkeypatch.setattr(raster, "rasterize", lambda *args: calls.append(args) or rasterize(*args))
    snap = state.snapshot()
    views.frames(snap.scene, state.packed_arrays(), snap.display, buffers=snap.buffers)
    assert len(calls) == 1
    for field, value in (("materials.left.ks", 0.3), ("lights[0].position", [1, 2, 3]), ("ambient.intensity", 0.2)):
        state.set(field, value)
        snap = state.snapshot()
        frame, = views.frames(snap.scene, state.packed_arrays(), snap.display, buffers=snap.buffers)
        assert len(calls) == 1, f"an edit of {field} must not rasterize again"
        expected = encode(shadelab.render(state.scene))
        del calls[1:]                                   # that render's own rasterization
        assert np.array_equal(decoded(frame.png), expected), field
    state.set("objects[0].radius", 0.3)
    snap = state.snapshot()
    views.frames(snap.scene, state.packed_arrays(), snap.display, buffers=snap.buffers)
    assert len(calls) == 2, "a geometry edit rasterizes again"


# --- the scene file ------------------------------------------------------------------------------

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


# --- the server ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def server(tmp_path_factory):
    pytest.importorskip("uvicorn", reason="the explorer's server needs the explore extra (pip install .[explore])")
    pytest.importorskip("websockets")
    from shadelab.explore.server import Background, prepared

    running = Background(prepared(small_default(), root=tmp_path_factory.mktemp("root")))
    yield running
    running.stop()


class Page:
    """A WebSocket client speaking the page's protocol, to the Background ``server``, as the
    server's own page (its Origin, the token)."""

    def __init__(self, server, **options):
        from websockets.sync.client import connect

        self.connection = connect(server.websocket_url, max_size=None, **{"origin": server.origin, **options})
        self.seq = 0
        self.frames, self.replies = [], []

    def __enter__(self):
        self.socket = self.connection.__enter__()
        return self

    def __exit__(self, *exc):
        return self.connection.__exit__(*exc)

    def send(self, **message):
        self.seq += 1
        self.socket.send(json.dumps({**message, "seq": self.seq}))
        return self.seq

    def receive(self, until):
        """Messages until ``until(kind, value)`` is true for one; returns that one."""
        while True:
            message = self.socket.recv(timeout=30)
            if isinstance(message, bytes):
                length = struct.unpack(">I", message[:4])[0]
                header = json.loads(message[4:4 + length])
                value = (header, decoded(message[4 + length:]))
                self.frames.append(value)
                kind = "frame"
            else:
                value = json.loads(message)
                self.replies.append(value)
                kind = value["type"]
            if until(kind, value):
                return value

    def frame(self, seq, slot="main"):
        return self.receive(lambda kind, v: kind == "frame" and v[0]["slot"] == slot and v[0]["seq"] >= seq
                            and not v[0]["preview"])

    def reply(self, kind):
        return self.receive(lambda k, v: k == kind)


def with_ks(ks):
    scene = small_default()
    scene.materials["left"] = dataclasses.replace(scene.materials["left"], ks=ks)
    return scene


def test_the_server_survives_malformed_messages(server):
    with Page(server) as page:
        page.reply("scene")
        page.frame(0)
        page.socket.send("this is not JSON")
        assert "message: malformed JSON" in page.reply("error")["message"]
        page.socket.send(b"\x00\x01")
        assert "expected a text message" in page.reply("error")["message"]
        page.send(op="set", field="materials.left.ks", value=7)
        error = page.reply("error")
        assert error["message"] == "materials.left.ks: must be between 0 and 1, got 7"
        assert error["field"] == "materials.left.ks" and error["value"] == 0.8, "the page puts the control back"
        header, pixels = page.frame(page.send(op="set", field="materials.left.ks", value=0.25))
        assert np.array_equal(pixels, encode(shadelab.render(with_ks(0.25))))


def test_only_the_latest_request_is_rendered(server):
    with Page(server) as page:
        page.frame(0)
        values = np.linspace(0.0, 1.0, 40)
        for ks in values:
            page.send(op="set", field="materials.left.ks", value=float(ks), preview=True)
        header, pixels = page.frame(page.send(op="set", field="materials.left.ks", value=0.5))
        rendered = [h for h, _ in page.frames if h["seq"] is not None and h["seq"] > 0]
        assert len(rendered) < len(values) / 2, "superseded requests must be dropped, not queued"
        assert np.array_equal(pixels, encode(shadelab.render(with_ks(0.5))))


def test_pages_have_their_own_state(server):
    with Page(server) as first, Page(server) as second:
        first.frame(first.send(op="set", field="materials.left.ks", value=0.05))
        second.send(op="scene_toml")
        assert "ks = 0.05" not in second.reply("toml")["text"]
        first.send(op="scene_toml")
        assert "ks = 0.05" in first.reply("toml")["text"]


def test_the_server_refuses_paths_outside_the_folder_and_goes_on(server):
    with Page(server) as page:
        page.send(op="open", path="../../etc/passwd")
        assert "refused" in page.reply("error")["message"]
        page.send(op="probe", x=40, y=30)
        assert page.reply("probe")["hit"]


def test_a_geometry_edit_is_packed_again_outside_the_event_loop(server):
    with Page(server) as page:
        page.frame(0)
        header, pixels = page.frame(page.send(op="set", field="objects[0].subdivisions", value=1))
        scene = small_default()
        scene.objects[0] = dataclasses.replace(scene.objects[0], subdivisions=1)
        assert np.array_equal(pixels, encode(shadelab.render(scene)))


def test_a_page_that_leaves_mid_render_leaves_the_server_serving(server, capfd):
    with Page(server) as page:
        page.send(op="set", field="render.width", value=1200)
        page.send(op="probe", x=3, y=3)
    with Page(server) as page:
        header, pixels = page.frame(0)
        assert pixels.shape == (75, 160, 3)
    assert "Traceback" not in capfd.readouterr().err


def test_the_server_refines_the_path_traced_picture_and_an_edit_restarts_it(server):
    with Page(server) as page:
        page.frame(0)
        switched = page.send(op="set", field="render.renderer", value="pathtrace")

        def counts(after, at_least):
            """The sample counts of the frames for request ``after`` until one has ``at_least``."""
            seen = []
            page.receive(lambda kind, v: kind == "frame" and v[0]["seq"] >= after and not v[0]["preview"]
                         and seen.append(v[0]["progress"]["samples"]) is None and seen[-1] >= at_least)
            return seen

        grown = counts(switched, 8)
        assert grown[0] == 1 and grown == sorted(set(grown)), grown
        assert page.frames[-1][0]["progress"] == {"renderer": "pathtrace", "samples": 8, "of": 256, "done": False}
        edited = page.send(op="set", field="materials.left.kd", value=0.3)
        assert counts(edited, 2)[0] == 1, "an edit starts the count again"
        page.send(op="probe", x=40, y=30)
        assert page.reply("probe")["renderer"] == "pathtrace"
        page.send(op="set", field="render.renderer", value="raster")
        header, _ = page.frame(page.seq)
        assert "progress" not in header


def test_the_server_refuses_other_sites(server):
    from websockets.exceptions import InvalidStatus

    with pytest.raises(InvalidStatus), Page(server, origin="http://elsewhere.example"):
        pass


# --- responsive whatever a page asks ----------------------------------------------------------------

def frame_after(page, seq, limit):
    """Seconds until ``page`` shows a full frame of its request ``seq``; fails past ``limit``."""
    start = time.perf_counter()
    page.frame(seq)
    seconds = time.perf_counter() - start
    assert seconds < limit, f"{seconds:.2f} s for a frame"
    return seconds


def test_a_light_page_gets_its_frames_while_a_heavy_one_renders(server):
    with Page(server) as heavy, Page(server) as light:
        heavy.frame(0)
        light.frame(0)
        for field, value in (("render.width", 2048), ("render.height", 2048), ("render.shadows", True)):
            heavy.send(op="set", field=field, value=value)
        heavy.send(op="display", compare=True)                       # three renders of 4 million pixels
        for k in range(4):
            frame_after(light, light.send(op="set", field="materials.left.ks", value=0.2 + 0.1 * k), 3.0)
        heavy.send(op="set", field="render.renderer", value="pathtrace")
        heavy.send(op="set", field="render.width", value=1024)
        heavy.send(op="set", field="render.height", value=1024)
        time.sleep(0.5)
        for k in range(4):
            frame_after(light, light.send(op="set", field="materials.left.kd", value=0.2 + 0.1 * k), 5.0)
        header, _ = heavy.receive(lambda kind, v: kind == "frame" and v[0]["seq"] == heavy.seq and not v[0]["preview"])
        assert header["partial"] and not header["progress"]["done"], "the heavy page refines on"


def test_hundreds_of_png_and_probe_requests_do_not_delay_another_page(server):
    with Page(server) as flood:
        flood.frame(flood.send(op="set", field="render.width", value=640))
        for _ in range(300):
            flood.send(op="png")
            flood.send(op="probe", x=100, y=30)
        with Page(server) as other:
            frame_after(other, 0, 2.0)
        flood.receive(lambda kind, v: kind == "probe" and v["seq"] == flood.seq)
        answered = [reply for reply in flood.replies if reply["type"] == "probe"]
        # a probe may be answered while later ones are still on their way; the rest are dropped, not queued
        assert answered[-1]["seq"] == flood.seq and len(answered) < 300, len(answered)


def test_past_its_budget_a_frame_comes_smaller_first_marked_partial(server, monkeypatch):
    from shadelab.explore import session

    monkeypatch.setattr(session, "FRAME_BUDGET_S", 0.0)
    with Page(server) as page:
        seq = page.send(op="set", field="materials.left.ks", value=0.45)
        first = page.receive(lambda kind, v: kind == "frame" and v[0]["seq"] == seq)[0]
        full = page.frame(seq)[0]
        assert first["partial"] and first["preview"] and first["width"] == 160 // 8
        assert not full["partial"] and full["width"] == 160


def test_the_command_line_warns_off_loopback_and_stops_on_ctrl_c(tmp_path):
    pytest.importorskip("uvicorn", reason="the explorer's server needs the explore extra (pip install .[explore])")
    import signal
    import subprocess
    import sys
    import urllib.error
    import urllib.request

    scene = tmp_path / "tiny.toml"
    scene.write_text(shadelab.dump_scene(small_default()))
    process = subprocess.Popen([sys.executable, "-m", "shadelab.cli", "explore", str(scene), "--host", "0.0.0.0",
                                "--no-browser"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = ""
        while "explorer:" not in line:
            line = process.stdout.readline()
            assert line, process.stderr.read()
        assert line.startswith("shadelab explorer: http://0.0.0.0:") and "/?token=" in line
        url = line.split()[2]
        with urllib.request.urlopen(url, timeout=10) as answer:
            assert answer.status == 200, "the printed address opens the page"
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(url.split("?")[0], timeout=10)
        assert refused.value.code == 403, "without the token it does not"
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == 0, err
    assert "warning: serving on 0.0.0.0" in err and "Traceback" not in err
    assert "explorer stopped" in out


def test_without_the_explore_extra_the_command_says_what_to_install(monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "starlette", None)
    for name in [n for n in sys.modules if n.startswith("starlette.") or n == "shadelab.explore.server"]:
        monkeypatch.delitem(sys.modules, name)
    assert main(["explore", "--no-browser"]) == 2
    assert 'explore: needs the web server packages (starlette is missing): pip install "shadelab[explore]"' \
        in capsys.readouterr().err


def test_a_ray_traced_frame_comes_in_tiles_that_other_pages_can_come_between(examples_dir):
    scene = shadelab.load_scene(examples_dir / "raytrace_mirror.toml")
    scene.render.width, scene.render.height = 256, 160
    packed = shadelab.pack(scene)
    steps = views.frame_steps(scene, packed, Display())
    pauses = 0
    while True:
        try:
            next(steps)
            pauses += 1
        except StopIteration as finished:
            frames = finished.value
            break
    assert pauses >= 256 * 160 // views.RAY_TILE
    assert np.array_equal(decoded(frames[0].png), encode(shadelab.render(scene, progress=False)))
