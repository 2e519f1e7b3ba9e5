"""``shadelab export``: the files it writes, what --explain prints, and every bad input as one
line with exit status 2, nothing written."""

import pytest

import shadelab

from conftest import run


@pytest.mark.parametrize("suffix, names", [(".pov", ["out.pov"]), (".xml", ["out.xml"]),
                                           (".obj", ["out.obj", "out.mtl"]), (".html", ["out.html"]),
                                           (".gl.json", ["out.gl.json"]), (".GL.JSON", ["out.GL.JSON"])])
def test_export_writes_the_target_and_prints_its_files(capsys, tmp_path, spheres, suffix, names):
    status, out, err = run(capsys, "export", spheres, "-o", tmp_path / f"out{suffix}")
    assert (status, err) == (0, "")
    assert out.split() == [str(tmp_path / name) for name in names]
    assert all((tmp_path / name).stat().st_size > 0 for name in names)


def test_explain_prints_every_term_with_its_status(capsys, tmp_path, spheres):
    status, out, _ = run(capsys, "export", spheres, "-o", tmp_path / "out.obj", "--explain", "--quiet")
    lines = out.splitlines()
    assert status == 0 and lines[0] == "Wavefront OBJ/MTL: each term of the lecture's model and how it is written"
    terms = shadelab.export(shadelab.load_scene(spheres), tmp_path / "again.obj").terms
    assert lines[1:-1] == ["  " + t.line() for t in terms]
    counts = {s: sum(t.status == s for t in terms) for s in ("exact", "approximate", "dropped")}
    assert lines[-1] == f"  {counts['exact']} exact, {counts['approximate']} approximate, {counts['dropped']} dropped"
    assert counts["approximate"] and all(t.error is not None for t in terms if t.status == "approximate")
    assert all(t.error is None for t in terms if t.status != "approximate")
    assert "(largest difference " in out


def test_unknown_suffix(capsys, tmp_path, spheres):
    status, out, err = run(capsys, "export", spheres, "-o", tmp_path / "out.png")
    assert (status, out) == (2, "")
    assert err == (f'shadelab: output: cannot write "{tmp_path / "out.png"}": ".png" is not an export format '
                   "(use .pov, .xml, .obj, .gltf, .glb, .html, .gl.json)\n")
    assert list(tmp_path.iterdir()) == []


def test_json_without_gl_is_no_target(capsys, tmp_path, spheres):
    status, out, err = run(capsys, "export", spheres, "-o", tmp_path / "out.json")
    assert (status, out) == (2, "")
    assert err == (f'shadelab: output: cannot write "{tmp_path / "out.json"}": ".json" is not an export format '
                   "(use .pov, .xml, .obj, .gltf, .glb, .html, .gl.json)\n")
    assert list(tmp_path.iterdir()) == []


def test_missing_folder(capsys, tmp_path, spheres):
    status, _, err = run(capsys, "export", spheres, "-o", tmp_path / "no" / "out.pov")
    assert status == 2
    assert err == f'shadelab: output: cannot write "{tmp_path / "no" / "out.pov"}": folder "{tmp_path / "no"}" ' \
                  "does not exist\n"


def test_a_file_beside_that_cannot_be_written_writes_nothing(capsys, tmp_path, spheres):
    (tmp_path / "out.mtl").mkdir()
    status, _, err = run(capsys, "export", spheres, "-o", tmp_path / "out.obj")
    assert status == 2
    assert err == f'shadelab: output: cannot write "{tmp_path / "out.mtl"}": it is a folder\n'
    assert not (tmp_path / "out.obj").exists()


def test_missing_scene(capsys, tmp_path):
    status, _, err = run(capsys, "export", tmp_path / "none.toml", "-o", tmp_path / "out.pov")
    assert status == 2 and err.count("\n") == 1 and "none.toml" in err
    assert not (tmp_path / "out.pov").exists()


def test_python_form(tmp_path, spheres):
    written = shadelab.export(spheres, tmp_path / "a.pov")
    assert written.files == [tmp_path / "a.pov"]
    assert (tmp_path / "a.pov").read_text().startswith("// render with: povray")
