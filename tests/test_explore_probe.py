"""The probe of one pixel (``explore/probe.py``): its terms sum to the pixel in each shading mode,
the vectors N, L, R are those of the lecture, and shadows, mirrors and directional lights."""

import dataclasses
import json

import numpy as np
import pytest

import shadelab
from shadelab.explore.probe import probe
from shadelab.explore.state import ExplorerState
from shadelab.image import encode

from explore_scene import small_default, state  # noqa: F401


def sphere_pixel(scene, index=0, offset=(0.15, 0.2, 0.45)):
    """A pixel near the highlight of sphere ``index`` (a point at ``offset`` from its centre)."""
    centre = np.array(scene.objects[index].center) + offset
    pixels, _ = scene.camera.project(centre[None], scene.render.width, scene.render.height)
    return int(pixels[0, 0]), int(pixels[0, 1])


@pytest.mark.parametrize("mode", ["phong", "gouraud", "flat"])
def test_the_probe_s_terms_sum_to_the_pixel(state, mode):
    state.set("render.shading", mode)
    scene, packed = state.scene, state.packed_arrays()
    x, y = sphere_pixel(scene)
    result = probe(scene, packed, x, y)
    json.dumps(result)
    image = np.asarray(shadelab.render(scene))
    assert result["hit"] and result["shading"] == mode
    terms = np.sum([t["value"] for t in result["terms"]], axis=0)
    assert np.allclose(terms, image[y, x], atol=1e-5) and np.allclose(result["sum"], terms)
    assert result["encoded"] == encode(image)[y, x].tolist()
    assert {t["aov"] for t in result["terms"]} == {"intrinsic", "ambient", "diffuse_0", "specular_0"}
    (light,) = result["lights"]
    assert 0 < light["n_dot_l"] <= 1 and light["fatt"] == 1 and light["spot"] == 1
    assert result["material"]["name"] == "left" and result["material"]["ks"] == 0.8
    samples = result["samples"]
    assert len(samples) == (3 if mode == "gouraud" else 1)
    assert np.isclose(sum(s["weight"] for s in samples), 1)
    interpolated = np.sum([s["weight"] * np.array(s["I"]) for s in samples], axis=0)
    assert np.allclose(interpolated, image[y, x], atol=1e-5), "the evaluation points make the pixel"
    for s in samples:
        (geometry,) = s["lights"]
        L, N, R = (np.array(v) for v in (geometry["L"], s["N"], geometry["R"]))
        assert np.isclose(np.linalg.norm(L), 1) and np.isclose(np.linalg.norm(N), 1)
        assert_mirror(R, L, N)
        assert np.allclose(np.array(s["point"]) + geometry["d"] * L, [2, 2, 2])


def assert_mirror(R, L, N):
    """R is L mirrored about N, checked by geometry rather than by the formula: unit, at the
    same angle to N as L, in the plane of N and L, on the other side of N (R + L along N)."""
    assert np.isclose(np.linalg.norm(R), 1)
    assert np.isclose(R @ N, L @ N), "the angle of reflection is the angle of incidence"
    assert abs(np.cross(N, L) @ R) < 1e-9, "R lies in the plane of N and L"
    assert np.linalg.norm(np.cross(R + L, N)) < 1e-9, "R + L points along N"
    if np.linalg.norm(np.cross(N, L)) > 1e-6:
        assert not np.allclose(R, L)


def test_the_ray_traced_probe_sums_its_reflected_light_too(state):
    state.set("render.renderer", "raytrace")
    state.set("materials.left.kr", 0.6)
    state.set("lights[0].position", [-2, 2, 2])
    scene, packed = state.scene, state.packed_arrays()
    x, y = sphere_pixel(scene, offset=(0.42, 0.0, 0.27))       # its right side, which mirrors the centre sphere
    result = probe(scene, packed, x, y)
    assert {t["aov"] for t in result["terms"]} >= {"reflected", "transmitted"}
    reflected = next(t["value"] for t in result["terms"] if t["aov"] == "reflected")
    assert np.any(np.array(reflected) > 0)
    terms = np.sum([t["value"] for t in result["terms"]], axis=0)
    assert np.allclose(terms, np.asarray(shadelab.render(scene))[y, x], atol=1e-5)
    local = np.sum([t["value"] for t in result["terms"] if t["aov"] not in ("reflected", "transmitted")], axis=0)
    assert result["renderer"] == "raytrace" and result["samples"][0]["where"] == "the primary ray's hit"
    assert np.allclose(result["samples"][0]["I"], local, atol=1e-3), "the hit on the tessellation is close"


def test_the_probe_of_a_raster_render_with_shadows(tmp_path):
    scene = small_default()
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, shadows=True),
                                lights=[shadelab.PointLight(position=[-3, 0.3, 0.6], intensity=0.8)])
    state = ExplorerState(scene, tmp_path)
    x, y = sphere_pixel(scene, index=1, offset=(-0.45, 0.0, 0.2))     # the centre sphere, in the left one's shadow
    result = probe(state.scene, state.packed_arrays(), x, y)
    pixel = np.asarray(shadelab.render(state.scene))[y, x]
    diffuse = next(t["value"] for t in result["terms"] if t["aov"] == "diffuse_0")
    assert np.allclose(diffuse, 0) and result["lights"][0]["n_dot_l"] > 0.5, "lit side, but shadowed"
    assert np.allclose(result["samples"][0]["I"], pixel, atol=1e-5)


def test_the_probe_of_the_background_and_of_a_pixel_outside(state):
    result = probe(state.scene, state.packed_arrays(), 0, 0)
    assert result["hit"] is False and result["background"] == [0, 0, 0]
    with pytest.raises(shadelab.SceneError, match="x: expected a pixel between 0 and 159"):
        probe(state.scene, state.packed_arrays(), 160, 3)


def test_the_probe_with_a_directional_light_is_json(state):
    state.set("lights[0].type", "directional")
    x, y = sphere_pixel(state.scene)
    result = probe(state.scene, state.packed_arrays(), x, y)
    assert result["samples"][0]["lights"][0]["d"] == "inf"
    json.dumps(result)
