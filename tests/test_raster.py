"""The scan-line rasterizer: coverage, the z-buffer, clipping and perspective-correct attributes."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import shadelab
from shadelab.model import surface_arrays
from shadelab.raster import rasterize

from conftest import mesh_scene, ortho_camera
from pure import load_pure


def _grid(n, jitter, rng):
    """An n x n grid of squares over [-1, 1]^2, two triangles each, interior vertices jittered."""
    coords = np.linspace(-1, 1, n + 1)
    gx, gy = np.meshgrid(coords, coords)
    inner = (np.abs(gx) < 1) & (np.abs(gy) < 1)
    gx = gx + inner * rng.uniform(-jitter, jitter, gx.shape)
    gy = gy + inner * rng.uniform(-jitter, jitter, gy.shape)
    vertices = np.c_[gx.ravel(), gy.ravel(), np.zeros(gx.size)]
    index = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = index[:-1, :-1], index[:-1, 1:], index[1:, 1:], index[1:, :-1]
    faces = np.concatenate([np.c_[a.ravel(), b.ravel(), c.ravel()], np.c_[a.ravel(), c.ravel(), d.ravel()]])
    return vertices, faces


def _coverage_count(vertices, faces, camera, width, height):
    """How many triangles cover each pixel, rasterizing them one at a time."""
    count = np.zeros((height, width), int)
    for face in faces:
        scene = mesh_scene(vertices, face[None], camera=camera, width=width, height=height)
        count += rasterize(shadelab.pack(scene), width, height).ids >= 0
    return count


@pytest.mark.parametrize("camera", [
    ortho_camera(2.0),                                                  # vertices on pixel edges: ties
    shadelab.Camera(position=[0.3, -0.2, 3], look_at=[0.1, 0.05, 0], up=[0.2, 1, 0], fov=45),
])
def test_shared_edges_cover_every_pixel_exactly_once(camera):
    rng = np.random.default_rng(7)
    vertices, faces = _grid(4, 0.15 if not camera.orthographic else 0.0, rng)
    if camera.orthographic:
        vertices[:, :2] = np.round((vertices[:, :2] + 1) * 12) / 12 - 1   # on a lattice of pixel corners/centres
    count = _coverage_count(vertices, faces, camera, 48, 48)
    assert count.max() == 1
    inside = count == 1
    # inside the square's outline every pixel is drawn: the union equals the whole-square coverage
    square = mesh_scene(np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0.0]]), np.array([[0, 1, 2], [0, 2, 3]]),
                        camera=camera, width=48, height=48)
    outline = rasterize(shadelab.pack(square), 48, 48).ids >= 0
    assert_array_equal(inside, outline)
    assert inside.sum() > 500


def test_pixel_centres_on_an_edge_are_drawn_once_by_the_top_left_rule():
    camera = ortho_camera(2.0)
    # two triangles sharing the diagonal of a square whose corners are pixel centres
    vertices = np.array([[-0.5, -0.5, 0], [0.5, -0.5, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0]]) + [1 / 32, 1 / 32, 0]
    count = _coverage_count(vertices, np.array([[0, 1, 2], [0, 2, 3]]), camera, 32, 32)
    assert count.max() == 1
    assert count.sum() == 16 * 16


def test_z_order_does_not_depend_on_draw_order():
    near = np.array([[-1, -1, 0.5], [1, -1, 0.5], [0, 1, 0.5]])
    far = np.array([[-1, 1, -0.5], [1, 1, -0.5], [0, -1, -0.5]])
    camera = shadelab.Camera(position=[0, 0, 4], fov=50)
    results = []
    for order in ((near, far), (far, near)):
        vertices = np.concatenate(order)
        scene = mesh_scene(vertices, np.array([[0, 1, 2], [3, 4, 5]]), camera=camera, width=40, height=40)
        buffer = rasterize(shadelab.pack(scene), 40, 40)
        packed = shadelab.pack(scene)
        z = np.where(buffer.ids >= 0, packed.triangles[buffer.ids, 0, 2], np.nan)
        results.append(z)
    assert_array_equal(results[0], results[1])
    both = (results[0] == 0.5)
    assert both.sum() > 100 and (results[0] == -0.5).sum() > 50


def test_triangles_crossing_the_near_plane_are_clipped_not_dropped():
    camera = shadelab.Camera(position=[0, 1, 0], look_at=[0, 1, -1], fov=60, near=0.1)
    floor = np.array([[-50, 0, 10], [50, 0, 10], [50, 0, -50], [-50, 0, -50.0]])
    scene = mesh_scene(floor, np.array([[0, 1, 2], [0, 2, 3]]), camera=camera, width=64, height=64)
    ids = rasterize(shadelab.pack(scene), 64, 64).ids
    # every row below the horizon (the far edge at z = -50 lies just below the centre) is covered
    pixels, _ = camera.project(np.array([[0, 0, -50.0]]), 64, 64)
    far_row = int(np.ceil(pixels[0, 1] - 0.5))
    assert np.all(ids[far_row + 1:] >= 0)
    assert np.all(ids[:far_row - 1] < 0)


def test_the_near_clip_keeps_inside_corners_and_cuts_crossing_edges_from_their_inside_corner():
    """``clip_vertex``, the near clip of the rasterizer and of the hemicube's faces (run as its
    source): vertex k of the clipped polygon as corner a, or (a, b, s) = (1 - s) a + s b with
    s = d_a / (d_a - d_b) from the edge's inside corner a."""
    clip_vertex = load_pure().raster.fill.clip_vertex
    assert [clip_vertex(1.0, 2.0, 0.0, k) for k in range(3)] == [(0, -1, 0.0), (1, -1, 0.0), (2, -1, 0.0)]
    # one corner outside: a quadrilateral, its two new vertices on the edges 0-1 and 1-2
    assert [clip_vertex(1.0, -3.0, 2.0, k) for k in range(4)] == [(0, -1, 0.0), (0, 1, 0.25), (2, 1, 0.4),
                                                                  (2, -1, 0.0)]
    # two outside: a triangle, corner 2 and the crossings of its edges to 1 and 0
    assert [clip_vertex(-1.0, -1.0, 3.0, k) for k in range(3)] == [(2, 1, 0.75), (2, -1, 0.0), (2, 0, 0.75)]
    # a neighbour walking the shared edge the other way cuts it at the same s, bit for bit
    inside, outside = 0.1, -0.7
    assert clip_vertex(inside, outside, 1.0, 1)[2] == clip_vertex(outside, inside, -1.0, 0)[2]
    assert clip_vertex(outside, inside, -1.0, 0)[:2] == (1, 0)


def test_interpolation_is_perspective_correct():
    camera = shadelab.Camera(position=[0.5, 1.5, 3], look_at=[0, 0, 0], fov=50)
    # a slanted quad; its points must lie on the camera ray through each pixel centre
    vertices = np.array([[-2, -0.5, 1], [2, -0.5, 1], [2, 0.5, -3], [-2, 0.5, -3.0]])
    scene = mesh_scene(vertices, np.array([[0, 1, 2], [0, 2, 3]]), camera=camera, width=80, height=60)
    packed = shadelab.pack(scene)
    buffer = rasterize(packed, 80, 60)
    hit = buffer.ids >= 0
    assert hit.sum() > 2000
    points, _, _ = surface_arrays(buffer.ids[hit], buffer.b1[hit], buffer.b2[hit], packed)
    origins, directions = camera.rays(80, 60)
    to_point = points - origins[hit]
    off_ray = np.linalg.norm(np.cross(to_point, directions[hit]), axis=1)
    assert off_ray.max() < 1e-9
    # and the barycentric b1 of the first triangle is the exact one of the ray-plane intersection
    first = hit & (buffer.ids == 0)
    tri = packed.triangles[0]
    o, d = origins[first], directions[first]
    normal = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    t = ((tri[0] - o) @ normal) / (d @ normal)
    p = o + t[:, None] * d
    area = np.linalg.norm(normal)
    b1 = np.linalg.norm(np.cross(p - tri[0], tri[2] - tri[0]), axis=1) / area
    assert_allclose(buffer.b1[first], b1, atol=1e-9)


def test_back_faces_of_closed_objects_are_culled():
    camera = shadelab.Camera(position=[0, 0, 0.2], look_at=[0, 0, -1], fov=60)
    inside = shadelab.Scene(render=shadelab.RenderSettings(width=32, height=32), camera=camera, ambient=1,
                            objects=[shadelab.Sphere(radius=2)])
    assert np.all(shadelab.render(inside) == 0)          # the camera inside a closed sphere sees nothing
    behind = shadelab.Scene(render=shadelab.RenderSettings(width=32, height=32), camera=camera, ambient=1,
                            objects=[shadelab.Sphere(center=[0, 0, 5], radius=1)])
    assert np.all(shadelab.render(behind) == 0)          # objects behind the camera are not drawn


def test_open_surfaces_are_lit_from_both_sides():
    material = shadelab.Material(ka=0, kd=1, ks=0)
    for side in (1, -1):
        camera = shadelab.Camera(position=[0, 3 * side, 0.01], look_at=[0, 0, 0])
        light = shadelab.PointLight(position=[0, 2 * side, 0])
        scene = shadelab.Scene(render=shadelab.RenderSettings(width=16, height=16), camera=camera,
                               lights=[light], objects=[shadelab.Plane(size=4, material=material)])
        image = shadelab.render(scene)
        assert image[8, 8, 0] == pytest.approx(1.0, abs=1e-3)


def test_degenerate_and_non_finite_triangles_render_without_crashing():
    vertices = np.array([[0, 0, 0], [1, 1, 0], [2, 2, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0],
                         [np.nan, 0, 0], [1, 0, 0], [0, 1, 0], [-1, -1, 0], [1, -1, 0], [0, 1, 0.0]])
    faces = np.arange(12).reshape(4, 3)
    scene = mesh_scene(vertices, faces, camera=shadelab.Camera(position=[0, 0, 3]), ambient=1)
    image = shadelab.render(scene)
    assert np.isfinite(image).all()
    assert (image[..., 0] > 0).sum() > 50            # the one good triangle is drawn


def test_empty_scene_is_the_background():
    scene = shadelab.Scene(render=shadelab.RenderSettings(width=8, height=4, background=[0.1, 0.2, 0.3]))
    assert_allclose(shadelab.render(scene), np.broadcast_to(np.float32([0.1, 0.2, 0.3]), (4, 8, 3)))


def test_a_kept_visibility_buffer_is_shaded_again_and_a_foreign_one_refused():
    from shadelab.rendering import visibility

    scene = shadelab.Scene(render=shadelab.RenderSettings(width=40, height=30),
                           lights=[shadelab.PointLight(position=[2, 2, 2])], objects=[shadelab.Sphere()])
    packed = shadelab.pack(scene)
    buffer = visibility(packed, 40, 30)
    brighter = packed.with_lights([shadelab.PointLight(position=[2, 2, 2], intensity=2.0)], 0.1)
    expected = shadelab.render(dataclasses.replace(scene, ambient=0.1,
                                                   lights=[shadelab.PointLight(position=[2, 2, 2], intensity=2.0)]))
    assert np.array_equal(shadelab.render(scene, packed=brighter, buffer=buffer), expected)
    with pytest.raises(ValueError, match=r"^buffer: expected the visibility buffer of this packing at 20 x 30"):
        shadelab.render(scene, packed=packed, buffer=buffer, width=20)
    few = shadelab.pack(dataclasses.replace(scene, objects=[shadelab.Sphere(subdivisions=0)]))
    with pytest.raises(ValueError, match=r"got one of 40 x 30 with triangle ids up to \d+"):
        shadelab.render(scene, packed=few, buffer=buffer)
