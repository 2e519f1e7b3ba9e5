"""The compiled kernels against their own source run uncompiled (tests/pure.py), on small inputs.

Both sides get the same arrays; float64 results agree to 1e-12, float32 images exactly.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import shadelab
from shadelab import model, packed as pk, raster, trace, vec
from shadelab.trace import rays

from pure import load_pure

pure = load_pure()

LIGHTS = [
    shadelab.PointLight(position=[2, 2, 3], intensity=[1, 0.5, 0.2], attenuation=[1, 0.1, 0.02]),
    shadelab.SpotLight(position=[-2, 1, 3], direction=[2, -1, -3], cutoff=35, exponent=4, intensity=0.7),
    shadelab.DirectionalLight(direction=[0, -1, -1], intensity=[0.3, 0.4, 0.5]),
    shadelab.SphereLight(position=[0, 3, 1], radius=0.5, samples=3, intensity=0.6, attenuation=[0.5, 0.2, 0]),
    shadelab.LineLight(start=[-1, 2, 2], end=[1, 2, 2], samples=2, intensity=0.4),
]
ROWS = pk.light_table(LIGHTS, seed=5)                 # 1 + 1 + 1 + 3 + 2 = 8 rows of 5 lights
MATERIALS = np.array([pk.material_row(m) for m in (
    shadelab.Material(),
    shadelab.Material(color=[1, 0.5, 0.25], specular_color=[0.2, 0.9, 0.4], ki=0.1, ka=0.3, kd=0.7, ks=0.8, n=37),
    shadelab.Material(ka=0.1, kd=0.5, ks=0.9, n=12, specular="blinn"),
    shadelab.Material(ka=0.0, kd=0.0, ks=0.6, n=0),         # 0^0 = 1: the highlight without a power
    shadelab.Material(ka=0.5, kd=0.0, ks=0.0),              # no light term at all
    shadelab.Material(kd=0.6, ks=0.5, n=8, specular="blinn", normalization="energy"),
)])


def same(compiled, uncompiled):
    """float32 arrays bit for bit, float64 to 1e-12, None as None."""
    if compiled is None or uncompiled is None:
        assert compiled is None and uncompiled is None
    elif np.asarray(compiled).dtype == np.float32:
        assert_array_equal(compiled, uncompiled)
    else:
        assert_allclose(compiled, uncompiled, rtol=1e-12, atol=1e-12)


def random_units(rng, count):
    return vec.unit(rng.normal(size=(count, 3)))


def test_the_reference_is_the_uncompiled_source():
    assert shadelab.model.__file__.endswith((".so", ".pyd")) and pure.model.__file__.endswith("model.py")
    assert not pure.model.cython.compiled
    assert pure.trace.rays.reflect is pure.model.reflect      # its cimports are the uncompiled modules


@pytest.mark.parametrize("split, factors, with_vis", [(False, False, False), (True, False, True),
                                                      (False, True, True), (True, True, False)])
def test_shade(split, factors, with_vis):
    rng = np.random.default_rng(1)
    count = 40
    points = rng.uniform(-1.5, 1.5, (count, 3))
    points[0] = LIGHTS[0].position                       # at the point light: d = 0
    normals, views = random_units(rng, count), random_units(rng, count)
    normals[1] = vec.unit(LIGHTS[1].position - points[1])  # the spot seen head-on
    mat_ids = rng.integers(0, len(MATERIALS), count)
    vis = rng.choice([0.0, 0.3, 1.0], (count, len(ROWS))) if with_vis else None
    args = (points, normals, views, mat_ids, MATERIALS, [0.2, 0.3, 0.4], ROWS, len(LIGHTS), vis, split, factors)
    for compiled, uncompiled in zip(model.shade(*args), pure.model.shade(*args)):
        same(compiled, uncompiled)


def test_shade_with_derivatives():
    rng = np.random.default_rng(3)
    count = 40
    points = rng.uniform(-1.5, 1.5, (count, 3))
    normals, views = random_units(rng, count), random_units(rng, count)
    mat_ids = rng.integers(0, len(MATERIALS), count)
    args = (points, normals, views, mat_ids, MATERIALS, [0.2, 0.3, 0.4], ROWS, len(LIGHTS))
    compiled, uncompiled = model.shade(*args, derivs=True), pure.model.shade(*args, derivs=True)
    assert np.abs(compiled[2]).max() > 0
    for a, b in zip(compiled, uncompiled):
        same(a, b)


def packed_scene(camera):
    """An open quad (two-sided), a closed sphere and a closed box, three materials, every light."""
    quad = np.array([[-2, -1, -1], [2, -1, -1], [2, -1, -3], [-2, -1, -3.0]])
    return shadelab.pack(shadelab.Scene(
        camera=camera, ambient=[0.1, 0.2, 0.3], lights=LIGHTS,
        materials={"gold": shadelab.Material(color=[1, 0.8, 0.2], ks=0.9, n=40, specular="blinn")},
        objects=[shadelab.MeshObject.from_arrays(quad, [[0, 1, 2], [0, 2, 3]], closed=False),
                 shadelab.Sphere(radius=0.8, subdivisions=1, material="gold"),
                 shadelab.Box(size=[0.5, 0.5, 0.5], translate=[1, 0, 0.5], rotate=[10, 20, 30],
                              material=shadelab.Material(ki=0.05, ks=0.3, n=5))]))


CAMERAS = [shadelab.Camera(position=[0.5, 1, 4], look_at=[0, 0, 0], fov=40),
           shadelab.Camera(position=[0, -3, 1], look_at=[0, 0, -1.5], projection="orthographic", ortho_height=3)]


def random_hits(packed, count, rng):
    ids = rng.integers(-1, len(packed.triangles), count).astype(np.int32)
    b1, b2 = rng.uniform(0, 1, count), rng.uniform(0, 1, count)
    outside = b1 + b2 > 1
    b1[outside], b2[outside] = 1 - b1[outside], 1 - b2[outside]
    b1[:3], b2[:3] = [0, 1, 0], [0, 0, 1]                # the corners themselves
    return ids, b1, b2


@pytest.mark.parametrize("camera", CAMERAS, ids=["perspective", "orthographic"])
@pytest.mark.parametrize("smooth, split, factors, with_vis", [(True, False, False, False), (False, True, True, True),
                                                              (True, True, False, True), (False, False, True, False)])
def test_shade_hits(camera, smooth, split, factors, with_vis):
    packed = packed_scene(camera)
    rng = np.random.default_rng(2)
    ids, b1, b2 = random_hits(packed, 60, rng)
    vis = rng.uniform(0, 1, (len(ids), len(packed.lights))) if with_vis else None
    kwargs = dict(smooth=smooth, vis=vis, split=split, factors=factors, background=(0.25, 0.5, 0.75))
    compiled = model.shade_hits(ids, b1, b2, packed, **kwargs)
    uncompiled = pure.model.shade_hits(ids, b1, b2, packed, **kwargs)
    assert compiled[0].dtype == np.float32
    for a, b in zip(compiled, uncompiled):
        same(a, b)


def test_shade_hits_with_other_light_rows():
    packed = packed_scene(CAMERAS[0])
    ids, b1, b2 = random_hits(packed, 30, np.random.default_rng(3))
    rows = packed.light_pass(2)
    for a, b in zip(model.shade_hits(ids, b1, b2, packed, lights=rows, split=True),
                    pure.model.shade_hits(ids, b1, b2, packed, lights=rows, split=True)):
        same(a, b)


@pytest.mark.parametrize("camera", CAMERAS, ids=["perspective", "orthographic"])
@pytest.mark.parametrize("smooth", [True, False])
def test_surface_arrays(camera, smooth):
    packed = packed_scene(camera)
    ids, b1, b2 = random_hits(packed, 60, np.random.default_rng(4))
    for a, b in zip(model.surface_arrays(ids, b1, b2, packed, smooth),
                    pure.model.surface_arrays(ids, b1, b2, packed, smooth)):
        same(a, b)


def test_incident_arrays():
    rng = np.random.default_rng(5)
    points = rng.uniform(-3, 3, (30, 3))
    points[0] = LIGHTS[0].position
    points[1] = LIGHTS[1].position + 2 * vec.unit(LIGHTS[1].direction)   # on the spot's axis
    for a, b in zip(model.incident_arrays(ROWS, points), pure.model.incident_arrays(ROWS, points)):
        same(a, b)


def test_light_incident():
    points = np.random.default_rng(6).uniform(-3, 3, (20, 3))
    for light in LIGHTS:
        twin = getattr(pure, type(light).__name__)(**vars(light))        # the same light, of the pure classes
        for a, b in zip(model.light_incident(light, points, seed=2), pure.model.light_incident(twin, points, seed=2)):
            same(a, b)


@pytest.mark.parametrize("per_point_normals", [False, True])
def test_reflect_arrays(per_point_normals):
    rng = np.random.default_rng(7)
    A = random_units(rng, 25)
    N = random_units(rng, 25) if per_point_normals else vec.unit(np.array([0.2, -0.3, 1.0]))
    same(model.reflect_arrays(A, N), pure.model.reflect_arrays(A, N))


# --- the rasterizer ------------------------------------------------------------------------

def raster_scene(camera):
    """A few triangles for a 24 x 16 image: an open quad behind, a closed box in front, and an
    open triangle reaching behind the eye (clipped at the near plane)."""
    quad = [[-2, -1.5, -1], [2, -1.5, -1], [2, 1.5, -1.5], [-2, 1.5, -1.5]]
    through_near = [[-0.2, -0.2, 5.5], [1.0, 0.3, -1.0], [-0.8, 0.6, -1.5]]
    return shadelab.pack(shadelab.Scene(
        camera=camera, ambient=0.2, lights=LIGHTS[:3],
        objects=[shadelab.MeshObject.from_arrays(quad, [[0, 1, 2], [0, 2, 3]], closed=False),
                 shadelab.Box(size=[0.8, 0.6, 0.7], rotate=[20, 30, 0], translate=[0.3, -0.2, 0.5],
                              material=shadelab.Material(ks=0.7, n=15, specular="blinn")),
                 shadelab.MeshObject.from_arrays(through_near, [[0, 1, 2]], closed=False)]))


@pytest.mark.parametrize("camera", CAMERAS[:1] + [shadelab.Camera(position=[0.2, 0.3, 4], projection="orthographic",
                                                                  ortho_height=3)], ids=["perspective", "orthographic"])
def test_rasterize(camera):
    packed = raster_scene(camera)
    compiled, uncompiled = raster.rasterize(packed, 24, 16), pure.raster.rasterize(packed, 24, 16)
    assert 50 < (compiled.ids >= 0).sum() < compiled.ids.size
    assert len(np.unique(compiled.ids)) >= 5           # the background, the quad, box faces, the clipped triangle
    assert_array_equal(compiled.ids, uncompiled.ids)
    covered = compiled.ids >= 0
    for a, b in zip(compiled[1:], uncompiled[1:]):
        same(a[covered], b[covered])
    assert_array_equal(np.isinf(compiled.depth), ~covered)


def test_face_normals():
    rng = np.random.default_rng(3)
    triangles = rng.normal(size=(40, 3, 3))
    triangles[7] = [[0, 0, 0], [1, 1, 1], [2, 2, 2]]            # degenerate: a zero normal
    same(vec.face_normals(triangles), pure.vec.face_normals(triangles))
    expected = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    length = np.linalg.norm(expected, axis=1, keepdims=True)
    assert_allclose(vec.face_normals(triangles), np.divide(expected, length, out=np.zeros_like(expected),
                                                           where=length > 0), atol=1e-15)


def test_rasterize_past_255_triangles_with_clipped_quads():
    """Counts and offsets of more than 255 triangles, many split in two by the near plane:
    the uncompiled source must not wrap its small-integer sums where C does not."""
    rng = np.random.default_rng(7)
    small = rng.uniform([-2, -1.5, -4], [2, 1.5, 3], size=(260, 1, 3)) + rng.uniform(-0.3, 0.3, size=(260, 3, 3))
    side = rng.choice([-1, 1], size=(60, 1, 1)) * [3, 0, 0]                # beside the eye at z = 6 ...
    crossing_near = side + rng.uniform([-0.5, -0.5, 4], [0.5, 0.5, 8], size=(60, 3, 3))  # ... through its near plane
    corners = np.concatenate([small, crossing_near])
    vertices = corners.reshape(-1, 3)
    faces = np.arange(len(vertices)).reshape(-1, 3)
    scene = shadelab.Scene(objects=[shadelab.MeshObject.from_arrays(vertices, faces, closed=False)])
    packed = shadelab.pack(scene)
    compiled, uncompiled = raster.rasterize(packed, 32, 20), pure.raster.rasterize(packed, 32, 20)
    crossing = np.sum(np.any(corners[:, :, 2] > 6 - 0.01, axis=1) & np.any(corners[:, :, 2] < 6 - 0.01, axis=1))
    assert crossing > 30 and len(np.unique(compiled.ids)) > 40 and np.unique(compiled.ids).max() > 255
    assert_array_equal(compiled.ids, uncompiled.ids)
    covered = compiled.ids >= 0
    for a, b in zip(compiled[1:], uncompiled[1:]):
        same(a[covered], b[covered])


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
@pytest.mark.parametrize("split, factors, with_vis", [(False, False, False), (True, True, True)])
def test_shading_modes(mode, split, factors, with_vis):
    packed = raster_scene(CAMERAS[0])
    buffer = raster.rasterize(packed, 24, 16)
    count = len(raster.sample_points(buffer, packed, mode)[0])
    vis = np.random.default_rng(8).uniform(0, 1, (count, len(packed.lights))) if with_vis else None
    kwargs = dict(split=split, factors=factors, vis=vis)
    compiled = raster.SHADERS[mode](buffer, packed, (0.1, 0.2, 0.3), **kwargs)
    uncompiled = pure.raster.SHADERS[mode](buffer, packed, (0.1, 0.2, 0.3), **kwargs)
    for a, b in zip(compiled, uncompiled):
        same(a, b)
    for a, b in zip(raster.sample_points(buffer, packed, mode), pure.raster.sample_points(buffer, packed, mode)):
        assert_array_equal(a, b)


# --- the ray tracer ------------------------------------------------------------------------

def traced_scene(camera):
    """Exact spheres and a plane, a mesh for Embree, a mirror and a glass, an area light."""
    mirror = shadelab.Material(kr=0.6, ks=0.5, n=30)
    glass = shadelab.Material(kt=0.7, ior=1.4, ka=0.05, kd=0.2)
    return shadelab.pack(shadelab.Scene(
        camera=camera, ambient=0.15, lights=LIGHTS,
        objects=[shadelab.Sphere(center=[-0.6, 0, 0], radius=0.5, material=mirror),
                 shadelab.Sphere(center=[0.6, 0.1, 0.3], radius=0.4, material=glass),
                 shadelab.Plane(point=[0, -0.6, 0], normal=[0, 1, 0], size=6),
                 shadelab.Box(size=[0.5, 0.5, 0.5], translate=[0, 0.5, -0.8], rotate=[0, 30, 10])]),
        renderer="raytrace", seed=3)


def test_primary_rays():
    for camera in CAMERAS:
        frame = pk.camera_frame(pk.pack_camera(camera), 8, 6)
        for jitter in (np.zeros((0, 2)), np.random.default_rng(9).uniform(0, 1, (20, 2))):
            out = [np.empty((20, 3)) for _ in range(4)]
            rays.primary_rays(13, 8, 6, jitter, frame, camera.orthographic, out[0], out[1])
            pure.trace.rays.primary_rays(13, 8, 6, jitter, frame, camera.orthographic, out[2], out[3])
            same(out[0], out[2])
            same(out[1], out[3])


def some_rays(rng, count):
    """Rays from around the scene towards it, and a few from inside the spheres."""
    origins = rng.uniform(-2, 2, (count, 3)) + [0, 0, 2.5]
    origins[:3] = [[-0.6, 0, 0], [0.6, 0.1, 0.3], [-0.6, 0.2, 0.1]]
    dirs = vec.unit(rng.uniform(-1, 1, (count, 3)) - origins * 0.3)
    return origins, dirs


def test_closest_hits_and_surfaces():
    packed = traced_scene(CAMERAS[0])
    origins, dirs = some_rays(np.random.default_rng(10), 64)
    compiled, uncompiled = trace.Geometry(packed), pure.trace.Geometry(packed)
    hits = compiled.closest_hit(origins, dirs), uncompiled.closest_hit(origins, dirs)
    for a, b in zip(*hits):
        same(a, b)
    kinds = hits[0].prim - len(packed.triangles)
    assert (hits[0].prim < 0).any() and (kinds < 0).any() and (kinds >= 0).any()
    found = np.flatnonzero(hits[0].prim >= 0)
    rays = origins[found], dirs[found]
    surfaces = compiled.surfaces(*rays, hits[0].take(found)), uncompiled.surfaces(*rays, hits[1].take(found))
    for a, b in zip(*surfaces):
        same(a, b)
    vis = [geometry.visibility(s.points, s.normals, s.geometric, packed.lights)
           for geometry, s in zip((compiled, uncompiled), surfaces)]
    same(*vis)
    assert 0 < vis[0].mean() < 1


def test_trace_image():
    packed = traced_scene(CAMERAS[0])
    kwargs = dict(samples=2, max_depth=3, background=(0.1, 0.2, 0.3), aovs=True, quiet=True, derivs=True)
    compiled = trace.trace_image(packed, 10, 8, **kwargs)
    uncompiled = pure.trace.trace_image(packed, 10, 8, **kwargs)
    assert compiled.derivs is not None and np.abs(compiled.derivs).max() > 0
    for a, b in zip(compiled, uncompiled):
        same(a, b)
