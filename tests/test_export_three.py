"""The three.js export: the page's ShaderMaterial, rendered by headless Chromium (WebGL through
SwiftShader) with three from the npm registry, equals shadelab's raster within one 8-bit level
in every shading mode; the MeshPhongMaterial canvas differs by what --explain predicts."""

import base64
import dataclasses
import io
import json
import math
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

import shadelab
from shadelab.convention import three
from shadelab.convention.terms import APPROXIMATE, EXACT

from explore_page import CHROMIUM, CHROMIUM_ARGS, needs_chromium, sync_api
from export_images import assert_within_a_level, interior, reference_scene, shadelab_image, within_a_level

NPM_TIMEOUT = 300      # seconds for one npm install of three


@pytest.fixture(scope="session")
def three_modules(request, tmp_path_factory):
    """A node_modules folder holding three@THREE_VERSION from the npm registry, installed once into
    pytest's cache (a session folder where the cache is off; skipped where npm is missing or the
    registry cannot be reached)."""
    name = f"npm-three-{three.THREE_VERSION}"
    cache = getattr(request.config, "cache", None)
    folder = cache.mkdir(name) if cache is not None else tmp_path_factory.mktemp(name)
    modules = folder / "node_modules"
    if not (modules / "three" / "build" / "three.module.js").is_file():
        if shutil.which("npm") is None:
            pytest.skip("npm is not installed (apt-get install npm): three comes from the npm registry")
        done = subprocess.run(["npm", "install", "--no-save", "--no-package-lock", "--no-audit", "--no-fund",
                               "--prefix", str(folder), f"three@{three.THREE_VERSION}"], capture_output=True,
                              text=True, timeout=NPM_TIMEOUT)
        if done.returncode != 0:
            pytest.skip(f"npm could not install three@{three.THREE_VERSION}: {done.stderr.strip()[-200:]}")
    return modules


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS + [
            "--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        yield browser
        browser.close()


def page_images(browser, path):
    """{canvas id: (H, W, 3) float 8-bit levels} of the exported page at ``path``, once it has
    rendered, and "bits": its WebGL's SUBPIXEL_BITS."""
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    page.on("console", lambda message: errors.append(message.text) if message.type == "error" else None)
    try:
        page.goto(path.as_uri())
        page.wait_for_function("document.body.dataset.rendered", timeout=60_000)
        assert (page.evaluate("document.body.dataset.rendered"), errors) == ("yes", [])
        images = {}
        for name in ("lecture", "phong"):
            url = page.evaluate(f"document.getElementById('{name}').toDataURL('image/png')")
            data = base64.b64decode(url.split(",", 1)[1])
            images[name] = np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), dtype=np.float64)
        context = "document.getElementById('lecture').getContext('webgl2')"
        images["bits"] = page.evaluate(f"{context}.getParameter({context}.SUBPIXEL_BITS)")
        return images
    finally:
        page.close()


def lecture_scene(shading="phong"):
    """Two spheres (Phong and Blinn highlights, one glowing) on a floor under a point, a
    directional and a spot light and Ia, every term the ShaderMaterial takes."""
    red = shadelab.Material(color=[0.9, 0.3, 0.2], specular_color=[1.0, 0.9, 0.8], ka=0.3, kd=0.6, ks=0.5, n=25)
    blue = shadelab.Material(color=[0.2, 0.4, 0.9], ki=0.1, ka=0.2, kd=0.7, ks=0.6, n=40, specular="blinn")
    floor = shadelab.Material(color=[0.7, 0.8, 0.6], ka=0.3, kd=0.7, ks=0.2, n=5)
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=120, height=80, shading=shading, background=[0.1, 0.1, 0.2]),
        camera=shadelab.Camera(position=[0, 1.5, 5], look_at=[0, 0, 0], fov=35), ambient=[0.3, 0.25, 0.2],
        lights=[shadelab.PointLight(position=[2, 3, 2], intensity=0.7, attenuation=[1, 0.05, 0.02]),
                shadelab.DirectionalLight(direction=[-1, -2, -1], intensity=[0.3, 0.3, 0.35]),
                shadelab.SpotLight(position=[-1, 3, 1], direction=[1, -3, -1], cutoff=25, exponent=4, intensity=0.6)],
        materials={"red": red, "blue": blue, "floor": floor},
        objects=[shadelab.Sphere(center=[-0.7, 0, 0], radius=0.7, subdivisions=3, material="red"),
                 shadelab.Sphere(center=[0.9, -0.2, 0.3], radius=0.5, subdivisions=3, material="blue"),
                 shadelab.Plane(point=[0, -0.7, 0], size=6, material="floor")])


@needs_chromium
@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_the_shader_page_renders_as_shadelabs_raster(tmp_path, monkeypatch, browser, three_modules, shading):
    monkeypatch.setenv("NODE_PATH", str(three_modules))
    scene = lecture_scene(shading)
    shadelab.export(scene, tmp_path / "scene.html")
    assert "data:text/javascript;base64," in (tmp_path / "scene.html").read_text()      # three, inlined
    images = page_images(browser, tmp_path / "scene.html")
    assert_within_a_level(images["lecture"], scene, images["bits"])


@needs_chromium
@pytest.mark.parametrize("specular", ["phong", "blinn"])
def test_the_mesh_phong_page_differs_by_the_predicted_error(tmp_path, monkeypatch, browser, three_modules, specular):
    monkeypatch.setenv("NODE_PATH", str(three_modules))
    material = shadelab.Material(color=[0.3, 0.5, 0.8], specular_color=[1.0, 0.9, 0.7], ka=0.3, kd=0.5, ks=0.6,
                                 n=15, specular=specular)
    scene = reference_scene(material, shadelab.PointLight(position=[3, 3, 4], intensity=0.9))
    written = shadelab.export(scene, tmp_path / "ball.html")
    (term,) = [t for t in written.terms if t.status != EXACT]
    assert (term.term, term.status) == ("ks, n", APPROXIMATE) and term.error > 5
    images = page_images(browser, tmp_path / "ball.html")
    ours = shadelab_image(scene)
    inside = interior(scene)
    assert within_a_level(images["lecture"], ours, inside, images["bits"]) <= 0
    difference = np.abs(images["phong"] - ours).max(axis=-1)[inside]
    # the pixels sample the sphere at other points than the prediction's lattice
    assert term.error - 2 <= difference.max() <= term.error + 1


@needs_chromium
@pytest.mark.parametrize("term, light", [
    ("fatt", shadelab.PointLight(position=[2, 2, 3], intensity=0.8, attenuation=[1, 0.3, 0])),
    ("spot", shadelab.SpotLight(position=[0.5, 1, 4], direction=[-0.5, -1, -4], cutoff=20, exponent=30,
                                intensity=1.0, attenuation=[1, 0, 0]))])
def test_an_approximate_light_differs_by_the_predicted_error(tmp_path, monkeypatch, browser, three_modules, term,
                                                             light):
    monkeypatch.setenv("NODE_PATH", str(three_modules))
    scene = reference_scene(shadelab.Material(color=[0.8, 0.7, 0.5], ka=0.2, kd=0.8, ks=0.0), light)
    written = shadelab.export(scene, tmp_path / "ball.html")
    (predicted,) = [t for t in written.terms if t.status != EXACT]
    assert (predicted.term, predicted.status) == (term, APPROXIMATE) and predicted.error > 5
    theirs = page_images(browser, tmp_path / "ball.html")["phong"]
    difference = np.abs(theirs - shadelab_image(scene)).max(axis=-1)[interior(scene)]
    assert predicted.error - 2 <= difference.max() <= predicted.error + 1, (difference.max(), predicted.error)


@needs_chromium
def test_an_orthographic_camera(tmp_path, monkeypatch, browser, three_modules):
    monkeypatch.setenv("NODE_PATH", str(three_modules))
    scene = lecture_scene()
    scene.camera = shadelab.Camera(position=[0, 1.5, 5], look_at=[0, 0, 0], projection="orthographic", ortho_height=3)
    shadelab.export(scene, tmp_path / "scene.html")
    images = page_images(browser, tmp_path / "scene.html")
    assert_within_a_level(images["lecture"], scene, images["bits"])


@needs_chromium
def test_the_mesh_phong_page_is_exact_without_a_highlight(tmp_path, monkeypatch, browser, three_modules):
    monkeypatch.setenv("NODE_PATH", str(three_modules))
    scene = lecture_scene()
    for name in scene.materials:
        scene.materials[name] = dataclasses.replace(scene.materials[name], ks=0.0)
    scene.lights = [shadelab.PointLight(position=[2, 3, 2], intensity=0.7, attenuation=[2, 0, 0]),
                    shadelab.DirectionalLight(direction=[-1, -2, -1], intensity=[0.3, 0.3, 0.35])]
    written = shadelab.export(scene, tmp_path / "scene.html")
    assert {t.status for t in written.terms} == {EXACT}, [t.line() for t in written.terms if t.status != EXACT]
    images = page_images(browser, tmp_path / "scene.html")
    assert within_a_level(images["phong"], shadelab_image(scene), interior(scene), images["bits"]) <= 0


def test_the_highlight_prediction_is_threes_formula_at_the_mirror_direction():
    # where V = L = N, three's highlight is IL F(f0, 1) (s/2 + 1)/(4 pi) = IL (ks Os (1 - f) + f (s/2 + 1)/(4 pi)),
    # f = 2^(-5.55473 - 6.98316) the Fresnel weight at V.H = 1
    material = shadelab.Material(color=[1, 1, 1], specular_color=[0.8, 0.6, 0.4], ka=0, kd=0, ks=0.5, n=30,
                                 specular="blinn")
    light = shadelab.DirectionalLight(direction=[0, 0, -1], intensity=0.7)
    highlight = three.mesh_phong_highlight(np.zeros((1, 3)), np.array([[0.0, 0, 1]]), np.array([[0.0, 0, 1]]),
                                           material, [light])
    f = 2.0 ** (-5.55473 - 6.98316)
    expected = 0.7 * (0.5 * np.array([0.8, 0.6, 0.4]) * (1 - f) + f * (30 / 2 + 1) / (4 * math.pi))
    np.testing.assert_allclose(highlight[0], expected, rtol=1e-12)


def test_attenuations_map_to_decay_or_are_measured():
    assert three.decay([2, 0, 0]) == (0, 0.5)
    assert three.decay([0, 0, 4]) == (2, 0.25) and three.decay([0, 0.5, 0]) == (1, 2.0)
    assert three.decay([1, 0.1, 0]) is None
    light = shadelab.PointLight(position=[2, 2, 3], attenuation=[1, 0.3, 0])
    scene = reference_scene(shadelab.Material(ks=0.0), light)
    (fatt,) = [t for t in three.convert(scene, "a.html")[1] if t.term == "fatt"]
    assert fatt.status == APPROXIMATE and fatt.error > 1


def test_without_three_installed_the_page_imports_it_from_the_cdn(tmp_path, monkeypatch):
    monkeypatch.setenv("NODE_PATH", "")
    monkeypatch.chdir(tmp_path)
    assert three.find_three() is None
    scene = reference_scene(shadelab.Material(), shadelab.PointLight(position=[2, 2, 3]))
    page = three.convert(scene, "a.html")[0]["a.html"]
    url = f"https://cdn.jsdelivr.net/npm/three@{three.THREE_VERSION}/build/three.module.js"
    assert f'{{"imports": {{"three": "{url}"}}}}' in page.decode()


def page_data(page):
    """The scene data a page carries (its script of type application/json)."""
    text = page.decode().split('<script type="application/json" id="shadelab-scene">', 1)[1].split("</script>", 1)[0]
    return json.loads(text)


def test_the_spot_cone_is_uniform_but_for_its_edge():
    # three's smoothstep(cos angle, cos(angle (1 - penumbra)), cos): 1 inside the edge, 0 outside the cone
    scene = reference_scene(shadelab.Material(), shadelab.SpotLight(position=[0, 0, 3], direction=[0, 0, -1],
                                                                    cutoff=30, exponent=0))
    (spot,) = page_data(three.convert(scene, "a.html")[0]["a.html"])["phong"]
    assert spot["angle"] == pytest.approx(math.radians(30))
    low, high = math.cos(spot["angle"]), math.cos(spot["angle"] * (1 - spot["penumbra"]))
    angles = np.linspace(0, math.radians(40), 4001)
    t = np.clip((np.cos(angles) - low) / (high - low), 0, 1)
    factor = t * t * (3 - 2 * t)
    edge = spot["angle"] - three.CONE_EDGE
    assert np.all(factor[angles <= edge - 1e-12] == 1) and np.all(factor[angles >= spot["angle"]] == 0)


@pytest.mark.parametrize("shading, status", [("phong", EXACT), ("gouraud", "dropped"), ("flat", "dropped")])
def test_mesh_phong_material_shades_per_fragment(shading, status):
    (term,) = [t for t in three.convert(lecture_scene(shading), "a.html")[1] if t.term == "shading"]
    assert term.status == status
