"""Closed forms every renderer must meet exactly: a plane under a directional light, ambient
light alone, and the mirror direction's defining properties."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import shadelab
from shadelab import model, vec

MODES = [("raster", "flat"), ("raster", "gouraud"), ("raster", "phong"), ("raytrace", "phong")]
NORMAL = np.array([0.2, 1.0, 0.3]) / np.linalg.norm([0.2, 1.0, 0.3])
CAMERA = shadelab.Camera(position=[0.5, 3, 4], look_at=[0, 0, 0], fov=50)   # on the side NORMAL points to


def plane_scene(renderer, shading, lights, ambient, material, shadows=None):
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=48, height=36, shading=shading, renderer=renderer, shadows=shadows,
                                       background=[0.5, 0.5, 0.5]),
        camera=CAMERA, ambient=ambient, lights=lights,
        objects=[shadelab.Plane(point=[0, 0, 0], normal=NORMAL, size=[4, 3], subdivisions=3, material=material)])


def covered_pixels(scene):
    image, aovs = shadelab.render(scene, aovs=True)
    covered = aovs["coverage"] > 0
    assert 300 < covered.sum() < covered.size - 100      # the plane and the background both in view
    return image, covered


@pytest.mark.parametrize("renderer, shading", MODES)
@pytest.mark.parametrize("towards_light", [[0.3, 1, 0.5], [-1, 0.4, 0.2], [1, -0.13, -0.2], [0, -1, 0]],
                         ids=["steep", "low", "grazing", "from_behind"])
@pytest.mark.parametrize("shadows", [None, True])
def test_a_plane_under_a_directional_light_is_ambient_plus_lambert(renderer, shading, towards_light, shadows):
    """I = Ia ka Od + IL kd Od cos(theta) at every covered pixel, cos(theta) = max(N.L, 0) the
    same everywhere on the plane (ks = 0: no highlight)."""
    L = vec.unit(np.array(towards_light, dtype=float))
    Ia, IL, Od = np.array([0.2, 0.3, 0.4]), np.array([0.9, 0.7, 0.5]), np.array([1.0, 0.6, 0.3])
    material = shadelab.Material(color=Od, ka=0.35, kd=0.8, ks=0.0)
    scene = plane_scene(renderer, shading, [shadelab.DirectionalLight(direction=-L, intensity=IL)], Ia, material,
                        shadows)
    image, covered = covered_pixels(scene)
    cos_theta = max(float(NORMAL @ L), 0.0)
    expected = Ia * 0.35 * Od + IL * 0.8 * Od * cos_theta
    assert_allclose(image[covered], np.broadcast_to(expected, image[covered].shape), rtol=0, atol=1e-6)
    assert_allclose(image[~covered], 0.5)


@pytest.mark.parametrize("renderer, shading", MODES)
def test_ambient_alone_is_exactly_ia_ka_od(renderer, shading):
    material = shadelab.Material(color=[1.0, 0.5, 0.25], ka=0.4, kd=0.9, ks=0.9)
    image, covered = covered_pixels(plane_scene(renderer, shading, [], [0.3, 0.5, 0.7], material))
    expected = np.float32(np.array([0.3, 0.5, 0.7]) * 0.4 * np.array([1.0, 0.5, 0.25]))
    assert_allclose(image[covered], np.broadcast_to(expected, image[covered].shape), rtol=0, atol=1e-7)


unit_vectors = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: np.linalg.norm(v) > 0.1).map(
    lambda v: np.array(v) / np.linalg.norm(v))


@settings(max_examples=300, deadline=None)
@given(N=unit_vectors, A=st.lists(unit_vectors, min_size=2, max_size=6))
def test_reflect_keeps_the_angle_to_the_normal_and_mirrors_about_it(N, A):
    """R = reflect(A, N) makes the same angle with N as A (R.N = A.N), is unit, and R + A lies
    along N (the part of A across N is reversed, the part along N kept)."""
    A = np.array(A)
    R = model.reflect_arrays(A, N)
    assert_allclose(R @ N, A @ N, rtol=0, atol=1e-12)
    assert_allclose(np.linalg.norm(R, axis=1), 1.0, rtol=0, atol=1e-12)
    assert_allclose(np.cross(R + A, N), 0.0, rtol=0, atol=1e-12)
    assert_allclose(model.reflect_arrays(R, N), A, rtol=0, atol=1e-12)     # mirroring twice gives A back
