"""The POV-Ray export: POV-Ray 3.7 itself renders it as shadelab's ray tracer does, within half an
8-bit level, on scenes whose every term --explain calls exact; the fade that stands for other
attenuations has the closed form it claims, and its predicted error is the one POV-Ray shows."""

import dataclasses
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

import shadelab
from shadelab.convention import pov
from shadelab.convention.terms import APPROXIMATE, EXACT, reference_sphere
from shadelab.model import incident_arrays
from shadelab.packed import light_rows

# POV-Ray keeps colours in single precision: a value at k + 1/2 levels may round either way
HALF_LEVEL = 0.5 + 0.01
needs_povray = pytest.mark.skipif(shutil.which("povray") is None,
                                  reason="POV-Ray 3.7 is not installed (apt-get install povray)")


def scene(light=None, kr=0.0, specular="phong", shadows=None, width=96, height=64):
    """A sphere on a floor under one light, Ia 0.3, a Phong (or Blinn) highlight, kr on the sphere."""
    sphere = shadelab.Material(color=[0.9, 0.4, 0.3], ka=0.3, kd=0.6, ks=0.5, n=25, kr=kr, specular=specular)
    floor = shadelab.Material(color=[0.7, 0.8, 0.6], ka=0.3, kd=0.7, ks=0.0)
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=width, height=height, renderer="raytrace", max_depth=3,
                                       background=[0.1, 0.1, 0.2], shadows=shadows),
        camera=shadelab.Camera(position=[0, 1.2, 5], look_at=[0, 0, 0], fov=35), ambient=0.3,
        lights=[light or shadelab.PointLight(position=[2, 3, 2], intensity=0.8)],
        materials={"sphere": sphere, "floor": floor},
        objects=[shadelab.Sphere(center=[0, 0, 0], radius=0.8, material="sphere"),
                 shadelab.Plane(point=[0, -0.8, 0], size=8, material="floor")])


def povray_image(tmp_path, the_scene):
    """(H, W, 3) float 8-bit levels: the .pov export rendered by POV-Ray."""
    shadelab.export(the_scene, tmp_path / "scene.pov")
    command = pov.povray_command("scene.pov", "povray.png", the_scene.render.width, the_scene.render.height, threads=1)
    subprocess.run(command, cwd=tmp_path, check=True, capture_output=True)
    return np.asarray(Image.open(tmp_path / "povray.png"), dtype=np.float64)[..., :3]


def shadelab_image(the_scene):
    return 255 * np.clip(np.asarray(shadelab.render(the_scene, progress=False), dtype=np.float64), 0, 1)


EXACT_SCENES = {
    "point light, shadows, Phong highlight, Ia ka Od": scene(),
    "mirror (kr 0.4, depth 3)": scene(kr=0.4),
    "Blinn highlight": scene(specular="blinn"),
    "c1-only attenuation": scene(shadelab.PointLight(position=[2, 3, 2], intensity=0.9, attenuation=[2, 0, 0])),
    "c1 >= 1 with c3: a fade": scene(shadelab.PointLight(position=[2, 3, 2], intensity=0.9, attenuation=[1, 0, 0.05])),
    "directional light": scene(shadelab.DirectionalLight(direction=[-1, -2, -1], intensity=0.8)),
    "spot light": scene(shadelab.SpotLight(position=[1, 3, 1], direction=[-1, -3, -1], cutoff=25, exponent=4,
                                           intensity=0.9)),
    "sphere light, no shadows": scene(shadelab.SphereLight(position=[2, 3, 2], radius=0.4, samples=8, intensity=0.9),
                                      shadows=False),
}


@needs_povray
@pytest.mark.parametrize("name", EXACT_SCENES)
def test_povray_renders_the_export_as_the_ray_tracer_does(tmp_path, name):
    the_scene = EXACT_SCENES[name]
    assert {t.status for t in shadelab.export(the_scene, tmp_path / "check.pov").terms} == {EXACT}
    difference = np.abs(povray_image(tmp_path, the_scene) - shadelab_image(the_scene))
    assert difference.max() <= HALF_LEVEL, np.unravel_index(np.argmax(difference), difference.shape)


def test_fade_is_the_attenuation_it_claims():
    # s 2 / (1 + (d/fd)^p) = 1 / (c1 + c d^p) wherever the cap min(1, ...) does not bind (c1 >= 1)
    d = np.linspace(0.0, 20.0, 201)
    for attenuation in ([1, 0, 0.05], [3, 0.2, 0], [1.5, 0, 2]):
        (s, fd, p), *_ = pov.fade(attenuation)[0]
        c1, c2, c3 = attenuation
        np.testing.assert_allclose(s * 2 / (1 + (d / fd) ** p), 1 / (c1 + c2 * d + c3 * d * d), rtol=1e-12)
    assert pov.fade([1, 0, 0.05])[1] and pov.fade([2, 0, 0])[1]
    assert not pov.fade([0.5, 0, 0.05])[1] and not pov.fade([1, 0.1, 0.05])[1] and not pov.fade([0, 0, 1])[1]


def test_the_fade_written_in_the_lectures_terms_is_povrays_formula():
    light = shadelab.PointLight(position=[0, 0, 0], intensity=1.0, attenuation=[0.5, 0, 0.2])
    points = np.c_[np.linspace(0.0, 10.0, 101), np.zeros(101), np.zeros(101)]
    for s, fd, p in pov.fade(light.attenuation)[0]:
        faded = pov._faded(light, s, fd, p)
        _, d, fatt, _ = incident_arrays(light_rows(faded), points)
        np.testing.assert_allclose(faded.intensity[0] * fatt[0], s * 2 / (1 + (d[0] / fd) ** p), rtol=1e-12)


@needs_povray
def test_the_predicted_error_of_an_approximate_fade_is_what_povray_shows(tmp_path):
    # the reference sphere itself (radius 1: the light is 2.08 from its centre), alone under a light
    # whose cap min(1, ...) binds near it
    light = shadelab.PointLight(position=[1.2, 1.2, 1.2], intensity=0.5, attenuation=[0.5, 0, 0.3])
    material = shadelab.Material(color=[0.8, 0.6, 0.4], ka=0.0, kd=0.8, ks=0.0)
    the_scene = shadelab.Scene(
        render=shadelab.RenderSettings(width=128, height=128, renderer="raytrace", max_depth=0, shadows=False),
        camera=shadelab.Camera(position=[0, 0, 6], look_at=[0, 0, 0], fov=25), lights=[light],
        materials={"m": material}, objects=[shadelab.Sphere(center=[0, 0, 0], radius=1.0, material="m")])
    (fatt,) = [t for t in shadelab.export(the_scene, tmp_path / "check.pov").terms if t.term == "fatt"]
    assert fatt.status == APPROXIMATE and fatt.error > 5
    difference = np.abs(povray_image(tmp_path, the_scene) - shadelab_image(the_scene))
    # the image samples the sphere at its pixels, the prediction at its lattice's points
    assert fatt.error - 2 <= difference.max() <= fatt.error + HALF_LEVEL


def test_a_grey_specular_colour_is_exact_and_a_coloured_one_is_measured(tmp_path):
    exact = scene()
    exact.materials["sphere"].specular_color = np.full(3, 0.5)
    coloured = scene()
    coloured.materials["sphere"].specular_color = np.array([1.0, 0.2, 0.2])
    (grey,) = [t for t in shadelab.export(exact, tmp_path / "a.pov").terms if t.term == "Os" and "sphere" in t.part]
    (red,) = [t for t in shadelab.export(coloured, tmp_path / "b.pov").terms if t.term == "Os" and "sphere" in t.part]
    assert grey.status == EXACT
    assert red.status == APPROXIMATE and red.error > 1


def test_reference_sphere_faces_the_camera():
    camera = shadelab.Camera(position=[0, 0, 6], look_at=[1, 2, 3])
    points, normals, views = reference_sphere(camera)
    np.testing.assert_allclose(np.linalg.norm(points - camera.look_at, axis=1), 1.0)
    assert len(points) > 1000 and np.all(np.einsum("ij,ij->i", normals, views) > 0)


def reference_scene(light, material, samples=1):
    """The reference sphere alone (radius 1 about look_at), under ``light``, no shadows."""
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=128, height=128, renderer="raytrace", max_depth=0, shadows=False,
                                       samples=samples),
        camera=shadelab.Camera(position=[0, 0, 6], look_at=[0, 0, 0], fov=25), ambient=0.2, lights=[light],
        materials={"m": material}, objects=[shadelab.Sphere(center=[0, 0, 0], radius=1.0, material="m")])


def interior(image_scene):
    """(H, W) bool: the pixels whose 3 x 3 neighbourhood is all on the sphere (jitter moves no edge there)."""
    alone = dataclasses.replace(image_scene, ambient=1.0, lights=[], render=dataclasses.replace(
        image_scene.render, samples=1, background=[0, 0, 0]))
    hit = np.asarray(shadelab.render(alone, progress=False))[..., 0] > 0
    inside = hit.copy()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            inside &= np.roll(np.roll(hit, dr, axis=0), dc, axis=1)
    return inside


@needs_povray
def test_the_predicted_error_of_a_coloured_highlight_is_what_povray_shows(tmp_path):
    material = shadelab.Material(color=[0.3, 0.5, 0.8], specular_color=[1.0, 0.3, 0.1], ka=0.3, kd=0.5, ks=0.6, n=15)
    the_scene = reference_scene(shadelab.PointLight(position=[3, 3, 4], intensity=0.9), material)
    (term,) = [t for t in shadelab.export(the_scene, tmp_path / "check.pov").terms if t.term == "Os"]
    assert term.status == APPROXIMATE and term.error > 5
    difference = np.abs(povray_image(tmp_path, the_scene) - shadelab_image(the_scene))
    assert term.error - 1 <= difference.max() <= term.error + HALF_LEVEL


@needs_povray
def test_the_predicted_error_of_redrawn_area_samples_is_what_povray_shows(tmp_path):
    # POV-Ray's lights are the sample points of pass 0; shadelab draws new ones for each of its samples
    light = shadelab.SphereLight(position=[2, 2, 3], radius=1.5, samples=4, intensity=0.9)
    material = shadelab.Material(color=[0.8, 0.8, 0.8], ka=0.2, kd=0.6, ks=0.5, n=40)
    the_scene = reference_scene(light, material, samples=16)
    (term,) = [t for t in shadelab.export(the_scene, tmp_path / "check.pov").terms if t.term == "area samples"]
    assert term.status == APPROXIMATE and term.error > 5
    difference = np.abs(povray_image(tmp_path, the_scene) - shadelab_image(the_scene)).max(axis=-1)
    # inside the sphere's outline, where the samples' jitter in the pixel moves no edge
    assert term.error - 2 <= difference[interior(the_scene)].max() <= term.error + 1
