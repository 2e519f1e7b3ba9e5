"""The explorer end to end, in a real headless browser (Debian's Chromium driven by Playwright):
what the page shows after each control must be what ``shadelab.render`` gives at the size it is
shown, pixel for pixel."""

import re

import numpy as np
from PIL import Image as PILImage

import shadelab
from shadelab.cli import main
from shadelab.image import aov_picture, encode

from explore_page import (browser, server, page, click_pixel, close_page, drag, needs_chromium, open_page, projected,  # noqa: F401
                          scene_with, serving, shown, shown_size, sized, unfold)

pytestmark = needs_chromium


def rendered(page, scene, slot="main", **options):
    """``render(scene)`` at the size of the picture the page shows in ``slot``, encoded."""
    return encode(shadelab.render(sized(scene, *shown_size(page, slot)), **options))


def test_moving_ks_shows_what_render_gives(page):
    before = shown(page)
    assert np.array_equal(before, rendered(page, scene_with()))
    seq = drag(page, "materials.left.ks", [0.7, 0.6, 0.5, 0.4, 0.3])
    after = shown(page, after=seq)
    assert not np.array_equal(after, before)
    assert np.array_equal(after, rendered(page, scene_with(left=dict(ks=0.3))))
    assert page.input_value('[data-field="materials.left.ks"] input[type=number]') == "0.3"


def test_the_diffuse_term_view(page):
    page.select_option("#view", "diffuse")
    seq = page.evaluate("window.explorer.seq")
    picture = shown(page, after=seq)
    _, aovs = shadelab.render(sized(scene_with(), *shown_size(page)), aovs=True)
    assert np.array_equal(picture, encode(aov_picture(aovs["diffuse"], "diffuse")))


def test_the_probe_s_terms_sum_to_the_pixel(page):
    width, height = shown_size(page)
    scene = sized(scene_with(), width, height)
    x, y = projected(scene, [0.15, 0.25, 0.4], width, height)
    click_pixel(page, x, y)
    page.wait_for_function("() => window.explorer.probe")
    probe = page.evaluate("window.explorer.probe")
    assert (probe["x"], probe["y"]) == (x, y) and probe["hit"]
    image = np.asarray(shadelab.render(scene))
    terms = np.sum([t["value"] for t in probe["terms"]], axis=0)
    assert np.allclose(terms, image[y, x], atol=1e-5)
    assert probe["encoded"] == shown(page)[y, x].tolist()
    text = page.inner_text("#probe")
    for words in ("Pixel", "sum I", "N\u00b7L", "R\u00b7V", "fatt", "spot", "the pixel"):
        assert words in text


def test_a_malformed_message_leaves_the_server_and_the_page_working(page):
    page.evaluate("window.explorer.socket.send('{this is not JSON')")
    page.wait_for_selector("#error:not([hidden])")
    assert "malformed JSON" in page.inner_text("#error")
    seq = drag(page, "materials.center.n", [9, 12])
    assert np.array_equal(shown(page, after=seq), rendered(page, scene_with(center=dict(n=12.0))))
    assert page.is_hidden("#error")


def test_a_bad_value_gets_a_clear_message_and_the_control_goes_back(page):
    number = '[data-field="materials.left.ks"] input[type=number]'
    page.fill(number, "5")
    page.dispatch_event(number, "change")
    page.wait_for_selector("#error:not([hidden])")
    assert page.inner_text("#error") == "materials.left.ks: must be between 0 and 1, got 5"
    page.wait_for_function("(s) => document.querySelector(s).value === '0.8'", arg=number)


def test_the_downloaded_scene_renders_the_same_image(page, tmp_path):
    seq = drag(page, "materials.right.ks", [0.5, 0.45])
    displayed = shown(page, after=seq)
    with page.expect_download() as download:
        page.click("#download-toml")
    download.value.save_as(tmp_path / "scene.toml")
    with page.expect_download() as download:
        page.click("#download-png")
    download.value.save_as(tmp_path / "downloaded.png")
    assert main(["render", str(tmp_path / "scene.toml"), "-o", str(tmp_path / "rendered.png"), "-q"]) == 0
    rendered_file = np.asarray(PILImage.open(tmp_path / "rendered.png").convert("RGB"))
    assert rendered_file.shape[:2] == (150, 320), "the scene file keeps the scene's own size"
    assert np.array_equal(np.asarray(PILImage.open(tmp_path / "downloaded.png").convert("RGB")), rendered_file)
    scene = shadelab.load_scene(tmp_path / "scene.toml")
    assert np.array_equal(displayed, encode(shadelab.render(sized(scene, *shown_size(page)))))


def test_compare_shows_the_three_shading_modes(page):
    page.check("#compare")
    seq = page.evaluate("window.explorer.seq")
    for mode in ("flat", "gouraud", "phong"):
        assert np.array_equal(shown(page, mode, seq), rendered(page, scene_with(), mode, shading=mode))
    assert shown(page, "difference", seq).any()
    assert page.is_visible("#compare-grid") and page.is_hidden("#single")


def test_two_tabs_have_their_own_scene(page, browser, server):
    seq = drag(page, "materials.left.ks", [0.2, 0.1])
    shown(page, after=seq)
    other = open_page(browser, server)
    assert np.array_equal(shown(other), rendered(other, scene_with()))
    assert other.input_value('[data-field="materials.left.ks"] input[type=number]') == "0.8"
    close_page(other)


def test_the_path_traced_picture_refines_and_an_edit_restarts_it(page):
    unfold(page, "render.renderer")
    page.select_option('[data-field="render.renderer"] select', label="pathtrace")
    switched = page.evaluate("window.explorer.seq")

    def samples_shown(after, at_least):
        """The sample count on the page, once a frame for request ``after`` shows ``at_least``."""
        page.wait_for_function("([after, n]) => { const s = window.explorer.last.main;"
                               " return s.seq >= after && s.progress && !s.preview && s.progress.samples >= n; }",
                               arg=[after, at_least], timeout=30000)
        return int(page.inner_text("#progress").split()[0].replace(",", ""))

    first = samples_shown(switched, 1)
    later = samples_shown(switched, first + 4)
    assert later > first and re.search(r"samples of 256, about [\d.]+ m?s to go$", page.inner_text("#progress"))
    assert page.is_visible("#progress") and page.is_disabled("#compare"), "the path tracer has no shading modes"
    assert page.is_hidden('[data-field="materials.left.ka"]'), "the integral computes what ka stood for"
    seq = drag(page, "materials.left.kd", [0.5, 0.4, 0.3])
    again = samples_shown(seq, 8)
    counts = page.evaluate("""(after) => window.explorer.received.filter((h) => h.slot === "main" && h.seq >= after)
                                  .map((h) => h.progress.samples)""", seq)
    assert counts[0] == 1 and counts == sorted(counts) and again >= 8, f"the count starts again: {counts}"
    unfold(page, "render.samples")
    page.fill('[data-field="render.samples"] input[type=number]', "24")
    page.dispatch_event('[data-field="render.samples"] input[type=number]', "change")
    seq = page.evaluate("window.explorer.seq")
    page.wait_for_function("(after) => { const s = window.explorer.last.main;"
                           " return s.seq >= after && s.progress.done; }", arg=seq, timeout=30000)
    assert page.inner_text("#progress") == "24 samples", "it stops at the scene's samples"
    assert np.array_equal(shown(page, after=seq), rendered(page, scene_with(left=dict(kd=0.3)),
                                                           renderer="pathtrace", samples=24))
