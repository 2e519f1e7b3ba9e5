"""The frames on the explorer's page, in headless Chromium: each shown as an image of its header's
format (a JPEG where a better frame replaces it soon), and the antialiased frame that follows
when nothing changes replacing the picture at the same size."""

import base64
import io
import json
import struct

import numpy as np
import pytest
from PIL import Image as PILImage

from explore_page import browser, close_page, drag, needs_chromium, on_screen, open_page, serving, shown, shown_size  # noqa: F401

pytestmark = needs_chromium


@pytest.fixture(scope="module")
def antialiasing(tmp_path_factory):
    with serving(tmp_path_factory, antialias=True) as url:
        yield url


def test_a_jpeg_frame_is_shown_as_a_jpeg(browser, antialiasing):
    """A frame as the server sends it (header length, header, image), its header's format "jpeg"."""
    page = open_page(browser, antialiasing)
    page.wait_for_function("() => window.explorer.last.main.antialias === 16", timeout=30000)   # the server's last frame
    pixels = np.zeros((30, 40, 3), dtype=np.uint8)
    pixels[:, 20:] = (250, 120, 10)
    jpeg = io.BytesIO()
    PILImage.fromarray(pixels).save(jpeg, "JPEG", quality=95)
    header = json.dumps({"seq": 999, "slot": "main", "width": 40, "height": 30, "full": [40, 30], "preview": False,
                         "partial": False, "ms": 1.0, "format": "jpeg"}).encode()
    frame = struct.pack(">I", len(header)) + header + jpeg.getvalue()
    page.evaluate("""(data) => {
        const bytes = Uint8Array.from(atob(data), (c) => c.charCodeAt(0));
        window.explorer.socket.onmessage({data: bytes.buffer});
    }""", base64.b64encode(frame).decode())
    page.wait_for_function("() => window.explorer.last.main.seq === 999")
    assert page.evaluate("[window.explorer.last.main.format, window.explorer.last.main.type]") == ["jpeg", "image/jpeg"]
    assert page.evaluate("window.explorer.last.main.blob.type") == "image/jpeg"
    decoded = shown(page, after=999)
    assert np.array_equal(decoded, np.asarray(PILImage.open(io.BytesIO(jpeg.getvalue())).convert("RGB")))
    assert page.evaluate("[document.querySelector('#image-main').width, document.querySelector('#image-main').height]") == [40, 30]
    close_page(page)


def test_the_antialiased_picture_replaces_the_full_one(browser, antialiasing):
    page = open_page(browser, antialiasing)
    seq = drag(page, "materials.left.ks", [0.7, 0.6, 0.5])
    page.wait_for_function("(seq) => { const s = window.explorer.last.main; return s.seq >= seq && s.antialias === 16; }",
                           arg=seq, timeout=30000)
    headers = page.evaluate("(seq) => window.explorer.received.filter((h) => h.seq >= seq)", seq)
    assert headers[-1]["format"] == "png" and headers[-1]["antialias"] == 16
    kinds = page.evaluate("(seq) => window.explorer.shown.filter((s) => s.seq >= seq).map((s) => [s.format, s.type])", seq)
    assert kinds[-1] == ["png", "image/png"] and all(kind == f"image/{format_}" for format_, kind in kinds)
    assert page.evaluate("window.explorer.last.main.blob.type") == "image/png"
    assert np.array_equal(on_screen(page), shown(page, after=seq)), "the canvas holds the frame's pixels"
    assert "16 samples per pixel" in page.inner_text("#status")
    width, height = shown_size(page)
    image = page.locator("#image-main").bounding_box()
    assert (image["width"], image["height"]) == (width, height), "it replaces the picture at the same size"
    close_page(page)


def test_a_slot_shows_one_frame_at_a_time_and_skips_to_the_newest(browser, antialiasing):
    """Frames that arrive while one decodes: the newest waits (those between are dropped), and
    it is shown once the one before is on screen."""
    page = open_page(browser, antialiasing)
    page.wait_for_function("() => window.explorer.last.main.antialias === 16", timeout=30000)
    frames = []
    for seq, colour in ((1001, (250, 0, 0)), (1002, (0, 250, 0)), (1003, (0, 0, 250))):
        png = io.BytesIO()
        PILImage.fromarray(np.full((30, 40, 3), colour, dtype=np.uint8)).save(png, "PNG")
        header = json.dumps({"seq": seq, "slot": "main", "width": 40, "height": 30, "full": [40, 30], "preview": False,
                             "partial": False, "ms": 1.0}).encode()
        frames.append(base64.b64encode(struct.pack(">I", len(header)) + header + png.getvalue()).decode())
    page.evaluate("""(frames) => {
        for (const data of frames) window.explorer.socket.onmessage({data: Uint8Array.from(atob(data), (c) => c.charCodeAt(0)).buffer});
    }""", frames)
    page.wait_for_function("() => window.explorer.last.main.seq === 1003")
    assert page.evaluate("window.explorer.shown.filter((s) => s.seq > 1000).map((s) => s.seq)") == [1001, 1003]
    assert page.evaluate("window.explorer.received.filter((h) => h.seq > 1000).length") == 3
    assert np.array_equal(on_screen(page), np.full((30, 40, 3), (0, 0, 250), dtype=np.uint8))
    close_page(page)


def test_a_refining_picture_tells_the_time_to_its_samples(browser, antialiasing):
    page = open_page(browser, antialiasing)
    text = page.evaluate("""async () => {
        const {describeFrame} = await import("/static/frames.js");
        const ctx = window.explorer.ctx, seq = window.explorer.seq + 1;
        describeFrame(ctx, {seq, slot: "main", width: 320, height: 150, full: [320, 150], preview: false, partial: true,
                            ms: 2000, progress: {renderer: "pathtrace", samples: 16, of: 64, done: false}});
        const during = [document.getElementById("progress").textContent, document.getElementById("status").textContent];
        describeFrame(ctx, {seq, slot: "main", width: 320, height: 150, full: [320, 150], preview: false, partial: false,
                            ms: 8000, progress: {renderer: "pathtrace", samples: 64, of: 64, done: true}});
        return [...during, document.getElementById("progress").textContent];
    }""")
    assert text[0] == "16 samples of 64, about 6.0 s to go", "the rest at the rate so far: 2 s x 48 / 16"
    assert text[1].startswith("rendering\u2026 16 samples of 64, about 6.0 s to go: 320 \u00d7 150 pixels")
    assert text[2] == "64 samples"
    close_page(page)


def test_a_picture_capped_in_size_says_it_is_enlarged(browser, antialiasing):
    page = open_page(browser, antialiasing, window={"width": 3840, "height": 2160})
    page.wait_for_function("() => !window.explorer.rendering && window.explorer.enlarged !== undefined", timeout=60000)
    width, _ = shown_size(page)
    scale = page.evaluate("window.explorer.enlarged")
    on_page = page.locator("#image-main").bounding_box()["width"]
    assert width == 2048 and scale == pytest.approx(on_page / width, abs=0.01) and scale > 1
    assert f"enlarged {scale:.1f}\u00d7 on screen" in page.inner_text("#status")
    close_page(page)
