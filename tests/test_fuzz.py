"""Fuzz of the scene and mesh loaders: mutated example scenes (deleted keys, wrong types, extreme
numbers, deep nesting, control characters) and mutated mesh files (truncated, out-of-range
indices, non-finite vertices, empty) end in a one-line SceneError naming a field, or in a scene
whose tiny render is finite, and print no warning.

Derandomized with bounded example counts, so a run is the same everywhere and takes seconds.
"""

import math
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import shadelab
from shadelab.scene.fields import key, quoted
from shadelab.scene.mesh import load_mesh

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
RENDERERS = ("raster", "raytrace")
FUZZ = settings(derandomize=True, database=None, deadline=None, max_examples=500,
                suppress_health_check=[HealthCheck.too_slow])

# tessellation capped, so that an 8 x 6 render of any example takes milliseconds
CAPS = {"segments": 32, "tube_segments": 16, "subdivisions": 2, "samples": 4}


def _capped(value):
    if isinstance(value, dict):
        return {k: min(v, CAPS[k]) if k in CAPS and isinstance(v, int) else _capped(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_capped(v) for v in value]
    return value


SCENES = {path.name: _capped(tomllib.loads(path.read_text())) for path in sorted(EXAMPLES.glob("*.toml"))}

EXTREMES = [0, -1, 1, 0.5, -0.0, 1e-308, 5e-324, 1e15, 1e30, 1e39, 1e308, -1e308, math.inf, -math.inf, math.nan,
            2 ** 31 - 1, 2 ** 63, -(2 ** 63), 10 ** 30]
HOSTILE = list("ab _-.\"\\\n\r\t\x00\x1b[\x7f\u2028\u202e\u00e9")


class Deep:
    """A value nested ``depth`` arrays (or inline tables) deep, written as text."""

    def __init__(self, depth, tables):
        self.depth, self.tables = depth, tables

    def toml(self):
        if self.tables:
            return "{a = " * self.depth + "1" + "}" * self.depth
        return "[" * self.depth + "]" * self.depth


texts = st.text(st.sampled_from(HOSTILE), max_size=6)
values = st.one_of(
    st.sampled_from(EXTREMES), texts, st.booleans(),
    st.lists(st.sampled_from(EXTREMES), max_size=4),
    st.builds(Deep, st.integers(1, 1500), st.booleans()),
    st.dictionaries(texts, st.sampled_from(EXTREMES), max_size=2),
)


def _inline(value):
    if isinstance(value, Deep):
        return value.toml()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        return ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return quoted(value)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{key(k)} = {_inline(v)}" for k, v in value.items()) + "}"
    return "[" + ", ".join(_inline(v) for v in value) + "]"


def _is_table_array(value):
    return isinstance(value, list) and value and all(isinstance(v, dict) for v in value)


def _dump(table, inline, prefix=()):
    """TOML text of ``table``: every value inline on one line, or with [tables] and [[arrays]]."""
    lines = [f"{key(k)} = {_inline(v)}" for k, v in table.items()
             if inline or not (isinstance(v, dict) or _is_table_array(v))]
    if not inline:
        for k, v in table.items():
            name = ".".join(key(part) for part in (*prefix, k))
            if isinstance(v, dict):
                lines += [f"[{name}]", _dump(v, False, (*prefix, k))]
            elif _is_table_array(v):
                for item in v:
                    lines += [f"[[{name}]]", _dump(item, False, (*prefix, k))]
    return "\n".join(lines)


def _paths(value, prefix=()):
    """Every (container path, key or index) in the nested dicts and lists of ``value``."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for k, v in items:
        yield prefix, k
        yield from _paths(v, (*prefix, k))


def _copy(value):
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_copy(v) for v in value]
    return value


@st.composite
def mutated_scenes(draw):
    name = draw(st.sampled_from(sorted(SCENES)))
    data = _copy(SCENES[name])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(data))
        if not paths:
            break
        where, last = draw(st.sampled_from(paths))
        parent = data
        for step in where:
            parent = parent[step]
        action = draw(st.sampled_from(["delete", "replace", "replace", "add", "rename"]))
        if action == "delete":
            del parent[last]
        elif action == "replace":
            parent[last] = draw(values)
        elif isinstance(parent, dict):
            new = draw(texts)
            if action == "add":
                parent.setdefault(new, draw(values))
            elif new not in parent:
                parent[new] = parent.pop(last)
    return name, _dump(data, draw(st.booleans()))


def _refused_in_one_line(error, source=None):
    message = str(error)
    assert message.isprintable(), message          # one line, no control characters
    assert error.field, message
    if source:
        assert message.startswith(f"{source}: "), message


def _renders_finitely(scene, source=None):
    for renderer in RENDERERS:
        try:
            image = shadelab.render(scene, width=8, height=6, samples=1, max_depth=1, renderer=renderer,
                                    progress=False)
        except shadelab.SceneError as error:
            _refused_in_one_line(error, source)
            continue
        assert image.shape == (6, 8, 3)
        assert np.all(np.isfinite(image)), renderer


@FUZZ
@given(mutated_scenes())
def test_a_mutated_example_scene_is_refused_in_one_line_or_renders_finitely(case):
    name, text = case
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene = shadelab.parse_scene(text, source=name, base=EXAMPLES)
        except shadelab.SceneError as error:
            _refused_in_one_line(error, name)
            event("refused")
        else:
            _renders_finitely(scene, name)
            event("rendered")
    assert not caught, [str(w.message) for w in caught]


# --- mesh files ------------------------------------------------------------------------------

BALL = trimesh.creation.icosphere(subdivisions=1)
BAD_INDICES = [-5, -1, len(BALL.vertices), 2 ** 31 - 1]
BAD_COORDINATES = [math.nan, math.inf, -math.inf, 1e300, -1e20]


def _ply(vertices, faces):
    header = (f"ply\nformat ascii 1.0\nelement vertex {len(vertices)}\nproperty float x\nproperty float y\n"
              f"property float z\nelement face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    return (header + "".join(f"{x!r} {y!r} {z!r}\n" for x, y, z in vertices.tolist())
            + "".join(f"3 {a} {b} {c}\n" for a, b, c in faces.tolist())).encode()


def _obj(vertices, faces):
    return ("".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in vertices.tolist())
            + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces.tolist())).encode()


def _trimesh_export(file_type):
    def write(vertices, faces):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return trimesh.Trimesh(vertices, faces, process=False).export(file_type=file_type)
    return write


WRITERS = {"ply": _ply, "obj": _obj, "glb": _trimesh_export("glb"), "stl": _trimesh_export("stl")}


@st.composite
def mutated_meshes(draw):
    suffix = draw(st.sampled_from(sorted(WRITERS)))
    vertices, faces = BALL.vertices.copy(), BALL.faces.copy()
    kind = draw(st.sampled_from(["index", "coordinate", "empty", "truncate", "bytes", "none"]))
    if kind == "index" and suffix != "stl":       # an STL has no indices
        faces[draw(st.integers(0, len(faces) - 1)), draw(st.integers(0, 2))] = draw(st.sampled_from(BAD_INDICES))
    elif kind == "coordinate":
        vertices[draw(st.integers(0, len(vertices) - 1)), draw(st.integers(0, 2))] = draw(
            st.sampled_from(BAD_COORDINATES))
    elif kind == "empty":
        faces = faces[:0]
        vertices = vertices[:draw(st.integers(0, 3))]
    data = WRITERS[suffix](vertices, faces)
    if kind == "truncate":
        data = data[:draw(st.integers(0, len(data) - 1))]
    elif kind == "bytes":
        data = bytearray(data)
        for _ in range(draw(st.integers(1, 8))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
        data = bytes(data)
    return suffix, data


@pytest.fixture(scope="module")
def mesh_folder(tmp_path_factory):
    return tmp_path_factory.mktemp("meshes")


@FUZZ
@given(case=mutated_meshes())
def test_a_mutated_mesh_file_is_refused_in_one_line_or_renders_finitely(mesh_folder, case):
    suffix, data = case
    path = mesh_folder / f"mesh.{suffix}"
    path.write_bytes(data)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            mesh = load_mesh(path)
        except shadelab.SceneError as error:
            _refused_in_one_line(error)
            assert error.field == "path"
            event("refused")
        else:
            assert len(mesh.faces) and np.all(np.isfinite(mesh.vertices)) and np.all(np.isfinite(mesh.normals))
            assert mesh.faces.min() >= 0 and mesh.faces.max() < len(mesh.vertices)
            scene = shadelab.Scene(camera=shadelab.Camera(position=[0, 0, 4]),
                                   lights=[shadelab.PointLight(position=[2, 2, 4])],
                                   objects=[shadelab.MeshObject(mesh=mesh)])
            _renders_finitely(scene)
            event("rendered")
    assert not caught, [str(w.message) for w in caught]


# --- command-line values: --set, --orbit, --fps, --aov ---------------------------------------------

KEYS = ["materials.left.ks", "materials.left.n", "lights[0].intensity", "camera.position", "render.shading",
        "objects[0].radius"]
COUNTS = [2, 3, 0, 1, -1, 1.5, 10 ** 7, 2 ** 63 - 1, "x"]
numbers = st.sampled_from(EXTREMES).map(_inline)
set_values = st.one_of(
    st.builds(_inline, values),
    st.lists(st.builds(_inline, values), min_size=1, max_size=3).map(",".join),
    st.tuples(numbers, numbers, st.sampled_from(COUNTS)).map(lambda t: f"{t[0]}:{t[1]}:{t[2]}"),
    st.tuples(st.builds(_inline, values), st.builds(_inline, values)).map(lambda t: f"{t[0]}..{t[1]}"),
)
options = st.one_of(
    st.tuples(st.just("--set"), st.tuples(st.sampled_from(KEYS), set_values).map("=".join)),
    st.tuples(st.just("--orbit"), numbers | texts),
    st.tuples(st.just("--fps"), numbers | texts),
    st.tuples(st.just("--aov"), texts | st.sampled_from(["diffuse", "../../x", "a/b", "all", "fatt_0,/"])),
)
TINY = {"render": ["--width", "4", "--height", "3"],
        "sweep": ["--set", "render.width=4", "--set", "render.height=3"],
        "animate": ["--frames", "2", "--set", "render.width=4", "--set", "render.height=3"]}
TAKES = {"render": {"--aov"}, "sweep": {"--set"}, "animate": {"--set", "--orbit", "--fps"}}


@pytest.fixture(scope="module")
def output_folder(tmp_path_factory):
    return tmp_path_factory.mktemp("outputs")


@settings(FUZZ, max_examples=200)
@given(command=st.sampled_from(sorted(TINY)), chosen=st.lists(options, min_size=1, max_size=3))
def test_a_hostile_command_line_value_is_refused_in_one_line_or_renders(output_folder, command, chosen):
    import contextlib
    import io

    from shadelab.cli import main

    arguments = [part for option, value in chosen if option in TAKES[command] for part in (option, value)]
    output = output_folder / ("out.png" if command == "render" else "out.gif" if command == "animate" else "out")
    where = [] if command == "render" else ["--workers", "1"]
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            status = main([command, str(EXAMPLES / "slide14_specular_n.toml"), *arguments, *TINY[command],
                           "-o", str(output), *where, "-q"])
        except SystemExit as stop:          # argparse's own refusals
            status = stop.code
    err = err.getvalue()
    assert status in (0, 2), err
    if status == 2:
        assert err.startswith("shadelab: ") and err.count("\n") == 1 and err[:-1].isprintable(), err
        event("refused")
    else:
        assert err == ""
        event("rendered")
