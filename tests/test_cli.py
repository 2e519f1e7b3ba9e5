"""The command line: every example renders; bad input exits 2 with one line; outputs are atomic."""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from shadelab.cli import main

from conftest import run


EXAMPLES = sorted(p.name for p in __import__("pathlib").Path(__file__).resolve().parent.parent.joinpath("examples").glob("*.toml"))


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_example_scene_renders(capsys, tmp_path, examples_dir, name):
    output = tmp_path / "out.png"
    status, out, err = run(capsys, "render", examples_dir / name, "-o", output, "--width", 96, "--height", 72)
    assert status == 0, err
    assert out.strip() == str(output)
    picture = np.asarray(Image.open(output))
    assert picture.shape == (72, 96, 3) and picture.max() > 0


def test_aovs_are_written_beside_the_image(capsys, tmp_path, examples_dir):
    output = tmp_path / "spheres.png"
    status, out, _ = run(capsys, "render", examples_dir / "slide14_specular_n.toml", "-o", output,
                         "--aov", "ambient,diffuse,specular,normal,depth,clipped", "--width", 80, "--height", 40)
    assert status == 0
    names = [line.rsplit("/", 1)[-1] for line in out.split()]
    assert names == ["spheres.png", "spheres_ambient.png", "spheres_diffuse.png", "spheres_specular.png",
                     "spheres_normal.png", "spheres_depth.png", "spheres_clipped.png"]
    # ambient alone is Ia ka Od = 0.5 * 0.4 on every sphere pixel: 51 of 255
    ambient = np.asarray(Image.open(tmp_path / "spheres_ambient.png"))
    assert set(np.unique(ambient)) == {0, 51}


def test_unknown_aov_is_refused(capsys, tmp_path, examples_dir):
    status, _, err = run(capsys, "render", examples_dir / "slide08_ambient.toml", "-o", tmp_path / "a.png",
                         "--aov", "glow")
    assert status == 2
    assert err.startswith("shadelab: --aov: unknown term 'glow' (this scene has: intrinsic, ambient, diffuse")


BAD = [
    ("[[lights]]\ntype = \"directional\"\ndirection = [0, 0, 0]\n",
     "lights[0].direction: must not be the zero vector (it has no direction)"),
    ("[render\n", "invalid TOML: Expected ']' at the end of a table declaration (at line 1, column 8)"),
    ("[[objects]]\ntype = \"sphere\"\nradius = -2\n", "objects[0].radius: must be greater than 0, got -2"),
    ("[[objects]]\ntype = \"mesh\"\npath = \"missing.obj\"\n", 'objects[0].path: mesh file "{dir}/missing.obj" does not exist'),
    ("[camera]\nfov = inf\n", "camera.fov: expected a finite number, got inf"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_scene_exits_2_with_one_line_and_keeps_the_old_output(capsys, tmp_path, text, message):
    scene = tmp_path / "scene.toml"
    scene.write_text(text)
    output = tmp_path / "out.png"
    output.write_bytes(b"previous image")
    status, out, err = run(capsys, "render", scene, "-o", output)
    assert status == 2
    assert err == f"shadelab: {scene}: {message.format(dir=tmp_path)}\n"
    assert output.read_bytes() == b"previous image"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png", "scene.toml"]


def test_missing_scene_file(capsys, tmp_path):
    status, _, err = run(capsys, "render", tmp_path / "nothing.toml")
    assert status == 2 and err == f"shadelab: {tmp_path / 'nothing.toml'}: file not found\n"


def test_unwritable_output_folder(capsys, tmp_path, examples_dir):
    status, _, err = run(capsys, "render", examples_dir / "slide08_ambient.toml", "-o", tmp_path / "no" / "x.png")
    assert status == 2
    assert err == f'shadelab: output: cannot write "{tmp_path / "no" / "x.png"}": folder "{tmp_path / "no"}" does not exist\n'


def test_a_failed_write_leaves_the_previous_file(tmp_path, monkeypatch):
    import PIL.Image

    import shadelab

    output = tmp_path / "out.png"
    output.write_bytes(b"previous image")

    def broken_save(self, *args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(PIL.Image.Image, "save", broken_save)
    with pytest.raises(shadelab.SceneError, match='cannot write ".*out.png": disk full'):
        shadelab.save_image(np.zeros((4, 4, 3)), output)
    assert output.read_bytes() == b"previous image"
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]


def test_figures_command_writes_panels_and_contact_sheets(capsys, tmp_path):
    status, out, _ = run(capsys, "figures", "-o", tmp_path / "figs", "--only", "slide08_ambient,section95_shading")
    assert status == 0
    written = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert written == ["section95_shading.png", "section95_shading_1_1.png", "section95_shading_1_2.png",
                       "section95_shading_1_3.png", "slide08_ambient.png", "slide08_ambient_1_1.png"]


def test_unknown_figure(capsys, tmp_path):
    status, _, err = run(capsys, "figures", "-o", tmp_path, "--only", "slide99")
    assert status == 2 and err.startswith("shadelab: --only: unknown figure 'slide99' (known: slide08_ambient,")


def test_the_installed_command_runs(tmp_path, examples_dir):
    output = tmp_path / "o.png"
    result = subprocess.run([sys.executable, "-m", "shadelab.cli", "render", str(examples_dir / "slide08_ambient.toml"),
                             "-o", str(output), "-q"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout == "" and output.exists()


def test_version(capsys):
    import shadelab

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out == f"shadelab {shadelab.__version__}\n"
    assert shadelab.__version__.count(".") == 2


def test_figures_help_lists_every_figure(capsys):
    from shadelab.figures import FIGURES

    with pytest.raises(SystemExit):
        main(["figures", "--help"])
    listing = capsys.readouterr().out.split("figures:\n", 1)[1]
    names = [line.split()[0] for line in listing.splitlines() if line.startswith("  ") and not line.startswith("   ")]
    assert names == list(FIGURES)
    assert "Slide 8: ambient light only" in listing


def test_render_without_output_writes_into_the_current_folder(capsys, tmp_path, examples_dir, monkeypatch):
    """A scene in a shared or read-only folder renders beside the user, not beside the scene."""
    monkeypatch.chdir(tmp_path)
    status, out, err = run(capsys, "render", examples_dir / "slide08_ambient.toml", "--width", 32, "--height", 24)
    assert status == 0, err
    assert out == "slide08_ambient.png\n" and (tmp_path / "slide08_ambient.png").exists()
    assert not (examples_dir / "slide08_ambient.png").exists()


def test_quiet_writes_nothing_even_a_warning(tmp_path):
    """-q: no progress, no path, no warning (radiosity warns that it leaves kr and kt out)."""
    scene = tmp_path / "mirror.toml"
    scene.write_text('[render]\nwidth = 24\nheight = 16\nrenderer = "radiosity"\n[radiosity]\nhemicube = 8\n'
                     '[materials.m]\nkr = 0.5\n[[objects]]\ntype = "sphere"\nmaterial = "m"\nsubdivisions = 1\n'
                     '[[lights]]\ntype = "point"\nposition = [2, 2, 2]\n')
    command = [sys.executable, "-m", "shadelab.cli", "render", str(scene), "-o", str(tmp_path / "m.png")]
    loud = subprocess.run(command, capture_output=True, text=True)
    assert loud.returncode == 0 and "warning" in loud.stderr, loud.stderr
    quiet = subprocess.run(command + ["-q"], capture_output=True, text=True)
    assert (quiet.returncode, quiet.stdout, quiet.stderr) == (0, "", "")
