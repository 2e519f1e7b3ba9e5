"""Shadows: hard shadows against their exact geometry, soft shadows from area lights, filtered
shadows of transparent objects, the rasterizer's shadows, and bad input."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shadelab
from shadelab.trace import Geometry, queries
from test_cli import test_bad_scene_exits_2_with_one_line_and_keeps_the_old_output as check_bad_scene

UP = [0.0, 1.0, 0.0]


def floor_scene(occluders, lights, renderer="raytrace", width=96, height=72, shadows=None, **render):
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=width, height=height, renderer=renderer, shadows=shadows, **render),
        camera=shadelab.Camera(position=[0, 6, 0.001], look_at=[0, 0, 0], up=[0, 0, -1], fov=60), ambient=0.2,
        lights=list(lights), objects=list(occluders) + [shadelab.Plane(size=20)])


def floor_pixel(scene, x, z=0.0):
    """(row, col) of the pixel that shows the floor point (x, 0, z)."""
    settings = scene.render
    pixels, _ = scene.camera.project(np.array([[x, 0.0, z]]), settings.width, settings.height)
    return int(pixels[0, 1]), int(pixels[0, 0])


def floor_visibility(scene, xs, seed=0):
    """(len(xs), K) visibility of each light row at the floor points (x, 0, 0)."""
    packed = shadelab.pack(scene, renderer="raytrace", seed=seed)
    points = np.c_[xs, np.zeros(len(xs)), np.zeros(len(xs))]
    normals = np.tile(UP, (len(xs), 1))
    return Geometry(packed).visibility(points, normals, normals, packed.lights)


# --- hard shadows -----------------------------------------------------------------------------

LIGHT_H, CENTRE_H, RADIUS = 4.0, 1.5, 0.6
# similar triangles: the cone from the light tangent to the sphere, sin(alpha) = r / D, meets the
# floor at R = H tan(alpha) = H r / sqrt(D^2 - r^2)
SHADOW_R = LIGHT_H * RADIUS / math.sqrt((LIGHT_H - CENTRE_H) ** 2 - RADIUS ** 2)


def _sphere_under_light(material=None, light=None):
    return floor_scene([shadelab.Sphere(center=[0, CENTRE_H, 0], radius=RADIUS, material=material)],
                       [light or shadelab.PointLight(position=[0, LIGHT_H, 0])])


def test_a_point_straight_under_an_opaque_sphere_is_in_shadow_and_outside_its_circle_is_lit():
    vis = floor_visibility(_sphere_under_light(), [0.0, 0.5 * SHADOW_R, 1.01 * SHADOW_R, 2.0])[:, 0]
    assert_allclose(vis, [0, 0, 1, 1])


def test_the_shadows_radius_on_the_plane_is_the_similar_triangles_formula():
    xs = np.linspace(0.5 * SHADOW_R, 1.5 * SHADOW_R, 20001)
    vis = floor_visibility(_sphere_under_light(), xs)[:, 0]
    edge = xs[np.argmax(vis > 0)]
    assert_allclose(edge, SHADOW_R, atol=xs[1] - xs[0])
    # the same shadow in a rendered image, seen past the sphere: the shadowed floor keeps only Ia ka
    scene = _sphere_under_light()
    image = shadelab.render(scene)
    assert_allclose(image[floor_pixel(scene, 0.93 * SHADOW_R)], 0.2 * 0.2, atol=1e-6)
    assert image[floor_pixel(scene, 1.07 * SHADOW_R)][0] > 0.5


def test_a_directional_light_straight_down_casts_a_shadow_of_the_spheres_own_radius():
    light = shadelab.DirectionalLight(direction=[0, -1, 0])
    xs = np.linspace(0.9 * RADIUS, 1.1 * RADIUS, 2001)
    vis = floor_visibility(_sphere_under_light(light=light), xs)[:, 0]
    assert_allclose(xs[np.argmax(vis > 0)], RADIUS, atol=xs[1] - xs[0])


def test_a_spot_light_casts_the_same_shadow_as_a_point_light_inside_its_cone():
    spot = shadelab.SpotLight(position=[0, LIGHT_H, 0], direction=[0, -1, 0], cutoff=60, exponent=2)
    xs = np.linspace(0, 2, 101)
    assert_allclose(floor_visibility(_sphere_under_light(light=spot), xs),
                    floor_visibility(_sphere_under_light(), xs))


def test_shadows_off_lights_every_point():
    scene = _sphere_under_light()
    lit, shadowed = shadelab.render(scene, shadows=False), shadelab.render(scene)
    pixel = floor_pixel(scene, 0.93 * SHADOW_R)
    assert lit[pixel][0] > shadowed[pixel][0] + 0.5


def test_a_mesh_occluder_casts_its_shadow_through_embree():
    box = shadelab.Box(center=[0, CENTRE_H, 0], size=[1.0, 0.2, 1.0])
    scene = floor_scene([box], [shadelab.PointLight(position=[0, LIGHT_H, 0]),
                                shadelab.DirectionalLight(direction=[0, -1, 0])])
    half = 0.5 * LIGHT_H / (LIGHT_H - CENTRE_H - 0.1)     # the box's lower face, projected from the light
    vis = floor_visibility(scene, [0.0, 0.49, 0.51, 0.98 * half, 1.02 * half])
    assert_allclose(vis, [[0, 0], [0, 0], [0, 1], [0, 1], [1, 1]])


# --- transparent objects ----------------------------------------------------------------------

@pytest.mark.parametrize("shape", ["sphere", "box"])
def test_a_glass_objects_shadow_is_lighter_kt_per_surface_crossed(shape):
    glass = shadelab.Material(kt=0.8, kr=0.1, ior=1.5)
    objects = {"sphere": shadelab.Sphere(center=[0, CENTRE_H, 0], radius=RADIUS, material=glass),
               "box": shadelab.Box(center=[0, CENTRE_H, 0], size=[1, 0.4, 1], material=glass)}
    scene = floor_scene([objects[shape]], [shadelab.PointLight(position=[0, LIGHT_H, 0])])
    vis = floor_visibility(scene, [0.0, 3.0])[:, 0]
    assert_allclose(vis, [0.8 ** 2, 1.0])          # in through one surface, out through another
    opaque = floor_scene([shadelab.Sphere(center=[0, CENTRE_H, 0], radius=RADIUS)],
                         [shadelab.PointLight(position=[0, LIGHT_H, 0])])
    assert shadelab.render(scene)[36, 48].mean() > shadelab.render(opaque)[36, 48].mean() + 0.1


# --- soft shadows -----------------------------------------------------------------------------

def _penumbra_width(radius, samples=512):
    light = shadelab.SphereLight(position=[0, LIGHT_H, 0], radius=radius, samples=samples)
    xs = np.linspace(0, 3, 3001)
    vis = floor_visibility(_sphere_under_light(light=light), xs).mean(axis=1)
    return xs[np.argmax(vis >= 1.0)] - xs[np.argmax(vis > 0.0)]


def test_the_penumbra_widens_with_the_lights_radius():
    widths = [_penumbra_width(r) for r in (0.1, 0.2, 0.4)]
    assert 0 < widths[0] < widths[1] < widths[2]
    # by similar triangles the penumbra grows about linearly with the light's size
    assert_allclose(np.diff(widths) / widths[0], [1, 2], rtol=0.35)


def test_passing_over_the_shapes_that_cannot_shadow_a_point_changes_nothing():
    """Shadow rays skip the spheres and planes that lie outside the hull of a point and an area
    light's samples; the visibility is the same as testing every shape on every ray."""
    rng = np.random.default_rng(3)
    spheres = [shadelab.Sphere(center=c, radius=r, material=shadelab.Material(kt=kt))
               for c, r, kt in zip(rng.uniform(-2, 2, (6, 3)) + [0, 2, 0], rng.uniform(0.2, 0.6, 6), [0, 0, 0.5, 0, 0.8, 0])]
    walls = [shadelab.Plane(point=[0, 0, -3], normal=[0, 0.2, 1], size=6),
             shadelab.Plane(point=[3, 1, 0], normal=[-1, 0, 0.3], size=[2, 4])]
    lights = [shadelab.SphereLight(position=[1, 5, 1], radius=0.8, samples=24),
              shadelab.LineLight(start=[-3, 4, 0], end=[2, 4.5, -1], samples=12),
              shadelab.PointLight(position=[0, 3, 3]), shadelab.DirectionalLight(direction=[0.3, -1, 0.2])]
    packed = shadelab.pack(floor_scene(spheres + walls, lights), renderer="raytrace")
    geometry = Geometry(packed)
    points = np.c_[rng.uniform(-5, 5, 4000), np.zeros(4000), rng.uniform(-5, 5, 4000)]
    normals = np.tile(UP, (len(points), 1))
    culled = geometry.visibility(points, normals, normals, packed.lights)
    every = np.empty_like(culled)
    queries.visibility(geometry.tables, points, normals, normals, packed.lights,
                       np.full((len(packed.lights), 4), -1.0), every)
    assert 0.05 < np.mean(culled == 0) < 0.95
    assert np.array_equal(culled, every)


def test_a_sphere_light_of_radius_zero_is_the_point_light_exactly():
    point = _sphere_under_light(light=shadelab.PointLight(position=[0, LIGHT_H, 0], intensity=0.9))
    sphere = _sphere_under_light(light=shadelab.SphereLight(position=[0, LIGHT_H, 0], radius=0.0, intensity=0.9,
                                                            samples=16))
    assert_allclose(shadelab.render(sphere), shadelab.render(point), rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("light", [
    shadelab.SphereLight(position=[0, LIGHT_H, 0], radius=1e-7, intensity=0.9, samples=16),
    shadelab.LineLight(start=[-1e-7, LIGHT_H, 0], end=[1e-7, LIGHT_H, 0], intensity=0.9, samples=16),
])
def test_an_area_light_shrinking_to_a_point_becomes_the_point_light(light):
    point = shadelab.render(_sphere_under_light(light=shadelab.PointLight(position=[0, LIGHT_H, 0], intensity=0.9)))
    area = shadelab.render(_sphere_under_light(light=light))
    assert np.mean(np.abs(area - point) > 1e-4) < 0.002       # at most a few pixels on the shadow's edge
    assert_allclose(np.median(area - point), 0, atol=1e-6)


def test_without_shadows_both_renderers_shade_an_area_light_as_the_sum_of_its_point_samples():
    light = shadelab.SphereLight(position=[1, 3, 1], radius=0.5, intensity=0.9, samples=8)
    points = [shadelab.PointLight(position=p, intensity=0.9 / 8) for p in light.sample_points(seed=0)]
    for renderer in ("raster", "raytrace"):
        area = shadelab.render(_sphere_under_light(light=light), renderer=renderer, shadows=False)
        summed = shadelab.render(floor_scene([shadelab.Sphere(center=[0, CENTRE_H, 0], radius=RADIUS)], points),
                                 renderer=renderer, shadows=False)
        assert_allclose(area, summed, atol=1e-6)


# --- the rasterizer's shadows -----------------------------------------------------------------

@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
def test_the_rasterizer_casts_shadows_with_shadows_true(shading):
    """Shadow rays from where each mode evaluates the model: pixels (Phong), corners (Gouraud),
    centroids (flat), so the floor is split finely enough for the last two to show a shadow."""
    scene = floor_scene([shadelab.Sphere(center=[0, CENTRE_H, 0], radius=RADIUS, subdivisions=4)],
                        [shadelab.PointLight(position=[2, LIGHT_H, 0])], renderer="raster", shading=shading)
    scene.objects[-1].subdivisions = 64
    plain = shadelab.render(scene)
    scene.render.shadows = True
    shadowed = shadelab.render(scene)
    # the shadow falls around x = -1.2 (the light, the centre and the floor in line)
    assert floor_visibility(scene, [-1.2])[0, 0] == 0
    inside, outside = floor_pixel(scene, -1.2), floor_pixel(scene, 1.5, 1.5)
    assert shadowed[inside][0] < plain[inside][0] - 0.3
    assert_allclose(shadowed[outside], plain[outside])
    if shading == "phong":
        assert_allclose(shadowed[inside], 0.2 * 0.2, atol=1e-6)


def test_raster_and_ray_traced_shadows_agree():
    objects = [shadelab.Sphere(center=[0, CENTRE_H, 0], radius=RADIUS, subdivisions=5),
               shadelab.Box(center=[1.5, 0.5, 0.5], size=[0.6, 1, 0.6])]
    light = [shadelab.PointLight(position=[1, LIGHT_H, 1])]
    raster = shadelab.render(floor_scene(objects, light, "raster", shadows=True))
    traced = shadelab.render(floor_scene(objects, light, "raytrace"))
    assert np.mean(np.abs(raster - traced).max(axis=2) > 0.02) < 0.02    # all but the edges of things


# --- bad input --------------------------------------------------------------------------------

BAD = [
    ("[render]\nmax_depth = 65\n", "render.max_depth: must be between 0 and 64, got 65"),
    ("[render]\nmax_depth = -1\n", "render.max_depth: must be between 0 and 64, got -1"),
    ("[render]\nsamples = 0\n", "render.samples: must be between 1 and 65536, got 0"),
    ("[render]\nsamples = -4\n", "render.samples: must be between 1 and 65536, got -4"),
    ("[render]\nsamples = 70000\n", "render.samples: must be between 1 and 65536, got 70000"),
    ("[render]\nsamples = 2.5\n", "render.samples: expected a whole number, got 2.5"),
    ('[render]\nrenderer = "povray"\n', 'render.renderer: expected one of "raster" | "raytrace" | "pathtrace" | "radiosity", got the string "povray"'),
    ('[render]\nshadows = "yes"\n', 'render.shadows: expected true or false, got the string "yes"'),
    ("[render]\nseed = -1\n", "render.seed: must be between 0 and 4294967295, got -1"),
    ('[[lights]]\ntype = "sphere"\nposition = [0, 2, 0]\nradius = -0.5\n', "lights[0].radius: must be at least 0, got -0.5"),
    ('[[lights]]\ntype = "sphere"\nposition = [0, 2, 0]\nradius = 0.5\nsamples = -3\n',
     "lights[0].samples: must be between 1 and 4096, got -3"),
    ('[[lights]]\ntype = "line"\nstart = [0, 2, 0]\nend = [0, 2, 0]\n',
     "lights[0].end: must differ from start (a line light needs a length)"),
    ('[[lights]]\ntype = "line"\nstart = [0, 2, 0]\nend = [1, 2, 0]\nsamples = 5000\n',
     "lights[0].samples: must be between 1 and 4096, got 5000"),
    ("[materials.glass]\nkt = 0.9\nior = 0\n", "materials.glass.ior: must be greater than 0, got 0"),
    ("[materials.glass]\nkt = 0.9\nior = -1.5\n", "materials.glass.ior: must be greater than 0, got -1.5"),
    ("[materials.glass]\nkr = 0.5\nkt = 0.6\n", "materials.glass.kt: kr + kt must be at most 1, got 0.5 + 0.6"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_ray_tracing_input_exits_2_with_one_line_naming_the_field(capsys, tmp_path, text, message):
    check_bad_scene(capsys, tmp_path, text, message)
