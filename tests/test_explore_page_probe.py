"""The probe on the explorer's page, in headless Chromium: it follows every edit (the same pixel
probed again once the edit's picture is shown), forgets the pixel when another scene opens, and
draws the vectors N, L, R, V at the probed point with the angles theta and alpha, and a marker
on the picture where the pixel is."""

import math

import numpy as np
import pytest

import shadelab
from shadelab.scene.file import dump_scene

from explore_page import (browser, page, click_pixel, close_page, needs_chromium, open_page, pixel_point,  # noqa: F401
                          probe_of, scene_with, serving, settled, shown, shown_size, sized, type_value)

pytestmark = needs_chromium


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    other = scene_with(left=dict(kd=0.9))
    with serving(tmp_path_factory, files={"other.toml": dump_scene(other)}) as url:
        yield url


def probe_left_sphere(page):
    """Click a pixel of the left sphere's highlight, half way from its brightest to its edge;
    returns (x, y, the probe reply)."""
    settled(page)
    width, height = shown_size(page)
    _, aovs = shadelab.render(sized(scene_with(), width, height), aovs=True)
    specular = aovs["specular_0"][:, : width // 3, 0]
    y, x = np.unravel_index(np.argmax(specular), specular.shape)
    x, y = int(x), int(y + 0.5 * np.count_nonzero(specular[:, x] > 0.05 * specular.max()) / 2)
    assert specular[y, x] > 0.01
    before = page.evaluate("window.explorer.seq")
    click_pixel(page, x, y)
    return x, y, probe_of(page, before)


def test_the_probe_follows_an_edit_and_forgets_the_pixel_of_another_scene(page):
    x, y, probe = probe_left_sphere(page)
    assert probe["material"]["name"] == "left" and probe["material"]["ks"] == 0.8
    seq = type_value(page, "materials.left.ks", 0.1)
    again = probe_of(page, seq)
    assert (again["x"], again["y"]) == (x, y) and again["material"]["ks"] == 0.1
    image = np.asarray(shadelab.render(sized(scene_with(left=dict(ks=0.1)), *shown_size(page))))
    assert np.allclose(np.sum([t["value"] for t in again["terms"]], axis=0), image[y, x], atol=1e-5)
    assert not np.allclose(again["sum"], probe["sum"], atol=1e-3), "ks changed the pixel"
    assert "ks = 0.1," in page.inner_text("#probe .material")
    assert page.is_visible("#single .marker")

    page.select_option("#scene-file", "other.toml")
    page.wait_for_function("() => window.explorer.probe === null && window.explorer.ctx.probing === null")
    shown(page, after=page.evaluate("window.explorer.seq"))
    settled(page)
    assert page.is_hidden("#probe") and page.is_hidden("#single .marker")
    assert page.evaluate("window.explorer.probe") is None, "no probe of the scene before"


def test_a_refused_scene_keeps_the_probe(page):
    x, y, probe = probe_left_sphere(page)
    page.evaluate("window.explorer.ctx.send({op: 'open', path: 'missing.toml'})")
    page.wait_for_selector("#error:not([hidden])")
    assert page.inner_text("#error") == "missing.toml: path: cannot read the file: no such file or directory"
    assert page.is_visible("#probe") and page.evaluate("window.explorer.probe")["seq"] == probe["seq"]


def test_the_vector_diagram_draws_the_probed_point_s_vectors(page):
    x, y, probe = probe_left_sphere(page)
    sample = probe["samples"][0]
    light = sample["lights"][0]
    N, V, L, R = (np.array(v) for v in (sample["N"], sample["V"], light["L"], light["R"]))
    page.wait_for_function("() => window.explorer.diagram && window.explorer.diagram.length === 1")
    drawn = page.evaluate("window.explorer.diagram[0]")
    theta, alpha = math.degrees(math.acos(N @ L)), math.degrees(math.acos(R @ V))
    assert drawn["cosTheta"] == pytest.approx(N @ L, abs=1e-12) and drawn["theta"] == pytest.approx(theta)
    assert drawn["cosAlpha"] == pytest.approx(R @ V, abs=1e-12) and drawn["alpha"] == pytest.approx(alpha)
    assert drawn["cosTheta"] == pytest.approx(probe["lights"][0]["n_dot_l"], abs=1e-6), "the model's own N.L"
    # V is seldom in the plane of N and L: its angle out of it, and its drawing dashed
    out = math.degrees(math.asin(abs(V @ np.cross(L - (N @ L) * N, N)) / np.linalg.norm(L - (N @ L) * N)))
    assert drawn["vOut"] == pytest.approx(out, abs=1e-9) and drawn["vDashed"] == (out > 0.5)

    # the arrows: N straight up, L at theta from it, R its mirror image, each of unit length
    ends = page.evaluate("""() => Object.fromEntries([...document.querySelectorAll('#probe [data-vector]')]
        .map((g) => [g.dataset.vector, g.dataset.end.split(',').map(Number)]))""")
    (ox, oy), scale = drawn["origin"], drawn["scale"]
    s, c = math.sin(math.radians(theta)), math.cos(math.radians(theta))
    assert ends["N"] == pytest.approx([ox, oy - scale], abs=0.01)
    assert ends["L"] == pytest.approx([ox + scale * s, oy - scale * c], abs=0.01)
    assert ends["R"] == pytest.approx([ox - scale * s, oy - scale * c], abs=0.01)
    assert math.hypot(ends["V"][0] - ox, ends["V"][1] - oy) == pytest.approx(scale * math.cos(math.radians(out)), abs=0.02)
    dashed = page.get_attribute('#probe [data-vector="V"] line', "stroke-dasharray")
    assert (dashed is not None) == drawn["vDashed"]
    text = page.inner_text("#probe .diagram-light figcaption")
    assert f"\u03b8 = {theta:.1f}\u00b0, cos \u03b8 = N\u00b7L = {N @ L:.3f}" in text
    assert f"\u03b1 (R to V) = {alpha:.1f}\u00b0, cos \u03b1 = R\u00b7V = {R @ V:.3f}" in text

    # the marker sits on the clicked pixel
    marker = page.locator("#single .marker").bounding_box()
    cx, cy = pixel_point(page, x, y)
    assert abs(marker["x"] + marker["width"] / 2 - cx) <= 1 and abs(marker["y"] + marker["height"] / 2 - cy) <= 1


def test_the_diagram_follows_the_light(page):
    x, y, probe = probe_left_sphere(page)
    page.wait_for_function("() => window.explorer.diagram && window.explorer.diagram.length === 1")
    before = page.evaluate("window.explorer.diagram[0].theta")
    # the light moved from the right to the left: the highlight's point, which faced it, now turns away
    seq = page.evaluate("""() => {
        const box = document.querySelector('[data-field="lights[0].position"] input[type=number]');
        box.value = "-2"; box.dispatchEvent(new Event("change"));
        return window.explorer.seq; }""")
    after = probe_of(page, seq)
    page.wait_for_function("(seq) => window.explorer.probe.seq > seq && window.explorer.diagram.length === 1", arg=seq)
    sample = after["samples"][0]
    N, L = np.array(sample["N"]), np.array(sample["lights"][0]["L"])
    theta = page.evaluate("window.explorer.diagram[0].theta")
    assert theta == pytest.approx(math.degrees(math.acos(N @ L))) and theta > before + 10


def test_the_gouraud_probe_draws_the_corner_of_the_largest_weight_and_says_so(page):
    settled(page)
    page.select_option('[data-field="render.shading"] select', label="gouraud")
    settled(page)
    x, y, probe = probe_left_sphere(page)
    for dx in range(1, 12):         # a pixel whose heaviest corner is not corner 0
        weights = [s["weight"] for s in probe["samples"]]
        heaviest = int(np.argmax(weights))
        if heaviest:
            break
        before = page.evaluate("window.explorer.seq")
        click_pixel(page, x + dx, y)
        probe = probe_of(page, before)
    assert heaviest, "a pixel nearer another corner than corner 0"
    assert len(weights) == 3 and sum(weights) == pytest.approx(1)
    page.wait_for_function("() => window.explorer.diagram && window.explorer.diagram.length === 1")
    chosen = page.eval_on_selector("#probe .diagrams h3 select", "(s) => +s.value")
    assert chosen == heaviest, "the corner nearest the pixel, not corner 0"
    sample = probe["samples"][heaviest]
    N, L = np.array(sample["N"]), np.array(sample["lights"][0]["L"])
    assert page.evaluate("window.explorer.diagram[0].cosTheta") == pytest.approx(N @ L, abs=1e-12)
    mark = page.evaluate("window.explorer.curves['materials.left.kd'].mark")
    assert mark["x"] == pytest.approx(math.degrees(math.acos(N @ L))), "the curve's mark at the same corner"
    note = page.inner_text("#probe .diagrams .note")
    assert note.startswith("The corner of the largest weight") and "interpolated" in note
