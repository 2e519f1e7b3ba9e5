"""Sweeps: the --set values, every combination checked before any work, frames equal wherever they
render, written atomically and resumed, and the contact sheet; a cluster's faults (a killed worker,
a lost scheduler, Ctrl-C, workers without shadelab or of another version), each through the
command against a real cluster, every wait bounded and ended by an event (a line, a frame, an exit)."""

import fcntl
import io
import json
import logging
import os
import pty
import queue
import re
import select
import signal
import subprocess
import sys
import termios
import threading
import warnings

import numpy as np
import pytest
from PIL import Image

import shadelab
from shadelab.scale import jobs
from shadelab.scale.folder import FrameFolder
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
     "materials.left.nn: unknown key (expected one of color, specular_color, ki, ka, kd, ks, n, specular, normalization, "
     "kr, kt, ior)"),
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
     'materials.left.ks: malformed range "0.2:0.8:1" (k, the number of values, must be a whole number from 2 to 1,000,000)'),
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
    here = sweep(knot, values, progress=False)
    assert np.array_equal(here.images, sweep(knot, values, workers=1, progress=False).images)
    dask = pytest.importorskip("dask")
    with dask.config.set({"distributed.admin.large-graph-warning-threshold": "100kB"}):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            there = sweep(knot, values, client=client, progress=False)
    assert np.array_equal(here.images, there.images) and here.params == there.params
    assert [str(w.message) for w in caught] == []   # the 0.47 MB mesh went to the workers once, not in the tasks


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
    here = sweep(spheres, values, progress=False).images
    address = client.scheduler.address
    assert np.array_equal(sweep(spheres, values, scheduler=address, progress=False).images, here)
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", address)
    assert np.array_equal(sweep(spheres, values, progress=False).images, here)
    assert np.array_equal(sweep(spheres, values, workers=1, progress=False).images, here)   # the process's own
    with pytest.raises(shadelab.SceneError) as error:
        sweep(spheres, values, scheduler="nowhere", output=tmp_path / "sweep", progress=False)
    assert str(error.value) == "scheduler: cannot reach the Dask scheduler at nowhere: missing port number in " \
                               "address 'nowhere'"
    assert not (tmp_path / "sweep").exists()


def test_a_killed_worker_costs_only_its_frames(client, tmp_path, spheres, monkeypatch):
    values = {"materials.left.n": list(range(1, 25)), "render.renderer": "raytrace", "render.samples": 2,
              "render.width": 96, "render.height": 48}
    victim = sorted(client.run(os.getpid).values())[0]
    write, written = FrameFolder.write, []

    def killing(folder, index, *args):          # the 4th frame in place: a worker killed, the sweep in its middle
        write(folder, index, *args)
        written.append(index)
        if len(written) == 4:
            os.kill(victim, signal.SIGKILL)

    monkeypatch.setattr(FrameFolder, "write", killing)
    there = sweep(spheres, values, client=client, output=tmp_path / "cluster", progress=False)
    monkeypatch.undo()
    assert sorted(written) == list(range(24))
    here = sweep(spheres, values, output=tmp_path / "here", progress=False)
    assert len(there) == 24 and np.array_equal(there.images, here.images)
    for name in (f"frame_{i:04d}.png" for i in range(24)):
        assert (tmp_path / "cluster" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()


def test_without_dask_the_default_renders_and_workers_say_what_to_install(tmp_path, spheres):
    def sweep_without_dask(*where):
        code = ("import sys; sys.modules['dask'] = sys.modules['distributed'] = None\n"
                "from shadelab.cli import main\n"
                "sys.exit(main(sys.argv[1:]))")
        return subprocess.run([sys.executable, "-c", code, "sweep", str(spheres), "--set", "materials.left.n=1,5",
                               "--set", "render.width=16", "--set", "render.height=8", "-o",
                               str(tmp_path / "-".join(where or ["default"])), *where], capture_output=True, text=True)

    for where in ([], ["--workers", "1"]):
        here = sweep_without_dask(*where)
        assert (here.returncode, here.stderr) == (0, "")
        assert sorted(os.listdir(tmp_path / "-".join(where or ["default"])))[:3] == [
            "contact.png", "frame_0000.png", "frame_0001.png"]
    message = ("rendering on a Dask cluster needs Dask's distributed scheduler (distributed is missing): pip install "
               '"shadelab[scale]", or leave out workers and scheduler to render in this process')
    for where in (["--workers", "2"], ["--scheduler", "tcp://127.0.0.1:8786"]):
        several = sweep_without_dask(*where)
        assert (several.returncode, several.stdout, several.stderr) == (2, "", f"shadelab: workers: {message}\n")
        assert not (tmp_path / "-".join(where)).exists()


@pytest.mark.parametrize("command", [["sweep", "--set", "materials.left.n=1,5"], ["animate", "--frames", "2"],
                                     ["render", "--tiles", "2"]])
def test_workers_and_a_scheduler_exclude_each_other(capsys, tmp_path, spheres, command):
    output = tmp_path / ("out.png" if command[0] == "render" else "out")
    status, out, err = run(capsys, command[0], spheres, *command[1:], "--workers", 2, "--scheduler",
                           "tcp://127.0.0.1:8786", "-o", output)
    assert (status, out, err) == (2, "", "shadelab: --scheduler: cannot be given with --workers (--workers K renders "
                                         "on K processes of this machine, --scheduler on the workers of an existing "
                                         "cluster)\n")
    assert list(tmp_path.iterdir()) == []


# --- a cluster's faults, through the command, against clusters of processes of their own ------

WAIT = 120      # seconds that any one awaited event (a line, a frame, an exit) may take, on a loaded machine
HOOK = """
import os, sys
{before}
from shadelab.cli import main
from shadelab.scale.folder import FrameFolder

write = FrameFolder.write


def told(*args):                # each frame in place is told, then held until the test says go
    write(*args)
    os.write({told}, b"f")
    os.read({go}, 1)


FrameFolder.write = told
sys.exit(main(sys.argv[1:]))
"""
BLOCKED = "import sys; sys.modules['shadelab'] = None"                 # a worker without shadelab
CANNOT = "ModuleNotFoundError(\"No module named 'shadelab.scale'; 'shadelab' is not a package\")"   # as it says
OLDER = "import shadelab; shadelab.__version__ = '0.0.1'"             # a worker with another version
WORKER = "import sys\n{before}\nfrom distributed.cli.dask_worker import main\nmain()"


class Lines:
    """A process whose stderr is read line by line as it comes, on a thread of its own."""

    def __init__(self, command, **options):
        self.process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                        **options)
        self.lines, self.seen = queue.Queue(), []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.process.stderr:
            self.lines.put(line)
        self.lines.put(None)

    def wait_for(self, pattern):
        """The match of ``pattern`` in the first line that has it."""
        while True:
            try:
                line = self.lines.get(timeout=WAIT)
            except queue.Empty:
                pytest.fail(f"no line within {WAIT} s matched {pattern!r}: {''.join(self.seen)}")
            assert line is not None, f"ended before a line matched {pattern!r}: {''.join(self.seen)}"
            self.seen.append(line)
            match = re.search(pattern, line)
            if match:
                return match


class Scheduler:
    """A ``dask scheduler`` on loopback, and ``dask worker --nthreads 1`` processes it has."""

    def __init__(self):
        self.scheduler = Lines([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                "--port", "0", "--dashboard-address", "127.0.0.1:0", "--no-dashboard"])
        self.address = self.scheduler.wait_for(r"Scheduler at:\s+(\S+)")[1]
        self.workers = []

    def worker(self, before=""):
        """Start a worker (``before``: code it runs first) and wait until it is the scheduler's: its address."""
        worker = Lines([sys.executable, "-c", WORKER.format(before=before), self.address, "--nthreads", "1",
                        "--no-nanny", "--no-dashboard"])
        self.workers.append(worker)
        address = worker.wait_for(r"Start worker at:\s+(\S+)")[1]
        worker.wait_for(r"Registered to:")
        return address

    def close(self):
        for lines in [self.scheduler, *self.workers]:
            lines.process.kill()
            lines.process.wait()


@pytest.fixture
def scheduler():
    pytest.importorskip("distributed")
    cluster = Scheduler()
    yield cluster
    cluster.close()


def _take_terminal():
    fcntl.ioctl(0, termios.TIOCSCTTY, 0)


class Command:
    """``shadelab ARGS`` in a process of its own that tells each frame it writes and waits for
    ``go`` to go on; on a pseudo-terminal of its own (``terminal``: its controlling terminal,
    echo off, its output read as it comes), else with stdout and stderr piped."""

    def __init__(self, *args, terminal=False, env=None):
        self.told, told = os.pipe()
        go, self.going = os.pipe()
        code = HOOK.format(before="", told=told, go=go)
        command = [sys.executable, "-c", code, *map(str, args)]
        if terminal:
            self.terminal, slave = pty.openpty()
            attributes = termios.tcgetattr(slave)
            attributes[3] &= ~termios.ECHO
            termios.tcsetattr(slave, termios.TCSANOW, attributes)
            self.process = subprocess.Popen(command, stdin=slave, stdout=slave, stderr=slave, pass_fds=(told, go),
                                            start_new_session=True, preexec_fn=_take_terminal, env=env)
            os.close(slave)
            self.output = []
            self.reader = threading.Thread(target=self._read, daemon=True)
            self.reader.start()
        else:
            self.terminal = None
            self.process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                            pass_fds=(told, go), env=env)
        os.close(told)
        os.close(go)

    def _read(self):
        while True:
            try:
                chunk = os.read(self.terminal, 4096)
            except OSError:         # EIO: no process has the terminal open any more
                return
            if not chunk:
                return
            self.output.append(chunk)

    def frame(self):
        """Wait for the command's next frame (held until ``go``): the frames told so far."""
        ready, _, _ = select.select([self.told], [], [], WAIT)
        assert ready and os.read(self.told, 1) == b"f", "no frame came"
        return True

    def go(self):
        os.write(self.going, b"g")

    def finish(self):
        """(exit status, stdout, stderr) once it has ended, its frames no longer held (on a
        terminal: its output in stderr, once every process has closed the terminal)."""
        os.close(self.going)
        if self.terminal is None:
            out, err = self.process.communicate(timeout=WAIT)
        else:
            self.reader.join(timeout=WAIT)
            assert not self.reader.is_alive(), "the terminal is still open"
            out, err = "", b"".join(self.output).decode().replace("\r\n", "\n")
            os.close(self.terminal)
        status = self.process.wait(timeout=WAIT)
        os.close(self.told)
        return status, out, err


def _sweep_command(spheres, output, *where, frames=40):
    return ["sweep", spheres, "--set", f"materials.left.n=1:100:{frames}", "--set", "render.width=64", "--set",
            "render.height=48", "-o", output, *where]


def _records(output):
    return sorted(json.loads(line)["file"] for line in (output / "frames.jsonl").read_text().splitlines())


def test_the_command_names_the_dashboard_of_its_cluster(capsys, tmp_path, spheres):
    pytest.importorskip("bokeh")                 # which draws the dashboard
    output = tmp_path / "sweep"
    status, out, err = run(capsys, *_sweep_command(spheres, output, "--workers", "2", frames=2))
    assert (status, out) == (0, f"{output / 'sweep.csv'}\n{output / 'contact.png'}\n")
    assert re.fullmatch(r"shadelab: Dask dashboard: http://127\.0\.0\.1:\d+/status\n", err), err


@pytest.mark.parametrize("where", [[], ["--workers", "2"]])
def test_ctrl_c_on_a_terminal_says_one_line_and_leaves_only_complete_frames(tmp_path, spheres, where):
    output = tmp_path / "sweep"
    command = Command(*_sweep_command(spheres, output, *where), "-q", terminal=True)
    command.frame()
    command.go()
    command.frame()
    os.write(command.terminal, b"\x03")          # Ctrl-C: SIGINT to the terminal's process group, the workers too
    assert command.finish() == (130, "", "shadelab: interrupted\n")
    frames = sorted(p.name for p in output.glob("frame_*.png"))
    assert 2 <= len(frames) < 40 and not list(output.glob(".*"))
    for name in frames:
        with Image.open(output / name) as picture:
            picture.load()                                   # complete files
    assert _records(output) == frames                        # each recorded, so a run again keeps them


def test_a_lost_scheduler_is_one_line_and_the_same_command_resumes(capsys, tmp_path, spheres, scheduler):
    scheduler.worker()
    output = tmp_path / "sweep"
    command = Command(*_sweep_command(spheres, output, "--scheduler", scheduler.address))
    command.frame()
    command.go()
    command.frame()
    scheduler.scheduler.process.kill()
    scheduler.scheduler.process.wait()
    assert command.finish() == (2, "", f"shadelab: scheduler: lost the Dask scheduler at {scheduler.address}: 2 of 40 "
                                       f"frames are in {output}; the same command again renders only the other 38\n")
    assert len(_records(output)) == 2
    kept = {name: os.stat(output / name).st_ino for name in _records(output)}
    status, out, err = run(capsys, *_sweep_command(spheres, output))          # here, this time
    assert (status, err) == (0, "") and len(_records(output)) == 40
    assert {name: os.stat(output / name).st_ino for name in kept} == kept     # those two kept, not written again


def test_a_killed_worker_with_q_prints_nothing(tmp_path, spheres, scheduler):
    scheduler.worker()
    scheduler.worker()
    output = tmp_path / "sweep"
    command = Command(*_sweep_command(spheres, output, "--scheduler", scheduler.address, frames=24), "-q")
    command.frame()
    scheduler.workers[0].process.kill()
    command.go()
    assert command.finish() == (0, "", "")
    assert _records(output) == [f"frame_{i:04d}.png" for i in range(24)]


def test_dasks_own_lines_such_as_a_lost_workers_rescheduling_are_not_shown_while_connected(scheduler):
    from shadelab.scale.cluster import connect

    loggers = [logging.getLogger("distributed.client"), logging.getLogger("distributed.scheduler")]
    shown = io.StringIO()
    handler = logging.StreamHandler(shown)      # a handler of their own, as a logging configuration may give them
    for logger in loggers:
        logger.addHandler(handler)
    scheduler.worker()
    try:
        with connect(scheduler=scheduler.address):
            loggers[0].warning("Couldn't gather 1 keys, rescheduling ('frame-3',)")
            loggers[1].critical("Closed comm <BatchedSend: closed> while trying to write [...]")  # a client gone
        assert shown.getvalue() == ""
        loggers[0].warning("Couldn't gather 1 keys, rescheduling ('frame-3',)")       # shown again once done
        loggers[1].critical("Closed comm")
        assert shown.getvalue() == "Couldn't gather 1 keys, rescheduling ('frame-3',)\nClosed comm\n"
    finally:
        for logger in loggers:
            logger.removeHandler(handler)


def test_a_scheduler_without_workers_says_so_after_its_wait(tmp_path, spheres, scheduler):
    output = tmp_path / "sweep"
    command = Command(*_sweep_command(spheres, output, "--scheduler", scheduler.address),
                      env={**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "5s"})
    assert command.finish() == (2, "", f"shadelab: scheduler: no worker joined the Dask scheduler at "
                                       f"{scheduler.address} within 5 s: start workers with `dask worker "
                                       f"{scheduler.address}` where shadelab {shadelab.__version__} is installed "
                                       '(pip install "shadelab[scale]")\n')
    assert not output.exists()


@pytest.mark.parametrize("before, message", [
    (BLOCKED, "no worker of the Dask scheduler at {scheduler} can render: 1 cannot import shadelab ({cannot}): "
              "install shadelab {version} with the same extras where they run"),
    (OLDER, "1 of 1 workers run another shadelab than this process's {version} ({worker} runs 0.0.1): install "
            "shadelab {version} with the same extras on every worker"),
], ids=["without shadelab", "another version"])
def test_workers_that_cannot_render_are_refused_before_any_frame(tmp_path, spheres, scheduler, before, message):
    worker = scheduler.worker(before)
    output = tmp_path / "sweep"
    line = message.format(scheduler=scheduler.address, worker=worker, cannot=CANNOT, version=shadelab.__version__)
    assert Command(*_sweep_command(spheres, output, "--scheduler", scheduler.address)).finish() == (
        2, "", f"shadelab: scheduler: {line}\n")
    assert not output.exists()


def test_a_worker_without_shadelab_beside_a_good_one_is_a_warning(tmp_path, spheres, scheduler):
    broken = scheduler.worker(BLOCKED)
    scheduler.worker()
    output = tmp_path / "sweep"
    status, out, err = Command(*_sweep_command(spheres, output, "--scheduler", scheduler.address, frames=4)).finish()
    assert (status, out) == (0, f"{output / 'sweep.csv'}\n{output / 'contact.png'}\n")
    assert err == f"shadelab: warning: 1 of 2 workers cannot import shadelab ({broken}: {CANNOT}): the work goes to " \
                  "the other 1\n"
    assert _records(output) == [f"frame_{i:04d}.png" for i in range(4)]


# --- the folder: atomic, resumable -----------------------------------------------------------

def test_the_folder_holds_frames_the_table_and_the_contact_sheet(capsys, tmp_path, spheres):
    output = tmp_path / "sweep"
    status, out, err = run(capsys, "sweep", spheres, "--set", "materials.left.n=1,5,20", "--set",
                           "camera.position=[0, 0, 6]:[0, 1, 6]:2", "--set", "render.width=32", "--set",
                           "render.height=16", "-o", output)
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
        return sweep(scene, {"materials.left.n": list(n), "materials.left.ks": [0.2, 0.8], **SMALL}, output=output,
                     progress=False, **options).rendered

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


def test_a_frame_another_version_made_is_rendered_again(tmp_path, spheres):
    output = tmp_path / "sweep"

    def again():
        return sweep(spheres, {"materials.left.n": [1, 5, 20], **SMALL}, output=output, progress=False).rendered

    assert again() == [0, 1, 2]
    records = [json.loads(line) for line in (output / "frames.jsonl").read_text().splitlines()]
    assert [record["version"] for record in records] == [shadelab.__version__] * 3
    records[1]["version"] = "0.0.1"
    (output / "frames.jsonl").write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in records))
    assert again() == [1]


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


class _Started(Exception):
    """Raised where the frames would start to render."""


@pytest.mark.parametrize("command", ["sweep", "animate"])
def test_the_frames_take_no_memory_before_they_render(spheres, monkeypatch, command):
    import tracemalloc

    from shadelab.scale import sweep as sweeping

    def started(frames, *args):
        assert frames.params[-1] is not None
        raise _Started(tracemalloc.get_traced_memory()[1])

    monkeypatch.setattr(sweeping.Frames, "render", started)
    peaks = []
    for count in (100, 2_000):
        tracemalloc.start()
        with pytest.raises(_Started) as stop:
            if command == "sweep":
                shadelab.sweep(spheres, {"materials.left.ks": [k / count for k in range(count)]}, progress=False)
            else:
                shadelab.animate(spheres, {"materials.left.ks": (0, 1)}, frames=count, orbit=360, progress=False)
        tracemalloc.stop()
        peaks.append(stop.value.args[0])
    # each frame's Scene (about 1 KB of its own) is made, checked and dropped; what stays per frame
    # is the value the caller gave and its copy in a list
    assert (peaks[1] - peaks[0]) / (2_000 - 100) < 400, peaks


def _forever():
    """A task that never ends by itself (as a frame of hours)."""
    import threading

    threading.Event().wait()


def test_ctrl_c_kills_the_workers_of_a_local_cluster_rendering_a_frame_that_does_not_end(client):
    from shadelab.scale.cluster import _stop_workers

    cluster = client.cluster
    pids = [nanny.process.process.pid for nanny in cluster.workers.values()]
    busy = [client.submit(_forever, pure=False) for _ in pids]
    client.wait_for_workers(len(pids))
    _stop_workers(cluster)              # returns: it does not wait for the task, which never ends
    for pid in pids:
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)     # reaped: the worker process is gone
    assert all(nanny.status.name == "closed" for nanny in cluster.workers.values())
    assert not any(future.done() and future.status == "finished" for future in busy)
