"""A/B snapshots on the explorer's page, in headless Chromium: "keep as A" keeps the picture and
the values; after an edit, A, B (the picture now) and |A - B| x 4 show side by side, with the
changed fields listed."""

import base64

import numpy as np

from explore_page import (browser, server, page, close_page, needs_chromium, on_screen, settled,  # noqa: F401
                          type_value)

pytestmark = needs_chromium


def pixels(page, selector):
    width, height, data = page.evaluate("""(s) => { const c = document.querySelector(s);
        const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
        let text = ""; for (let i = 0; i < d.length; i += 8192) text += String.fromCharCode(...d.subarray(i, i + 8192));
        return [c.width, c.height, btoa(text)]; }""", selector)
    return np.frombuffer(base64.b64decode(data), dtype=np.uint8).reshape(height, width, 4)[..., :3].astype(int)


def test_a_kept_picture_is_compared_with_the_one_after_an_edit(page):
    settled(page)
    assert page.is_disabled("#compare-a")
    a = on_screen(page).astype(int)
    page.click("#keep-a")
    page.wait_for_selector("#ab:not([hidden])")
    assert page.evaluate("window.explorer.snapshots.changed") == []
    seq = type_value(page, "materials.left.ks", 0.1)
    page.wait_for_function("(s) => window.explorer.last.main.seq >= s && !window.explorer.last.main.partial", arg=seq)
    settled(page)
    page.wait_for_function("() => window.explorer.snapshots.changed.length === 1")
    assert page.evaluate("window.explorer.snapshots.changed") == ["materials.left.ks: 0.8 \u2192 0.1"]
    assert page.inner_text("#ab .ab-changed") == "materials.left.ks: 0.8 \u2192 0.1"
    b = on_screen(page).astype(int)
    assert not np.array_equal(a, b), "the edit changed the picture"
    assert np.array_equal(pixels(page, "#ab figure:nth-child(1) canvas"), a)
    assert np.array_equal(pixels(page, "#ab figure:nth-child(2) canvas"), b)
    assert np.array_equal(pixels(page, "#ab figure:nth-child(3) canvas"), np.minimum(255, 4 * np.abs(a - b)))
    page.uncheck("#compare-a")
    assert page.is_hidden("#ab")
