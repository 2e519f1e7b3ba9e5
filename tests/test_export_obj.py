"""The OBJ/MTL export and import: a round trip gives back the triangles and every material value
MTL holds; each illum model maps as documented; a Ka that is no multiple of Kd is a warning line;
the Phong-to-Blinn exponent's predicted error is what the renderer shows."""

import dataclasses
import warnings

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shadelab
from shadelab.convention import obj
from shadelab.convention.terms import APPROXIMATE, EXACT
from shadelab import packed as pk
from shadelab.packed import pack

from conftest import run


def blinn_scene():
    red = shadelab.Material(color=[0.9, 0.3, 0.2], specular_color=[1.0, 0.9, 0.8], ki=0.1, ka=0.25, kd=0.6, ks=0.4,
                            n=35, specular="blinn", ior=1.33)
    grey = shadelab.Material(color=[0.5, 0.6, 0.7], ka=0.2, kd=0.8, ks=0.0, n=1, specular="blinn")
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=48, height=32),
        lights=[shadelab.PointLight(position=[2, 3, 4])], materials={"red": red, "grey": grey},
        objects=[shadelab.Sphere(center=[-0.6, 0, 0], radius=0.5, subdivisions=2, material="red"),
                 shadelab.Box(center=[0.7, 0, 0], size=[0.6, 0.8, 0.5], rotate=[10, 30, 0], material="grey")])


def held(row):
    """What MTL holds of a material row: Ka = ka Od, Kd = kd Od, Ks = ks Os, Ke = ki Od, Ns, the
    Blinn model, Ni (Od and kd are a product there: Od comes back scaled to a largest channel of 1)."""
    od, os_ = row[pk.OD:pk.OD + 3], row[pk.OS:pk.OS + 3]
    return np.r_[row[pk.KA] * od, row[pk.KD] * od, row[pk.KS] * os_, row[pk.KI] * od, row[[pk.N_EXP, pk.MODEL, pk.IOR]]]


def test_round_trip_gives_back_the_triangles_and_the_materials(tmp_path):
    scene = blinn_scene()
    written = shadelab.export(scene, tmp_path / "scene.obj")
    assert [p.name for p in written.files] == ["scene.obj", "scene.mtl"]
    assert {t.status for t in written.terms if t.part.startswith("material")} == {EXACT}
    back = dataclasses.replace(scene, materials={}, objects=[shadelab.MeshObject(path=str(tmp_path / "scene.obj"))])
    before, after = pack(scene, "raster"), pack(back, "raster")
    assert len(after.triangles) == len(before.triangles)
    for name, row in before.material_rows.items():
        mine = before.material_ids == row
        (theirs,) = {m for m in np.unique(after.material_ids)
                     if np.allclose(held(after.materials[m]), held(before.materials[row]), atol=1e-9)}
        assert np.count_nonzero(after.material_ids == theirs) == np.count_nonzero(mine), name
        for packed, faces in ((before, mine), (after, after.material_ids == theirs)):
            corners = np.round(packed.triangles[faces].reshape(-1, 9), 7)
            order = np.lexsort(corners.T)
            packed_faces = corners[order], np.round(packed.vertex_normals[faces].reshape(-1, 9)[order], 7)
            if packed is before:
                expected = packed_faces
        assert_allclose(packed_faces[0], expected[0], atol=2e-7, err_msg=name)
        assert_allclose(packed_faces[1], expected[1], atol=2e-7, err_msg=name)


def test_phong_exponent_becomes_four_times_the_blinn_exponent_and_its_error_is_what_renders(tmp_path):
    phong = shadelab.Material(color=[0.8, 0.8, 0.8], ka=0.1, kd=0.5, ks=0.6, n=20)
    scene = shadelab.Scene(render=shadelab.RenderSettings(width=160, height=160, shading="phong"),
                           camera=shadelab.Camera(position=[0, 0, 6], fov=25),
                           lights=[shadelab.PointLight(position=[3, 3, 5])], materials={"m": phong},
                           objects=[shadelab.Sphere(radius=1.0, subdivisions=5, material="m")])
    written = shadelab.export(scene, tmp_path / "ball.obj")
    (term,) = [t for t in written.terms if t.term == "n"]
    assert term.status == APPROXIMATE and term.error > 1
    assert "Ns 80\n" in (tmp_path / "ball.mtl").read_text()
    back = dataclasses.replace(scene, materials={}, objects=[shadelab.MeshObject(path=str(tmp_path / "ball.obj"))])
    difference = 255 * np.abs(np.clip(shadelab.render(back, progress=False), 0, 1)
                              - np.clip(shadelab.render(scene, progress=False), 0, 1))
    # the pixels sample the sphere more coarsely than the prediction's lattice of 16384 points
    assert term.error - 1.5 <= difference.max() <= term.error + 0.5


ILLUM = {  # illum: (ki, ka, kd, ks, kr, kt)
    0: (1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    1: (0.0, 0.2, 0.5, 0.0, 0.0, 0.0),
    2: (0.0, 0.2, 0.5, 0.4, 0.0, 0.0),
    3: (0.0, 0.2, 0.5, 0.4, 0.4, 0.0),
    4: (0.0, 0.2, 0.5, 0.4, 0.4, 0.25),
    5: (0.0, 0.2, 0.5, 0.4, 0.4, 0.0),
    6: (0.0, 0.2, 0.5, 0.4, 0.4, 0.25),
    7: (0.0, 0.2, 0.5, 0.4, 0.4, 0.25),
    8: (0.0, 0.2, 0.5, 0.4, 0.4, 0.0),
    9: (0.0, 0.2, 0.5, 0.4, 0.4, 0.25),
    10: (0.0, 0.2, 0.5, 0.4, 0.0, 0.0),
}


@pytest.mark.parametrize("illum", ILLUM)
def test_each_illumination_model_maps_as_documented(illum):
    od = np.array([1.0, 0.5, 0.25])
    m = shadelab.Material.from_mtl(0.2 * od, 0.5 * od, [0.4, 0.4, 0.4], 30, illum=illum, ni=1.4, dissolve=0.75)
    assert (m.ki, m.ka, m.kd, m.ks, m.kr, m.kt) == pytest.approx(ILLUM[illum])
    assert_allclose(m.color, od)
    assert m.specular == "blinn" and m.n == 30 and m.ior == 1.4


def test_dissolve_is_limited_by_the_reflection():
    m = shadelab.Material.from_mtl([0, 0, 0], [0.5, 0.5, 0.5], [0.8, 0.8, 0.8], 10, illum=6, dissolve=0.0)
    assert (m.kr, m.kt) == pytest.approx((0.8, 0.2))


def test_ka_that_is_not_a_multiple_of_kd_is_a_warning_line(capsys, tmp_path):
    (tmp_path / "a.mtl").write_text("newmtl odd\nKa 0.1 0.2 0.3\nKd 0.5 0.5 0.5\nKs 0 0 0\nNs 1\nillum 1\n")
    (tmp_path / "a.obj").write_text("mtllib a.mtl\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nusemtl odd\nf 1 2 3\n")
    (tmp_path / "s.toml").write_text('[[objects]]\ntype = "mesh"\npath = "a.obj"\n')
    status, out, err = run(capsys, "export", tmp_path / "s.toml", "-o", tmp_path / "out.obj")
    assert status == 0
    assert err == (f'shadelab: warning: mesh file "{tmp_path / "a.obj"}", material "odd": Ka [0.1, 0.2, 0.3] is not '
                   "a multiple of Kd [0.5, 0.5, 0.5]; taken as 0.3 times Od = Kd / 0.5 = [0.3, 0.3, 0.3]\n")


def test_ka_that_is_a_multiple_of_kd_is_silent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = shadelab.Material.from_mtl([0.1, 0.05, 0.0], [0.8, 0.4, 0.0], [0, 0, 0], 1)
    assert m.ka == pytest.approx(0.1) and m.kd == pytest.approx(0.8)


def test_obj_holds_no_lights_and_says_so():
    _, terms = obj.convert(blinn_scene(), "x.obj")
    assert [t.status for t in terms if t.part.startswith("lights")] == ["dropped"]


def test_an_obj_file_is_a_scene_to_export(capsys, tmp_path):
    (tmp_path / "a.mtl").write_text("newmtl odd\nKa 0.1 0.2 0.3\nKd 0.5 0.5 0.5\nKs 0.4 0.4 0.4\nNs 30\nillum 3\n")
    (tmp_path / "a.obj").write_text("mtllib a.mtl\nv -1 -1 0\nv 1 -1 0\nv 0 1 0\nusemtl odd\nf 1 2 3\n")
    status, out, err = run(capsys, "export", tmp_path / "a.obj", "-o", tmp_path / "out.pov", "--explain")
    assert status == 0 and "kr: reflection { kr }" in out
    assert err == (f'shadelab: warning: mesh file "{tmp_path / "a.obj"}", material "odd": Ka [0.1, 0.2, 0.3] is not '
                   "a multiple of Kd [0.5, 0.5, 0.5]; taken as 0.3 times Od = Kd / 0.5 = [0.3, 0.3, 0.3]\n")
    pov = (tmp_path / "out.pov").read_text()
    # illum 3: Blinn's highlight (N.H)^Ns and a mirror of kr = Ks
    assert "diffuse 0.5 specular 0.4 roughness 0.03333333333 reflection { 0.4 }" in pov


def test_a_missing_obj_file_is_one_line(capsys, tmp_path):
    status, out, err = run(capsys, "export", tmp_path / "none.obj", "-o", tmp_path / "out.pov")
    assert (status, out) == (2, "")
    assert err.count("\n") == 1 and err.startswith(f"shadelab: {tmp_path / 'none.obj'}: ")
