"""The path tracer against closed forms: the furnace, a convex object under the environment,
an emitter seen directly and from a plane, the ray tracer at max_depth 0; its seeds, its AOVs
and its checks."""

import importlib
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

import shadelab
from shadelab import Box, Camera, Material, Plane, PointLight, RenderSettings, Scene, Sphere
from shadelab.process import set_threads
from shadelab.trace import paths
from shadelab.trace.pathtrace import PathTracer

from pure import load_pure

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def furnace(rho, E, max_depth, samples=64, size=16, box=True):
    """Inside a closed box (or sphere) whose every surface has kd Od = rho and emits ki Od = E."""
    material = Material(color=1, kd=rho, ks=0, ka=0, ki=E)
    room = Box(center=[0, 0, 0], size=[4, 4, 4]) if box else Sphere(center=[0, 0, 0], radius=2)
    room.material = "m"
    return Scene(render=RenderSettings(width=size, height=size, renderer="pathtrace", samples=samples,
                                       max_depth=max_depth),
                 camera=Camera(position=[0.3, -0.2, 0.1], look_at=[1, 0.5, -1]), materials={"m": material},
                 objects=[room])


@pytest.mark.parametrize("box", [True, False], ids=["box of triangles", "exact sphere"])
@pytest.mark.parametrize("max_depth", [0, 1, 3])
def test_furnace_sums_rho_to_the_k_times_E_over_d_plus_2_reflections(box, max_depth):
    rho, E = 0.5, 0.2
    image = shadelab.render(furnace(rho, E, max_depth, box=box), progress=False)
    expected = E * (1 - rho ** (max_depth + 2)) / (1 - rho)
    assert_allclose(image.mean(), expected, rtol=0.01)
    assert_allclose(image, expected, rtol=0.15)


def separate_furnace(rho, E, max_depth, samples, size=32):
    """A room of six two-sided planes that meet at its edges, holding a turned box standing on
    the floor and a sphere near the middle: every surface kd Od = rho, ki Od = E."""
    walls = []
    for axis in range(3):
        for sign in (-1, 1):
            normal = np.zeros(3)
            normal[axis] = sign
            walls.append(Plane(point=-2 * normal, normal=normal, size=4, material="m"))
    return Scene(render=RenderSettings(width=size, height=size, renderer="pathtrace", samples=samples,
                                       max_depth=max_depth),
                 camera=Camera(position=[0.3, 0.5, 1.8], look_at=[0, -1, -1], fov=80),
                 materials={"m": Material(color=1, kd=rho, ks=0, ka=0, ki=E)},
                 objects=walls + [Box(center=[0.5, -1.4, 0.3], size=[1, 1.2, 0.8], rotate=[0, 30, 0], material="m"),
                                  Sphere(center=[0, 0, -0.5], radius=0.7, material="m")])


def test_a_furnace_of_separate_objects_loses_nothing_at_their_edges_and_contacts():
    """Next-event estimation aimed at an emitter point must not count that emitter's own surface
    as a blocker (it did where the shadow ray's offset carried it further towards the point than
    the point's margin: 0.12 % was lost here, 8 standard errors)."""
    rho, E, max_depth = 0.5, 0.25, 1
    image, aovs = shadelab.render(separate_furnace(rho, E, max_depth, samples=512), aovs=True, progress=False)
    expected = E * (1 - rho ** (max_depth + 2)) / (1 - rho)
    paths_count = image.size / 3 * 512
    standard_error = np.sqrt(aovs["variance"].mean() / paths_count) / expected
    assert standard_error < 2e-4
    assert abs(image.mean() / expected - 1) < 4 * standard_error


def test_furnace_converges_to_E_over_1_minus_rho():
    rho, E = 0.6, 0.1
    image = shadelab.render(furnace(rho, E, 64, samples=128), progress=False)
    assert_allclose(image.mean(), E / (1 - rho), rtol=0.02)


def test_a_convex_object_under_Ia_alone_gets_exactly_kd_Od_Ia():
    material = Material(color=[0.9, 0.5, 0.2], kd=0.7, ks=0.5, ka=0.3, n=10)
    scene = Scene(render=RenderSettings(width=24, height=24, renderer="pathtrace", samples=3, max_depth=2),
                  camera=Camera(position=[0, 0, 4]), ambient=[0.6, 0.5, 0.4], materials={"m": material},
                  objects=[Sphere(radius=1, material="m")])
    image, aovs = shadelab.render(scene, aovs=True, progress=False)
    inside = aovs["coverage"] == 1
    assert inside.sum() > 100
    assert_allclose(image[inside], np.broadcast_to(0.7 * np.array([0.9, 0.5, 0.2]) * [0.6, 0.5, 0.4],
                                                   (inside.sum(), 3)), atol=1e-6)
    assert_allclose(aovs["variance"][inside], 0, atol=1e-10)
    assert np.all(image[aovs["coverage"] == 0] == 0), "primary rays that leave the scene see the background, not Ia"


def test_a_box_closed_around_the_camera_gets_nothing_from_Ia():
    scene = furnace(0.5, 0.0, 4)
    scene.ambient = np.full(3, 0.7)
    assert shadelab.render(scene, progress=False).max() == 0


def test_an_emitter_seen_directly_is_its_radiance_ki_Od():
    light = Material(color=[1, 0.5, 0.25], ki=8, kd=0.3, ks=0)
    scene = Scene(render=RenderSettings(width=8, height=8, renderer="pathtrace", samples=4, max_depth=0),
                  camera=Camera(position=[0, 0, 3]), materials={"light": light},
                  objects=[Plane(point=[0, 0, 0], normal=[0, 0, 1], size=10, material="light")])
    assert_allclose(shadelab.render(scene, progress=False), np.broadcast_to([8, 4, 2], (8, 8, 3)), rtol=1e-6)


@pytest.mark.parametrize("radius", [0.05, 0.5])
def test_a_plane_under_a_spherical_emitter_is_albedo_Le_r2_over_D2(radius):
    """A sphere of radiance Le, radius r at height D above a diffuse plane sends it the
    irradiance pi Le (r / D)^2 straight below; the plane's radiance is kd Od / pi times that.
    Small or large, the emitter converges as fast (next-event estimation and the bounce,
    weighted against each other)."""
    D, Le, albedo = 2.0, 3.0, 0.8
    scene = Scene(render=RenderSettings(width=5, height=5, renderer="pathtrace", samples=400, max_depth=0),
                  camera=Camera(position=[0, 0.5, 0], look_at=[0, 0, 0], up=[0, 0, -1], fov=2),
                  materials={"floor": Material(color=1, kd=albedo, ks=0), "bulb": Material(color=1, ki=Le, kd=0, ks=0)},
                  objects=[Plane(point=[0, 0, 0], size=100, material="floor"),
                           Sphere(center=[0, D, 0], radius=radius, material="bulb")])
    image = shadelab.render(scene, progress=False)         # 10,000 paths within 0.02 of the centre
    assert_allclose(image.mean(axis=(0, 1)), albedo * Le * (radius / D) ** 2, rtol=0.03)


def lit_scene(**render):
    settings = dict(width=40, height=30, samples=16, max_depth=0, seed=3)
    settings.update(render)
    return Scene(render=RenderSettings(**settings), camera=Camera(position=[0, 2, 5]),
                 lights=[PointLight(position=[2, 4, 3], intensity=0.9)],
                 materials={"m": Material(color=[0.9, 0.5, 0.2], kd=0.7, ks=0.5, n=20),
                            "floor": Material(color=1, kd=0.8, ks=0)},
                 objects=[Sphere(radius=1, material="m"), Plane(point=[0, -1, 0], size=8, material="floor")])


def test_max_depth_0_is_the_ray_tracer_with_shadows_and_no_ambient():
    scene = lit_scene()
    traced = shadelab.render(scene, renderer="raytrace", progress=False)
    paths_image = shadelab.render(scene, renderer="pathtrace", progress=False)
    difference = np.abs(traced - paths_image)
    assert np.median(difference) < 1e-3, "equal but where a pixel's samples fall differently (edges)"
    assert difference.mean() < 0.01


def test_the_same_seed_gives_the_same_image_on_1_and_2_threads():
    scene = lit_scene(max_depth=3, samples=4)
    try:
        set_threads(1)
        one = shadelab.render(scene, renderer="pathtrace", progress=False)
        set_threads(2)
        two = shadelab.render(scene, renderer="pathtrace", progress=False)
    finally:
        set_threads(None)
    assert np.array_equal(one, two)


def test_seeds_give_independent_samples_whose_mean_converges():
    scene = furnace(0.5, 0.2, 6, samples=4)
    images = []
    for seed in range(4):
        scene.render.seed = seed
        images.append(shadelab.render(scene, progress=False))
    assert not np.array_equal(images[0], images[1])
    expected = 0.2 * (1 - 0.5 ** 8) / 0.5
    one, four = np.abs(images[0] - expected).mean(), np.abs(np.mean(images, axis=0) - expected).mean()
    assert four < 0.7 * one


def test_aovs_sum_to_the_image_and_name_the_integral():
    scene = lit_scene(max_depth=4, samples=8)
    scene.materials["mirror"] = Material(color=1, kd=0.2, ks=0, kr=0.5)
    scene.materials["bulb"] = Material(color=[1, 0.8, 0.6], ki=5, kd=0, ks=0)
    scene.objects += [Sphere(center=[1.6, -0.4, 0.5], radius=0.6, material="mirror"),
                      Sphere(center=[-1.5, 1.5, 0], radius=0.3, material="bulb")]
    scene.ambient = np.full(3, 0.2)
    image, aovs = shadelab.render(scene, renderer="pathtrace", aovs=True, progress=False)
    parts = sum(aovs[name] for name in ("intrinsic", "ambient", "diffuse", "specular", "reflected", "transmitted"))
    hit = aovs["coverage"] > 0
    assert_allclose(parts[hit], image[hit], atol=1e-5)
    assert aovs["ambient"].max() > 0 and aovs["reflected"].max() > 0 and aovs["intrinsic"].max() >= 5
    assert np.all(aovs["indirect"] >= aovs["ambient"] - 1e-6), "the integral's light at the primary hits is indirect"
    assert np.all(aovs["indirect"] <= image + 1e-5)
    assert aovs["variance"].max() > 0 and aovs["variance"].min() >= 0
    assert_allclose(aovs["albedo"][aovs["coverage"] == 1].max(axis=0), [0.8, 0.8, 0.8])


def test_samples_are_summed_not_kept():
    scene = lit_scene(max_depth=2)
    packed = shadelab.pack(scene, "pathtrace")
    peaks = []
    for count in (2, 32):
        tracer = PathTracer(packed, 40, 30, max_depth=2)
        tracemalloc.start()
        tracer.trace(count)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert peaks[1] < 1.5 * peaks[0]


def test_progressive_passes_add_up_to_one_render():
    scene = lit_scene(max_depth=2, samples=6)
    packed = shadelab.pack(scene, "pathtrace")
    tracer = PathTracer(packed, 40, 30, max_depth=2)
    for count in (1, 2, 3):
        tracer.trace(count)
    assert tracer.result().samples == 6
    assert np.array_equal(tracer.result().color.reshape(30, 40, 3),
                          shadelab.render(scene, renderer="pathtrace", progress=False))


def test_light_that_is_not_a_finite_number_is_counted_and_left_out():
    scene = furnace(0.9, 1.0, 2, samples=2, size=4)
    packed = shadelab.pack(scene, "pathtrace")
    packed.materials[:, shadelab.packed.KI] = 1e308          # past what a scene key allows
    with pytest.warns(RuntimeWarning, match=r"paths gave no finite light and were left out of the image "
                                            r"\(the first at pixel x = \d+, y = \d+\)"):
        image = shadelab.render(scene, packed=packed, progress=False)
    assert np.all(np.isfinite(image))


@pytest.mark.parametrize("override, message", [
    (dict(renderer="pathtrac"), 'renderer: expected one of "raster" | "raytrace" | "pathtrace" | "radiosity", '
                                'got the string "pathtrac"'),
    (dict(renderer="pathtrace", samples=0), "samples: must be between 1 and 65536, got 0"),
    (dict(renderer="pathtrace", max_depth=65), "max_depth: must be between 0 and 64, got 65"),
    (dict(shading="smooth"), 'shading: expected one of "flat" | "gouraud" | "phong", got the string "smooth"'),
    (dict(width=0), "width: must be between 1 and 16384, got 0"),
    (dict(shadows="yes"), "shadows: expected true or false, got the string \"yes\""),
])
def test_render_checks_its_overrides_as_scene_keys(override, message):
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.render(lit_scene(), progress=False, **override)
    assert str(error.value) == message


def test_the_random_numbers_are_those_of_the_source():
    pure = load_pure()
    for seed, pixel, sample in ((0, 0, 0), (7, 123456, 65535), (2 ** 40, 3, 9)):
        numbers = paths.uniforms(seed, pixel, sample, 20)
        assert numbers == importlib.import_module(pure.__name__ + ".trace.paths").uniforms(seed, pixel, sample, 20)
        assert all(0 <= u < 1 for u in numbers) and len(set(numbers)) == 20


def test_the_compiled_path_tracer_is_its_source():
    pure = load_pure()
    scene = lit_scene(width=6, height=5, max_depth=3, samples=2)
    scene.materials["bulb"] = Material(color=1, ki=4, kd=0.5, ks=0, kr=0.2, kt=0.3)
    scene.objects.append(Box(center=[-1.5, 0, 0], size=[0.5, 0.5, 0.5], material="bulb"))
    packed = shadelab.pack(scene, "pathtrace")
    results = []
    for module in (shadelab.trace.pathtrace, importlib.import_module(pure.__name__ + ".trace.pathtrace")):
        tracer = module.PathTracer(packed, 6, 5, max_depth=3, aovs=True)
        tracer.trace(2)
        results.append(tracer.result())
    for a, b in zip(*results):
        if isinstance(a, np.ndarray):
            assert_allclose(a, b, rtol=1e-9, atol=1e-12)
        else:
            assert a == b


def cornell(size=48, samples=4):
    scene = shadelab.load_scene(EXAMPLES / "cornell_box.toml")
    scene.render.width = scene.render.height = size
    scene.render.samples = samples
    return scene


def test_denoising_brings_a_noisy_image_nearer_the_converged_one():
    pytest.importorskip("pyoidn")
    scene = cornell()
    converged = shadelab.render(scene, samples=256, progress=False)
    denoised, aovs = shadelab.render(scene, denoise=True, aovs=True, progress=False)
    assert np.array_equal(aovs["noisy"], shadelab.render(scene, progress=False))
    def error(image):
        return np.mean((np.clip(image, 0, 1) - np.clip(converged, 0, 1)) ** 2)

    assert error(denoised) < 0.5 * error(aovs["noisy"])


def test_only_the_path_tracer_denoises():
    with pytest.raises(shadelab.SceneError, match=r'^denoise: only the path tracer\'s images are denoised '
                                                  r'\(the renderer is "raytrace"\)$'):
        shadelab.render(lit_scene(), renderer="raytrace", denoise=True, progress=False)


@settings(max_examples=12, deadline=None)
@given(rho=st.floats(0.05, 0.9), E=st.floats(0.01, 5.0), max_depth=st.integers(0, 4))
def test_any_furnace_sums_its_reflections(rho, E, max_depth):
    image = shadelab.render(furnace(rho, E, max_depth, samples=16, size=12), progress=False)
    assert_allclose(image.mean(), E * (1 - rho ** (max_depth + 2)) / (1 - rho), rtol=0.03)


def test_a_pixels_first_2_to_the_k_samples_are_stratified_in_each_pair_of_dimensions():
    """The first 16 samples of a pixel put one point in each box of every elementary 16-box
    grid (16 x 1, 8 x 2, 4 x 4, 2 x 8, 1 x 16) of its jitter and of the first vertices' pairs."""
    for pixel in (0, 12345):
        numbers = np.array([paths.uniforms(7, pixel, s, 2 + paths.QMC_VERTICES * paths.DIMENSIONS)
                            for s in range(16)])
        for pair in range(0, numbers.shape[1], 2):
            x, y = numbers[:, pair], numbers[:, pair + 1]
            for columns in (1, 2, 4, 8, 16):
                boxes = (x * columns).astype(int) * (16 // columns) + (y * (16 // columns)).astype(int)
                assert len(set(boxes)) == 16, (pixel, pair, columns)
    other = np.array([paths.uniforms(7, 1, s, 2) for s in range(16)])
    assert not np.allclose(other, np.array([paths.uniforms(7, 0, s, 2) for s in range(16)])), "pixels differ"


def test_a_geometry_takes_other_materials_without_building_its_shapes_again():
    from shadelab.trace.geometry import Geometry

    scene = lit_scene(max_depth=2, samples=2)
    scene.objects.append(Box(center=[1.5, 0, 0], size=[0.6, 0.6, 0.6], material="m"))
    packed = shadelab.pack(scene, "pathtrace")
    glass = packed.with_material("m", Material(color=1, kd=0.1, kt=0.8))
    own = Geometry(packed)
    shared = own.with_materials(glass)
    assert shared.engine is own.engine and shared.engine.address != 0 and shared.packed is glass
    a = PathTracer(glass, 40, 30, max_depth=2, geometry=shared)
    b = PathTracer(glass, 40, 30, max_depth=2)
    a.trace(2), b.trace(2)
    assert np.array_equal(a.result().color, b.result().color)


def test_any_tiling_gives_the_same_image():
    scene = lit_scene(max_depth=3, samples=3)
    packed = shadelab.pack(scene, "pathtrace")
    images = []
    for tile in (None, 37, 1000):
        tracer = PathTracer(packed, 40, 30, max_depth=3, tile=tile)
        tracer.trace(3)
        images.append(tracer.result().color)
    assert np.array_equal(images[0], images[1]) and np.array_equal(images[0], images[2])


def test_a_stopped_tracer_goes_on_from_where_it_stopped():
    scene = lit_scene(max_depth=1, samples=3)
    tracer = PathTracer(shadelab.pack(scene, "pathtrace"), 40, 30, max_depth=1, tile=256)
    asked = []
    tracer.trace(3, stop=lambda: len(asked) > 2 or asked.append(1))
    assert tracer.stopped and tracer.samples == 0 and tracer.next == 3 * 256
    partial = tracer.result().color.reshape(30, 40, 3)
    one = shadelab.render(scene, renderer="pathtrace", samples=1, max_depth=1, progress=False)
    assert np.array_equal(partial.reshape(-1, 3)[:3 * 256], one.reshape(-1, 3)[:3 * 256])
    tracer.trace(3)
    assert not tracer.stopped and tracer.samples == 3
    assert np.array_equal(tracer.result().color.reshape(30, 40, 3),
                          shadelab.render(scene, renderer="pathtrace", max_depth=1, progress=False))

def test_sobols_second_component_is_the_direction_numbers_of_its_definition():
    """Each bit k of the index adds direction number v_k, v_0 = 1/2 and v_(k+1) = v_k xor v_k / 2."""
    def by_directions(i):
        v, r = 0x80000000, 0
        while i:
            if i & 1:
                r ^= v
            i, v = i >> 1, v ^ (v >> 1)
        return r
    pure = importlib.import_module(load_pure().__name__ + ".trace.paths")
    for i in [0, 1, 2, 3, 5, 255, 256, 65535, 123456789, 2 ** 31, 2 ** 32 - 1]:
        assert pure._reverse(pure._sobol_bits(i, 1)) == by_directions(i), i
