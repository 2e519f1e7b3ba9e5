"""Sweeps: the --set values, every combination checked before any work, frames equal wherever they
render (a killed worker included), written atomically and resumed, Ctrl-C, and the contact sheet."""

import glob
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from PIL import Image

import shadelab
from shadelab.scale import jobs
from shadelab.scale.params import Span, parse_setting
from shadelab.scale.sweep import sweep
from shadelab.scene.edit import with_field

from conftest import run

SMALL = {"render.width": 48, "render.height": 24}


# --- the values ------------------------------------------------------------------------------

@pytest.mark.parametrize("text, values", [
    ("materials.shiny.n=1,5,20,40", [1, 5, 20, 40]),
    ("materials.shiny.ks=0.2:0.8:4", [0.2, 0.4, 0.6, 0.8]),
    ("render.samples=1:64:4", [1, 22, 43, 64]),
    ("materials.shiny.n=0:1:4", [0, 0.333333333333, 0.666666666667, 1]),
    ("render.shading=flat,gouraud,phong", ["flat", "gouraud", "phong"]),
    ("camera.position=[0, 0, 6]:[0, 2, 3]:3", [[0, 0, 6], [0, 1, 4.5], [0, 2, 3]]),
    ('objects[0].path="a,b.obj",../meshes/knot.obj', ["a,b.obj", "../meshes/knot.obj"]),
    ("lights[0].intensity=0.5,[1, 0.5, 0.25]", [0.5, [1, 0.5, 0.25]]),
])
def test_lists_and_ranges(text, values):
    setting = parse_setting(text)
    assert setting.key == text.split("=")[0] and setting.values == values and setting.span is None
    assert [type(v) for v in setting.values] == [type(v) for v in values]


def test_an_interpolation_is_exact_at_its_ends():
    span = parse_setting("camera.position=[0.1, 0, 6]..[0.7, 2, 3]").span
    assert span == Span([0.1, 0, 6], [0.7, 2, 3])
    assert span.at(0.0) == [0.1, 0, 6] and span.at(1.0) == [0.7, 2, 3]
    assert span.at(0.5) == [0.5 * 0.1 + 0.5 * 0.7, 1, 4.5]            # (1 - t) a + t b
    assert Span(1, 64).at(0.3, whole=True) == 20 and isinstance(Span(1, 64).at(0.3, whole=True), int)


# --- every combination, checked first --------------------------------------------------------

def test_a_sweep_renders_every_combination_the_last_key_fastest(spheres):
    result = sweep(spheres, {"materials.left.n": [1, 40], "materials.left.ks": [0.2, 0.5, 0.8], **SMALL}, workers=1,
                   progress=False)
    assert [(p["materials.left.n"], p["materials.left.ks"]) for p in result.params] == [
        (1, 0.2), (1, 0.5), (1, 0.8), (40, 0.2), (40, 0.5), (40, 0.8)]
    assert result.axes == [("materials.left.n", [1, 40]), ("materials.left.ks", [0.2, 0.5, 0.8])]
    assert result.images.shape == (6, 24, 48, 3) and result.images.dtype == np.float32
    scene = shadelab.load_scene(spheres)
    scene.materials["left"].n, scene.materials["left"].ks = 40, 0.5
    assert np.array_equal(result.images[4], shadelab.render(scene, width=48, height=24, progress=False))
    assert result.rendered == list(range(6))


@pytest.mark.parametrize("key, values", [
    ("materials.center.kd", [0.1, 0.9]), ("lights[0].intensity", [0.3, [1, 0.5, 0]]),
    ("ambient.intensity", [0.1, 0.7]), ("camera.position", [[0, 1, 6], [1, 0, 5]]),
    ("render.shading", ["flat", "gouraud"]), ("objects[1].radius", [0.3, 0.6]),
    ("render.renderer", ["raytrace", "pathtrace"]), ("render.seed", [0, 7]),
])
def test_each_frame_is_the_render_of_its_own_scene(spheres, key, values):
    # (the frames' packing is the first's, its materials, lights and camera patched, where it can be)
    result = sweep(spheres, {key: values, "render.samples": 2, **SMALL}, workers=1, progress=False)
    for image, value in zip(result.images, values):
        scene = with_field(shadelab.load_scene(spheres), key, value)
        assert np.array_equal(image, shadelab.render(scene, width=48, height=24, samples=2, progress=False))


BAD_SETS = [
    (["materials.left.nn=1,5"],
     "materials.left.nn: unknown key (expected one of color, specular_color, ki, ka, kd, ks, n, specular, kr, kt, "
     "ior)"),
    (["materials.shiny.n=1,5"], 'materials.shiny: no material named "shiny" (known: "left", "center", "right")'),
    (["lights[1].intensity=1"], "lights[1]: no such light (the scene has 1)"),
    (["shading=flat"], "shading: unknown field (expected one of ambient.intensity, render.*, radiosity.*, camera.*, "
                       "materials.NAME.*, lights[J].*, objects[K].*)"),
    (["materials.left.n=1,5,big"], 'materials.left.n: expected a number, got the string "big"'),
    (["render.shading=flat,toon"],
     'render.shading: expected one of "flat" | "gouraud" | "phong", got the string "toon"'),
    (["camera.position=[0, 0]"], "camera.position: expected a list of 3 numbers, got [0, 0]"),
    (["materials.left.ks=0.2:1.4:4"], "materials.left.ks: must be between 0 and 1, got 1.4"),
    (["render.samples=1:10:3", "render.renderer=raytrace"], "render.samples: expected a whole number, got 5.5"),
    (["materials.left.kr=0.6", "materials.left.kt=0.2,0.5"],
     "materials.left.kt: kr + kt must be at most 1, got 0.6 + 0.5"),
    (["materials.left.ks=0.2:0.8"],
     'materials.left.ks: malformed range "0.2:0.8" (expected a:b:k, k evenly spaced values from a to b)'),
    (["materials.left.ks=0.2:0.8:1"],
     'materials.left.ks: malformed range "0.2:0.8:1" (k, the number of values, must be a whole number of at least 2)'),
    (["materials.left.ks=low:high:3"],
     'materials.left.ks: malformed range "low:high:3" (expected a:b:k, k evenly spaced values from a to b)'),
    (["camera.position=[0, 0, 6]:4:3"],
     'camera.position: malformed range "[0, 0, 6]:4:3" (expected a:b:k, k evenly spaced values from a to b)'),
    (["materials.left.n=1..200"], "materials.left.n: a..b goes from a to b over an animation's frames "
                                  "(shadelab animate); a sweep takes a list a,b,c or a range a:b:k, k evenly spaced "
                                  "values from a to b"),
    (["materials.left.n=1,,5"], 'materials.left.n: a value of "1,,5" is empty (values are separated by commas)'),
    (["materials.left.n=[1, 5"],
     'materials.left.n: malformed value "[1, 5" (expected a value as a scene file writes it)'),
    (["materials.left.n"], '--set: expected KEY=VALUES (as materials.left.n=1,5,20), got "materials.left.n"'),
    (["materials.left.n=1", "materials.left.n=2"], "materials.left.n: given twice (one --set per key)"),
    (["render.width=32,64"], "render.width: the frames of a sweep share one size: give it one value"),
]


@pytest.mark.parametrize("sets, message", BAD_SETS)
def test_a_bad_set_is_one_line_and_exit_2_before_any_frame(capsys, tmp_path, spheres, sets, message):
    output = tmp_path / "sweep"
    status, out, err = run(capsys, "sweep", spheres, *[a for s in sets for a in ("--set", s)], "-o", output,
                           "--workers", 1)
    assert (status, out, err) == (2, "", f"shadelab: {spheres}: {message}\n")
    assert not output.exists()


# --- where the frames render -----------------------------------------------------------------

def test_frames_on_the_cluster_equal_those_rendered_here(client, examples_dir):
    values = {"materials.floor.ks": [0.0, 0.5], "objects[0].rotate": [[0, 20, 0], [0, 80, 0]], **SMALL}
    knot = examples_dir / "knot_mesh.toml"          # the mesh and its MTL travel with the scene
    here = sweep(knot, values, workers=1, progress=False)
    there = sweep(knot, values, client=client, progress=False)
    assert np.array_equal(here.images, there.images) and here.params == there.params


def test_a_worker_gets_the_mesh_files_and_the_files_they_name(tmp_path, examples_dir):
    (tmp_path / "meshes" / "materials").mkdir(parents=True)
    (tmp_path / "meshes" / "materials" / "red.mtl").write_text("newmtl red\nKa 0.2 0 0\nKd 0.8 0 0\nNs 1\n")
    (tmp_path / "meshes" / "quad.obj").write_text("mtllib materials/red.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\n"
                                                  "v -1 1 0\nusemtl red\nf 1 2 3\nf 1 3 4\n")
    (tmp_path / "quad.toml").write_text('[ambient]\nintensity = 1\n[[objects]]\ntype = "mesh"\n'
                                        'path = "meshes/quad.obj"\n')
    scene = shadelab.load_scene(tmp_path / "quad.toml")
    job = jobs.job_of(scene)
    assert [name for name, _ in job.files] == ["mesh0/quad.obj", "mesh0/materials/red.mtl"]
    there = jobs.base_of(job).scene          # read back from the worker's own folder
    assert there.objects[0].path != scene.objects[0].path
    image = shadelab.render(there, width=8, height=8, progress=False)
    assert np.array_equal(image, shadelab.render(scene, width=8, height=8, progress=False))
    assert np.allclose(image[4, 4], [0.2, 0, 0])            # Ia ka Od from the MTL file: the material came too


def test_an_existing_cluster_by_its_address_or_the_environment(client, tmp_path, spheres, monkeypatch):
    values = {"materials.left.n": [1, 5], **SMALL}
    here = sweep(spheres, values, workers=1, progress=False).images
    address = client.scheduler.address
    assert np.array_equal(sweep(spheres, values, scheduler=address, progress=False).images, here)
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)
    assert np.array_equal(sweep(spheres, values, progress=False).images, here)
    with pytest.raises(shadelab.SceneError) as error:
        sweep(spheres, values, scheduler="nowhere", output=tmp_path / "sweep", progress=False)
    assert str(error.value) == "scheduler: cannot reach the Dask scheduler at nowhere: missing port number in " \
                               "address 'nowhere'"
    assert not (tmp_path / "sweep").exists()


def test_a_killed_worker_costs_only_its_frames(client, tmp_path, spheres):
    values = {"materials.left.n": list(range(1, 25)), "render.renderer": "raytrace", "render.samples": 2,
              "render.width": 96, "render.height": 48}
    done = {}

    def on_the_cluster():
        try:
            done["sweep"] = sweep(spheres, values, client=client, output=tmp_path / "cluster", progress=False)
        except Exception as error:      # the test says what stopped the sweep
            done["error"] = error

    thread = threading.Thread(target=on_the_cluster)
    thread.start()
    deadline = time.monotonic() + 60
    while len(glob.glob(str(tmp_path / "cluster" / "frame_*.png"))) < 4 and thread.is_alive():
        assert time.monotonic() < deadline, "no frames from the cluster"
        time.sleep(0.01)
    os.kill(sorted(client.run(os.getpid).values())[0], signal.SIGKILL)
    written_then = len(glob.glob(str(tmp_path / "cluster" / "frame_*.png")))
    thread.join(timeout=120)
    assert not thread.is_alive() and written_then < 24      # the worker died in the middle of the sweep
    assert "error" not in done, repr(done.get("error"))
    here = sweep(spheres, values, workers=1, output=tmp_path / "here", progress=False)
    assert len(done["sweep"]) == 24 and np.array_equal(done["sweep"].images, here.images)
    for name in (f"frame_{i:04d}.png" for i in range(24)):
        assert (tmp_path / "cluster" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()


def test_without_dask_one_worker_renders_and_more_say_what_to_install(tmp_path, spheres):
    def sweep_without_dask(workers):
        code = ("import sys; sys.modules['dask'] = sys.modules['distributed'] = None\n"
                "from shadelab.cli import main\n"
                "sys.exit(main(sys.argv[1:]))")
        return subprocess.run([sys.executable, "-c", code, "sweep", str(spheres), "--set", "materials.left.n=1,5",
                               "--set", "render.width=16", "--set", "render.height=8", "-o", str(tmp_path / workers),
                               "--workers", workers], capture_output=True, text=True)

    here = sweep_without_dask("1")
    assert here.returncode == 0 and sorted(os.listdir(tmp_path / "1"))[:3] == ["contact.png", "frame_0000.png",
                                                                               "frame_0001.png"]
    several = sweep_without_dask("2")
    assert several.returncode == 2 and not (tmp_path / "2").exists()
    assert several.stderr == ("shadelab: workers: rendering on several workers needs Dask's distributed scheduler "
                              '(distributed is missing): pip install "shadelab[scale]", or --workers 1 (workers=1) '
                              "renders in this process\n")


# --- the folder: atomic, resumable -----------------------------------------------------------

def test_the_folder_holds_frames_the_table_and_the_contact_sheet(capsys, tmp_path, spheres):
    output = tmp_path / "sweep"
    status, out, err = run(capsys, "sweep", spheres, "--set", "materials.left.n=1,5,20", "--set",
                           "camera.position=[0, 0, 6]:[0, 1, 6]:2", "--set", "render.width=32", "--set",
                           "render.height=16", "-o", output, "--workers", 1)
    assert (status, err) == (0, "")
    assert out.split() == [str(output / "sweep.csv"), str(output / "contact.png")]
    assert (output / "sweep.csv").read_text() == (
        "frame,materials.left.n,camera.position,render.width,render.height\n"
        '0,1,"[0, 0, 6]",32,16\n1,1,"[0, 1, 6]",32,16\n2,5,"[0, 0, 6]",32,16\n'
        '3,5,"[0, 1, 6]",32,16\n4,20,"[0, 0, 6]",32,16\n5,20,"[0, 1, 6]",32,16\n')
    assert sorted(p.name for p in output.iterdir()) == ["contact.png", *(f"frame_{i:04d}.png" for i in range(6)),
                                                        "frames.jsonl", "sweep.csv"]
    records = [json.loads(line) for line in (output / "frames.jsonl").read_text().splitlines()]
    assert [r["file"] for r in records] == [f"frame_{i:04d}.png" for i in range(6)]
    assert records[3]["params"] == {"materials.left.n": 5, "camera.position": [0, 1, 6], "render.width": 32,
                                    "render.height": 16}
    assert Image.open(output / "frame_0003.png").size == (32, 16)


def test_a_second_run_keeps_the_frames_whose_scene_and_values_match(tmp_path, spheres):
    scene = tmp_path / "scene.toml"
    scene.write_text(spheres.read_text())
    output = tmp_path / "sweep"

    def again(n=(1, 5), **options):
        return sweep(scene, {"materials.left.n": list(n), "materials.left.ks": [0.2, 0.8], **SMALL}, workers=1,
                     output=output, progress=False, **options).rendered

    assert again() == [0, 1, 2, 3]
    before = {p.name: p.read_bytes() for p in output.glob("frame_*.png")}
    assert again() == []
    assert {p.name: p.read_bytes() for p in output.glob("frame_*.png")} == before
    assert again(n=(1, 6)) == [2, 3]                         # the frames of the changed value only
    (output / "frame_0001.png").unlink()
    assert again(n=(1, 6)) == [1]
    with open(output / "frames.jsonl", "r+") as records:     # a record cut short by a stop counts for nothing
        records.truncate(len(records.read()) - 10)
    assert again(n=(1, 6)) == [1]
    scene.write_text(spheres.read_text().replace("intensity = 0.5", "intensity = 0.4"))
    assert again(n=(1, 6)) == [0, 1, 2, 3]                   # another scene
    assert again(n=(1, 6), force=True) == [0, 1, 2, 3]
    assert not list(output.glob(".*"))                       # no temporary file left behind


def test_ctrl_c_stops_the_cluster_and_leaves_only_complete_frames(tmp_path, spheres):
    output = tmp_path / "sweep"
    command = [sys.executable, "-m", "shadelab.cli", "sweep", str(spheres), "--set", "materials.left.n=1:100:40",
               "--set", "render.renderer=raytrace", "--set", "render.samples=4", "--set", "render.width=320",
               "--set", "render.height=240", "-o", str(output), "--workers", "2"]     # some 7 s of frames
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while len(list(output.glob("frame_*.png"))) < 2 and process.poll() is None:
        time.sleep(0.01)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=60)
    assert (process.returncode, out, err) == (130, "", "shadelab: interrupted\n")
    frames = sorted(p.name for p in output.glob("frame_*.png"))
    assert 2 <= len(frames) < 40 and not list(output.glob(".*"))
    for name in frames:
        with Image.open(output / name) as picture:
            picture.load()                                   # complete files
    records = [json.loads(line)["file"] for line in (output / "frames.jsonl").read_text().splitlines()]
    assert sorted(records) == frames                         # each recorded, so a run again keeps them


# --- the contact sheet -----------------------------------------------------------------------

def _place(sheet, picture):
    """(x, y) of the top left corner of ``picture`` within ``sheet`` (arrays), where it appears once."""
    y, x = np.unravel_index(np.argmax(picture.sum(axis=2)), picture.shape[:2])     # its brightest pixel
    places = [(cx - x, cy - y) for cy, cx in zip(*np.nonzero((sheet == picture[y, x]).all(axis=2)))
              if cy >= y and cx >= x and np.array_equal(sheet[cy - y:cy - y + picture.shape[0],
                                                              cx - x:cx - x + picture.shape[1]], picture)]
    assert len(places) == 1
    return places[0]


def test_the_contact_sheet_names_its_rows_and_columns(spheres):
    result = sweep(spheres, {"render.shading": ["flat", "phong"], "materials.left.n": [1, 5, 40],
                             "materials.left.ks": [0.2, 0.8], "ambient.intensity": 0.3, **SMALL}, workers=1,
                   progress=False)
    layouts = result.sheet_layouts()
    assert [(layout.fixed, layout.frames) for layout in layouts] == [({"render.shading": "flat"}, list(range(6))),
                                                                     ({"render.shading": "phong"}, list(range(6, 12)))]
    assert layouts[1].columns == 2 and layouts[1].column_labels == ["ks = 0.2", "ks = 0.8"]
    assert layouts[1].row_labels == ["n = 1", "n = 5", "n = 40"]
    assert layouts[1].title == "rows: materials.left.n    columns: materials.left.ks\nrender.shading = phong"
    sheet = np.asarray(result.contact_sheets()[1][1])
    places = [_place(sheet, np.asarray(shadelab.image.to_pil(image))) for image in result.images[6:]]
    xs, ys = sorted({x for x, _ in places}), sorted({y for _, y in places})
    assert places == [(xs[c], ys[r]) for r in range(3) for c in range(2)]     # n down the rows, ks across
    assert xs[0] > 0 and ys[0] > 0                                            # room for the labels


def test_a_sweep_of_one_key_captions_each_frame_and_shows_in_a_notebook(spheres):
    result = sweep(spheres, {"materials.left.n": [1, 5, 40], **SMALL}, workers=1, progress=False)
    (layout,) = result.sheet_layouts()
    assert (layout.columns, layout.captions, layout.title) == (3, ["n = 1", "n = 5", "n = 40"], "materials.left.n")
    png = result._repr_png_()
    assert png.startswith(b"\x89PNG") and Image.open(__import__("io").BytesIO(png)).size == result.contact_sheet().size
