"""The page's controls (``explore/controls.py``): one for every parameter of the model, each
renderer's own, their units, and one for the tessellation of every sphere."""

import json

import pytest

import shadelab
from shadelab.explore.controls import controls

from explore_scene import state  # noqa: F401


def test_the_lecture_s_coefficients_come_first_and_the_technical_settings_last_folded(state):
    groups = controls(state)
    titles = [group["title"] for group in groups]
    assert titles[:5] == ["Material \u201cleft\u201d (sphere 0)", "Material \u201ccenter\u201d (sphere 1)",
                          "Material \u201cright\u201d (sphere 2)", "Ambient light", "Light 0"]
    assert titles[5:] == ["Shading", "Object 0: sphere", "Object 1: sphere", "Object 2: sphere", "Camera",
                          "Renderer and image"]
    assert [c["label"] for c in groups[0]["controls"]][:6] == ["ka", "kd", "ks", "n", "Od", "Os"]
    assert [c["label"] for c in groups[4]["controls"]] == ["kind", "position", "IL", "c1 c2 c3"]
    assert [g.get("closed", False) for g in groups] == [False] * 6 + [True] * 5
    last = {c["field"] for c in groups[-1]["controls"]}
    assert {"render.renderer", "render.shadows", "render.width", "render.gamma"} <= last


def test_one_control_sets_the_tessellation_of_every_sphere_beside_the_shading(state):
    rows = next(group for group in controls(state) if group["title"] == "Shading")["controls"]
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


def test_a_materials_normalization_is_chosen_from_its_two_settings(state):
    rows = controls(state)[0]["controls"]
    control = next(c for c in rows if c["field"] == "materials.left.normalization")
    assert (control["widget"], control["options"], control["value"]) == ("choice", ["none", "energy"], "none")
