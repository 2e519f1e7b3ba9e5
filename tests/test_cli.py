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


def _refused(capsys, *arguments):
    """(exit status, stderr) of ``shadelab ARGUMENTS`` that argparse refuses (it exits)."""
    with pytest.raises(SystemExit) as stop:
        main(list(map(str, arguments)))
    captured = capsys.readouterr()
    assert captured.out == ""
    return stop.value.code, captured.err


@pytest.mark.parametrize("command, arguments, message", [
    ("animate", ["--frames", "1e9"], "--frames: expected a whole number, got '1e9'"),
    ("render", ["--tiles", "1e3"], "--tiles: expected a whole number, got '1e3'"),
    ("render", ["--samples", "1.5"], "--samples: expected a whole number, got '1.5'"),
    ("render", ["--max-memory", "0"], "--max-memory: expected a size greater than 0, such as 512M or 8G, got '0'"),
    ("render", ["--max-memory", "nan"], "--max-memory: expected a size greater than 0, such as 512M or 8G, got 'nan'"),
    ("render", ["--max-memory", "1e400"], "--max-memory: expected a size greater than 0, such as 512M or 8G, "
                                          "got '1e400'"),
    ("render", ["--max-memory", ""], "--max-memory: expected a size such as 512M or 8G, got ''"),
    ("render", ["--max-memory", "8Q"], "--max-memory: expected a size such as 512M or 8G, got '8Q'"),
    ("render", ["--max-memory", "-1G"], "--max-memory: expected a size greater than 0, such as 512M or 8G, got '-1G'"),
    ("animate", ["--orbit", "abc"], "--orbit: expected a number, got 'abc'"),
    ("render", ["--shading", "toon"], "--shading: invalid choice: 'toon' (choose from 'flat', 'gouraud', 'phong')"),
    ("render", ["--nope"], "unrecognized arguments: --nope"),
])
def test_an_argument_argparse_refuses_is_one_line_and_exit_2(capsys, tmp_path, spheres, command, arguments, message):
    status, err = _refused(capsys, command, spheres, *arguments, "-o", tmp_path / "x.gif")
    assert (status, err) == (2, f"shadelab: {message}\n")
    assert list(tmp_path.iterdir()) == []


def test_a_missing_argument_is_one_line(capsys):
    assert _refused(capsys, "render") == (2, "shadelab: the following arguments are required: scene\n")


@pytest.mark.parametrize("value, message", [
    ("-inf", "--orbit: expected a finite number, got -inf"),
    ("1e308", "--orbit: must be between -360000000 and 360000000, got 1e+308"),
    ("-1e308", "--orbit: must be between -360000000 and 360000000, got -1e+308"),
])
def test_an_orbit_too_large_or_negative_infinite_is_a_value_refused_in_one_line(capsys, tmp_path, spheres, value,
                                                                                 message):
    status, out, err = run(capsys, "animate", spheres, "--frames", 3, "--orbit", value, "-o", tmp_path / "o.gif")
    assert (status, out, err) == (2, "", f"shadelab: {message}\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("suffix", [".gif", ".mp4", ".webm"])
@pytest.mark.parametrize("fps", ["0.001", "1e-9", "0.0099"])
def test_a_tiny_fps_is_refused_before_any_frame(capsys, tmp_path, spheres, suffix, fps):
    status, out, err = run(capsys, "animate", spheres, "--frames", 3, "--fps", fps, "-o", tmp_path / f"f{suffix}")
    assert (status, out, err) == (2, "", f"shadelab: --fps: must be between 0.01 and 1000, got {float(fps):g}\n")
    assert list(tmp_path.iterdir()) == []


def test_the_smallest_fps_makes_a_gif_whose_frames_last_100_s(capsys, tmp_path, spheres):
    output = tmp_path / "slow.gif"
    status, _, err = run(capsys, "animate", spheres, "--frames", 2, "--fps", "0.01", "--set", "ambient.intensity=0..1",
                         "--set", "render.width=8",
                         "--set", "render.height=4", "-o", output, "-q")
    assert status == 0, err
    with Image.open(output) as gif:
        assert [gif.seek(k) or gif.info["duration"] for k in range(gif.n_frames)] == [100_000, 100_000]


@pytest.mark.parametrize("name", ["../../x", "a/b", "a\\b", ".", "x y"])
def test_a_path_in_an_aov_name_is_an_unknown_term(capsys, tmp_path, spheres, name):
    status, out, err = run(capsys, "render", spheres, "-o", tmp_path / "x.png", "--aov", f"diffuse,{name}")
    assert (status, out) == (2, "")
    assert err == f'shadelab: --aov: unknown term "{name.replace(chr(92), chr(92) * 2)}" (a term is a word such as ' \
                  "diffuse or fatt_0)\n"
    assert list(tmp_path.iterdir()) == []


DEEP = "[" * 496 + "0.5" + "]" * 496
TABLE = "{a = " * 40 + "1" + "}" * 40


@pytest.mark.parametrize("command, value", [
    ("sweep", DEEP), ("sweep", TABLE), ("sweep", f"{DEEP}:{DEEP}:3"), ("sweep", f"0.1,{DEEP}"),
    ("animate", f"0..{DEEP}"), ("animate", f"{DEEP}..1"), ("animate", DEEP),
])
def test_a_set_value_nested_deeper_than_a_scene_file_may_is_one_line(capsys, tmp_path, spheres, command, value):
    status, out, err = run(capsys, command, spheres, "--set", f"materials.left.ks={value}", "-o", tmp_path / "o")
    assert (status, out) == (2, "")
    assert err == f"shadelab: {spheres}: materials.left.ks: arrays and inline tables nested more than 32 deep\n"
    assert list(tmp_path.iterdir()) == []


def test_a_set_value_as_deep_as_a_scene_file_may_is_read(capsys, tmp_path, spheres):
    from shadelab.scale.params import parse_setting
    from shadelab.scene.file import MAX_NESTING

    assert parse_setting("a.b=" + "[" * MAX_NESTING + "]" * MAX_NESTING).values[0] is not None


@pytest.mark.parametrize("settings, message", [
    (["materials.left.ks=0:1:1000000000"], 'materials.left.ks: malformed range "0:1:1000000000" (k, the number of '
                                          "values, must be a whole number from 2 to 1,000,000)"),
    ([f"materials.left.ks=0:1:{2 ** 63 - 1}"], f'materials.left.ks: malformed range "0:1:{2 ** 63 - 1}" (k, the '
                                              "number of values, must be a whole number from 2 to 1,000,000)"),
    (["materials.left.ks=" + ",".join(["0:1:600000"] * 2)], "materials.left.ks: more than 1,000,000 values"),
    (["materials.left.ks=0:1:1000", "materials.left.n=1:100:1001"],
     "materials.left.n: the values combined make at least 1,001,000 frames, more than the 1,000,000 a sweep renders"),
])
def test_a_sweep_of_more_frames_than_the_cap_is_refused_before_any_is_built(capsys, tmp_path, spheres, settings,
                                                                            message):
    arguments = [part for setting in settings for part in ("--set", setting)]
    status, out, err = run(capsys, "sweep", spheres, *arguments, "-o", tmp_path / "s")
    assert (status, out, err) == (2, "", f"shadelab: {spheres}: {message}\n")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", ["sweep", "animate"])
def test_a_full_disk_while_recording_a_frame_is_one_line_and_leaves_whole_records(capsys, tmp_path, spheres,
                                                                                 monkeypatch, command):
    import errno
    import json
    import os

    real = os.write
    written = []

    def write(handle, data):          # the disk fills at the second record, after a part of it
        if os.readlink(f"/proc/self/fd/{handle}").endswith("frames.jsonl") and b'"file"' in bytes(data):
            written.append(data)
            if len(written) == 2:
                real(handle, bytes(data)[:20])
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(handle, data)

    monkeypatch.setattr(os, "write", write)
    output = tmp_path / "frames"
    values = "materials.left.ks=0.1,0.2,0.3" if command == "sweep" else "materials.left.ks=0.1..0.3"
    status, out, err = run(capsys, command, spheres, "--set", values, "--set", "render.width=8",
                           "--set", "render.height=4", "--frames" if command == "animate" else "--force",
                           *(["3"] if command == "animate" else []), "-o", output)
    assert (status, out) == (2, "")
    assert err == f'shadelab: output: cannot write "{output / "frames.jsonl"}": no space left on device\n'
    lines = (output / "frames.jsonl").read_text().splitlines(keepends=True)
    assert [json.loads(line)["file"] for line in lines] == ["frame_0000.png"]
    monkeypatch.setattr(os, "write", real)       # room again: the frame without its record is rendered again
    status, _, err = run(capsys, command, spheres, "--set", values, "--set", "render.width=8",
                         "--set", "render.height=4", *(["--frames", "3"] if command == "animate" else []),
                         "-o", output, "-q")
    assert status == 0, err
    records = [json.loads(line)["file"] for line in (output / "frames.jsonl").read_text().splitlines()]
    assert records == ["frame_0000.png", "frame_0001.png", "frame_0002.png"]
    assert not [p for p in output.iterdir() if p.name.endswith(".part")]


def test_denoise_without_pyoidn_is_refused_before_the_render(capsys, tmp_path, spheres, monkeypatch):
    import shadelab.rendering

    monkeypatch.setitem(sys.modules, "pyoidn", None)         # not installed
    monkeypatch.setattr(shadelab.rendering, "render", lambda *a, **k: pytest.fail("rendered before the check"))
    status, out, err = run(capsys, "render", spheres, "--renderer", "pathtrace", "--denoise", "-o", tmp_path / "d.png")
    assert (status, out, err) == (2, "", 'shadelab: denoise: denoising needs Intel Open Image Denoise: pip install '
                                         '"shadelab[denoise]"\n')
    assert list(tmp_path.iterdir()) == []


# --- the ray tracer's options ----------------------------------------------------------------

RAY_TRACED = """
[render]
width = 32
height = 24
renderer = "raytrace"
[[lights]]
type = "point"
position = [2, 2, 2]
[[objects]]
type = "sphere"
radius = 0.8
"""


def test_cli_renders_with_the_ray_tracer_and_its_options(capsys, tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(RAY_TRACED.replace('renderer = "raytrace"', ""))
    for options in ([], ["--renderer", "raytrace", "--samples", "4", "--max-depth", "0", "--no-shadows"],
                    ["--shadows"]):
        assert main(["render", str(path), "-o", str(tmp_path / "out.png"), *options]) == 0
    captured = capsys.readouterr()
    assert captured.err == ""


@pytest.mark.parametrize("options, message", [
    (["--samples", "0"], "--samples: must be between 1 and 65536, got 0"),
    (["--samples", "-5"], "--samples: must be between 1 and 65536, got -5"),
    (["--max-depth", "65"], "--max-depth: must be between 0 and 64, got 65"),
])
def test_cli_refuses_bad_ray_tracing_options(capsys, tmp_path, options, message):
    path = tmp_path / "scene.toml"
    path.write_text(RAY_TRACED)
    assert main(["render", str(path), "-o", str(tmp_path / "out.png"), *options]) == 2
    assert capsys.readouterr().err == f"shadelab: {message}\n"
    assert not (tmp_path / "out.png").exists()
