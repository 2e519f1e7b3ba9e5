"""The curves beside the sliders, in headless Chromium: each plotted curve is the model's function
of its slider's value (cos^n(alpha) beside n, kd cos(theta) beside kd, fatt(d) beside c1 c2 c3, a
spot's factor beside its cutoff and exponent), and its marker sits at the probed point, where
the curve's value is the renderer's own factor there."""

import math

import numpy as np
import pytest

import shadelab

from explore_page import (browser, server, page, click_pixel, close_page, drag, needs_chromium, open_page,  # noqa: F401
                          probe_of, scene_with, serving, settled, shown_size, sized)

pytestmark = needs_chromium
ALPHAS = (0.0, 10.0, 25.0, 45.0, 60.0, 89.0)


def plotted(page, field):
    """The points (x, y) of the curve drawn under ``field``'s control, in the plot's own units
    (read back from the SVG polyline through the plot's axes), and its marker's (or None)."""
    return page.evaluate("""(field) => {
        const svg = document.querySelector(`[data-curve="${field}"] svg`);
        const d = (k) => +svg.dataset[k];
        const back = ([px, py]) => [d("x0") + (px - d("left")) / d("width") * (d("x1") - d("x0")),
                                    d("y0") + (1 - (py - d("top")) / d("height")) * (d("y1") - d("y0"))];
        const points = svg.querySelector("polyline").getAttribute("points").trim().split(" ")
            .map((p) => back(p.split(",").map(Number)));
        const mark = svg.querySelector("circle.mark");
        return {points, mark: mark ? back([+mark.getAttribute("cx"), +mark.getAttribute("cy")]) : null};
    }""", field)


def curve_at(points, x):
    """The plotted curve at ``x`` (linear between its points)."""
    xs, ys = np.array(points).T
    return float(np.interp(x, xs, ys))


def probe_highlight(page):
    """Probe a pixel of the left sphere's highlight (where R.V and N.L are well inside (0, 1))."""
    settled(page)
    width, height = shown_size(page)
    _, aovs = shadelab.render(sized(scene_with(), width, height), aovs=True)
    specular = aovs["specular_0"][:, : width // 3, 0]
    inside = np.argwhere((specular > 0.2 * specular.max()) & (specular < 0.5 * specular.max()))
    y, x = (int(v) for v in inside[len(inside) // 2])
    before = page.evaluate("window.explorer.seq")
    click_pixel(page, x, y)
    probe = probe_of(page, before)
    page.wait_for_function("(seq) => { const c = window.explorer.curves['materials.left.n'];"
                           " return c && c.mark !== null; }", arg=before)
    return probe


def test_the_specular_curve_is_cos_n_with_the_probed_alpha_marked(page):
    probe = probe_highlight(page)
    field = "materials.left.n"
    curve = plotted(page, field)
    for alpha in ALPHAS:
        assert curve_at(curve["points"], alpha) == pytest.approx(math.cos(math.radians(alpha)) ** 20, abs=0.02)
    record = page.evaluate("(f) => window.explorer.curves[f]", field)
    assert record["y"] == pytest.approx([max(math.cos(math.radians(a)), 0) ** 20 for a in record["x"]], abs=1e-12)
    sample, light = probe["samples"][0], probe["samples"][0]["lights"][0]
    alpha = math.degrees(math.acos(np.dot(light["R"], sample["V"])))
    assert record["mark"]["x"] == pytest.approx(alpha)
    assert record["mark"]["y"] == pytest.approx(probe["lights"][0]["r_dot_v"] ** 20, rel=1e-6), "the renderer's (R.V)^n"
    assert curve["mark"] == pytest.approx([alpha, record["mark"]["y"]], abs=0.05)

    # the slider moves the curve while it moves (once the server takes each value)
    page.evaluate("""() => { const r = document.querySelector('[data-field="materials.left.n"] input[type=range]');
                             r.value = window.explorer.controls["materials.left.n"].position(80);
                             r.dispatchEvent(new Event("input")); }""")
    page.wait_for_function("(f) => window.explorer.curves[f].label.endsWith('^80')", arg=field)
    curve = plotted(page, field)
    for alpha in ALPHAS:
        assert curve_at(curve["points"], alpha) == pytest.approx(math.cos(math.radians(alpha)) ** 80, abs=0.02)
    assert "(R\u00b7V)^80" in page.inner_text(f'[data-curve="{field}"]')


def test_the_lambert_curve_is_kd_cos_theta(page):
    probe = probe_highlight(page)
    field = "materials.left.kd"
    seq = drag(page, field, [0.6, 0.7])
    probe = probe_of(page, seq)
    page.wait_for_function("(f) => window.explorer.curves[f].mark !== null", arg=field)
    curve = plotted(page, field)
    for theta in ALPHAS:
        assert curve_at(curve["points"], theta) == pytest.approx(0.7 * math.cos(math.radians(theta)), abs=0.02)
    record = page.evaluate("(f) => window.explorer.curves[f]", field)
    sample = probe["samples"][0]
    theta = math.degrees(math.acos(np.dot(sample["N"], sample["lights"][0]["L"])))
    assert record["mark"]["x"] == pytest.approx(theta)
    assert record["mark"]["y"] == pytest.approx(0.7 * probe["lights"][0]["n_dot_l"], rel=1e-6)


def test_the_attenuation_curve_is_fatt_with_the_probed_distance(page):
    field = "lights[0].attenuation"
    seq = page.evaluate("""() => {
        const boxes = document.querySelectorAll('[data-field="lights[0].attenuation"] input[type=number]');
        boxes[1].value = "0.2"; boxes[1].dispatchEvent(new Event("change"));
        boxes[2].value = "0.05"; boxes[2].dispatchEvent(new Event("change"));
        return window.explorer.seq; }""")
    settled(page)
    probe = probe_highlight(page)
    probe = probe_of(page, seq)
    curve = plotted(page, field)
    fatt = lambda d: min(1.0, 1.0 / (1 + 0.2 * d + 0.05 * d * d))     # noqa: E731  model.incident's
    for d in (0.0, 1.0, 2.5, 4.0):
        assert curve_at(curve["points"], d) == pytest.approx(fatt(d), abs=0.02)
    record = page.evaluate("(f) => window.explorer.curves[f]", field)
    d = probe["samples"][0]["lights"][0]["d"]
    assert record["mark"]["x"] == pytest.approx(d)
    assert record["mark"]["y"] == pytest.approx(probe["lights"][0]["fatt"], rel=1e-6), "the renderer's fatt there"


def test_the_spot_curve_and_the_probed_angle_off_its_axis(page):
    page.select_option('[data-field="lights[0].type"] select', label="spot")
    page.wait_for_selector('[data-curve="lights[0].exponent"] svg')
    settled(page)
    probe = probe_highlight(page)
    field = "lights[0].exponent"
    values = page.evaluate("""() => ["cutoff", "exponent", "direction"]
        .map((k) => window.explorer.ctx.values[`lights[0].${k}`])""")
    cutoff, p, direction = values
    curve = plotted(page, field)
    for gamma in (0.0, 10.0, cutoff - 1, cutoff + 1, 60.0):
        expected = math.cos(math.radians(gamma)) ** p if gamma <= cutoff else 0.0
        assert curve_at(curve["points"], gamma) == pytest.approx(expected, abs=0.03)
    record = page.evaluate("(f) => window.explorer.curves[f]", field)
    L = np.array(probe["samples"][0]["lights"][0]["L"])
    D = np.array(direction) / np.linalg.norm(direction)
    assert record["mark"]["x"] == pytest.approx(math.degrees(math.acos(-L @ D)))
    assert record["mark"]["y"] == pytest.approx(probe["lights"][0]["spot"], rel=1e-6, abs=1e-12), "the renderer's spot"


def test_a_refused_value_puts_the_curve_back(page):
    settled(page)
    console = []
    page.on("console", lambda message: console.append(message.text) if message.type == "error" else None)
    drawn = []
    page.expose_function("curveDrawn", lambda label: drawn.append(label))
    page.evaluate("""() => new MutationObserver(() => window.curveDrawn(
        document.querySelector('[data-curve="materials.left.n"] svg').getAttribute("aria-label")))
        .observe(document.querySelector('[data-curve="materials.left.n"]'), {childList: true})""")
    box = '[data-field="materials.left.n"] input[type=number]'
    page.fill(box, "-3")
    page.dispatch_event(box, "change")
    page.wait_for_selector("#error:not([hidden])")
    page.wait_for_function("(s) => document.querySelector(s).value === '20'", arg=box)
    assert page.evaluate("document.querySelector('[data-row=\"materials.left.n\"]').classList.contains('refused')")
    assert all("-3" not in label for label in drawn), "the refused value is never drawn"
    assert not console, console
    curve = plotted(page, "materials.left.n")
    for alpha in ALPHAS:
        assert curve_at(curve["points"], alpha) == pytest.approx(math.cos(math.radians(alpha)) ** 20, abs=0.02)
