"""The scan-line profile without a browser: the pixels of a line, one per step along its longer
side; its terms sum to the picture's I there, which is the render's own; each shading mode's I
in the compare view; bad lines refused with one line naming the key."""

import numpy as np
import pytest

import shadelab
from shadelab.explore.profile import line_pixels, profile
from shadelab.raster import rasterize

from explore_scene import small_default


def test_a_line_has_one_pixel_per_step_along_its_longer_side():
    assert line_pixels([3, 5], [7, 5], 10, 10).tolist() == [[3, 5], [4, 5], [5, 5], [6, 5], [7, 5]]
    assert line_pixels([2, 2], [2, 2], 10, 10).tolist() == [[2, 2]]
    diagonal = line_pixels([0, 9], [9, 0], 10, 10)
    assert diagonal.tolist() == [[k, 9 - k] for k in range(10)]
    steep = line_pixels([0, 0], [2, 8], 10, 10)
    assert len(steep) == 9 and np.all(np.diff(steep[:, 1]) == 1) and np.all(np.abs(np.diff(steep[:, 0])) <= 1)


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_the_terms_sum_to_the_picture_s_own_i_along_the_line(shading):
    scene = small_default(shading=shading)
    packed = shadelab.pack(scene)
    y = 40
    result = profile(scene, packed, [0, y], [159, y], compare=True, buffers={})
    image = shadelab.render(scene)
    assert np.array_equal(result["pixel"], image[y])
    assert np.allclose(np.sum([t["values"] for t in result["terms"]], axis=0), image[y], atol=1e-6)
    assert [(t["aov"], t["light"]) for t in result["terms"]] == [("intrinsic", None), ("ambient", None),
                                                                 ("diffuse", 0), ("specular", 0)]
    for mode in ("flat", "gouraud", "phong"):
        assert np.array_equal(result["modes"][mode], shadelab.render(scene, shading=mode)[y])
    hit = rasterize(packed, 160, 75).ids[y] >= 0
    assert np.all(result["terms"][1]["values"][hit] > 0) and np.all(result["terms"][1]["values"][~hit] == 0), \
        "the ambient term where the line crosses a sphere, nothing on the background"


@pytest.mark.parametrize("start, end, text", [
    ([0, 75], [5, 5], "from: expected a pixel [x, y] with x from 0 to 159 and y from 0 to 74, got [0, 75]"),
    ([0, 0], [5], "to: expected a pixel [x, y] with x from 0 to 159 and y from 0 to 74, got [5]"),
    ([0, 0], [1.5, 2], "to: expected a pixel [x, y] with x from 0 to 159 and y from 0 to 74, got [1.5, 2]"),
    (None, [1, 2], "from: expected a pixel [x, y] with x from 0 to 159 and y from 0 to 74, got None"),
])
def test_a_bad_line_is_refused_naming_its_key(start, end, text):
    scene = small_default()
    with pytest.raises(shadelab.SceneError) as error:
        profile(scene, shadelab.pack(scene), start, end)
    assert str(error.value) == text
