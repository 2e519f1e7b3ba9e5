"""Tiles: bands of rows rendered apart are, stacked, the whole image bit for bit, in every renderer."""

import numpy as np
import pytest

import shadelab
from shadelab.scale.tiles import render_tiled
from shadelab.scene.edit import with_field
from shadelab.trace import trace_tiles
from shadelab.trace.pathtrace import PathTracer

from conftest import run

CUTS = (0, 5, 6, 17, 30)        # bands of 5, 1, 11 and 13 rows of a 30-row image


def banded(scene, **options):
    """render(scene, aovs=True, **options) of each band of CUTS, stacked."""
    parts = [shadelab.render(scene, rows=(a, b), aovs=True, progress=False, **options) for a, b in zip(CUTS, CUTS[1:])]
    return np.concatenate([p[0] for p in parts]), {k: np.concatenate([p[1][k] for p in parts]) for k in parts[0][1]}


def assert_same(got, whole):
    image, terms = got
    assert np.array_equal(image, whole[0], equal_nan=True)
    assert terms.keys() == whole[1].keys()
    for name in terms:
        assert np.array_equal(terms[name], whole[1][name], equal_nan=True), name


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("shadows", [False, True])
def test_raster_bands_are_the_whole_frame(examples_dir, shading, shadows):
    # a mesh on an open (two-sided) plane: Gouraud's vertices take their side and their shadow rays
    # from the triangle the whole frame shows, in every band
    scene = shadelab.load_scene(examples_dir / "knot_mesh.toml")
    options = dict(width=40, height=30, shading=shading, shadows=shadows)
    assert_same(banded(scene, **options), shadelab.render(scene, aovs=True, progress=False, **options))


@pytest.mark.parametrize("name, options", [
    ("raytrace_area_light.toml", dict(samples=4)),
    ("raytrace_glass.toml", dict(samples=3, max_depth=4)),
    ("cornell_box.toml", dict(samples=3)),
    ("cornell_box.toml", dict(renderer="radiosity")),
])
def test_traced_and_radiosity_bands_are_the_whole_image(examples_dir, name, options):
    scene = coarse(shadelab.load_scene(examples_dir / name))
    options = dict(width=24, height=30, **options)
    assert_same(banded(scene, **options), shadelab.render(scene, aovs=True, progress=False, **options))


def coarse(scene):
    """``scene`` with large radiosity patches and a small hemicube (every band solves it again)."""
    return with_field(with_field(scene, "radiosity.patch_size", 0.5), "radiosity.hemicube", 16)


def _traced(steps):
    while True:
        try:
            next(steps)
        except StopIteration as finished:
            return finished.value


def test_a_span_across_the_ray_tracers_tiles_draws_their_jitter(examples_dir):
    packed = shadelab.pack(shadelab.load_scene(examples_dir / "raytrace_area_light.toml"), "raytrace")
    width, height, options = 20, 15, dict(samples=4, tile=70)     # spans cut tiles of 70 pixels in the middle
    whole = _traced(trace_tiles(packed, width, height, **options)).color
    spans = [(0, 33), (33, 34), (34, 140), (140, 300)]
    parts = [_traced(trace_tiles(packed, width, height, span=span, **options)).color for span in spans]
    assert np.array_equal(np.concatenate(parts), whole)


def test_a_span_of_the_path_tracer_is_its_pixels_of_the_whole_image(examples_dir):
    packed = shadelab.pack(shadelab.load_scene(examples_dir / "cornell_box.toml"), "pathtrace")
    tracers = [PathTracer(packed, 12, 10, max_depth=3, tile=25, span=span) for span in ((0, 61), (61, 120))]
    whole = PathTracer(packed, 12, 10, max_depth=3)
    for tracer in [*tracers, whole]:
        tracer.trace(3)
    assert np.array_equal(np.concatenate([t.result().color for t in tracers]), whole.result().color)


def test_tiles_on_the_workers_are_the_whole_image(client, examples_dir):
    for name, options, counts in (("cornell_box.toml", dict(samples=2), (1, 7, 100)),
                                  ("knot_mesh.toml", dict(shading="gouraud"), (5,))):
        scene = shadelab.load_scene(examples_dir / name)
        whole = shadelab.render(scene, width=32, height=24, progress=False, **options)
        for tiles in counts:                        # 100 tiles of a 24-row image: 24 bands of a row
            tiled = render_tiled(scene, tiles, client=client, width=32, height=24, **options)
            assert np.array_equal(tiled, whole) and tiled.gamma == whole.gamma
    here = render_tiled(scene, 5, workers=1, width=32, height=24, aovs=True, **options)
    assert_same(here, shadelab.render(scene, width=32, height=24, aovs=True, progress=False, **options))


def test_render_tiles_writes_the_same_file(capsys, tmp_path, examples_dir):
    scene = examples_dir / "raytrace_spheres.toml"
    common = ["--width", 40, "--height", 30, "--samples", 2, "--aov", "depth"]
    assert run(capsys, "render", scene, *common, "-o", tmp_path / "whole.png")[0] == 0
    status, out, err = run(capsys, "render", scene, *common, "--tiles", 4, "--workers", 1, "-o", tmp_path / "t.png")
    assert (status, out.split(), err) == (0, [str(tmp_path / "t.png"), str(tmp_path / "t_depth.png")], "")
    for name in ("", "_depth"):
        assert (tmp_path / f"t{name}.png").read_bytes() == (tmp_path / f"whole{name}.png").read_bytes()


def test_radiosity_is_rendered_whole_and_says_so(capsys, tmp_path, examples_dir):
    scene = tmp_path / "box.toml"
    scene.write_text(shadelab.dump_scene(coarse(shadelab.load_scene(examples_dir / "cornell_box.toml"))))
    status, _, err = run(capsys, "render", scene, "--renderer", "radiosity", "--width", 16,
                         "--height", 16, "--tiles", 4, "--workers", 1, "-o", tmp_path / "r.png")
    assert (status, err) == (0, "shadelab: warning: radiosity solves the whole scene at once: the image is "
                                "rendered whole, not in 4 tiles\n")


@pytest.mark.parametrize("arguments, message", [
    (["--tiles", 0], "--tiles: must be between 1 and 16384, got 0"),
    (["--tiles", 4, "--workers", 0], "--workers: must be at least 1, got 0"),
    (["--workers", 2], "--workers: render the image in --tiles to render it on workers"),
    (["--tiles", 4, "--width", 0], "--width: must be between 1 and 16384, got 0"),
])
def test_bad_tiles_are_one_line(capsys, tmp_path, examples_dir, arguments, message):
    scene = examples_dir / "slide08_ambient.toml"
    status, out, err = run(capsys, "render", scene, *arguments, "-o", tmp_path / "a.png")
    assert (status, out, err) == (2, "", f"shadelab: {message}\n")


def test_rows_outside_the_image_are_refused(examples_dir):
    scene = shadelab.load_scene(examples_dir / "slide08_ambient.toml")
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.render(scene, width=8, height=8, rows=(5, 3))
    assert str(error.value) == "rows: must be between 6 and 8, got 3"
