"""A render's memory, estimated before it starts, and the refusal of what does not fit."""

import re
import tracemalloc

import numpy as np
import pytest

import shadelab
from shadelab.rendering import budget
from shadelab.cli import main
from shadelab.scene.objects import OBJECT_TYPES

OBJECTS = [shadelab.Sphere(subdivisions=3), shadelab.Plane(subdivisions=5), shadelab.Box(),
           shadelab.Cylinder(segments=17), shadelab.Torus(segments=9, tube_segments=7),
           shadelab.MeshObject.from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])]


def test_every_kind_of_object_knows_its_triangles_before_it_makes_them():
    assert {type(obj) for obj in OBJECTS} == set(OBJECT_TYPES.values())
    for obj in OBJECTS:
        assert obj.triangle_count() == len(obj.tessellate().faces), type(obj).__name__


@pytest.mark.parametrize("renderer", ["raster", "raytrace", "pathtrace"])
@pytest.mark.parametrize("aovs", [False, True])
def test_the_estimate_holds_a_renders_peak(renderer, aovs):
    scene = shadelab.Scene(render=shadelab.RenderSettings(width=160, height=120, renderer=renderer, max_depth=2),
                           lights=[shadelab.PointLight(position=[2, 2, 2])], camera=shadelab.Camera(position=[0, 0, 5]),
                           objects=[shadelab.Torus(segments=200, tube_segments=100)])
    estimate = sum(part[0] for part in budget.estimate(scene, renderer, 160, 120, aovs))
    tracemalloc.start()
    shadelab.render(scene, aovs=aovs, progress=False)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < estimate < 4 * peak + (64 << 20)


@pytest.mark.parametrize("scene, message", [
    (shadelab.Scene(render=shadelab.RenderSettings(width=16384, height=16384)),
     r"^render\.width: the render needs about [\d,]+ MiB \(16384 x 16384 pixels: [\d,]+ MiB\), more than the 1,024 MiB "
     r"allowed \(--max-memory to allow more\)$"),
    (shadelab.Scene(objects=[shadelab.Sphere(), shadelab.Torus(segments=4096, tube_segments=4096)]),
     r"^objects\[1\]: the render needs about [\d,]+ MiB \(33,554,432 triangles: [\d,]+ MiB\), more than the 1,024 MiB "
     r"allowed \(--max-memory to allow more\)$"),
])
def test_a_render_that_does_not_fit_is_refused_before_it_starts(scene, message):
    tracemalloc.start()
    with pytest.raises(shadelab.SceneError, match=message):
        shadelab.render(scene, max_memory=1 << 30, progress=False)
    assert tracemalloc.get_traced_memory()[1] < 1 << 20, "nothing was allocated"
    tracemalloc.stop()


def test_the_command_line_refuses_with_one_line_and_takes_max_memory(capsys, tmp_path):
    scene = tmp_path / "big.toml"
    scene.write_text("[render]\nwidth = 400\nheight = 300\n[[objects]]\ntype = \"sphere\"\n")
    output = tmp_path / "big.png"
    assert main(["render", str(scene), "-o", str(output), "--max-memory", "1M", "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"shadelab: {scene}: render.width: the render needs about ") and err.count("\n") == 1
    assert not output.exists()
    assert main(["render", str(scene), "-o", str(output), "--max-memory", "2G", "-q"]) == 0
    assert output.exists()
    with pytest.raises(SystemExit) as stopped:
        main(["render", str(scene), "-o", str(output), "--max-memory", "lots"])
    assert stopped.value.code == 2
    assert capsys.readouterr().err == "shadelab: --max-memory: expected a size such as 512M or 8G, got 'lots'\n"


def test_without_a_limit_the_machines_free_memory_is_the_limit(monkeypatch):
    monkeypatch.setattr(budget, "available_memory", lambda: 1 << 20)
    with pytest.raises(shadelab.SceneError, match=r"more than the 1 MiB free \(--max-memory to allow more\)$"):
        shadelab.render(shadelab.Scene(), progress=False)
    assert np.asarray(shadelab.render(shadelab.Scene(), max_memory=1 << 30, progress=False)).shape == (480, 640, 3)


def test_a_pixel_that_is_not_a_finite_number_is_reported_with_where_it_is():
    import warnings

    scene = shadelab.Scene(render=shadelab.RenderSettings(width=8, height=6), camera=shadelab.Camera(position=[0, 0, 4]),
                           objects=[shadelab.Sphere(radius=1)])
    packed = shadelab.pack(scene)
    packed.materials[:, shadelab.packed.KA] = np.inf              # past what any scene key allows
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        image = shadelab.render(scene, packed=packed._replace(ambient=np.ones(3)), progress=False)
    bad = ~np.isfinite(image).all(axis=-1)
    y, x = np.argwhere(bad)[0]
    assert 0 < bad.sum() < bad.size
    assert [str(w.message) for w in caught] == [f"{bad.sum()} pixels are not finite numbers (the first at pixel "
                                                f"x = {x}, y = {y})"]


def test_the_command_line_gives_a_warning_one_line(capsys, tmp_path):
    scene = tmp_path / "emitter.toml"
    scene.write_text('[render]\nwidth = 4\nheight = 4\nrenderer = "pathtrace"\nsamples = 2\n'
                     '[materials.m]\nki = 1e308\nkd = 0.9\n[[objects]]\ntype = "box"\nsize = [9, 9, 9]\nmaterial = "m"\n')
    status = main(["render", str(scene), "-o", str(tmp_path / "out.png"), "-q"])
    err = capsys.readouterr().err
    if status == 2:                      # refused as a scene key, which is as good
        assert err.count("\n") == 1 and "ki" in err
    else:
        assert status == 0 and err.startswith("shadelab: warning: ") and err.count("\n") == 1


def test_the_tracers_exact_spheres_and_planes_hold_no_triangles():
    scene = shadelab.Scene(objects=[shadelab.Sphere(subdivisions=8), shadelab.Plane(subdivisions=1024)])
    assert [part[1] for part in budget.estimate(scene, "raytrace", 64, 48)] == ["render.width", "render.width"]
    assert budget.estimate(scene, "raster", 64, 48)[0][1] == "objects[1]"


LIMITED = """
import resource, sys
from shadelab.cli import main
_, hard = resource.getrlimit(resource.RLIMIT_AS)
resource.setrlimit(resource.RLIMIT_AS, ({limit}, hard))
sys.exit(main(sys.argv[1:]))
"""


def _under_an_address_space_limit(tmp_path, *arguments, room=1 << 30):
    """``shadelab ARGUMENTS`` in a process whose RLIMIT_AS leaves it ``room`` bytes more than
    it holds at the start: (exit status, stdout, stderr)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    source = str(Path(shadelab.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([source, os.environ.get("PYTHONPATH", "")])}
    start = subprocess.run([sys.executable, "-c", "from shadelab.rendering import budget; print(budget._fields("
                            "'/proc/self/status')['VmSize'])"], capture_output=True, text=True, check=True, env=env)
    limit = int(start.stdout) * 2 + room      # the command imports more than the probe: room either way
    done = subprocess.run([sys.executable, "-c", LIMITED.format(limit=limit), *map(str, arguments)],
                          capture_output=True, text=True, cwd=tmp_path, timeout=300, env=env)
    return done.returncode, done.stdout, done.stderr


def test_an_address_space_limit_is_the_memory_free(tmp_path):
    scene = tmp_path / "big.toml"
    scene.write_text('[render]\nwidth = 16384\nheight = 16384\n[[objects]]\ntype = "sphere"\n')
    status, out, err = _under_an_address_space_limit(tmp_path, "render", scene, "-o", tmp_path / "big.png")
    assert (status, out) == (2, ""), err
    assert re.fullmatch(rf"shadelab: {re.escape(str(scene))}: render\.width: the render needs about 12,290 MiB "
                        r"\(16384 x 16384 pixels: 12,288 MiB\), more than the [\d,]+ MiB free \(--max-memory to "
                        r"allow more\)\n", err), err
    free = int(re.search(r"more than the ([\d,]+) MiB free", err).group(1).replace(",", ""))
    assert free < 4096
    assert not (tmp_path / "big.png").exists()


def test_a_memory_error_all_the_same_is_one_line_naming_the_field(tmp_path):
    scene = tmp_path / "big.toml"
    scene.write_text('[render]\nwidth = 16384\nheight = 16384\n[[objects]]\ntype = "sphere"\n')
    status, out, err = _under_an_address_space_limit(tmp_path, "render", scene, "-o", tmp_path / "big.png",
                                                     "--max-memory", "1T", "-q")
    assert (status, out, err) == (2, "", f"shadelab: {scene}: render.width: the render ran out of memory (16384 x "
                                         "16384 pixels: about 12,288 MiB)\n")
    assert not (tmp_path / "big.png").exists()


def test_the_least_of_the_limits_is_the_memory_free(monkeypatch):
    import resource

    monkeypatch.setattr(budget, "_fields", lambda path: {"MemAvailable": 8 << 30, "VmSize": 3 << 30,
                                                          "VmData": 1 << 30})
    limits = {resource.RLIMIT_AS: (4 << 30, resource.RLIM_INFINITY),
              resource.RLIMIT_DATA: (resource.RLIM_INFINITY, resource.RLIM_INFINITY)}
    monkeypatch.setattr(resource, "getrlimit", limits.__getitem__)
    monkeypatch.setattr(budget, "_cgroup_room", lambda: None)
    assert budget.available_memory() == 1 << 30                 # RLIMIT_AS less VmSize
    limits[resource.RLIMIT_DATA] = (1 << 29, resource.RLIM_INFINITY)
    assert budget.available_memory() == 0                       # RLIMIT_DATA less VmData, at least 0
    limits[resource.RLIMIT_DATA] = (resource.RLIM_INFINITY, resource.RLIM_INFINITY)
    monkeypatch.setattr(budget, "_cgroup_room", lambda: 1 << 20)
    assert budget.available_memory() == 1 << 20                 # memory.max less memory.current


@pytest.mark.parametrize("version", ["2", "1"])
def test_the_cgroups_limit_less_its_use_is_read_from_either_version(tmp_path, version):
    if version == "2":
        line, folder, limit, usage = "0::/user.slice/job\n", "user.slice/job", "memory.max", "memory.current"
    else:
        line, folder = "12:pids:/other\n5:cpuset,memory:/user.slice/job\n", "memory/user.slice/job"
        limit, usage = "memory.limit_in_bytes", "memory.usage_in_bytes"
    proc, root = tmp_path / "cgroup", tmp_path / "fs"
    proc.write_text(line)
    assert budget._cgroup_room(proc, root) is None                             # no such files: no limit known
    (root / folder).mkdir(parents=True)
    (root / folder / limit).write_text(f"{3 << 30}\n")
    (root / folder / usage).write_text(f"{1 << 30}\n")
    assert budget._cgroup_room(proc, root) == 2 << 30
    (root / folder / usage).write_text(f"{4 << 30}\n")
    assert budget._cgroup_room(proc, root) == 0                                # over its limit: at least 0
    (root / folder / limit).write_text("max\n" if version == "2" else "garbage\n")
    assert budget._cgroup_room(proc, root) is None


def test_a_cgroup_path_of_the_host_is_looked_for_at_the_mount(tmp_path):
    proc, root = tmp_path / "cgroup", tmp_path / "fs"
    proc.write_text("4:memory:/docker/0123abcd\n")               # as a container sees it, its own mount at the root
    (root / "memory").mkdir(parents=True)
    (root / "memory" / "memory.limit_in_bytes").write_text(f"{1 << 30}\n")
    (root / "memory" / "memory.usage_in_bytes").write_text(f"{1 << 28}\n")
    assert budget._cgroup_room(proc, root) == 3 << 28
