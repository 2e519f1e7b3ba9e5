"""Float images to pixels: the lecture's linear encoding, sRGB, inline display."""

import io

import numpy as np
from numpy.testing import assert_array_equal
from PIL import Image as PILImage

import shadelab
from shadelab.image import contact_sheet, encode


def test_linear_encoding_is_clamp_times_255_rounded():
    values = np.array([[[-1.0, 0.0, 0.2], [0.5, 1.0, 7.0]]])
    assert_array_equal(encode(values), [[[0, 0, 51], [128, 255, 255]]])


def test_srgb_encoding():
    assert_array_equal(encode(np.array([[[0.0, 0.5, 1.0]]]), "srgb"), [[[0, 188, 255]]])


def test_rendered_images_show_inline():
    scene = shadelab.Scene(render=shadelab.RenderSettings(width=8, height=6), ambient=1,
                           objects=[shadelab.Sphere(radius=1)])
    image = shadelab.render(scene)
    assert isinstance(image, np.ndarray) and image.dtype == np.float32 and image.shape == (6, 8, 3)
    # an Image by its _repr_png_, a Scene by the PNG formatter shadelab registers with IPython
    for png in (image._repr_png_(), shadelab._scene_png(scene)):
        picture = PILImage.open(io.BytesIO(png))
        assert picture.size == (8, 6)


def test_contact_sheet_lays_out_panels_with_captions():
    panels = [np.full((10, 20, 3), v) for v in (0.2, 0.4, 0.6)]
    sheet = contact_sheet(panels, 2, [[(10, "a")], [(10, "b")], [(10, "c")]], title="T")
    assert sheet.width == 2 * 20 + 3 * 6
    pixels = np.asarray(sheet)
    for value in (51, 102, 153):     # each 10 x 20 panel is there whole (captions may add a few more)
        assert 200 <= (pixels == value).all(axis=2).sum() <= 210
