"""A mesh's own materials (from its MTL file) on the explorer's page, in headless Chromium: each
has its controls, an edit of one reaches the picture, and the probe names it."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import shadelab
from shadelab.image import encode
from shadelab.raster import rasterize

from explore_page import (browser, click_pixel, close_page, needs_chromium, open_page, probe_of, serving,  # noqa: F401
                          settled, shown, shown_size, sized, type_value)

pytestmark = needs_chromium
EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def knot(**copper):
    scene = shadelab.load_scene(EXAMPLES / "knot_mesh.toml")
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=240, height=180))
    if copper:
        k = mesh_index(scene)
        mesh = scene.objects[k].mesh
        materials = (mesh.materials[0], dataclasses.replace(mesh.materials[1], **copper))
        scene.objects[k] = dataclasses.replace(scene.objects[k], mesh=dataclasses.replace(mesh, materials=materials))
    return scene


def mesh_index(scene):
    return next(i for i, o in enumerate(scene.objects) if isinstance(o, shadelab.MeshObject))


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with serving(tmp_path_factory, scene=knot()) as url:
        yield url


def test_a_mesh_s_own_material_has_controls_and_the_probe_names_it(browser, server):
    page = open_page(browser, server)
    settled(page)
    k = mesh_index(knot())
    titles = page.evaluate("() => [...document.querySelectorAll('#groups summary')].map((s) => s.textContent)")
    assert f"Material \u201ccopper\u201d (object {k}: mesh, from its file)" in titles
    field = f"objects[{k}].materials[1].kd"
    seq = type_value(page, field, 0.2)
    assert np.array_equal(shown(page, after=seq), encode(shadelab.render(sized(knot(kd=0.2), *shown_size(page)))))

    scene = sized(knot(kd=0.2), *shown_size(page))
    packed = shadelab.pack(scene)
    row = next(r for r in range(len(packed.materials))
               if np.array_equal(packed.materials[r], shadelab.packed.material_row(scene.objects[k].mesh.materials[1])))
    ids = rasterize(packed, *shown_size(page)).ids
    pixels = np.argwhere((ids >= 0) & (packed.material_ids[np.maximum(ids, 0)] == row))
    y, x = pixels[len(pixels) // 2]
    before = page.evaluate("window.explorer.seq")
    click_pixel(page, int(x), int(y))
    probe = probe_of(page, before)
    assert probe["material"]["name"] == "copper" and probe["material"]["kd"] == pytest.approx(0.2)
    assert page.inner_text("#probe .material").startswith("material \u201ccopper\u201d: ka = ")
    page.wait_for_function("(f) => window.explorer.curves[f] && window.explorer.curves[f].mark !== null",
                           arg=f"objects[{k}].materials[1].n")
    close_page(page)
