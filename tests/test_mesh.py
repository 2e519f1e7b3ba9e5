"""Meshes: primitives wind outwards, normals, and mesh files through trimesh."""

import numpy as np
import pytest
import trimesh
from numpy.testing import assert_allclose

import shadelab
from shadelab.scene.mesh import load_mesh, vertex_normals

PRIMITIVES = [
    shadelab.Sphere(radius=0.7, subdivisions=2),
    shadelab.Box(size=[1, 2, 3]),
    shadelab.Cylinder(radius=0.5, height=2, segments=32),
    shadelab.Torus(major_radius=1, minor_radius=0.3, segments=32, tube_segments=16),
]


@pytest.mark.parametrize("primitive", PRIMITIVES, ids=lambda p: type(p).__name__)
def test_closed_primitives_wind_outwards_with_outward_normals(primitive):
    mesh = primitive.tessellate()
    solid = trimesh.Trimesh(mesh.vertices, mesh.faces, process=True)
    assert solid.is_watertight and solid.volume > 0
    corners = mesh.vertices[mesh.faces]
    face_normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    assert np.all(np.einsum("ij,ij->i", face_normal, mesh.normals[mesh.faces[:, 0]]) > 0)


def test_primitive_volumes():
    assert trimesh.Trimesh(*_arrays(shadelab.Box(size=[1, 2, 3]))).volume == pytest.approx(6)
    cylinder = trimesh.Trimesh(*_arrays(shadelab.Cylinder(radius=0.5, height=2, segments=512)))
    assert cylinder.volume == pytest.approx(np.pi * 0.25 * 2, rel=1e-3)
    torus = trimesh.Trimesh(*_arrays(shadelab.Torus(major_radius=1, minor_radius=0.25, segments=256, tube_segments=128)))
    assert torus.volume == pytest.approx(2 * np.pi ** 2 * 1 * 0.25 ** 2, rel=1e-3)


def _arrays(primitive):
    mesh = primitive.tessellate()
    return mesh.vertices, mesh.faces


def test_sphere_vertices_lie_on_the_exact_sphere_with_radial_normals():
    sphere = shadelab.Sphere(center=[1, 2, 3], radius=0.5, subdivisions=3)
    mesh = sphere.tessellate()
    assert len(mesh.faces) == 20 * 4 ** 3
    assert_allclose(np.linalg.norm(mesh.vertices - [1, 2, 3], axis=1), 0.5)
    assert_allclose(mesh.normals, (mesh.vertices - [1, 2, 3]) / 0.5, atol=1e-12)


def test_transform_scales_rotates_then_translates_and_keeps_normals_normal():
    box = shadelab.Box(size=[1, 1, 1], scale=[2, 1, 1], rotate=[0, 90, 0], translate=[0, 5, 0])
    mesh = box.world_mesh()
    # x scaled by 2, then turned 90 degrees about y: the long side lies along z
    extent = mesh.vertices.max(axis=0) - mesh.vertices.min(axis=0)
    assert_allclose(extent, [1, 1, 2], atol=1e-12)
    assert_allclose(mesh.vertices.mean(axis=0), [0, 5, 0], atol=1e-12)
    assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1)


def test_area_weighted_vertex_normals():
    # a vertex shared by a big triangle facing +z and a small one facing +x
    vertices = np.array([[0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 0, -1], [0, 1, 0.0]])
    faces = np.array([[0, 1, 2], [0, 3, 4]])
    normal = vertex_normals(vertices, faces)[0]
    expected = np.array([0, 0, 16.0]) + np.array([1.0, 0, 0])    # twice each face's area
    assert_allclose(normal, expected / np.linalg.norm(expected))


def test_obj_with_mtl_keeps_file_normals_and_maps_materials(tmp_path):
    (tmp_path / "a.mtl").write_text("newmtl red\nKa 0.1 0 0\nKd 0.8 0 0\nKs 0.5 0.5 0.5\nNs 30\nillum 2\n")
    (tmp_path / "a.obj").write_text(
        "mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0.6 0.8\nvn 0.6 0 0.8\nusemtl red\nf 1//1 2//2 3//3\n")
    mesh = load_mesh(tmp_path / "a.obj")
    assert_allclose(sorted(map(tuple, mesh.normals)), sorted([(0, 0, 1), (0, 0.6, 0.8), (0.6, 0, 0.8)]))
    material = mesh.materials[mesh.face_groups[0]]
    assert_allclose(material.kd * material.color, [0.8, 0, 0])
    assert_allclose(material.ka * material.color, [0.1, 0, 0])
    assert_allclose(material.ks * material.specular_color, [0.5, 0.5, 0.5])
    assert material.n == 30
    assert not mesh.closed


def test_mesh_file_materials_are_used_where_the_object_names_none(tmp_path):
    (tmp_path / "a.mtl").write_text("newmtl green\nKa 0 0 0\nKd 0 0.5 0\nKs 0 0 0\nNs 1\n")
    (tmp_path / "a.obj").write_text("mtllib a.mtl\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nusemtl green\nf 1 2 3\n")
    scene = shadelab.Scene(render=shadelab.RenderSettings(width=16, height=16),
                           camera=shadelab.Camera(position=[0, 0, 3]),
                           lights=[shadelab.DirectionalLight(direction=[0, 0, -1])],
                           objects=[shadelab.MeshObject(path=str(tmp_path / "a.obj"))])
    image = shadelab.render(scene)
    assert_allclose(image[8, 8], [0, 0.5, 0], atol=1e-6)


@pytest.mark.parametrize("suffix", ["stl", "ply", "glb"])
def test_other_mesh_formats_load_with_area_weighted_normals(tmp_path, suffix):
    source = trimesh.creation.icosphere(subdivisions=2)
    path = tmp_path / f"ball.{suffix}"
    source.export(path)
    mesh = load_mesh(path)
    assert len(mesh.faces) == len(source.faces)
    assert mesh.closed
    # merged vertices: the normals are smooth, close to radial on a sphere
    radial = mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    assert np.all(np.einsum("ij,ij->i", radial, mesh.normals) > 0.99)


def test_unreadable_mesh_file(tmp_path):
    path = tmp_path / "bad.obj"
    path.write_text("this is not an obj file\n")
    with pytest.raises(shadelab.SceneError) as error:
        load_mesh(path)
    assert str(error.value) == f'path: mesh file "{path}" holds no triangles'
