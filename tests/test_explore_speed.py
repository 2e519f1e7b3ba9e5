"""The explorer's fast paths give the pictures and numbers of the slow ones: the shading modes at
some pixels only, the kept buffer shaded again after an edit, the probe of one pixel, the frames
at the page's viewport, the antialiased frames and the frames' encodings."""

import dataclasses
import json
import struct

import numpy as np
import pytest

import shadelab
from shadelab import raster
from shadelab.explore import probe as probing
from shadelab.explore import views
from shadelab.explore.probe import probe
from shadelab.explore.caps import CAPS
from shadelab.explore.display import Display
from shadelab.explore.state import ExplorerState
from shadelab.raster.shadows import visibility_at

from explore_scene import decoded, server, small_default  # noqa: F401


def shown_values(state, buffers=True):
    """The main frame's values of the state's current snapshot, at the size shown."""
    snap = state.snapshot()
    scene = views.shown_scene(snap.scene, snap.display)
    (frame,) = views.frames(scene, state.packed_arrays(), snap.display, buffers=snap.buffers if buffers else None)
    return frame.values


def sized(scene, width, height):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height))


def folded_sheet():
    """An open (two-sided) mesh folded along x = 0, seen so that one half shows its front and
    the other its back: the vertices on the fold take their side from the triangle that owns
    them in Gouraud shading."""
    xs, ys = np.linspace(-1, 1, 9), np.linspace(-0.8, 0.8, 7)
    vertices = np.array([[x, y, -0.9 * abs(x) if x < 0 else 0.9 * x] for y in ys for x in xs])
    faces = []
    for j in range(len(ys) - 1):
        for i in range(len(xs) - 1):
            a, b, c, d = j * 9 + i, j * 9 + i + 1, (j + 1) * 9 + i, (j + 1) * 9 + i + 1
            faces += [[a, b, d], [a, d, c]]
    sheet = shadelab.MeshObject.from_arrays(vertices, np.array(faces), closed=False, material="sheet",
                                            rotate=[0, 35, 0])
    return shadelab.Scene(render=shadelab.RenderSettings(width=64, height=48),
                          camera=shadelab.Camera(position=[0, 0.5, 4], fov=45), ambient=0.2,
                          lights=[shadelab.PointLight(position=[1, 2, 3]), shadelab.PointLight(position=[-3, 1, 1])],
                          materials={"sheet": shadelab.Material(ks=0.6, n=12)}, objects=[sheet])


# --- the shading modes at some pixels ----------------------------------------------------------

@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("scene", [small_default(96, 64, shadows=True), folded_sheet()], ids=["spheres", "fold"])
def test_the_modes_at_some_pixels_give_those_pixels_of_the_whole_image(mode, scene):
    packed = shadelab.pack(scene)
    buffer = raster.rasterize(packed, scene.render.width, scene.render.height)
    pixels = np.random.default_rng(4).choice(buffer.ids.size, 300, replace=False)
    assert (buffer.ids.reshape(-1)[pixels] >= 0).sum() > 50
    shadows = scene.render.casts_shadows()
    for split in (False, True):
        vis = visibility_at(packed, *raster.sample_points(buffer, packed, mode), quiet=True) if shadows else None
        whole = raster.SHADERS[mode](buffer, packed, (0.1, 0.2, 0.3), split=split, factors=split, vis=vis)
        some_vis = (visibility_at(packed, *raster.sample_points(buffer, packed, mode, pixels=pixels), quiet=True)
                    if shadows else None)
        some = raster.SHADERS[mode](buffer, packed, (0.1, 0.2, 0.3), split=split, factors=split, vis=some_vis,
                                    pixels=pixels)
        assert np.array_equal(some[0], whole[0][pixels])
        if split:
            assert np.array_equal(some[1], whole[1][pixels])


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_the_modes_at_some_pixels_run_the_same_uncompiled(mode):
    from pure import load_pure

    pure = load_pure()
    scene = folded_sheet()
    packed = shadelab.pack(scene)
    buffer = raster.rasterize(packed, 64, 48)
    pixels = np.random.default_rng(5).choice(buffer.ids.size, 200, replace=False)
    count = len(raster.sample_points(buffer, packed, mode, pixels=pixels)[0])
    vis = np.random.default_rng(6).uniform(0, 1, (count, len(packed.lights)))
    for module in (raster, pure.raster):
        assert all(np.array_equal(a, b) for a, b in zip(module.sample_points(buffer, packed, mode, pixels=pixels),
                                                         raster.sample_points(buffer, packed, mode, pixels=pixels)))
    compiled = raster.SHADERS[mode](buffer, packed, (0.1, 0.2, 0.3), split=True, factors=True, vis=vis, pixels=pixels)
    uncompiled = pure.raster.SHADERS[mode](buffer, packed, (0.1, 0.2, 0.3), split=True, factors=True, vis=vis,
                                          pixels=pixels)
    for a, b in zip(compiled, uncompiled):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)


def test_gouraud_at_some_pixels_shades_only_the_corners_of_their_triangles():
    scene = small_default(96, 64)
    packed = shadelab.pack(scene)
    buffer = raster.rasterize(packed, 96, 64)
    pixel = int(np.flatnonzero(buffer.ids.reshape(-1) >= 0)[100])
    ids, b1, b2, smooth = raster.sample_points(buffer, packed, "gouraud", pixels=np.array([pixel]))
    assert len(ids) == 3 and smooth
    corners = packed.triangles[buffer.ids.reshape(-1)[pixel]]
    points = [packed.triangles[t, 0] * (1 - u - v) + packed.triangles[t, 1] * u + packed.triangles[t, 2] * v
              for t, u, v in zip(ids, b1, b2)]
    assert sorted(map(tuple, points)) == sorted(map(tuple, corners))


# --- the kept buffer shaded again ------------------------------------------------------------

EDITS = [("materials.left.ks", 0.3), ("materials.center.color", [0.2, 0.9, 0.4]), ("lights[0].position", [1, 2, 3]),
         ("ambient.intensity", 0.2), ("render.background", [0.1, 0.2, 0.3]), ("materials.right.n", 80),
         ("materials.left.kt", 0.5), ("render.shadows", None), ("render.shadows", True), ("render.shadows", False)]


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("shadows", [False, True])
def test_an_edit_shades_the_kept_buffer_again_exactly_as_a_render(tmp_path, monkeypatch, mode, shadows):
    state = ExplorerState(small_default(shading=mode, shadows=shadows), tmp_path)
    state.set_display(compare=True)
    snap = state.snapshot()
    views.frames(snap.scene, state.packed_arrays(), snap.display, buffers=snap.buffers)
    calls = []
    rasterize, shadow_rays = views.visibility, views.visibility_at
    monkeypatch.setattr(views, "visibility", lambda *args: calls.append("rasterize") or rasterize(*args))
    monkeypatch.setattr(views, "visibility_at", lambda *args, **kw: calls.append("shadows") or shadow_rays(*args, **kw))
    for field, value in EDITS:
        del calls[:]
        state.set(field, value)
        snap = state.snapshot()
        frames = {f.slot: f.values for f in views.frames(snap.scene, state.packed_arrays(), snap.display,
                                                           buffers=snap.buffers)}
        for shading in ("flat", "gouraud", "phong"):
            assert np.array_equal(frames[shading], shadelab.render(snap.scene, shading=shading, progress=False)), \
                (field, shading)
        assert "rasterize" not in calls, f"an edit of {field} must not rasterize again"
        traced = snap.scene.render.casts_shadows() and (field.startswith("lights") or field.endswith(".kt")
                                                         or field == "render.shadows")
        assert calls.count("shadows") == (3 if traced else 0), \
            f"{field}: the shadow rays are traced again only when a light moves, a kt changes or shadows come on"


def test_a_material_edit_shades_only_that_material_s_pixels_again(tmp_path, monkeypatch):
    state = ExplorerState(small_default(), tmp_path)
    shown_values(state)
    wanted = []
    phong = views.SHADERS["phong"]
    monkeypatch.setitem(views.SHADERS, "phong", lambda *args, pixels=None, **kw: wanted.append(pixels) or
                        phong(*args, pixels=pixels, **kw))
    state.set("materials.right.ks", 0.2)
    values = shown_values(state)
    (pixels,) = wanted
    packed = state.packed_arrays()
    ids = views.kept_buffer(state.buffers, packed, 160, 75).ids.reshape(-1)
    right = np.flatnonzero((ids >= 0) & (packed.material_ids[np.maximum(ids, 0)] == packed.material_rows["right"]))
    assert np.array_equal(pixels, right) and len(right) > 100
    assert np.array_equal(values, shadelab.render(state.scene, progress=False))
    state.set("lights[0].intensity", 0.5)
    shown_values(state)
    assert wanted[-1] is None, "a light edit shades every pixel again"
    sheet = ExplorerState(folded_sheet(), tmp_path)
    shown_values(sheet)
    sheet.set("materials.sheet.ks", 0.1)
    assert np.array_equal(shown_values(sheet), shadelab.render(sheet.scene, progress=False))
    assert wanted[-1] is None, "a material of most of the covered pixels: all are shaded again, which is faster"


def test_the_kept_buffers_and_images_stay_within_their_budget(tmp_path, monkeypatch):
    pixels = 160 * 75
    one = pixels * (4 + 3 * 8) + pixels * 3 * 4          # a visibility buffer, and its Phong image
    monkeypatch.setattr(views, "KEPT_BYTES", 2 * one)
    state = ExplorerState(small_default(), tmp_path)
    for yaw in range(5):
        state.move_camera(orbit=[10, 0])
        shown_values(state)
    sizes = state.buffers["bytes"]
    assert sum(sizes.values()) <= 2 * one
    assert sorted(key[0] for key in sizes) == ["shaded", "visibility", "visibility"], "the last two cameras' buffers"
    assert set(sizes) == {key for key in state.buffers if key != "bytes"}
    assert np.array_equal(shown_values(state), shadelab.render(state.scene, progress=False))


# --- the probe of one pixel -------------------------------------------------------------------

def pixel_of(scene, point):
    pixels, _ = scene.camera.project(np.array([point]), scene.render.width, scene.render.height)
    return int(pixels[0, 0]), int(pixels[0, 1])


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_the_probe_s_terms_sum_to_the_pixel_shown_at_the_viewport(tmp_path, mode):
    state = ExplorerState(small_default(shading=mode, shadows=True), tmp_path)
    state.set_display(viewport=[250, 400])
    snap = state.snapshot()
    scene = views.shown_scene(snap.scene, snap.display)
    values = shown_values(state)
    x, y = pixel_of(scene, [-1.05, 0.2, 0.45])
    result = probe(scene, state.packed_arrays(), x, y, buffers=snap.buffers)
    json.dumps(result)
    assert (result["width"], result["height"]) == (250, 117) == values.shape[1::-1]
    assert result["pixel"] == values[y, x].tolist(), "the pixel shown, exactly"
    assert np.allclose(result["sum"], values[y, x], atol=1e-6)
    assert np.allclose(np.sum([t["value"] for t in result["terms"]], axis=0), values[y, x], atol=1e-6)
    assert np.allclose(np.sum([s["weight"] * np.array(s["I"]) for s in result["samples"]], axis=0), values[y, x],
                       atol=1e-5)


def test_the_probe_evaluates_only_its_pixel(tmp_path, monkeypatch):
    state = ExplorerState(small_default(shadows=True), tmp_path)
    snap = state.snapshot()
    shown_values(state)
    counted = []
    shadow_rays = probing.visibility_at
    monkeypatch.setattr(probing, "visibility_at", lambda packed, ids, *args, **kw: counted.append(len(ids)) or
                        shadow_rays(packed, ids, *args, **kw))
    monkeypatch.setattr(probing, "rasterize", lambda *args: pytest.fail("the kept buffer serves the probe"))
    x, y = pixel_of(snap.scene, [0.1, 0.2, 0.45])
    assert probe(snap.scene, state.packed_arrays(), x, y, buffers=snap.buffers)["hit"]
    assert counted == [1, 1], "one point's shadow rays for the pixel, one for the diagram"


@pytest.mark.parametrize("samples", [1, 4])
def test_the_ray_traced_probe_traces_the_pixel_s_own_rays(tmp_path, samples):
    state = ExplorerState(small_default(renderer="raytrace", samples=samples), tmp_path)
    state.set("materials.left.kr", 0.5)
    scene, packed = state.scene, state.packed_arrays()
    (frame,) = views.frames(scene, packed, Display())
    x, y = pixel_of(scene, [-0.8, 0.1, 0.4])
    result = probe(scene, packed, x, y)
    assert result["pixel"] == frame.values[y, x].tolist(), "the pixel shown, exactly"
    assert np.allclose(result["sum"], frame.values[y, x], atol=1e-6)
    assert {t["aov"] for t in result["terms"]} >= {"reflected", "transmitted"}


# --- the frames at the page's viewport --------------------------------------------------------

@pytest.mark.parametrize("viewport, size", [(None, (160, 75)), ([320, 400], (320, 150)), ([1000, 100], (213, 100)),
                                            ([5000, 5000], (CAPS["width"], 960)), ([1, 1], (1, 1))])
def test_frames_are_rendered_at_the_largest_size_that_fits_the_viewport(tmp_path, viewport, size):
    state = ExplorerState(small_default(), tmp_path)
    if viewport is not None:
        state.set_display(viewport=viewport)
    snap = state.snapshot()
    scene = views.shown_scene(snap.scene, snap.display)
    assert (scene.render.width, scene.render.height) == size
    if size[0] <= 320:
        assert np.array_equal(shown_values(state), shadelab.render(sized(state.scene, *size), progress=False))
    assert (state.scene.render.width, state.scene.render.height) == (160, 75), "the scene keeps its own size"


# --- antialiasing when idle ---------------------------------------------------------------------

def test_the_sample_positions_fill_a_grid_and_every_shown_prefix_is_centred():
    offsets = views.sample_offsets()
    grid = {(round((dx + 0.5) * views.GRID - 0.5), round((dy + 0.5) * views.GRID - 0.5)) for dx, dy in offsets}
    assert len(offsets) == views.AA_SAMPLES[-1] == len(grid) == views.GRID ** 2
    first = offsets[:views.AA_SAMPLES[0]]
    assert len({dx for dx, _ in first}) == len({dy for _, dy in first}) == views.GRID, "one per row and column"
    for count in views.AA_SAMPLES:
        assert np.allclose(np.mean(offsets[:count], axis=0), 0)


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_a_sample_camera_sees_at_each_pixel_centre_what_the_offset_point_shows(projection):
    camera = shadelab.Camera(position=[1, 2, 6], look_at=[0, 0.2, 0], fov=40, projection=projection)
    width, height = 64, 48
    moved = views.sample_camera(camera, width, height, 0.375, -0.125)
    (middle,), _ = camera.project(moved.look_at[None], width, height)
    assert np.allclose(middle, (32 + 0.375, 24 - 0.125), atol=1e-9), "the middle of the picture, exactly"
    origins, directions = moved.rays(width, height)
    for row, column in ((24, 32), (0, 0), (47, 63), (10, 50)):
        seen = origins[row, column] + 3.7 * directions[row, column]
        (pixel,), _ = camera.project(seen[None], width, height)
        expected = (column + 0.5 + 0.375, row + 0.5 - 0.125)
        # turned, a perspective camera's offsets grow towards the corners: here by a third at most
        assert np.allclose(pixel, expected, atol=1e-9 if projection == "orthographic" else 0.125)


@pytest.mark.parametrize("compare", [False, True])
def test_the_antialiased_frames_are_the_mean_of_the_supersamples(tmp_path, compare):
    scene = small_default(64, 30, gamma="srgb")
    state = ExplorerState(scene, tmp_path)
    display = Display(compare=compare)
    packed = state.packed_arrays()
    shown = [frames for frames in views.antialiased_steps(scene, packed, display) if frames is not None]
    assert [frames[0].antialias for frames in shown] == list(views.AA_SAMPLES)
    modes = ("flat", "gouraud", "phong") if compare else (None,)
    sums = {}
    for k, (dx, dy) in enumerate(views.sample_offsets(), 1):
        camera = views.sample_camera(scene.camera, 64, 30, dx, dy)
        for mode in modes:
            image = np.asarray(shadelab.render(dataclasses.replace(scene, camera=camera), shading=mode,
                                               progress=False), dtype=np.float64)
            sums[mode] = sums[mode] + image if mode in sums else image
        if k in views.AA_SAMPLES:
            frames = {f.slot: f for f in shown[views.AA_SAMPLES.index(k)]}
            for mode in modes:
                assert np.array_equal(frames[mode or "main"].values, sums[mode] / k)
                assert frames[mode or "main"].gamma == "srgb"
            if compare:
                a, b = (np.clip(sums[m] / k, 0, 1) for m in display.pair)
                assert np.array_equal(frames["difference"].values, np.abs(a - b) * display.gain)
    final = shown[-1][0].values
    plain = np.asarray(shadelab.render(scene, progress=False))
    edge = np.abs(final - plain).max(axis=2) > 0.05
    assert edge.any() and not edge.all(), "the silhouettes soften, the rest stays"


def test_the_ray_tracer_antialiases_with_its_own_samples(tmp_path):
    scene = small_default(48, 24, renderer="raytrace")
    state = ExplorerState(scene, tmp_path)
    shown = [frames for frames in views.antialiased_steps(scene, state.packed_arrays(), Display()) if frames]
    ((frame,),) = shown
    assert frame.antialias == views.RAY_SAMPLES
    assert np.array_equal(frame.values, shadelab.render(scene, samples=views.RAY_SAMPLES, progress=False))
    more = dataclasses.replace(scene, render=dataclasses.replace(scene.render, samples=views.RAY_SAMPLES))
    assert not views.antialiases(more) and not list(views.antialiased_steps(more, state.packed_arrays(), Display()))
    assert not views.antialiases(small_default(renderer="pathtrace"))


# --- the encodings --------------------------------------------------------------------------------

def test_a_lossy_frame_is_a_jpeg_of_nearly_the_same_pixels():
    scene = small_default()
    (frame,) = views.frames(scene, shadelab.pack(scene), Display())
    data, encoding = views.encode_frame(frame)
    assert encoding == "png" and data == frame.png
    assert np.array_equal(decoded(data), shadelab.image.encode(shadelab.render(scene, progress=False)))
    data, encoding = views.encode_frame(frame, lossy=True)
    assert encoding == "jpeg" and data[:3] == b"\xff\xd8\xff"
    assert np.abs(decoded(data).astype(int) - decoded(frame.png)).mean() < 1.5


# --- the server -----------------------------------------------------------------------------------

def frames_until(socket, test):
    """The frames (header, bytes) received until ``test(header)`` holds for one."""
    got = []
    while True:
        message = socket.recv(timeout=30)
        if isinstance(message, bytes):
            length = struct.unpack(">I", message[:4])[0]
            got.append((json.loads(message[4:4 + length]), message[4 + length:]))
            if test(got[-1][0]):
                return got


def test_the_server_sends_full_frames_as_png_then_antialiased_ones_when_idle(server):
    from websockets.sync.client import connect

    with connect(server.websocket_url, max_size=None, origin=server.origin) as socket:
        frames_until(socket, lambda h: not h["preview"])
        socket.send(json.dumps({"op": "display", "viewport": [200, 300], "seq": 1}))
        got = frames_until(socket, lambda h: h["seq"] == 1 and h.get("antialias") == views.AA_SAMPLES[-1])
        mine = [(h, data) for h, data in got if h["seq"] == 1]
        assert [h.get("antialias", 1) for h, _ in mine] == [1, *views.AA_SAMPLES]
        assert {h["format"] for h, _ in mine} == {"png"} and all(h["full"] == [200, 94] for h, _ in mine)
        scene = sized(small_default(), 200, 94)
        assert np.array_equal(decoded(mine[0][1]), shadelab.image.encode(shadelab.render(scene, progress=False)))
        socket.send(json.dumps({"op": "set", "field": "materials.left.ks", "value": 0.3, "preview": True, "seq": 2}))
        socket.send(json.dumps({"op": "camera", "orbit": [5, 0], "preview": True, "seq": 3}))
        socket.send(json.dumps({"op": "camera", "orbit": [5, 0], "seq": 4}))
        got = frames_until(socket, lambda h: h["seq"] == 4 and not h["preview"])
        assert all(h["format"] == "jpeg" for h, _ in got if h["seq"] in (2, 3)), "the hand's frames are JPEGs"
        assert got[-1][0]["format"] == "png" and "antialias" not in got[-1][0]
        socket.send(json.dumps({"op": "png", "seq": 5}))
        (header, data), = [f for f in frames_until(socket, lambda h: h["slot"] == "download")
                           if f[0]["slot"] == "download"]
        assert decoded(data).shape == (75, 160, 3), "the download has the scene's own size"


@pytest.mark.parametrize("width, height", [(1, 1), (1, 5), (7, 3), (160, 75)])
def test_the_frames_png_holds_the_pixels_save_image_writes(width, height):
    values = np.random.default_rng(width).uniform(-0.2, 1.3, (height, width, 3))
    values[0, 0] = [np.nan, np.inf, -np.inf]
    for gamma in ("linear", "srgb"):
        assert np.array_equal(decoded(views.png(values, gamma)), shadelab.image.encode(values, gamma))


# --- a refining picture's download ------------------------------------------------------------------

@pytest.mark.parametrize("renderer", ["pathtrace", "radiosity"])
def test_a_refining_picture_downloads_at_the_scene_s_own_size(examples_dir, tmp_path, renderer):
    from shadelab.explore import progressive

    scene = shadelab.load_scene(examples_dir / "cornell_box.toml")
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=24, height=20, samples=2,
                                                                  renderer=renderer),
                                radiosity=dataclasses.replace(scene.radiosity, patch_size=0.5))
    state = ExplorerState(scene, tmp_path)
    state.set_display(viewport=[48, 48])
    snap = state.snapshot()
    shown = views.shown_scene(snap.scene, snap.display)
    refinement = progressive.refinement(shown, state.packed_arrays(), snap.display)
    while not refinement.done:
        refinement.step(lambda: False)
    (frame,) = views.finished(refinement.download(snap.scene))
    assert (frame.width, frame.height) == (24, 20) and (refinement.width, refinement.height) == (48, 40)
    expected = shadelab.image.encode(shadelab.render(scene, progress=False), scene.render.gamma).astype(int)
    # the path tracer's passes are render's; radiosity's shots come in other batches than render's
    assert np.abs(decoded(frame.png) - expected).max() <= (0 if renderer == "pathtrace" else 1)
