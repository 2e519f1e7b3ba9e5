"""Light sources: attenuation, spot factor, directions, area lights as point samples."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shadelab
from shadelab import packed as pk
from shadelab.model import incident_arrays, light_incident


def test_point_light_direction_distance_and_attenuation():
    light = shadelab.PointLight(position=[0, 0, 0], intensity=[1, 0.5, 0.25], attenuation=[1, 0.5, 0.25])
    points = np.array([[2.0, 0, 0], [0, 0, -4.0]])
    L, E, d = light_incident(light, points)
    assert_allclose(L[0], [[-1, 0, 0], [0, 0, 1]])
    assert_allclose(d[0], [2, 4])
    # fatt = 1 / (1 + 0.5 d + 0.25 d^2): 1/3 at d = 2, 1/7 at d = 4
    assert_allclose(E[0], [np.array([1, 0.5, 0.25]) / 3, np.array([1, 0.5, 0.25]) / 7])


def test_attenuation_is_capped_at_one():
    light = shadelab.PointLight(position=[0, 0, 0], attenuation=[0.25, 0, 0])
    _, E, _ = light_incident(light, np.array([[1.0, 0, 0]]))
    assert_allclose(E[0, 0], 1.0)


def test_directional_light_is_the_same_everywhere():
    light = shadelab.DirectionalLight(direction=[0, -2, 0], intensity=0.8)
    L, E, d = light_incident(light, np.random.default_rng(0).normal(size=(5, 3)) * 100)
    assert_allclose(L[0], np.tile([0, 1, 0], (5, 1)))
    assert_allclose(E[0], 0.8)
    assert np.all(np.isinf(d))


@pytest.mark.parametrize("cutoff, exponent", [(30, 10), (45, 1), (10, 0), (89, 3)])
def test_spot_factor_inside_at_the_edge_and_outside_the_cone(cutoff, exponent):
    light = shadelab.SpotLight(position=[0, 0, 0], direction=[0, 0, -1], cutoff=cutoff, exponent=exponent)
    angles = np.radians([0.0, cutoff / 2, cutoff - 1e-6, cutoff + 1e-3, 95.0])
    points = np.c_[np.sin(angles), np.zeros(5), -np.cos(angles)] * 3.0
    _, E, _ = light_incident(light, points)
    expected = np.cos(angles) ** exponent
    expected[3:] = 0.0
    assert_allclose(E[0, :, 0], expected, atol=1e-9)


def test_spot_cone_edge_by_packed_row():
    light = shadelab.SpotLight(position=[0, 1, 0], direction=[0, -1, 0], cutoff=60, exponent=2)
    rows = pk.light_rows(light)
    assert math.isclose(rows[0, pk.COS_CUTOFF], 0.5)
    point = (math.sqrt(3) - 1e-9, 0.0, 0.0)     # 60 degrees off axis
    L, d, fatt, spot = (a[0, 0] for a in incident_arrays(rows, [point]))
    assert abs(spot - 0.25) < 1e-8 and fatt == 1.0 and abs(d - 2.0) < 1e-8


@pytest.mark.parametrize("kind", ["sphere", "line"])
def test_area_light_is_a_sum_of_point_samples_carrying_il_over_samples(kind):
    if kind == "sphere":
        light = shadelab.SphereLight(position=[0, 2, 0], radius=0.5, intensity=[1, 0.8, 0.6], samples=12)
        distance = np.linalg.norm(light.sample_points() - [0, 2, 0], axis=1)
        assert_allclose(distance, 0.5)
    else:
        light = shadelab.LineLight(start=[-1, 2, 0], end=[1, 2, 0], intensity=[1, 0.8, 0.6], samples=12)
        x = np.sort(light.sample_points()[:, 0])
        # one sample in each twelfth of the segment
        assert np.all(np.floor((x + 1) / 2 * 12) == np.arange(12))
    rows = pk.light_rows(light)
    assert rows.shape == (12, pk.LIGHT_COLUMNS)
    assert_allclose(rows[:, pk.IL:pk.IL + 3].sum(axis=0), [1, 0.8, 0.6])
    assert_allclose(rows[:, pk.WEIGHT], 1 / 12)


def test_area_lights_are_seeded_and_reproducible():
    light = shadelab.SphereLight(position=[0, 2, 0], radius=0.5, samples=16)
    assert_allclose(light.sample_points(seed=3), light.sample_points(seed=3))
    assert not np.allclose(light.sample_points(seed=3), light.sample_points(seed=4))


def test_area_light_of_vanishing_size_becomes_the_point_light():
    from conftest import sphere_scene

    material = shadelab.Material(ka=0.1, kd=0.6, ks=0.5, n=20)
    point = sphere_scene(material, [shadelab.PointLight(position=[2, 2, 3], intensity=0.9)], ambient=0.2)
    reference = shadelab.render(point)
    for light in (shadelab.SphereLight(position=[2, 2, 3], radius=0.0, intensity=0.9, samples=16),
                  shadelab.LineLight(start=[2, 2, 3], end=[2, 2, 3 + 1e-9], intensity=0.9, samples=16)):
        scene = sphere_scene(material, [light], ambient=0.2)
        assert_allclose(shadelab.render(scene), reference, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("make, message", [
    (lambda: shadelab.SpotLight(position=[0, 0, 0], direction=[0, 0, -1], cutoff=95),
     "cutoff: must be greater than 0 and at most 90, got 95"),
    (lambda: shadelab.SpotLight(position=[0, 0, 0], direction=[0, 0, -1], cutoff=0),
     "cutoff: must be greater than 0 and at most 90, got 0"),
    (lambda: shadelab.SpotLight(position=[0, 0, 0], direction=[0, 0, 0]),
     "direction: must not be the zero vector (it has no direction)"),
    (lambda: shadelab.PointLight(position=[0, 0, 0], attenuation=[0, 0, 0]),
     "attenuation: expected [c1, c2, c3], each at least 0 and not all 0"),
    (lambda: shadelab.PointLight(position=[0, 0, 0], intensity=-1),
     "intensity: each channel must be at least 0, got -1"),
    (lambda: shadelab.LineLight(start=[1, 2, 3], end=[1, 2, 3]),
     "end: must differ from start (a line light needs a length)"),
    (lambda: shadelab.SphereLight(position=[0, 0, 0], radius=-1),
     "radius: must be at least 0, got -1"),
    (lambda: shadelab.SphereLight(position=[0, 0, 0], radius=1, samples=0),
     "samples: must be between 1 and 4096, got 0"),
])
def test_bad_lights_are_refused_with_the_field_named(make, message):
    with pytest.raises(shadelab.SceneError) as error:
        make()
    assert str(error.value) == message
