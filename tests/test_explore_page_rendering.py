"""What the explorer's page says while a picture is on its way, in headless Chromium: "rendering…"
on the picture and in the status line, with the frames' progress (the path tracer's samples so
far of its total), the controls live meanwhile, and the finished picture's time once it is done."""

import re

import pytest

from explore_page import (browser, server, close_page, drag, needs_chromium, open_page, serving, settled,  # noqa: F401
                          type_value, unfold)

pytestmark = needs_chromium

WATCH = """() => {
    window.renderingLog = [];
    const note = () => window.renderingLog.push({on: document.querySelector(".shadelab-explorer").classList.contains("rendering"),
        badge: document.getElementById("rendering").textContent, status: document.getElementById("status").textContent,
        seq: window.explorer.last.main && window.explorer.last.main.seq});
    new MutationObserver(note).observe(document.getElementById("status"), {childList: true, characterData: true, subtree: true});
}"""


@pytest.fixture
def page(browser, server):
    page = open_page(browser, server)
    settled(page)
    page.evaluate(WATCH)
    yield page
    close_page(page)


def log(page):
    return page.evaluate("window.renderingLog")


def test_a_refining_picture_says_rendering_with_its_samples_and_the_controls_stay_live(page):
    unfold(page, "render.renderer")
    page.select_option('[data-field="render.renderer"] select', label="pathtrace")
    page.wait_for_function("() => { const s = window.explorer.last.main; return s.progress && s.progress.samples >= 2; }",
                           timeout=30000)
    assert page.is_visible("#rendering") and page.evaluate("window.explorer.rendering")
    badge, status = page.evaluate("() => ['rendering', 'status'].map((id) => document.getElementById(id).textContent)")
    assert badge.startswith("rendering\u2026 ") and re.search(r" samples of 256, about [\d.]+ m?s to go$", badge)
    assert status.startswith(badge + ": ") and "rendered in" not in status

    seq = drag(page, "materials.left.kd", [0.5, 0.3])         # a control moved while it renders
    page.wait_for_function("(seq) => { const s = window.explorer.last.main; return s.seq >= seq && s.progress; }",
                           arg=seq, timeout=30000)
    assert page.is_visible("#rendering")

    seq = type_value(page, "render.samples", 12)
    page.wait_for_function("(seq) => { const s = window.explorer.last.main; return s.seq >= seq && s.progress.done; }",
                           arg=seq, timeout=30000)
    settled(page)
    assert page.is_hidden("#rendering") and not page.evaluate("window.explorer.rendering")
    assert "done in" in page.inner_text("#status") and page.inner_text("#progress") == "12 samples"
    states = log(page)
    assert any(s["on"] and s["status"].startswith("rendering\u2026 ") for s in states)
    assert not states[-1]["on"]


def test_a_first_smaller_picture_says_rendering_until_the_full_one(page):
    # 16 rays a pixel, by a renderer not timed yet: a smaller picture comes first
    page.evaluate("() => window.explorer.ctx.send({op: 'set', field: 'render.samples', value: 16})")
    unfold(page, "render.renderer")
    page.select_option('[data-field="render.renderer"] select', label="raytrace")
    switched = page.evaluate("window.explorer.seq")
    page.wait_for_function("(seq) => window.explorer.received.some((h) => h.seq >= seq && !h.partial && !h.preview)",
                           arg=switched, timeout=30000)
    settled(page)
    headers = page.evaluate("(seq) => window.explorer.received.filter((h) => h.seq >= seq)", switched)
    assert headers[0]["partial"] and headers[0]["width"] < headers[-1]["width"], "the ray tracer's first picture is smaller"
    states = [s for s in log(page) if s["seq"] is not None and s["seq"] >= switched]
    assert any(s["on"] and s["status"].startswith("rendering\u2026") and "a first picture at" in s["status"] for s in states)
    assert not states[-1]["on"] and "rendered in" in states[-1]["status"]
    assert page.is_hidden("#rendering")

