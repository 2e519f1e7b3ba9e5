"""The lighting model against its closed forms (lecture 9.2 to 9.4)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

import shadelab
from shadelab import packed as pk
from shadelab.model import TERMS, only, shade, term_count, term_slot
from shadelab.raster import rasterize

from conftest import ortho_camera, pixel_centres_world, sphere_scene


def reference(N, L, V, IL, Ia, ki, ka, kd, ks, n, Od, Os, blinn=False):
    """The lecture's equation for one directional light, written out in NumPy."""
    n_dot_l = np.sum(N * L, axis=-1, keepdims=True)
    if blinn:
        H = L + V                       # where L = -V, H has no direction: N.H is taken as 0
        length = np.linalg.norm(H, axis=-1, keepdims=True)
        H = np.divide(H, length, out=np.zeros_like(H), where=length > 0)
        cosine = np.sum(N * H, axis=-1, keepdims=True)
    else:
        R = 2 * n_dot_l * N - L
        cosine = np.sum(R * V, axis=-1, keepdims=True)
    lit = n_dot_l > 0
    specular = np.where(lit, np.maximum(cosine, 0) ** n, 0)
    return ki * Od + Ia * ka * Od + IL * (kd * Od * np.maximum(n_dot_l, 0) + ks * Os * specular)


def test_ambient_alone_is_exactly_ia_ka_od():
    material = shadelab.Material(color=[1.0, 0.5, 0.25], ka=0.4, kd=0.9, ks=0.9)
    for mode in ("flat", "gouraud", "phong"):
        scene = sphere_scene(material, ambient=[0.3, 0.5, 0.7], shading=mode)
        image, aovs = shadelab.render(scene, aovs=True)
        covered = aovs["coverage"] > 0
        assert covered.sum() > 1000
        expected = np.float32(np.array([0.3, 0.5, 0.7]) * 0.4 * np.array([1.0, 0.5, 0.25]))
        assert_array_equal(image[covered], np.broadcast_to(expected, image[covered].shape))
        assert_array_equal(image[~covered], 0)


def test_intrinsic_light_is_ki_od():
    scene = sphere_scene(shadelab.Material(ki=0.7, ka=0, kd=0, ks=0, color=[1, 0.5, 0]))
    image, aovs = shadelab.render(scene, aovs=True)
    covered = aovs["coverage"] > 0
    assert_allclose(image[covered], np.broadcast_to(np.float32([0.7, 0.35, 0]), image[covered].shape), rtol=1e-7)


def _phong_error(subdivisions):
    """Max error of Phong shading on a tessellated sphere against the exact sphere."""
    material = shadelab.Material(ka=0.2, kd=0.6, ks=0.5, n=10)
    L = np.array([1.0, 1.0, 2.0]) / np.linalg.norm([1.0, 1.0, 2.0])
    camera = ortho_camera(2.4)
    scene = sphere_scene(material, [shadelab.DirectionalLight(direction=-L, intensity=0.9)], ambient=0.5,
                         width=96, height=96, subdivisions=subdivisions, camera=camera)
    image = np.asarray(shadelab.render(scene), dtype=np.float64)
    x, y = pixel_centres_world(camera, 96, 96)
    inside = x ** 2 + y ** 2 < 0.9 ** 2
    N = np.stack([x, y, np.sqrt(np.maximum(0, 1 - x ** 2 - y ** 2))], -1)
    expected = reference(N, L, np.array([0, 0, 1.0]), 0.9, 0.5, 0, 0.2, 0.6, 0.5, 10, 1.0, 1.0)
    return np.abs(image - expected)[inside].max()


def test_phong_converges_to_the_exact_sphere():
    errors = [_phong_error(k) for k in (1, 2, 3, 4, 5)]
    assert all(a > b for a, b in zip(errors, errors[1:])), errors
    assert errors[-1] < 0.01


def test_flat_shading_is_constant_over_each_triangle():
    scene = sphere_scene(shadelab.Material(ks=0.8, n=20), [shadelab.PointLight(position=[2, 2, 3])],
                         ambient=0.2, shading="flat", subdivisions=2, width=96, height=96)
    packed = shadelab.pack(scene)
    buffer = rasterize(packed, 96, 96)
    image = np.asarray(shadelab.render(scene, packed=packed)).reshape(-1, 3)
    ids = buffer.ids.ravel()
    for t in np.unique(ids[ids >= 0]):
        values = image[ids == t]
        assert_array_equal(values, np.broadcast_to(values[0], values.shape))


def test_gouraud_at_a_vertex_pixel_equals_the_model_at_that_vertex():
    # a 4x4 grid of vertices on pixel centres of an orthographic 32x32 view, bumpy normals
    camera = ortho_camera(2.0)
    coords = (np.arange(4) * 8 + 4.5) / 32 * 2 - 1    # pixel centres 4.5, 12.5, ...
    gx, gy = np.meshgrid(coords, -coords)
    vertices = np.c_[gx.ravel(), gy.ravel(), np.zeros(16)]
    rng = np.random.default_rng(3)
    normals = shadelab.vec.unit(np.c_[rng.uniform(-0.5, 0.5, (16, 2)), np.ones(16)])
    index = np.arange(16).reshape(4, 4)
    a, b, c, d = index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:]
    faces = np.concatenate([np.c_[a.ravel(), b.ravel(), c.ravel()], np.c_[a.ravel(), c.ravel(), d.ravel()]])
    faces = np.array([f if np.cross(vertices[f[1]] - vertices[f[0]], vertices[f[2]] - vertices[f[0]])[2] > 0
                      else f[::-1] for f in faces])
    material = shadelab.Material(ka=0.1, kd=0.6, ks=0.7, n=15)
    lights = [shadelab.PointLight(position=[0.3, 0.6, 1.5], intensity=[1.0, 0.8, 0.6])]
    from conftest import mesh_scene
    scene = mesh_scene(vertices, faces, normals, camera=camera, lights=lights, material=material, ambient=0.3)
    scene.render.shading = "gouraud"
    image = np.asarray(shadelab.render(scene), dtype=np.float64)
    packed = shadelab.pack(scene)
    # the top-left fill rule leaves out the pixels on the grid's bottom and right edges
    for row, col in [(r, c) for r in range(3) for c in range(3)]:
        v, pixel_row, pixel_col = row * 4 + col, row * 8 + 4, col * 8 + 4
        V = np.array([[0, 0, 1.0]])
        terms, _ = shade(vertices[v][None], normals[v][None], V, [1], packed.materials, packed.ambient,
                         packed.lights, 1)
        assert_allclose(image[pixel_row, pixel_col], terms[0, 0], rtol=1e-6, atol=1e-7)


def test_r_dot_v_peaks_where_the_mirror_direction_meets_the_eye():
    eye, light = np.array([0.0, 2.0, 4.0]), np.array([1.0, 3.0, -2.0])
    # on the plane y = 0 the highlight is where the ray from the eye to the light's mirror
    # image (1, -3, -2) crosses the plane
    mirror = np.array([1.0, -3.0, -2.0])
    s = eye[1] / (eye[1] - mirror[1])
    expected = eye + s * (mirror - eye)
    scene = shadelab.Scene(
        render=shadelab.RenderSettings(width=200, height=150),
        camera=shadelab.Camera(position=eye, look_at=expected, fov=40),
        lights=[shadelab.PointLight(position=light)],
        objects=[shadelab.Plane(size=20, material=shadelab.Material(ka=0, kd=0, ks=1, n=200))])
    _, aovs = shadelab.render(scene, aovs=True)
    row, col = np.unravel_index(np.argmax(aovs["r_dot_v_0"]), aovs["r_dot_v_0"].shape)
    pixels, _ = scene.camera.project(expected[None], 200, 150)
    assert abs(col + 0.5 - pixels[0, 0]) <= 1 and abs(row + 0.5 - pixels[0, 1]) <= 1
    assert aovs["r_dot_v_0"].max() > 0.9999


unit_vectors = st.tuples(*[st.floats(-1, 1)] * 3).filter(lambda v: 0.1 < np.linalg.norm(v)).map(
    lambda v: np.array(v) / np.linalg.norm(v))
coefficients = st.floats(0, 1)


@settings(max_examples=200, deadline=None)
@given(N=unit_vectors, L=unit_vectors, V=unit_vectors, ka=coefficients, kd=coefficients, ks=coefficients,
       n=st.one_of(st.floats(0, 200), st.integers(0, 5000).map(float)), blinn=st.booleans(),
       IL=st.tuples(*[coefficients] * 3),
       Od=st.tuples(*[coefficients] * 3), Os=st.tuples(*[coefficients] * 3))
def test_shade_matches_the_lecture_equation(N, L, V, ka, kd, ks, n, blinn, IL, Od, Os):
    material = shadelab.Material(ka=ka, kd=kd, ks=ks, n=n, color=Od, specular_color=Os,
                                 specular="blinn" if blinn else "phong")
    light = shadelab.DirectionalLight(direction=-L, intensity=IL)
    terms, _ = shade(np.zeros((1, 3)), N[None], V[None], [0], pk.material_row(material)[None], np.full(3, 0.3),
                     pk.light_rows(light), 1)
    expected = reference(N, L, V, np.array(IL), 0.3, 0, ka, kd, ks, n, np.array(Od), np.array(Os), blinn)
    assert_allclose(terms[0, 0], expected, rtol=1e-9, atol=1e-12)


def test_terms_sum_to_the_image_and_per_light_terms_to_the_totals():
    lights = [shadelab.PointLight(position=[2, 2, 3], intensity=[1, 0.5, 0.2]),
              shadelab.SpotLight(position=[-2, 1, 3], direction=[2, -1, -3], cutoff=20, intensity=0.7),
              shadelab.DirectionalLight(direction=[0, -1, -1], intensity=0.3)]
    scene = sphere_scene(shadelab.Material(ki=0.05, ks=0.6), lights, ambient=0.2)
    for mode in ("flat", "gouraud", "phong"):
        image, aovs = shadelab.render(scene, aovs=True, shading=mode)
        assert_allclose(aovs["intrinsic"] + aovs["ambient"] + aovs["diffuse"] + aovs["specular"], image, atol=1e-6)
        assert_allclose(sum(aovs[f"diffuse_{j}"] for j in range(3)), aovs["diffuse"], atol=1e-6)
        assert_allclose(sum(aovs[f"specular_{j}"] for j in range(3)), aovs["specular"], atol=1e-6)
        assert_allclose(image, shadelab.render(scene, shading=mode), rtol=1e-6)


def test_no_specular_where_the_light_is_behind_the_surface():
    # V along the mirror direction of a light below the surface: N.L < 0, so nothing but ambient
    N = np.array([[0, 0, 1.0]])
    L = shadelab.vec.unit(np.array([0.3, 0, -1.0]))
    V = 2 * np.dot(N[0], L) * N - L
    light = shadelab.DirectionalLight(direction=-L, intensity=1)
    material = shadelab.Material(ka=0.1, kd=1, ks=1, n=1)
    terms, _ = shade(np.zeros((1, 3)), N, V, [0], pk.material_row(material)[None], np.ones(3), pk.light_rows(light), 1,
                     split=True)
    assert_allclose(terms[0, 2:], 0)
    assert_allclose(terms[0, 1], 0.1)


def test_light_and_surface_colours_multiply_channel_by_channel():
    N = V = np.array([[0, 0, 1.0]])
    light = shadelab.DirectionalLight(direction=[0, 0, -1], intensity=[1.0, 1.0, 0.0])
    material = shadelab.Material(color=[0.2, 0.4, 1.0], ka=0, kd=1, ks=0)
    terms, _ = shade(np.zeros((1, 3)), N, V, [0], pk.material_row(material)[None], np.zeros(3), pk.light_rows(light), 1)
    assert_allclose(terms[0, 0], [0.2, 0.4, 0.0])


def test_visibility_scales_each_light_row():
    N = V = np.array([[0, 0, 1.0]])
    rows = np.concatenate([pk.light_rows(shadelab.DirectionalLight(direction=[0, 0, -1], intensity=0.5))] * 2)
    rows[1, pk.OWNER] = 1
    material = pk.material_row(shadelab.Material(ka=0, kd=1, ks=0))[None]
    terms, _ = shade(np.zeros((1, 3)), N, V, [0], material, np.zeros(3), rows, 2, vis=[[1.0, 0.25]], split=True)
    assert terms.shape == (1, term_count(2), 3)
    assert_allclose(terms[0, 2], 0.5)
    assert_allclose(terms[0, 4], 0.125)


def test_each_term_alone_is_its_slots_and_its_aov():
    """For each of the model's terms in model.TERMS: the model with only that term's columns
    (``only``) gives exactly the sum of its slots, and render's AOV of that name is that sum."""
    rng = np.random.default_rng(3)
    P = 64
    N = rng.normal(size=(P, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    V = N + 0.5 * rng.normal(size=(P, 3))
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    lights = [shadelab.PointLight(position=[1, 2, 3], intensity=[0.9, 0.7, 0.5]),
              shadelab.DirectionalLight(direction=[0, -1, -1], intensity=0.4)]
    rows = pk.light_table(lights)
    material = pk.material_row(shadelab.Material(color=[0.9, 0.5, 0.2], ki=0.1, ka=0.3, kd=0.6, ks=0.4, n=8))[None]
    Ia = np.array([0.2, 0.3, 0.4])
    points, ids = rng.normal(size=(P, 3)), np.zeros(P, np.int64)
    terms, _ = shade(points, N, V, ids, material, Ia, rows, 2, split=True)
    for term in (t for t in TERMS if t.slot is not None):
        slots = [term_slot(term, j) for j in range(2)] if term.per_light else [term.slot]
        alone, _ = shade(points, N, V, ids, only(material, term.name), Ia, rows, 2)
        assert np.any(terms[:, slots] != 0), term.name
        assert_allclose(alone[:, 0], terms[:, slots].sum(axis=1), rtol=1e-12, atol=0, err_msg=term.name)
    scene = sphere_scene(material=shadelab.Material(ki=0.1, ka=0.3, kd=0.6, ks=0.4), lights=lights, ambient=0.3,
                         width=16, height=12)
    image, aovs = shadelab.render(scene, aovs=True, progress=False)
    total = sum(aovs[term.name] for term in TERMS if term.slot is not None)
    assert_allclose(total, np.asarray(image), rtol=1e-5, atol=1e-6)
