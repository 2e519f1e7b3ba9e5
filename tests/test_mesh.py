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


# --- hostile mesh files and arrays: each a one-line SceneError naming the field --------------

def _ply(vertices, faces):
    header = (f"ply\nformat ascii 1.0\nelement vertex {len(vertices)}\nproperty float x\nproperty float y\n"
              f"property float z\nelement face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    return header + "".join(f"{x} {y} {z}\n" for x, y, z in vertices) + "".join(
        f"3 {a} {b} {c}\n" for a, b, c in faces)


TRIANGLE = [(0, 0, 0), (1, 0, 0), (0, 1, 0)]
BAD_FILES = [
    ("ply", _ply(TRIANGLE, [(0, 1, 7)]), "face 0 indexes vertex 7, but there are 3 vertices (0 to 2)"),
    ("ply", _ply(TRIANGLE, [(0, 1, 2), (0, 1, -5)]), "face 1 indexes vertex -5, but there are 3 vertices (0 to 2)"),
    ("ply", _ply(TRIANGLE, [(0, 1, 2 ** 31 - 1)]),
     "face 0 indexes vertex 2147483647, but there are 3 vertices (0 to 2)"),
    ("ply", _ply([(0, 0, 0), (1, "nan", 0), (0, 1, 0)], [(0, 1, 2)]), "vertex 1 is not finite: [1, nan, 0]"),
    ("ply", _ply([(0, 0, 0), (1, 0, "-inf"), (0, 1, 0)], [(0, 1, 2)]), "vertex 1 is not finite: [1, 0, -inf]"),
    ("ply", _ply([(0, 0, 0), (1, 0, 1e20), (0, 1, 0)], [(0, 1, 2)]),
     "vertex 1 has a coordinate larger than 1e+09 in size: [1, 0, 1e+20]"),
    ("ply", _ply([], []), "holds no triangles"),
    ("obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "vertex 1 is not finite: [1, nan, 0]"),
    ("stl", ("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 inf 0\nvertex 0 1 0\nendloop\n"
             "endfacet\nendsolid x\n"), "vertex 1 is not finite: [1, inf, 0]"),
    ("stl", "", "holds no triangles"),
]


@pytest.mark.parametrize("suffix, text, reason", BAD_FILES)
def test_a_bad_mesh_file_is_refused_before_trimesh_or_packing_reads_its_faces(tmp_path, suffix, text, reason):
    path = tmp_path / f"bad.{suffix}"
    path.write_text(text)
    with pytest.raises(shadelab.SceneError) as error:
        load_mesh(path)
    joiner = ": " if reason[0] != "h" else " "
    assert str(error.value) == f'path: mesh file "{path}"{joiner}{reason}'


def test_a_bad_mesh_is_named_by_the_object_of_the_scene_file(tmp_path):
    (tmp_path / "bad.ply").write_text(_ply(TRIANGLE, [(0, 1, 7)]))
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.parse_scene('[[objects]]\ntype = "sphere"\n[[objects]]\ntype = "mesh"\npath = "bad.ply"',
                             source="scene.toml", base=tmp_path)
    assert str(error.value) == (f'scene.toml: objects[1].path: mesh file "{tmp_path / "bad.ply"}": '
                                "face 0 indexes vertex 7, but there are 3 vertices (0 to 2)")


@pytest.mark.parametrize("suffix", ["ply", "glb", "stl", "obj"])
def test_a_truncated_mesh_file_is_refused_in_one_line(tmp_path, suffix):
    data = trimesh.creation.icosphere(subdivisions=1).export(file_type=suffix)
    data = data if isinstance(data, bytes) else data.encode()
    path = tmp_path / f"cut.{suffix}"
    for end in range(0, len(data), max(1, len(data) // 23)):
        path.write_bytes(data[:end])
        try:
            mesh = load_mesh(path)
        except shadelab.SceneError as error:
            assert str(error).isprintable() and error.field == "path"
        else:   # what was left is whole triangles
            assert mesh.faces.max() < len(mesh.vertices) and np.all(np.isfinite(mesh.vertices))


def test_a_gltf_face_beyond_its_vertices_is_refused(tmp_path):
    path = tmp_path / "bad.glb"
    path.write_bytes(trimesh.Trimesh(np.array(TRIANGLE, float), np.array([[0, 1, 7]]), process=False).export(
        file_type="glb"))
    with pytest.raises(shadelab.SceneError, match=r": face 0 indexes vertex 7, but there are 3 vertices \(0 to 2\)$"):
        load_mesh(path)


@pytest.mark.parametrize("vertices, faces, reason", [
    (TRIANGLE, [[0, 1, 3]], "face 0 indexes vertex 3, but there are 3 vertices (0 to 2)"),
    (np.zeros((0, 3)), [[0, 1, 2]], "face 0 indexes vertex 0, but there are no vertices"),
    (TRIANGLE, [[0, 1]], "expected faces of shape (F, 3) of vertex indices, got (1, 2) of int64"),
    (TRIANGLE, [[0, 1, 2.5]], "expected faces of shape (F, 3) of vertex indices, got (1, 3) of float64"),
    ([(0, 0), (1, 0)], [[0, 1, 1]], "expected vertices of shape (V, 3), got (2, 2)"),
    ([(0, 0, 0), (1, 0)], [[0, 1, 1]], "expected arrays of numbers"),
])
def test_mesh_arrays_are_checked_before_normals_or_packing(vertices, faces, reason):
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.MeshObject.from_arrays(vertices, faces)
    assert str(error.value).startswith(f"mesh: {reason}")


def test_a_given_mesh_is_checked_too():
    mesh = shadelab.Mesh(np.array(TRIANGLE, float), np.array([[0, 1, 2 ** 31 - 1]]), np.zeros((3, 3)))
    with pytest.raises(shadelab.SceneError, match=r"^mesh: face 0 indexes vertex 2147483647, but there are 3"):
        shadelab.MeshObject(mesh=mesh)


def _binary_stl(count, triangles):
    """A binary STL whose header counts ``count`` triangles and which holds ``triangles``."""
    return b"\0" * 80 + count.to_bytes(4, "little") + b"\0" * (50 * triangles)


@pytest.mark.parametrize("data, reason", [
    (_binary_stl(2 ** 32 - 1, 1), "is not a whole binary STL: its header counts 4,294,967,295 triangles, "
                                  "214,748,364,834 bytes, but it has 134"),
    (_binary_stl(3, 2), "is not a whole binary STL: its header counts 3 triangles, 234 bytes, but it has 184"),
    (_binary_stl(1, 1)[:40], "is not an STL: 40 bytes, shorter than a binary STL's 84-byte header, and not text"),
])
def test_an_stl_with_a_huge_or_truncated_triangle_count_is_named(tmp_path, data, reason):
    path = tmp_path / "cut.stl"
    path.write_bytes(data)
    with pytest.raises(shadelab.SceneError) as error:
        load_mesh(path)
    assert str(error.value) == f'path: mesh file "{path}" {reason}'


def test_an_stl_whose_header_starts_with_solid_is_read_as_binary(tmp_path):
    data = trimesh.creation.box().export(file_type="stl")
    path = tmp_path / "box.stl"
    path.write_bytes(b"solid made by a tool".ljust(80, b" ") + data[80:])
    assert len(load_mesh(path).faces) == 12
