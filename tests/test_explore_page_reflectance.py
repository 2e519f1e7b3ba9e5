"""The Reflectance panel on the explorer's page, in headless Chromium: the polar plot of I / IL in
the plane of incidence follows the probed pixel's N, L and V, its V marker holds the model's own
number there; the sliders set L when no pixel is probed; the albedo's curves are the closed
forms at normal incidence; models overlay, solo and go to a log scale without a message."""

import math

import numpy as np
import pytest

from shadelab import reflectance as rf

from explore_page import (browser, page, server, click_pixel, needs_chromium, probe_of, projected,  # noqa: F401
                          scene_with, settled, shown_size, sized)

pytestmark = needs_chromium


def reflected(page, probe=None, count=1):
    """The panel's record once it shows the curves of the probe reply of seq ``probe`` (or later),
    or with no probe those of its ``count``-th message (or later)."""
    page.wait_for_function("([probe, count]) => { const r = window.explorer.reflectance;"
                           " return r && (probe === null ? !r.probed && r.count >= count : r.probed && r.probeSeq >= probe); }",
                           arg=[probe, count], timeout=30000)
    return page.evaluate("window.explorer.reflectance")


def reply_of(page):
    return page.evaluate("window.explorer.ctx.reflectance.reply")


def grey(reflection):
    return reflection.intensity.mean(axis=1)


def test_the_panel_follows_the_probe_and_marks_the_model_s_value_at_v(page):
    settled(page)
    assert page.is_visible("#reflectance")
    scene = scene_with()
    width, height = shown_size(page)
    left = next(o for o in scene.objects if o.material == "left")
    x, y = projected(sized(scene, width, height), np.asarray(left.center) + [0.3 * left.radius, 0.4 * left.radius, 0],
                     width, height)
    before = page.evaluate("window.explorer.seq")
    click_pixel(page, x, y)
    probe = probe_of(page, before)
    record = reflected(page, probe["seq"])
    assert record["material"] == probe["material"]["name"] == "left"

    sample = max(probe["samples"], key=lambda s: s["weight"])
    N, V, L = (np.array(v) for v in (sample["N"], sample["V"], sample["lights"][0]["L"]))
    material = scene.materials["left"]
    own = rf.reflection(material, L, V, record["model"], N=N)
    assert record["model"] == "phong" and record["marker"]["model"] == "phong"
    assert record["marker"]["value"] == pytest.approx(float(grey(own)[0]), rel=1e-12)
    assert record["theta_l"] == pytest.approx(math.degrees(math.acos(N @ L)), abs=1e-9)

    # the curve is the model's in the plane of N and L, and V sits at its angle in that plane
    reply = reply_of(page)
    theta_v, curve = rf.polar(material, math.radians(record["theta_l"]), "phong", len(reply["theta_v"]))
    assert np.allclose(reply["theta_v"], np.degrees(theta_v)) and np.allclose(reply["polar"]["phong"], grey(curve))
    across = L - (N @ L) * N
    across /= np.linalg.norm(across)
    assert reply["view"]["theta"] == pytest.approx(math.degrees(math.atan2(V @ across, V @ N)), abs=1e-9)
    assert "I/IL at V = " in page.inner_text("#reflectance-caption")
    assert page.is_disabled("#reflectance-theta")

    # an edit of the material: the probe is asked again, and the panel follows it
    seq = page.evaluate("""() => { const box = document.querySelector('[data-field="materials.left.n"] input[type=number]');
        box.value = "60"; box.dispatchEvent(new Event("change")); return window.explorer.seq; }""")
    again = reflected(page, probe_of(page, seq)["seq"])
    sharper = rf.reflection(scene_with(left=dict(n=60.0)).materials["left"], L, V, "phong", N=N)
    assert again["marker"]["value"] == pytest.approx(float(grey(sharper)[0]), rel=1e-9)


def test_the_sliders_set_l_when_no_pixel_is_probed(page):
    settled(page)
    first = reflected(page)
    material = scene_with().materials[first["material"]]
    assert first["material"] == next(iter(scene_with().materials))
    seq = page.evaluate("window.explorer.seq")
    asked = page.evaluate("""() => { const range = document.querySelector('#reflectance-theta');
        range.value = "30"; range.dispatchEvent(new Event("input"));
        const phi = document.querySelector('#reflectance-phi');
        phi.value = "40"; phi.dispatchEvent(new Event("input")); return window.explorer.ctx.reflectance.asked; }""")
    record = reflected(page, count=asked)
    assert page.evaluate("window.explorer.seq") == seq, "the panel's messages leave the page's count as it was"
    reply = reply_of(page)
    assert (record["theta_l"], reply["phi_l"]) == pytest.approx((30.0, 40.0))
    for model in rf.MODELS:
        _, curve = rf.polar(material, math.radians(30.0), model, len(reply["theta_v"]), math.radians(40.0))
        assert np.allclose(reply["polar"][model], grey(curve), rtol=1e-12, atol=0), model
    assert record["marker"] is None and page.inner_text("#reflectance-theta-value") == "30.0\u00b0"


def test_the_albedo_at_normal_incidence_is_the_closed_form(page):
    settled(page)
    reflected(page)
    reply = reply_of(page)
    material = scene_with().materials[reply["material"]]
    ks, kd, n = material.ks * material.specular_color.mean(), material.kd * material.color.mean(), material.n
    albedo = reply["albedo"]
    assert albedo["theta_i"][0] == 0
    assert albedo["phong"]["specular"][0] == pytest.approx(ks * 2 * math.pi / (n + 2), rel=1e-3)
    assert albedo["phong_energy"]["specular"][0] == pytest.approx(ks, rel=1e-3)
    assert albedo["phong"]["diffuse"][0] == pytest.approx(math.pi * kd, rel=1e-9)
    assert albedo["phong_energy"]["diffuse"][0] == pytest.approx(kd, rel=1e-9)


def test_models_overlay_solo_and_a_log_scale_redraw_without_a_message(page):
    settled(page)
    first = reflected(page)
    assert first["models"] == ["phong"], "the material's own model is shown first"
    seq = page.evaluate("window.explorer.seq")
    page.check('#reflectance-models input[data-model="blinn"]')
    page.check('#reflectance-models input[data-model="threejs"]')
    assert page.evaluate("window.explorer.reflectance.models") == ["phong", "blinn", "threejs"]
    page.click('#reflectance-models button[data-solo="blinn"]')
    assert page.evaluate("window.explorer.reflectance.models") == ["blinn"]
    assert page.get_attribute('#reflectance-models button[data-solo="blinn"]', "aria-pressed") == "true"
    page.click('#reflectance-models button[data-solo="blinn"]')
    assert page.evaluate("window.explorer.reflectance.models") == ["phong", "blinn", "threejs"]
    page.check("#reflectance-log")
    assert page.evaluate("window.explorer.reflectance.log") is True
    assert page.evaluate("window.explorer.seq") == seq, "a toggle only redraws"
    colours = reply_of(page)["colours"]
    assert len(set(colours.values())) == len(rf.MODELS)


def test_a_reflectance_message_of_another_material_is_refused_in_one_line(page):
    settled(page)
    page.evaluate("window.explorer.ctx.send({op: 'reflectance', material: 'glass'})")
    page.wait_for_selector("#error:not([hidden])")
    names = ", ".join(scene_with().materials)
    assert page.inner_text("#error") == f"material: expected one of {names}, got 'glass'"
