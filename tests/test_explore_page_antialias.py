"""The probe of an antialiased picture, in headless Chromium: the pixel on screen is the mean of
the antialiased frames' samples, and the probe, whose terms are of one sample at the pixel's
centre (the sharp picture), says so and shows what the screen holds there."""

import pytest

from explore_page import browser, click_pixel, close_page, needs_chromium, open_page, probe_of, serving  # noqa: F401
from test_explore_page_probe import probe_left_sphere

pytestmark = needs_chromium


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with serving(tmp_path_factory, antialias=True) as url:
        yield url


def on_screen_pixel(page, x, y):
    return page.evaluate("([x, y]) => [...document.getElementById('image-main').getContext('2d')"
                         ".getImageData(x, y, 1, 1).data.slice(0, 3)]", [x, y])


def test_the_probe_says_the_pixel_on_screen_is_antialiased(browser, server):
    page = open_page(browser, server)
    page.wait_for_function("() => (window.explorer.last.main?.antialias ?? 1) === 16", timeout=60000)
    x, y, probe = probe_left_sphere(page)
    page.wait_for_selector("#probe tr.on-screen td")
    assert "antialiased: the mean of 16 samples" in page.inner_text("#probe tr.on-screen")
    assert "the sharp picture" in page.inner_text("#probe p.on-screen")
    on_screen = page.evaluate("window.explorer.onScreen")
    assert on_screen["samples"] == 16 and on_screen["pixel"] == on_screen_pixel(page, x, y)
    close_page(page)
