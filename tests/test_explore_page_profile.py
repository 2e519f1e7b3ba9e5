"""The scan-line profile on the explorer's page, in headless Chromium: a line dragged across the
picture (with "profile a line" pressed, the camera staying where it is) is plotted as I along
it, the model's terms stacked under it summing to I, with the clip level 1; in the compare view
flat, Gouraud and Phong's I share the plot; an edit reads the line again."""

import numpy as np
import pytest

import shadelab

from explore_page import (browser, server, page, close_page, messages_sent, needs_chromium, pixel_point,  # noqa: F401
                          record_messages, scene_with, settled, shown_size, sized, type_value)

pytestmark = needs_chromium


def drag_line(page, start, end, selector="#image-main"):
    """Press "profile a line" (if not pressed) and drag from pixel ``start`` to ``end``; returns
    the profile reply."""
    if page.get_attribute("#profile-mode", "aria-pressed") != "true":
        page.click("#profile-mode")
    before = page.evaluate("window.explorer.seq")
    page.mouse.move(*pixel_point(page, *start, selector))
    page.mouse.down()
    page.mouse.move(*pixel_point(page, *end, selector), steps=5)
    page.mouse.up()
    page.wait_for_function("(s) => window.explorer.profile && window.explorer.profile.seq > s", arg=before)
    return page.evaluate("window.explorer.profile")


def test_a_line_across_the_picture_plots_i_and_its_terms(page):
    settled(page)
    record_messages(page)
    width, height = shown_size(page)
    y = height // 2
    profile = drag_line(page, (2, y), (width // 3, y))
    assert [p[1] for p in profile["points"]] == [y] * len(profile["points"])
    assert [p[0] for p in profile["points"]] == list(range(2, width // 3 + 1)), "one pixel per column"
    assert not messages_sent(page, "camera"), "the camera stays"
    image, aovs = shadelab.render(sized(scene_with(), width, height), aovs=True)
    xs = np.arange(2, width // 3 + 1)
    assert np.array_equal(np.float32(profile["pixel"]), image[y, xs]), "I is the picture's own"
    assert np.allclose(np.sum([t["values"] for t in profile["terms"]], axis=0), profile["pixel"], atol=1e-6)
    assert [(t["aov"], t["light"]) for t in profile["terms"]] == [("intrinsic", None), ("ambient", None),
                                                                  ("diffuse", 0), ("specular", 0)]
    plot = page.evaluate("window.explorer.profilePlot")
    assert page.locator("#profile polygon.stack").count() == 4 and page.is_visible("#profile svg")
    clip = float(page.get_attribute("#profile line.clip-level", "y1"))
    assert clip == pytest.approx(plot["clip"]) and 10 < clip < 220 - 26, "the clip level 1 inside the plot"
    assert plot["stacks"][-1]["top"] == pytest.approx(plot["total"], abs=1e-6), "the stack's top is I"
    assert max(plot["total"]) == pytest.approx(float(image[y, xs, plot["channel"]].max()), abs=1e-6)

    seq = type_value(page, "materials.left.ks", 0.1)
    page.wait_for_function("(s) => window.explorer.profile.seq > s", arg=seq)
    again = page.evaluate("window.explorer.profile")
    edited = shadelab.render(sized(scene_with(left=dict(ks=0.1)), width, height))
    assert np.array_equal(np.float32(again["pixel"]), edited[y, xs]), "read again after the edit"


def test_the_compare_view_puts_flat_gouraud_and_phong_on_one_plot(page):
    settled(page)
    page.check("#compare")
    settled(page)
    # the compare view's pictures come after the main one's: wait for the Gouraud one itself
    page.wait_for_function("() => window.explorer.last.gouraud && window.explorer.last.phong", timeout=60000)
    width, height = shown_size(page, "gouraud")
    y = height // 2
    profile = drag_line(page, (1, y), (width // 3, y), 'canvas[data-slot="gouraud"]')
    scene = sized(scene_with(), width, height)
    xs = np.arange(1, width // 3 + 1)
    for mode in ("flat", "gouraud", "phong"):
        assert np.array_equal(np.float32(profile["modes"][mode]), shadelab.render(scene, shading=mode)[y, xs]), mode
    assert set(page.evaluate("window.explorer.profilePlot.modes")) == {"flat", "gouraud", "phong"}
    assert page.locator("#profile polyline").count() == 4, "I, and I of each mode"
