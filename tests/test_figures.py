"""The lecture's figures carry the slides' exact parameters and render to them."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shadelab
from shadelab.figures import FIGURES, Geometries, _fingerprint, figure_scenes, panel_captions, write_figures


def _coefficients(panel_scene, names):
    return [tuple(getattr(panel_scene.materials[m], n) for n in names) for m in ("left", "center", "right")]


def test_slide_8_ambient_spheres_are_ia_ka():
    figure = FIGURES["slide08_ambient"]()
    panel = figure.rows[0][0]
    assert_allclose(panel.scene.ambient, 1.0)
    assert _coefficients(panel.scene, ["ka"]) == [(0.4,), (0.8,), (0.6,)]
    image = shadelab.render(panel.scene)
    pixels, _ = panel.scene.camera.project(np.array([[x, 0, 0.4] for x in (-1.2, 0, 1.2)]), 640, 300)
    centres = [image[int(y), int(x), 0] for x, y in pixels]
    assert_allclose(centres, [0.4, 0.8, 0.6], rtol=1e-6)


def test_slide_11_and_14_use_the_slides_tables():
    diffuse = FIGURES["slide11_diffuse"]()
    assert _coefficients(diffuse.rows[0][0].scene, ["ka", "kd"]) == [(0.4, 0.4), (0.8, 0.4), (0.6, 0.4)]
    assert _coefficients(diffuse.rows[1][0].scene, ["ka", "kd"]) == [(0.4, 0.4), (0.4, 0.8), (0.4, 0.6)]
    specular = FIGURES["slide14_specular"]()
    assert _coefficients(specular.rows[0][0].scene, ["ka", "ks", "n"]) == [(0.4, 0.8, 20), (0.4, 0.8, 5), (0.4, 0.8, 40)]
    assert _coefficients(specular.rows[1][0].scene, ["ka", "ks", "n"]) == [(0.4, 0.4, 5), (0.4, 0.8, 5), (0.4, 0.6, 5)]
    for figure in (diffuse, specular):
        for row in figure.rows:
            scene = row[0].scene
            assert_allclose(scene.ambient, 0.5)
            assert_allclose(scene.lights[0].position, [2, 2, 2]) and assert_allclose(scene.lights[0].intensity, 0.8)


def test_captions_sit_under_their_spheres():
    panel = FIGURES["slide14_specular"]().rows[0][0]
    xs = [x for x, _ in panel_captions(panel)]
    assert xs[0] < 200 < xs[1] < 440 < xs[2]
    assert [t for _, t in panel_captions(panel)] == ["ka = 0.4, ks = 0.8, n = 20", "ka = 0.4, ks = 0.8, n = 5",
                                                     "ka = 0.4, ks = 0.8, n = 40"]


def test_gouraud_misses_the_highlight_that_phong_shows():
    flat, gouraud, phong = [p.scene for p in FIGURES["section95_shading"]().rows[0]]
    peaks = [shadelab.render(s, shading=m).max() for s, m in ((gouraud, "gouraud"), (phong, "phong"))]
    assert peaks[1] > peaks[0] + 0.3


@pytest.mark.parametrize("name, key", [(n, k) for n, k in {
    "slide08_ambient": "slide08_ambient_1_1", "slide14_specular_n": "slide14_specular_1_1",
    "section95_shading": "section95_shading_1_2", "spot": "spot_2_3"}.items()])
def test_examples_are_the_figure_scenes(examples_dir, name, key):
    scene = shadelab.load_scene(examples_dir / f"{name}.toml")
    assert np.array_equal(shadelab.render(scene), shadelab.render(figure_scenes()[key]))


def test_panels_of_one_geometry_share_a_packing_that_is_each_ones_own():
    """write_figures packs and rasterizes each geometry once; a panel's packing, with its own
    lights and materials patched in, is the one that pack(scene) makes."""
    geometries = Geometries()
    panels = [panel for build in FIGURES.values() for row in build().rows for panel in row]
    for panel in panels:
        shared, buffer = geometries.packing(panel.scene)
        own = shadelab.pack(panel.scene)
        for name, a, b in zip(own._fields, shared, own):
            if isinstance(b, np.ndarray):
                assert a.dtype == b.dtype and np.array_equal(a, b), name
            else:
                assert _fingerprint(a) == _fingerprint(b), name
        assert (buffer is None) == (panel.scene.render.renderer != "raster")
    assert len(geometries._entries) < len(panels) / 2


def test_figures_are_written_as_their_panels_render_one_by_one(tmp_path):
    from PIL import Image as PILImage

    from shadelab.image import encode

    names = ["section94_lights", "section95_shading"]
    written = write_figures(tmp_path, names)
    expected = []
    for name in names:
        figure = FIGURES[name]()
        for r, row in enumerate(figure.rows):
            for c, panel in enumerate(row):
                expected.append(f"{name}_{r + 1}_{c + 1}.png")
                picture = np.asarray(PILImage.open(tmp_path / expected[-1]))
                assert np.array_equal(picture, encode(panel.image())), expected[-1]
        expected.append(f"{name}.png")
    assert [path.name for path in written] == expected
