"""The pictures the page shows (``explore/views.py``): the image, each term, the clipped pixels,
the shading modes compared, the preview, the ray tracer's frames in tiles, and the kept
visibility buffer shaded again after an edit, each what ``render`` gives."""

import numpy as np

import shadelab
from shadelab.explore import views
from shadelab.explore.controls import controls
from shadelab.explore.display import Display
from shadelab.image import aov_picture, encode

from explore_scene import decoded, same_arrays, state  # noqa: F401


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
