"""The two renderers of inter-reflection against each other: radiosity and path tracing solve
the same equation, so on the Cornell box they agree wherever the patches are small against
the light's variation."""

from numpy.testing import assert_allclose

import shadelab
from shadelab.figures import _cornell_box
from shadelab.scene.scene import RadiositySettings

SIZE = 40
# (row, column) of 3 x 3 pixel windows on smooth regions of the 40 x 40 view
REGIONS = {"back wall": (17, 20), "ceiling": (3, 10), "floor": (37, 7), "red wall": (20, 3),
           "green wall": (20, 37), "tall block": (20, 15)}


def test_radiosity_and_path_tracing_agree_on_the_cornell_box():
    traced = _cornell_box("pathtrace", 256)
    traced.render.max_depth = 12
    solved = _cornell_box("radiosity", radiosity=RadiositySettings(patch_size=0.2, hemicube=64))
    images = []
    for scene in (traced, solved):
        scene.render.width = scene.render.height = SIZE
        images.append(shadelab.render(scene, progress=False))
    for name, (y, x) in REGIONS.items():
        window = [image[y - 1:y + 2, x - 1:x + 2].mean(axis=(0, 1)) for image in images]
        assert_allclose(window[1], window[0], rtol=0.08, atol=0.004, err_msg=name)
    assert images[0][REGIONS["red wall"]][0] > 3 * images[0][REGIONS["red wall"]][1], "the red wall is red"


def test_both_renderers_see_the_emitter_as_its_radiance():
    for renderer in ("pathtrace", "radiosity"):
        scene = _cornell_box(renderer, 4, radiosity=RadiositySettings(patch_size=0.5, hemicube=16))
        scene.render.width = scene.render.height = 2 * SIZE
        image = shadelab.render(scene, progress=False)
        assert_allclose(image[9:11, 36:44], 15.0, rtol=1e-6, err_msg=renderer)     # the quad, wholly in these pixels
