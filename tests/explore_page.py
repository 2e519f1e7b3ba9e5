"""What the explorer's browser tests share: Debian's Chromium driven by Playwright, a server of the
lecture's slide-14 spheres per test module, a page at a window size, and helpers that read what
the page shows (``window.explorer``) and act as a hand would."""

import base64
import contextlib
import dataclasses
import io
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image as PILImage

from shadelab.explore.lessons import default_scene

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
needs_chromium = pytest.mark.skipif(not Path(CHROMIUM).exists(),
                                    reason="no Chromium at /usr/bin/chromium (.ci/run installs Debian's chromium)")
sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install .[test])")
pytest.importorskip("uvicorn", reason="the explorer's server needs the explore extra (pip install .[explore])")

WIDTH, HEIGHT = 320, 150
WINDOW = {"width": 1400, "height": 900}


def scene_with(width=WIDTH, height=HEIGHT, **materials):
    """The lecture's slide-14 spheres at width x height, with material fields changed."""
    scene = default_scene()
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height))
    for name, changes in materials.items():
        scene.materials[name] = dataclasses.replace(scene.materials[name], **changes)
    return scene


def sized(scene, width, height):
    """``scene`` rendered at width x height (what the page shows at its own size)."""
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height))


@contextlib.contextmanager
def serving(tmp_path_factory, scene=None, files=(), antialias=False):
    """The address of a Background explorer of ``scene`` (default: ``scene_with()``) whose root
    folder holds ``files`` ({name: text}). Without ``antialias`` it sends no idle antialiased
    frames, so its full frames are PNGs of ``render`` itself, which a test compares exactly."""
    from shadelab.explore import views
    from shadelab.explore.server import Background, prepared

    root = tmp_path_factory.mktemp("scenes")
    for name, text in dict(files).items():
        (root / name).write_text(text)
    with pytest.MonkeyPatch.context() as patch:
        if not antialias:
            patch.setattr(views, "antialiases", lambda scene: False)
        running = Background(prepared(scene if scene is not None else scene_with(), root=root))
        try:
            yield running.url
        finally:
            running.stop()


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """The address of an explorer of the default scene, for one test module (a module serving
    other files defines its own ``server``)."""
    with serving(tmp_path_factory) as url:
        yield url


@pytest.fixture
def page(browser, server):
    """A page of ``server``, its first picture shown, closed after the test."""
    page = open_page(browser, server)
    yield page
    close_page(page)


def open_page(browser, url, window=WINDOW, scale=1):
    """A new page of ``url`` in a window of ``window`` CSS pixels at devicePixelRatio ``scale``,
    once its first picture is shown; ``page.errors`` collects the page's uncaught errors."""
    # bypass_csp lets Playwright evaluate its waiting conditions under the page's strict policy
    context = browser.new_context(bypass_csp=True, accept_downloads=True, viewport=window, device_scale_factor=scale)
    page = context.new_page()
    page.errors = []
    page.on("pageerror", lambda error: page.errors.append(str(error)))
    page.goto(url)
    shown(page)
    return page


def close_page(page):
    page.context.close()
    assert not page.errors, page.errors


def shown(page, slot="main", after=0):
    """The decoded image of the frame the page shows in ``slot`` once a full frame for request
    ``after`` is on screen."""
    page.wait_for_function("([slot, after]) => { const s = window.explorer && window.explorer.last[slot];"
                           " return s && s.seq >= after && !s.preview && !s.partial; }", arg=[slot, after], timeout=30000)
    data = page.evaluate("""async (slot) => {
        const bytes = new Uint8Array(await window.explorer.last[slot].blob.arrayBuffer());
        let text = "";
        for (let i = 0; i < bytes.length; i += 8192) text += String.fromCharCode(...bytes.subarray(i, i + 8192));
        return btoa(text);
    }""", slot)
    return np.asarray(PILImage.open(io.BytesIO(base64.b64decode(data))).convert("RGB"))


def on_screen(page, slot="main"):
    """The pixels (h, w, 3) uint8 the canvas of ``slot`` holds."""
    data = page.evaluate("""(slot) => {
        const canvas = document.querySelector(`canvas[data-slot="${slot}"]`);
        const pixels = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height);
        let text = "";
        for (let i = 0; i < pixels.data.length; i += 8192) text += String.fromCharCode(...pixels.data.subarray(i, i + 8192));
        return [canvas.width, canvas.height, btoa(text)];
    }""", slot)
    width, height, rgba = data
    return np.frombuffer(base64.b64decode(rgba), dtype=np.uint8).reshape(height, width, 4)[..., :3]


def shown_size(page, slot="main"):
    """(width, height) of the picture on screen in ``slot``."""
    last = page.evaluate("(slot) => window.explorer.last[slot]", slot)
    return last["width"], last["height"]


def settled(page):
    """Wait until the page has nothing on its way (its latest request's picture is shown)."""
    page.wait_for_function("() => window.explorer.ctx.pending === null", timeout=30000)


def drag(page, field, values):
    """Move the slider of ``field`` through ``values`` (where its track puts them: a logarithmic
    one, as n's, at their positions) as a hand would, then let it go; returns the seq of the
    last request."""
    return page.evaluate("""([field, values]) => {
        const range = document.querySelector(`[data-field="${field}"] input[type=range]`);
        const at = window.explorer.controls[field].position ?? ((v) => v);
        for (const v of values) { range.value = at(v); range.dispatchEvent(new Event("input")); }
        range.dispatchEvent(new Event("change"));
        return window.explorer.seq;
    }""", [field, values])


def unfold(page, field):
    """Open the group of ``field``'s control, as a hand clicks its title, if it is folded."""
    summary = f'details:not([open]):has([data-field="{field}"]) > summary'
    if page.locator(summary).count():
        page.click(summary)


def type_value(page, field, value):
    """Type ``value`` into the number box of ``field`` (its group opened first) and let it go;
    returns the request's seq."""
    unfold(page, field)
    box = f'[data-field="{field}"] input[type=number]'
    page.fill(box, str(value))
    page.dispatch_event(box, "change")
    return page.evaluate("window.explorer.seq")


def pixel_point(page, x, y, selector="#image-main"):
    """The whole CSS pixel of the window inside pixel (x, y) of the picture ``selector`` shows
    (the browser gives the page whole-pixel mouse positions): the first one in it."""
    box = page.locator(selector).bounding_box()
    width, height = page.evaluate("(s) => [document.querySelector(s).width, document.querySelector(s).height]", selector)

    def inside(start, k, scale):
        first = math.ceil(start + k * scale)
        return first if first < start + (k + 1) * scale else round(start + (k + 0.5) * scale)

    return inside(box["x"], x, box["width"] / width), inside(box["y"], y, box["height"] / height)


def click_pixel(page, x, y, selector="#image-main"):
    """Click pixel (x, y) of the picture ``selector`` shows."""
    page.mouse.click(*pixel_point(page, x, y, selector))


def probe_of(page, after=0):
    """The probe reply the panel shows, once one asked after request ``after`` is there."""
    page.wait_for_function("(after) => { const p = window.explorer.probe; return p && p.seq > after; }",
                           arg=after, timeout=30000)
    return page.evaluate("window.explorer.probe")


def projected(scene, point, width, height):
    """The pixel (x, y) of world point ``point`` in a width x height picture of ``scene``."""
    pixels, _ = scene.camera.project(np.array([point], dtype=np.float64), width, height)
    return int(pixels[0, 0]), int(pixels[0, 1])


def record_messages(page):
    """Record the messages the page sends from now on (``messages_sent`` reads them)."""
    page.evaluate("""() => {
        window.sentMessages = [];
        const socket = window.explorer.socket, send = socket.send.bind(socket);
        socket.send = (text) => { window.sentMessages.push(JSON.parse(text)); send(text); };
    }""")


def messages_sent(page, op=None):
    """The messages sent since ``record_messages`` (those of operation ``op``)."""
    return [m for m in page.evaluate("window.sentMessages") if op is None or m["op"] == op]
