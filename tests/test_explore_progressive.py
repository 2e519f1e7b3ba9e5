"""The pictures that refine while nothing changes (``explore/progressive.py``): the path tracer's
passes and radiosity's shots, restarted by an edit, each what ``render`` gives."""

import dataclasses
import json

import numpy as np

import shadelab
from shadelab.explore import progressive
from shadelab.explore.probe import probe
from shadelab.explore.state import ExplorerState
from shadelab.image import aov_picture, encode

from explore_scene import decoded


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
        assert (after.geometry.engine is before.geometry.engine) is kept, f"{field}: Embree's scene built again"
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
