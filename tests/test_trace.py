"""The ray tracer: exact intersections, offsets, mirrors, refraction, sampling, and its agreement
with the rasterizer."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

import shadelab
from shadelab.trace import rays as tk
from shadelab.packed import camera_frame, pack_camera
from shadelab.trace import Geometry
from pure import load_pure


def trace_scene(objects, lights=(), ambient=0.2, width=64, height=48, camera=None, materials=None, **render):
    return shadelab.Scene(render=shadelab.RenderSettings(width=width, height=height, renderer="raytrace", **render),
                          camera=camera or shadelab.Camera(position=[0, 1, 6], look_at=[0, 0, 0], fov=35),
                          ambient=ambient, lights=list(lights), materials=materials or {}, objects=list(objects))


def rays(origins, directions):
    origins = np.atleast_2d(np.asarray(origins, dtype=np.float64))
    directions = shadelab.vec.unit(np.atleast_2d(np.asarray(directions, dtype=np.float64)))
    return origins, directions


def hit_surface(geometry, ray_batch):
    hit = geometry.closest_hit(*ray_batch)
    return hit, geometry.surfaces(*ray_batch, hit)


# --- primary rays -----------------------------------------------------------------------------

@pytest.mark.parametrize("camera", [
    shadelab.Camera(position=[1, 2, 5], look_at=[0, 0.5, 0], fov=40),
    shadelab.Camera(position=[0, 0, 5], projection="orthographic", ortho_height=3),
])
def test_primary_rays_are_the_cameras_rays(camera):
    width, height = 24, 16
    jitter = np.random.default_rng(1).random((height, width, 2))
    for offsets in (None, jitter):
        expected_o, expected_d = camera.rays(width, height, offsets)
        origins, dirs = np.empty((width * height, 3)), np.empty((width * height, 3))
        flat = np.zeros((0, 2)) if offsets is None else offsets.reshape(-1, 2)
        tk.primary_rays(0, width, height, flat, camera_frame(pack_camera(camera), width, height), camera.orthographic, origins, dirs)
        assert_allclose(origins, expected_o.reshape(-1, 3), atol=1e-12)
        assert_allclose(dirs, expected_d.reshape(-1, 3), atol=1e-12)


# --- intersections ----------------------------------------------------------------------------

def test_spheres_and_planes_are_intersected_exactly():
    scene = trace_scene([shadelab.Sphere(center=[0, 1, 0], radius=0.5), shadelab.Plane(size=[4, 2])])
    packed = shadelab.pack(scene, renderer="raytrace")
    assert len(packed.triangles) == 0 and len(packed.spheres) == 1 and len(packed.planes) == 1
    geometry = Geometry(packed)
    batch = rays([[0, 5, 0], [0.3, 5, 0], [1.9, 5, 0.9], [2.1, 5, 0], [0, 5, 1.1]], [[0, -1, 0]] * 5)
    hit, surface = hit_surface(geometry, batch)
    # the sphere: t = 5 - 1.5 on the axis and 5 - 1 - sqrt(0.25 - 0.09) beside it; then the 4 x 2 rectangle
    assert_allclose(hit.t[:3], [3.5, 4 - math.sqrt(0.16), 5.0], rtol=1e-14)
    assert_array_equal(hit.prim, [0, 0, 1, -1, -1])
    assert_allclose(surface.normals[1], [0.3, math.sqrt(0.16), 0] / np.float64(0.5), rtol=1e-12)
    assert_allclose(surface.normals[2], [0, 1, 0])


def test_embree_u_v_are_the_barycentrics_b1_b2():
    vertices = np.array([[0.0, 0, 0], [2, 0, 0], [0, 1, 0], [2, 1, 0.5]])
    scene = trace_scene([shadelab.MeshObject.from_arrays(vertices, [[0, 1, 2], [1, 3, 2]], closed=False)])
    packed = shadelab.pack(scene, renderer="raytrace")
    b1, b2 = 0.25, 0.6
    # Embree given shared vertices (the scene's vertex ids), and given three corners a triangle
    for geometry in (Geometry(packed), Geometry(packed._replace(vertex_ids=np.zeros((0, 3), np.int64)))):
        for t, corners in enumerate(packed.triangles):
            target = (1 - b1 - b2) * corners[0] + b1 * corners[1] + b2 * corners[2]
            hit, surface = hit_surface(geometry, rays(target + [0, 0, 3], [0, 0, -1]))
            assert hit.prim[0] == t
            assert_allclose([hit.b1[0], hit.b2[0]], [b1, b2], atol=1e-6)
            assert_allclose(surface.points[0], target, atol=1e-6)


def _self_intersection_scene(shift, radius):
    """A sphere, a tessellated ellipsoid and a tilted plane, apart from one another."""
    ellipsoid = shadelab.Sphere(center=[0, 0, 0], radius=radius, scale=[1.0, 0.6, 1.3],
                                translate=shift + [3 * radius, 0, 0], subdivisions=3)
    return trace_scene([shadelab.Sphere(center=shift, radius=radius), ellipsoid,
                        shadelab.Plane(point=shift + [0, -2 * radius, 0], normal=[0.2, 1, 0.1], size=12 * radius)])


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.05, 3.0), st.sampled_from([0.0, 10.0, 300.0]))
def test_rays_leaving_a_surface_never_hit_it_again(seed, radius, distance):
    """From hit points on an exact sphere, a tessellated (convex) ellipsoid and a plane, rays in
    random directions: none hits its own surface at t ~ 0. Rays going out of a convex object
    never meet it again; rays going into it meet its far side a whole chord away."""
    rng = np.random.default_rng(seed)
    shift = rng.normal(size=3) * distance
    geometry = Geometry(shadelab.pack(_self_intersection_scene(shift, radius), renderer="raytrace"))
    count = 4000
    targets = shift + radius * (rng.normal(size=(count, 3)) * [2.5, 1.5, 2.5] + [1.5, 0, 0])
    sources = targets + rng.normal(size=(count, 3)) * 6 * radius
    first = rays(sources, targets - sources)
    hit, surface = hit_surface(geometry, first)
    on = hit.prim >= 0
    hit_prim, points, geometric = hit.prim[on], surface.points[on], surface.geometric[on]
    directions = shadelab.vec.unit(rng.normal(size=(len(points), 3)))
    origins = np.array([tk.offset_origin(tuple(p), tuple(g), tuple(d)) for p, g, d in zip(points, geometric, directions)])
    again = geometry.closest_hit(origins, directions)
    n_triangles = len(geometry.packed.triangles)
    is_sphere = hit_prim == n_triangles
    is_plane = hit_prim > n_triangles
    is_mesh = hit_prim < n_triangles
    outward = np.einsum("ij,ij->i", directions, geometric) > 0
    # the plane, and the outside of every convex object, are never hit again
    assert not np.any(again.prim[is_plane] == hit_prim[is_plane])
    assert not np.any((again.prim == hit_prim)[is_sphere & outward])
    on_mesh = (again.prim >= 0) & (again.prim < n_triangles)
    assert not np.any(on_mesh[is_mesh & outward])
    assert not np.any((again.prim == hit_prim)[is_mesh])
    # going into the sphere, the next hit is its far side, about the chord 2 r cos away
    inward = is_sphere & ~outward
    chord = -2 * radius * np.einsum("ij,ij->i", directions[inward], geometric[inward])
    assert np.all(again.prim[inward] == n_triangles)
    centre_to_origin = origins[inward] - shift
    b = np.einsum("ij,ij->i", centre_to_origin, directions[inward])
    far_root = -b + np.sqrt(b * b - np.einsum("ij,ij->i", centre_to_origin, centre_to_origin) + radius ** 2)
    assert_allclose(again.t[inward], far_root, rtol=1e-9)
    # started eps inside the sphere, the far side is at least chord (1 - eps / r) away: never ~0
    eps = tk.RAY_OFFSET * (1 + np.abs(points[inward]).max(axis=1))
    assert np.all(again.t[inward] >= chord * (1 - eps / radius) - 1e-9 * (1 + distance))


# --- inter-reflection -------------------------------------------------------------------------

def _mirrors(max_depth, kr):
    mirror = shadelab.Material(color=1, ka=0.1, kd=0, ks=0, kr=kr)
    return trace_scene([shadelab.Plane(point=[0, 0, -1], normal=[0, 0, 1], size=10, material=mirror),
                        shadelab.Plane(point=[0, 0, 1], normal=[0, 0, -1], size=10, material=mirror)],
                       ambient=1.0, width=8, height=8, max_depth=max_depth,
                       camera=shadelab.Camera(position=[0, 0, 0], look_at=[0, 0, -1], projection="orthographic"))


@pytest.mark.parametrize("kr", [0.8, 0.5])
def test_between_two_mirrors_the_brightness_is_the_series_of_kr(kr):
    """The camera between two parallel mirrors sees Ia ka (1 + kr + kr^2 + ... + kr^max_depth)."""
    for max_depth in range(7):
        image = shadelab.render(_mirrors(max_depth, kr))
        assert_allclose(image, 0.1 * sum(kr ** k for k in range(max_depth + 1)), rtol=1e-6)


def test_a_reflected_ray_leaving_the_scene_returns_the_background():
    mirror = shadelab.Material(color=1, ka=0.0, kd=0, ks=0, kr=0.5)
    scene = trace_scene([shadelab.Plane(point=[0, 0, -1], normal=[0, 0, 1], size=10, material=mirror)],
                        width=4, height=4, background=[0.2, 0.4, 0.6],
                        camera=shadelab.Camera(position=[0, 0, 0], look_at=[0, 0, -1], projection="orthographic"))
    assert_allclose(shadelab.render(scene), np.broadcast_to([0.1, 0.2, 0.3], (4, 4, 3)), rtol=1e-6)
    assert_allclose(shadelab.render(scene, max_depth=0), 0.0)


# --- refraction -------------------------------------------------------------------------------

def _follow(geometry, origin, direction, bounces):
    """The path of one ray along its reflected (or, where no light is reflected, transmitted)
    children, as the ray tracer's ``tree._bounce`` spawns them: [(point, direction, weight)]."""
    pure = load_pure()
    tree = pure.trace.tree
    tables = pure.trace.Geometry(geometry.packed).tables.c
    batch, path, weight = rays(origin, direction), [], 1.0
    for _ in range(bounces):
        hit, surface = hit_surface(geometry, batch)
        if hit.prim[0] < 0:
            break
        N, V, G = (tuple(part[0]) for part in (surface.normals, surface.views, surface.geometric))
        R, wr, T, wt = tree._bounce(tables, N, V, G, bool(surface.open_surface[0]), int(surface.material_ids[0]),
                                    weight, 0.0)
        child, weight = (R, wr) if wr > 0.0 else (T, wt)
        point = surface.points[0]
        batch = rays(pure.trace.rays.offset_origin(tuple(point), G, child), child)
        path.append((point, np.array(child), weight))
    return path


@pytest.mark.parametrize("degrees", [0.0, 20.0, 45.0, 70.0])
def test_a_ray_through_a_glass_slab_comes_out_parallel_and_shifted_by_snell(degrees):
    glass = shadelab.Material(ka=0, kd=0, ks=0, kt=1.0, ior=1.5)
    slab = shadelab.Box(center=[0, 0, 0], size=[40, 0.5, 40], material=glass)
    geometry = Geometry(shadelab.pack(trace_scene([slab]), renderer="raytrace"))
    theta = math.radians(degrees)
    incoming = np.array([math.sin(theta), -math.cos(theta), 0.0])
    (top, inside, _), (bottom, outgoing, _) = _follow(geometry, [0, 2, 0], incoming, 2)
    theta_t = math.asin(math.sin(theta) / 1.5)
    assert_allclose(inside, [math.sin(theta_t), -math.cos(theta_t), 0], atol=1e-9)
    assert_allclose(outgoing, incoming, atol=1e-9)
    # the exit point lies thickness * tan(theta_t) beyond the entry point (to within the ray offset)
    assert_allclose(bottom - top, [0.5 * math.tan(theta_t), -0.5, 0], atol=10 * tk.RAY_OFFSET)


def test_total_internal_reflection_beyond_the_critical_angle():
    critical = math.asin(1 / 1.5)
    N = (0.0, 1.0, 0.0)
    for angle, reflected in ((critical - 0.01, False), (critical + 0.01, True), (math.radians(80), True)):
        V = (math.sin(angle), math.cos(angle), 0.0)       # inside the glass, towards where the ray came from
        T, ok = tk.refract(V, N, 1.5)
        assert ok is not reflected
        if reflected:
            assert_allclose(T, (-V[0], V[1], 0.0), atol=1e-12)
        else:
            assert_allclose(T[0], -1.5 * math.sin(angle), rtol=1e-9)    # Snell: sin_t = eta sin_i
            assert T[1] < 0


def test_inside_glass_a_ray_past_the_critical_angle_is_all_reflected():
    glass = shadelab.Material(ka=0, kd=0, ks=0, kr=0.1, kt=0.9, ior=1.5)
    geometry = Geometry(shadelab.pack(trace_scene([shadelab.Box(size=[4, 1, 4], material=glass)]), renderer="raytrace"))
    angle = math.radians(60)
    path = _follow(geometry, [0, 0, 0], [math.sin(angle), math.cos(angle), 0], 1)
    point, direction, weight = path[0]
    assert_allclose(point[1], 0.5, atol=1e-9)
    assert_allclose(direction, [math.sin(angle), -math.cos(angle), 0], atol=1e-9)
    assert_allclose(weight, 1.0)    # kr + kt, all of it along the mirror direction


# --- sampling, seeds, and the rasterizer ------------------------------------------------------

def _lecture_floor(**render):
    materials = {"m": shadelab.Material(color=[0.9, 0.5, 0.3], ka=0.3, kd=0.6, ks=0.5, n=30, kr=0.3)}
    return trace_scene([shadelab.Sphere(center=[x, 0, 0], radius=0.5, material="m") for x in (-1.2, 0, 1.2)]
                       + [shadelab.Plane(point=[0, -0.5, 0], size=10)],
                       lights=[shadelab.SphereLight(position=[2, 2, 2], radius=0.4, intensity=0.8, samples=8)],
                       materials=materials, **render)


def test_same_seed_same_image_bit_for_bit():
    first = shadelab.render(_lecture_floor(samples=4, seed=7))
    again = shadelab.render(_lecture_floor(samples=4, seed=7))
    other = shadelab.render(_lecture_floor(samples=4, seed=8))
    assert first.tobytes() == again.tobytes()
    assert not np.array_equal(first, other)


def test_one_sample_goes_through_the_pixel_centre_and_more_average_jittered_strata():
    one = shadelab.render(_lecture_floor(samples=1))
    many = shadelab.render(_lecture_floor(samples=16))
    assert_allclose(one[40, 10:50], many[40, 10:50], atol=0.03)     # the floor far from edges: smooth
    assert np.abs(one - many).max() > 0.05                            # edges are antialiased


def _agreement_scene(renderer, objects):
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=120, height=90, renderer=renderer, shadows=False),
        camera=shadelab.Camera(position=[1.5, 2, 5], look_at=[0, 0, 0], fov=40), ambient=0.3,
        lights=[shadelab.PointLight(position=[2, 3, 3], intensity=0.7),
                shadelab.DirectionalLight(direction=[-1, -1, -0.5], intensity=0.4),
                shadelab.SpotLight(position=[-2, 3, 2], direction=[2, -3, -2], cutoff=40, intensity=0.5)],
        materials={"a": shadelab.Material(color=[0.9, 0.6, 0.3], ka=0.3, kd=0.6, ks=0.6, n=25),
                   "b": shadelab.Material(color=[0.3, 0.6, 0.9], ka=0.3, kd=0.5, ks=0.4, n=10, specular="blinn")},
        objects=objects)


def _interior(coverage):
    """Pixels whose 3 x 3 neighbourhood is all covered."""
    inside = coverage.astype(bool)
    interior = inside.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            interior &= np.roll(np.roll(inside, dy, 0), dx, 1)
    return interior


@pytest.mark.parametrize("objects, tolerance", [
    # meshes: the very same triangles in both renderers
    (lambda: [shadelab.Torus(major_radius=1.0, minor_radius=0.35, material="a", segments=48, tube_segments=24),
              shadelab.Box(center=[0, -0.6, 0], size=[3.5, 0.2, 3.5], material="b")], 1e-4),
    # exact spheres and planes in the ray tracer, their tessellations in the rasterizer
    (lambda: [shadelab.Sphere(center=[0, 0.2, 0], radius=0.8, material="a", subdivisions=6),
              shadelab.Plane(point=[0, -0.6, 0], size=6, material="b")], 0.02),
])
def test_ray_tracer_matches_the_rasterizers_phong_image_without_shadows_or_mirrors(objects, tolerance):
    raster, raster_aovs = shadelab.render(_agreement_scene("raster", objects()), aovs=True)
    traced, traced_aovs = shadelab.render(_agreement_scene("raytrace", objects()), aovs=True)
    interior = _interior(raster_aovs["coverage"]) & _interior(traced_aovs["coverage"])
    assert interior.mean() > 0.25
    assert_allclose(traced[interior], raster[interior], atol=tolerance)


def test_ray_traced_aovs_sum_to_the_image():
    scene = _lecture_floor(samples=2)
    image, aovs = shadelab.render(scene, aovs=True)
    total = aovs["intrinsic"] + aovs["ambient"] + aovs["diffuse"] + aovs["specular"] + aovs["reflected"] + aovs["transmitted"]
    covered = aovs["coverage"] == 1
    assert_allclose(total[covered], image[covered], atol=1e-5)
    assert aovs["reflected"].max() > 0.05 and aovs["transmitted"].max() == 0
    assert np.all(np.isinf(aovs["depth"][aovs["coverage"] == 0]))
    assert_allclose(np.linalg.norm(aovs["normal"][covered], axis=-1), 1, atol=1e-5)


def test_a_many_sample_area_light_is_traced_in_tiles_its_visibility_fits():
    """Each ray holds the visibility of every light row: a 4096-sample light gets smaller tiles,
    so the memory of a render stays bounded (the whole 96 x 96 image's (ray, row) table would
    be 300 MB)."""
    import tracemalloc

    from shadelab.trace.geometry import VIS_ENTRIES, tile_size

    assert tile_size(1) == 1 << 17 and tile_size(4096) * 4096 <= VIS_ENTRIES
    scene = shadelab.Scene(render=shadelab.RenderSettings(width=96, height=96, renderer="raytrace"),
                           lights=[shadelab.SphereLight(position=[3, 3, 6], radius=0.5, samples=4096)],
                           objects=[shadelab.Sphere(radius=3)])           # filling the image: every ray a hit
    tracemalloc.start()
    try:
        image = shadelab.render(scene, progress=False)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert np.asarray(image).max() > 0.1
    assert peak < 3 * VIS_ENTRIES * 8, f"peak {peak / 2**20:.0f} MB"


def _trap(**render):
    """The camera inside two nested spheres that each reflect and transmit half: every ray
    that meets one splits in two, and the ray tree doubles at each level."""
    half = shadelab.Material(color=[0.9, 0.95, 1], kd=0.3, ks=0.5, n=50, kr=0.5, kt=0.5, ior=1.5)
    return shadelab.Scene(render=shadelab.RenderSettings(width=8, height=6, renderer="raytrace", **render),
                          camera=shadelab.Camera(position=[0, 0, 0.5], look_at=[0, 0, -1]), ambient=0.2,
                          lights=[shadelab.PointLight(position=[0.2, 0.3, 0], intensity=0.8)], materials={"half": half},
                          objects=[shadelab.Sphere(radius=2, material="half"), shadelab.Sphere(radius=3, material="half")])


def test_adc_bailout_cuts_the_ray_tree_where_a_branch_weighs_less_than_it():
    """With kr = kt = 0.5 a branch of level k weighs 2^-k of its pixel: with the bailout 1/1024,
    the tree stops after level 10, whatever max_depth, so 64 levels cost what 10 do and give
    the very image of the whole tree cut at 10 (2^64 rays per pixel without it)."""
    import tracemalloc

    tracemalloc.start()
    deep = shadelab.render(_trap(max_depth=64), progress=False)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert np.array_equal(deep, shadelab.render(_trap(max_depth=10, adc_bailout=0.0), progress=False))
    assert not np.array_equal(deep, shadelab.render(_trap(max_depth=11, adc_bailout=0.0), progress=False))
    assert peak < 20e6


def test_adc_bailout_is_a_checked_scene_key():
    with pytest.raises(shadelab.SceneError, match=r"^scene\.toml: render\.adc_bailout: must be between 0 and 1, got 2$"):
        shadelab.parse_scene("[render]\nadc_bailout = 2\n", source="scene.toml")


def test_the_ray_tracers_memory_does_not_grow_with_samples():
    """Each sample's draw of an area light is made when its pass comes, not kept for all of
    them (a 4096-sample light at 1024 rays per pixel held 570 MB of light rows)."""
    import tracemalloc

    light = shadelab.SphereLight(position=[3, 3, 6], radius=0.5, samples=512)
    peaks = []
    for samples in (2, 32):
        scene = shadelab.Scene(render=shadelab.RenderSettings(width=8, height=8, renderer="raytrace", samples=samples),
                               lights=[light], objects=[shadelab.Sphere(radius=3)])
        tracemalloc.start()
        shadelab.render(scene, progress=False)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert peaks[1] < 1.3 * peaks[0]
