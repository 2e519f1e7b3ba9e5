"""The ray queries from compiled code (trace/embree, trace/queries) against Embree through
embreex's own Python API, and what a closed surface promises: no ray through it."""

import numpy as np
import trimesh
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

import shadelab
from shadelab import vec
from shadelab.trace import Geometry
from shadelab.trace.embree import Triangles, library_path


def mesh_packing(mesh):
    """A packing of trimesh ``mesh`` for the tracers, its faces as the scene's triangles."""
    obj = shadelab.MeshObject.from_arrays(mesh.vertices, mesh.faces, closed=True)
    return shadelab.pack(shadelab.Scene(objects=[obj]), renderer="raytrace")


def meshes():
    """Closed meshes of the kinds scenes hold: a sphere, a torus, a box, a cylinder, together."""
    parts = [trimesh.creation.icosphere(3, radius=0.8),
             trimesh.creation.torus(1.2, 0.3).apply_translation([0, 0, 0.2]),
             trimesh.creation.box([0.6, 0.4, 0.5]).apply_translation([1.4, 0.2, -0.3]),
             trimesh.creation.cylinder(0.3, 1.0).apply_translation([-1.4, 0, 0])]
    return trimesh.util.concatenate(parts)


def embreex_hits(vertices, faces, origins, dirs):
    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, vertices.astype(np.float32), faces.astype(np.int32))
    return scene.run(origins.astype(np.float32), dirs.astype(np.float32), output=1)


def random_rays(seed, count, spread):
    """The meshes' packing, rays from around them (towards points within ``spread``), and
    embreex's hits of those rays."""
    mesh = meshes()
    rng = np.random.default_rng(seed)
    origins = rng.uniform(-3, 3, (count, 3))
    dirs = vec.unit(rng.uniform(-spread, spread, (count, 3)) - origins)
    return mesh_packing(mesh), origins, dirs, embreex_hits(mesh.vertices, mesh.faces, origins, dirs)


def test_the_library_is_the_one_the_embreex_wheel_ships():
    assert "embree4" in library_path().name and library_path().is_file()


def test_closest_hits_are_embreex_hits_on_random_rays():
    packed, origins, dirs, found = random_rays(4, 20000, 2.5)
    hit = Geometry(packed).closest_hit(origins, dirs)
    reference_prim = np.where(found["geomID"] >= 0, found["primID"], -1)
    assert 0.2 < np.mean(reference_prim >= 0) < 0.9
    same = hit.prim == reference_prim
    # where two triangles meet the ray at the same t (an edge), either is the hit
    tie = ~same & (hit.prim >= 0) & (reference_prim >= 0) & np.isclose(hit.t, found["tfar"], rtol=1e-6)
    assert np.all(same | tie) and tie.sum() < 5
    both = reference_prim >= 0
    np.testing.assert_allclose(hit.t[both], found["tfar"][both], rtol=1e-6)
    np.testing.assert_allclose(hit.b1[same & both], found["u"][same & both], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(hit.b2[same & both], found["v"][same & both], rtol=1e-6, atol=1e-6)
    assert np.all(np.isinf(hit.t[~both]))


def test_any_hit_is_embreex_any_hit_within_a_distance():
    packed, origins, dirs, found = random_rays(5, 5000, 1.0)
    t_max = np.random.default_rng(6).uniform(0.1, 6, 5000)
    blocked = Geometry(packed).blocked(origins, dirs, t_max)
    # away from the segment's end, where float32 t and float64 t_max may disagree
    clear = np.abs(found["tfar"] - t_max) > 1e-5 * t_max
    expected = (found["geomID"] >= 0) & (found["tfar"] < t_max)
    assert 0.2 < expected.mean() < 0.8
    assert np.array_equal(blocked[clear], expected[clear])


def test_rays_at_shared_edges_and_vertices_of_a_closed_mesh_never_pass_through():
    mesh = trimesh.creation.icosphere(3, radius=1.0)
    geometry = Geometry(mesh_packing(mesh))
    edges = mesh.edges_unique
    targets = np.concatenate([mesh.vertices, mesh.vertices[edges].mean(axis=1)])
    for centre in ([0, 0, 0], [0.31, -0.17, 0.05]):
        # from inside out, and from outside in, aimed exactly at every vertex and edge midpoint
        inside = np.broadcast_to(np.array(centre, float), targets.shape)
        outside = targets * 3.0
        for origins in (inside, outside):
            dirs = vec.unit(targets - origins)
            hit = geometry.closest_hit(np.ascontiguousarray(origins), dirs)
            assert np.all(hit.prim >= 0), "a ray passed between the triangles at an edge or a vertex"
            far = np.full(len(targets), 10.0)
            assert np.all(geometry.blocked(np.ascontiguousarray(origins), dirs, far))


def test_a_geometry_keeps_one_engine_scene_for_other_materials():
    packed = mesh_packing(trimesh.creation.icosphere(2))
    assert Triangles(packed.triangles).address != 0
    assert Triangles(np.zeros((0, 3, 3))).address == 0
    geometry = Geometry(packed)
    assert geometry.with_materials(packed).engine is geometry.engine
