"""The explorer end to end, in a real headless browser (Debian's Chromium driven by Playwright):
what the page shows after each control must be what ``shadelab.render`` gives, pixel for pixel."""

import base64
import dataclasses
import io
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

import shadelab
from shadelab.cli import main
from shadelab.image import aov_picture
from shadelab.explore.state import default_scene
from shadelab.image import encode

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
pytestmark = pytest.mark.skipif(not Path(CHROMIUM).exists(),
                                reason="no Chromium at /usr/bin/chromium (.ci/run installs Debian's chromium)")
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install .[test])")
pytest.importorskip("uvicorn", reason="the explorer's server needs the explore extra (pip install .[explore])")

WIDTH, HEIGHT = 320, 150


def scene_with(**materials):
    """The lecture's slide-14 spheres at WIDTH x HEIGHT, with material fields changed."""
    scene = default_scene()
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=WIDTH, height=HEIGHT))
    for name, changes in materials.items():
        scene.materials[name] = dataclasses.replace(scene.materials[name], **changes)
    return scene


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from shadelab.explore.server import Background, prepared

    running = Background(prepared(scene_with(), root=tmp_path_factory.mktemp("scenes")))
    yield running.url
    running.stop()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture
def page(browser, server):
    # bypass_csp lets Playwright evaluate its waiting conditions under the page's strict policy
    context = browser.new_context(bypass_csp=True, accept_downloads=True, viewport={"width": 1400, "height": 900})
    page = context.new_page()
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.goto(server)
    shown(page)
    yield page
    context.close()
    assert not errors, errors


def shown(page, slot="main", after=0):
    """The decoded PNG the page shows in ``slot`` once a full frame for request ``after`` is on screen."""
    page.wait_for_function("([slot, after]) => { const s = window.explorer && window.explorer.last[slot];"
                           " return s && s.seq >= after && !s.preview; }", arg=[slot, after], timeout=30000)
    data = page.evaluate("""async (slot) => {
        const bytes = new Uint8Array(await (await fetch(window.explorer.last[slot].url)).arrayBuffer());
        let text = "";
        for (let i = 0; i < bytes.length; i += 8192) text += String.fromCharCode(...bytes.subarray(i, i + 8192));
        return btoa(text);
    }""", slot)
    return np.asarray(PILImage.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))


def drag(page, field, values):
    """Move the slider of ``field`` through ``values`` as a hand would, then let it go; returns
    the seq of the last request."""
    return page.evaluate("""([field, values]) => {
        const range = document.querySelector(`[data-field="${field}"] input[type=range]`);
        for (const v of values) { range.value = v; range.dispatchEvent(new Event("input")); }
        range.dispatchEvent(new Event("change"));
        return window.explorer.seq;
    }""", [field, values])


def test_moving_ks_shows_what_render_gives(page):
    before = shown(page)
    assert np.array_equal(before, encode(shadelab.render(scene_with())))
    seq = drag(page, "materials.left.ks", [0.7, 0.6, 0.5, 0.4, 0.3])
    after = shown(page, after=seq)
    assert not np.array_equal(after, before)
    assert np.array_equal(after, encode(shadelab.render(scene_with(left=dict(ks=0.3)))))
    assert page.input_value('[data-field="materials.left.ks"] input[type=number]') == "0.3"


def test_the_diffuse_term_view(page):
    page.select_option("#view", "diffuse")
    seq = page.evaluate("window.explorer.seq")
    _, aovs = shadelab.render(scene_with(), aovs=True)
    assert np.array_equal(shown(page, after=seq), encode(aov_picture(aovs["diffuse"], "diffuse")))


def test_the_probe_s_terms_sum_to_the_pixel(page):
    scene = scene_with()
    pixels, _ = scene.camera.project(np.array([[0.15, 0.25, 0.4]]), WIDTH, HEIGHT)
    x, y = int(pixels[0, 0]), int(pixels[0, 1])
    box = page.locator("#image-main").bounding_box()
    page.click("#image-main", position={"x": (x + 0.5) * box["width"] / WIDTH, "y": (y + 0.5) * box["height"] / HEIGHT})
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
    assert np.array_equal(shown(page, after=seq), encode(shadelab.render(scene_with(center=dict(n=12.0)))))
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
    rendered = np.asarray(PILImage.open(tmp_path / "rendered.png").convert("RGB"))
    assert np.array_equal(rendered, displayed)
    assert np.array_equal(np.asarray(PILImage.open(tmp_path / "downloaded.png").convert("RGB")), displayed)


def test_compare_shows_the_three_shading_modes(page):
    page.check("#compare")
    seq = page.evaluate("window.explorer.seq")
    for mode in ("flat", "gouraud", "phong"):
        assert np.array_equal(shown(page, mode, seq), encode(shadelab.render(scene_with(), shading=mode)))
    assert shown(page, "difference", seq).any()
    assert page.is_visible("#compare-grid") and page.is_hidden("#single")


def test_two_tabs_have_their_own_scene(page, browser, server):
    seq = drag(page, "materials.left.ks", [0.2, 0.1])
    shown(page, after=seq)
    context = browser.new_context(bypass_csp=True)
    other = context.new_page()
    other.goto(server)
    assert np.array_equal(shown(other), encode(shadelab.render(scene_with())))
    assert other.input_value('[data-field="materials.left.ks"] input[type=number]') == "0.8"
    context.close()


def test_the_path_traced_picture_refines_and_an_edit_restarts_it(page):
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
    assert later > first and page.inner_text("#progress").endswith("samples of 256")
    assert page.is_visible("#progress") and page.is_disabled("#compare"), "the path tracer has no shading modes"
    assert page.is_hidden('[data-field="materials.left.ka"]'), "the integral computes what ka stood for"
    seq = drag(page, "materials.left.kd", [0.5, 0.4, 0.3])
    again = samples_shown(seq, 8)
    counts = page.evaluate("""(after) => window.explorer.received.filter((h) => h.slot === "main" && h.seq >= after)
                                  .map((h) => h.progress.samples)""", seq)
    assert counts[0] == 1 and counts == sorted(counts) and again >= 8, f"the count starts again: {counts}"
    page.fill('[data-field="render.samples"] input[type=number]', "24")
    page.dispatch_event('[data-field="render.samples"] input[type=number]', "change")
    seq = page.evaluate("window.explorer.seq")
    page.wait_for_function("(after) => { const s = window.explorer.last.main;"
                           " return s.seq >= after && s.progress.done; }", arg=seq, timeout=30000)
    assert page.inner_text("#progress") == "24 samples", "it stops at the scene's samples"
    assert np.array_equal(shown(page, after=seq), encode(shadelab.render(
        scene_with(left=dict(kd=0.3)), renderer="pathtrace", samples=24)))
