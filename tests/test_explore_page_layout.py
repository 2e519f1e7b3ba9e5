"""The explorer's layout from 800x600 to 4K, in headless Chromium, by the boxes of its elements:
the picture keeps at least 60 % of the width, is rendered at its displayed size times the
device pixel ratio (sent as the display's viewport, again after a resize) and shown at that size;
folded sections have a disclosure marker; the probe's tables fit; number boxes show their whole
value; controls show their unit."""

import math

import numpy as np
import pytest

import shadelab
from shadelab.image import encode

from explore_page import (browser, server, click_pixel, close_page, drag, messages_sent, needs_chromium, open_page,  # noqa: F401
                          probe_of, record_messages, scene_with, serving, settled, shown, shown_size, sized)

pytestmark = needs_chromium
WINDOWS = [(800, 600), (1400, 900), (3840, 2160)]
PICTURE_SHARE = 0.6


def box(page, selector):
    return page.locator(selector).first.bounding_box()


@pytest.mark.parametrize("window", WINDOWS, ids=lambda w: f"{w[0]}x{w[1]}")
def test_the_picture_keeps_most_of_the_width_and_is_shown_at_its_own_size(browser, server, window):
    page = open_page(browser, server, window={"width": window[0], "height": window[1]})
    settled(page)
    stage, panel = box(page, "#stage"), box(page, "#controls")
    assert stage["width"] >= PICTURE_SHARE * window[0]
    assert panel["x"] >= stage["x"] + stage["width"] and panel["x"] + panel["width"] <= window[0] + 0.5
    viewport = page.evaluate("window.explorer.viewport")
    pictures = page.evaluate("document.getElementById('pictures').clientWidth")
    assert viewport[0] == pictures, "the viewport is the picture's room, in device pixels"
    width, height = shown_size(page)
    assert width <= viewport[0] and height <= viewport[1]
    image = box(page, "#image-main")
    assert image["width"] >= PICTURE_SHARE * window[0]
    if width == viewport[0] or height == viewport[1]:
        assert (image["width"], image["height"]) == (width, height), "one image pixel per CSS pixel at ratio 1"
    else:           # the server's largest picture fills neither side: shown as large as fits
        assert max(width, height) == 2048
        assert image["width"] == pytest.approx(viewport[0], abs=1) or image["height"] == pytest.approx(viewport[1], abs=1)
    close_page(page)


def test_at_ratio_2_the_picture_has_twice_the_pixels(browser, server):
    page = open_page(browser, server, window={"width": 1400, "height": 900}, scale=2)
    settled(page)
    viewport = page.evaluate("window.explorer.viewport")
    assert viewport[0] == 2 * page.evaluate("document.getElementById('pictures').clientWidth")
    width, height = shown_size(page)
    image = box(page, "#image-main")
    assert (image["width"], image["height"]) == (width / 2, height / 2)
    close_page(page)


def test_a_resize_sends_the_new_viewport(browser, server):
    page = open_page(browser, server, window={"width": 1400, "height": 900})
    settled(page)
    record_messages(page)
    before = page.evaluate("window.explorer.viewport")
    page.set_viewport_size({"width": 1000, "height": 700})
    page.wait_for_function("() => window.sentMessages.some((m) => m.op === 'display' && m.viewport)")
    displays = messages_sent(page, "display")
    assert len(displays) == 1, "once, when the size settles"
    viewport = displays[0]["viewport"]
    assert viewport != before and viewport == [page.evaluate("document.getElementById('pictures').clientWidth"),
                                               viewport[1]]
    shown(page, after=displays[0]["seq"])
    assert shown_size(page)[0] <= viewport[0] and shown_size(page)[1] <= viewport[1]
    close_page(page)


def test_the_splitter_narrows_the_parameters_but_not_below_the_picture_s_share(browser, server):
    page = open_page(browser, server, window={"width": 1400, "height": 900})
    splitter = box(page, "#splitter")
    page.mouse.move(splitter["x"] + 3, 400)
    page.mouse.down()
    page.mouse.move(200, 400, steps=5)       # far to the left: the panel stops at 40 %
    page.mouse.up()
    assert box(page, "#stage")["width"] >= PICTURE_SHARE * 1400 - 1
    page.mouse.move(box(page, "#splitter")["x"] + 3, 400)
    page.mouse.down()
    page.mouse.move(1300, 400, steps=5)
    page.mouse.up()
    assert box(page, "#controls")["width"] == pytest.approx(240, abs=1)
    close_page(page)


@pytest.mark.parametrize("window", [*WINDOWS[:2], (1100, 800)], ids=lambda w: f"{w[0]}x{w[1]}")
def test_folds_numbers_units_and_the_probe_s_tables_fit(browser, server, window):
    page = open_page(browser, server, window={"width": window[0], "height": window[1]})
    settled(page)
    markers = page.evaluate("""() => [...document.querySelectorAll('#groups details')].map((d) =>
        [d.open, getComputedStyle(d.querySelector('summary'), '::before').content])""")
    assert ([False, '"\u25b8"'] in markers) and ([True, '"\u25be"'] in markers)
    assert all(content == ('"\u25be"' if open_ else '"\u25b8"') for open_, content in markers)

    page.select_option('[data-field="lights[0].type"] select', label="spot")
    page.wait_for_selector('[data-field="lights[0].cutoff"]')
    settled(page)
    page.evaluate("""() => { const b = document.querySelector('[data-field="lights[0].direction"] input[type=number]');
                             b.value = "-0.484"; b.dispatchEvent(new Event("change")); }""")
    settled(page)
    page.evaluate("() => document.querySelectorAll('#groups details').forEach((d) => { d.open = true; })")
    clipped = page.evaluate("""() => [...document.querySelectorAll('#groups input[type=number]')]
        .filter((b) => b.scrollWidth > b.clientWidth).map((b) => [b.closest('[data-field]').dataset.field, b.value])""")
    assert not clipped, f"number boxes cut their values: {clipped}"
    assert page.evaluate("(() => { const a = document.getElementById('controls'); return a.scrollWidth <= a.clientWidth; })()"), \
        "the parameters fit their panel's width"
    assert page.input_value('[data-field="lights[0].direction"] input[type=number]') == "-0.484"
    units = page.evaluate("""() => Object.fromEntries([...document.querySelectorAll('#groups .unit')]
        .map((u) => [u.closest('[data-row]').dataset.row, u.textContent]))""")
    assert units["lights[0].cutoff"] == "\u00b0" and units["camera.fov"] == "\u00b0" and units["render.width"] == "px"
    assert units["objects[0].rotate"] == "\u00b0"
    row, unit = box(page, '[data-row="lights[0].cutoff"]'), box(page, '[data-field="lights[0].cutoff"] .unit')
    assert unit["x"] + unit["width"] <= row["x"] + row["width"] + 0.5, "the unit is inside its row"

    width, height = shown_size(page)
    click_pixel(page, width // 6, height // 2)
    probe_of(page)
    page.wait_for_selector("#probe table.geometry")
    panel = box(page, "#probe")
    for table in ("terms", "factors", "geometry"):
        right = box(page, f"#probe table.{table}")
        assert right["x"] + right["width"] <= panel["x"] + panel["width"] + 0.5, f"the {table} table is cut off"
    if window[0] >= 1400:
        assert page.evaluate("(() => { const s = document.querySelector('#probe .scroll'); return s.scrollWidth <= s.clientWidth; })()")
    close_page(page)


def test_a_narrow_window_puts_the_parameters_below_the_picture(browser, server):
    page = open_page(browser, server, window={"width": 640, "height": 800})
    settled(page)
    stage, panel = box(page, "#stage"), box(page, "#controls")
    assert panel["y"] >= stage["y"] + stage["height"] - 0.5 and stage["width"] == pytest.approx(640, abs=1)
    assert box(page, "#image-main")["width"] >= PICTURE_SHARE * 640
    close_page(page)


@pytest.mark.parametrize("window", [(390, 800), (600, 800), (1400, 900), (3840, 2160)], ids=lambda w: f"{w[0]}x{w[1]}")
def test_the_lesson_bar_fits_with_previous_and_next_beside_the_chooser(browser, server, window):
    page = open_page(browser, server, window={"width": window[0], "height": window[1]})
    page.wait_for_function("() => window.explorer.lessons")
    settled(page)
    bar = page.evaluate("""() => {
        const rect = (e) => { const r = e.getBoundingClientRect(); return {x: r.x, right: r.right, y: r.y, bottom: r.bottom}; };
        const bar = document.querySelector(".lesson-bar"), stage = document.getElementById("stage");
        const line = (e) => parseFloat(getComputedStyle(e).lineHeight);
        return {bar: rect(bar), scroll: bar.scrollWidth, client: bar.clientWidth, stage: stage.getBoundingClientRect().right,
                label: rect(bar.querySelector("label")), select: rect(document.getElementById("lesson")),
                buttons: ["lesson-previous", "lesson-next"].map((id) => {
                    const b = document.getElementById(id);
                    return {...rect(b), lines: (b.clientHeight - parseFloat(getComputedStyle(b).paddingTop)
                                                 - parseFloat(getComputedStyle(b).paddingBottom)) / line(b)};
                })};
    }""")
    assert bar["scroll"] <= bar["client"] and bar["bar"]["right"] <= bar["stage"] + 0.5, "nothing overflows the bar"
    assert bar["label"]["right"] - bar["label"]["x"] <= bar["client"] + 0.5, "the chooser's label within the bar"
    previous, following = bar["buttons"]
    assert all(round(b["lines"]) == 1 for b in bar["buttons"]), "each button's text on one line"
    assert previous["y"] == following["y"] and 0 <= following["x"] - previous["right"] <= 12, "next right after previous"
    if previous["y"] < bar["select"]["bottom"]:       # on the chooser's line: right after it
        assert 0 <= previous["x"] - bar["select"]["right"] <= 12
    else:                                              # on the line below: at its start
        assert previous["x"] == pytest.approx(bar["bar"]["x"], abs=1)
    assert following["right"] <= bar["bar"]["right"] + 0.5
    close_page(page)


def test_the_lecture_s_coefficients_open_at_the_top_and_n_has_a_logarithmic_track(browser, server):
    page = open_page(browser, server)
    settled(page)
    panel = box(page, "#controls")
    for key in ("ka", "kd", "ks", "n", "color", "specular_color"):
        row = box(page, f'[data-row="materials.left.{key}"]')
        assert row["y"] + row["height"] <= panel["y"] + panel["height"], f"{key} in sight without scrolling"
    assert page.evaluate("() => { const d = [...document.querySelectorAll('#groups details')].at(-1);"
                         " return [d.dataset.title, d.open]; }") == ["Renderer and image", False]
    position = page.evaluate("""() => { const r = document.querySelector('[data-field="materials.center.n"] input[type=range]');
        return +r.value / +r.max; }""")
    assert position == pytest.approx(math.log(6) / math.log(201), abs=1e-3), "n = 5 at a third of the track"
    seq = drag(page, "materials.center.n", [40, 120])
    settled(page)
    assert page.input_value('[data-field="materials.center.n"] input[type=number]') == "120"
    assert page.evaluate("window.explorer.ctx.values['materials.center.n']") == 120
    close_page(page)


def test_every_term_view_has_a_colour_bar_that_reads_its_grey_levels(browser, server):
    page = open_page(browser, server)
    settled(page)
    assert page.is_hidden("#legend"), "the image itself has no bar"
    for view in ("ambient", "diffuse", "specular", "n_dot_l", "r_dot_v", "fatt", "spot"):
        page.select_option("#view", view)
        page.wait_for_function("(v) => window.explorer.legend === v", arg=view)
        assert page.is_visible("#legend .legend-bar")
        name = page.eval_on_selector("#legend .legend-name", "(n) => n.textContent")
        assert name == page.eval_on_selector("#view", "(s) => s.selectedOptions[0].textContent").replace("^", "")
        ticks = page.eval_on_selector_all("#legend .legend-ticks span", "(s) => s.map((t) => t.textContent)")
        assert ticks == ["0", "0.25", "0.5", "0.75", "1"]
        gradient = page.eval_on_selector("#legend .legend-bar", "(b) => getComputedStyle(b).backgroundImage")
        assert gradient == "linear-gradient(to right, rgb(0, 0, 0), rgb(255, 255, 255))"
    page.select_option("#view", "n_dot_l")        # what the bar says: value x 255
    picture = shown(page, after=page.evaluate("window.explorer.seq"))
    width, height = shown_size(page)
    _, aovs = shadelab.render(sized(scene_with(), width, height), aovs=True)
    assert np.array_equal(picture[..., 0], encode(np.repeat(aovs["n_dot_l_0"][..., None], 3, axis=2))[..., 0])
    page.select_option("#view", "depth")
    page.wait_for_function("() => window.explorer.legend === 'depth'")
    assert page.eval_on_selector_all("#legend .legend-ticks span", "(s) => s.map((t) => t.textContent)") == \
        ["nearest", "farthest"]
    page.select_option("#view", "image")
    page.wait_for_function("() => window.explorer.legend === null")
    close_page(page)
