"""Scene files: TOML (read with tomllib) to Scene and back, and the wording of their errors.

Every key is a constructor argument of the part it describes; a key that is none, a value of
the wrong kind or out of range stops the load with a SceneError naming the file and the field
(``scene.toml: lights[1].direction: must not be the zero vector (it has no direction)``).
Arrays of tables are counted from 0, as ``lights[0]`` is the first ``[[lights]]``; a key that
is not bare is quoted as TOML writes it (``materials."a b".ka``).
"""

import dataclasses
import math
import re
import tomllib
from pathlib import Path

import numpy as np

from .camera import Camera
from .fields import SceneError, describe, key, quoted
from .lights import LIGHT_TYPES
from .material import Material
from .objects import OBJECT_TYPES, MeshObject
from .scene import RadiositySettings, RenderSettings, Scene

TOP_LEVEL = ("render", "radiosity", "camera", "ambient", "lights", "materials", "objects")
NOT_IN_FILES = {"mesh"}   # constructor arguments only Python code can give
MAX_NESTING = 32          # arrays and inline tables inside one another (a scene needs 2)


def load_scene(path):
    """Read a scene file; raises SceneError naming the file and the field."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError("file not found", source=path) from None
    except (OSError, UnicodeDecodeError) as error:
        raise SceneError(f"cannot read the file: {error}", source=path) from None
    return parse_scene(text, source=path, base=path.parent)


def parse_scene(text, source="<string>", base=".", mesh_path=None):
    """A Scene from TOML text; mesh paths are relative to ``base``. ``mesh_path(base, path,
    field)``, if given, turns each mesh path as written into the file to read, or raises
    SceneError (the explorer refuses paths outside its folder this way)."""
    try:
        _check_nesting(text)
        data = tomllib.loads(text)
    except SceneError as error:
        raise error.in_file(source) from None
    except ValueError as error:     # TOMLDecodeError, or an integer of more digits than Python converts
        raise SceneError(f"invalid TOML: {error}", source=source) from None
    try:
        return _scene(data, Path(base), mesh_path or (lambda folder, path, field: folder / path))
    except SceneError as error:
        raise error.in_file(source) from None


# a string or comment (one left open ends with its line, so the scan stays linear), or one
# character that opens or closes a value, a key or a line
_TOKEN = re.compile(r"""
    \"\"\"(?:[^\\]|\\.?)*?(?:\"\"\"|\Z) | '''.*?(?:'''|\Z)
    | "(?:[^"\\\n]|\\.?)*(?:"|(?=\n)|\Z) | '[^'\n]*(?:'|(?=\n)|\Z)
    | \#[^\n]* | [\[\]{}=\n]""", re.DOTALL | re.VERBOSE)
_HEADER = re.compile(r"\[(\[?)([^\]\n]*)\]?\]?[^\n]*")


def _check_nesting(text):
    """SceneError naming the key of the first value in TOML ``text`` that nests arrays and
    inline tables more than MAX_NESTING deep, before tomllib (which recurses once per level)
    reads it. A lexical scan: strings and comments are skipped, a ``[`` that starts a
    statement is a table header."""
    depth, table, name, line, position, arrays = 0, None, None, 0, 0, {}
    while token := _TOKEN.search(text, position):
        mark, position = token.group(), token.end()
        if depth == 0 and mark == "\n":
            name, line = None, position
        elif depth == 0 and mark == "=" and name is None:
            name = text[line:token.start()].strip()
        elif depth == 0 and mark == "[" and name is None:
            header = _HEADER.match(text, token.start())
            table = header.group(2).strip()
            if header.group(1):
                arrays[table] = arrays.get(table, -1) + 1
                table = f"{table}[{arrays[table]}]"
            position = header.end()
        elif mark in ("[", "{"):
            depth += 1
            if depth > MAX_NESTING:
                field = ".".join(part for part in (table, name) if part)
                raise SceneError(f"arrays and inline tables nested more than {MAX_NESTING} deep", field or None)
        elif mark in ("]", "}") and depth:
            depth -= 1


def _scene(data, base, mesh_path):
    check_known_keys(data, TOP_LEVEL, None)
    render = _build(RenderSettings, _table(data, "render"), "render")
    radiosity = _build(RadiositySettings, _table(data, "radiosity"), "radiosity")
    camera = _build(Camera, _table(data, "camera"), "camera")
    ambient = data.get("ambient", {"intensity": 0.0})
    if not isinstance(ambient, dict):
        ambient = {"intensity": ambient}
    check_known_keys(ambient, ("intensity",), "ambient")
    materials = {}
    for name, table in _table(data, "materials").items():
        where = f"materials.{key(name)}"
        materials[name] = _build(Material, _as_table(table, where), where)
    lights = [_typed(LIGHT_TYPES, table, f"lights[{i}]") for i, table in enumerate(_array(data, "lights"))]
    objects = []
    for i, table in enumerate(_array(data, "objects")):
        table = dict(_as_table(table, f"objects[{i}]"))
        if table.get("type") == "mesh" and isinstance(table.get("path"), str):
            table["path"] = str(mesh_path(base, table["path"], f"objects[{i}].path"))
        objects.append(_typed(OBJECT_TYPES, table, f"objects[{i}]"))
    return Scene(render=render, radiosity=radiosity, camera=camera, ambient=ambient.get("intensity", 0.0),
                 lights=lights, materials=materials, objects=objects)


def _table(data, key):
    return _as_table(data.get(key, {}), key)


def _as_table(value, where):
    if not isinstance(value, dict):
        raise SceneError(f"expected a table, got {type(value).__name__}", where)
    return value


def _array(data, key):
    value = data.get(key, [])
    if not isinstance(value, list):
        raise SceneError(f"expected an array of tables ([[{key}]]), got {type(value).__name__}", key)
    return value


def _typed(kinds, table, where):
    table = _as_table(table, where)
    if "type" not in table:
        raise SceneError(f"missing required field (one of {' | '.join(kinds)})", f"{where}.type")
    kind = table["type"]
    if not isinstance(kind, str) or kind not in kinds:
        shown = quoted(kind) if isinstance(kind, str) else describe(kind)
        raise SceneError(f"unknown type {shown} (expected one of {' | '.join(kinds)})", f"{where}.type")
    return _build(kinds[kind], {k: v for k, v in table.items() if k != "type"}, where)


def file_fields(cls):
    """The dataclass fields of ``cls`` that a scene file may set."""
    return [f for f in dataclasses.fields(cls) if f.name not in NOT_IN_FILES]


def _build(cls, table, where):
    names = [f.name for f in file_fields(cls)]
    check_known_keys(table, names + (["type"] if cls in (*LIGHT_TYPES.values(), *OBJECT_TYPES.values()) else []), where)
    for f in file_fields(cls):
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        if required and f.name not in table and not (cls is MeshObject and f.name == "path"):
            raise SceneError("missing required field", f"{where}.{f.name}")
    try:
        return cls(**table)
    except SceneError as error:
        raise error.within(where) from None
    except TypeError as error:  # a constructor argument the checks did not foresee
        raise SceneError(str(error), where) from None


def check_known_keys(table, names, where):
    """SceneError naming the first key of ``table`` not in ``names``."""
    for name in table:
        if name not in names:
            field = f"{where}.{key(name)}" if where else key(name)
            raise SceneError(f"unknown key (expected one of {', '.join(names)})", field)


# --- writing ---------------------------------------------------------------------------------

def dump_scene(scene):
    """The TOML text of ``scene``; ``load_scene`` of it renders the same image."""
    materials = dict(scene.materials)
    lines = [_section("render", _values(scene.render)), _section("radiosity", _values(scene.radiosity)),
             _section("camera", _values(scene.camera)),
             _section("ambient", {"intensity": scene.ambient})]
    kinds = {cls: name for name, cls in LIGHT_TYPES.items()}
    for light in scene.lights:
        lines.append(_section("[lights]", {"type": kinds[type(light)], **_values(light)}))
    object_tables = []
    kinds = {cls: name for name, cls in OBJECT_TYPES.items()}
    for index, obj in enumerate(scene.objects):
        values = _values(obj)
        if isinstance(obj.material, Material):
            name = next((n for n, m in materials.items() if m is obj.material), f"material{index}")
            materials[name] = obj.material
            values["material"] = name
        if values.get("material") is None:
            values.pop("material", None)
        if isinstance(obj, MeshObject):
            if obj.path is None:
                raise SceneError("a mesh given as arrays cannot be written to a scene file", f"objects[{index}]")
            values["path"] = str(Path(obj.path).resolve())
        object_tables.append(_section("[objects]", {"type": kinds[type(obj)], **values}))
    for name, material in materials.items():
        lines.append(_section(f"materials.{key(name)}", _values(material)))
    return "\n".join(lines + object_tables)


ALWAYS_WRITTEN = ("color", "ka", "kd", "ks", "n")   # a material's lecture parameters


def _values(part):
    """The fields of a scene part that differ from their defaults (and a material's lecture
    parameters always)."""
    values = {}
    for f in file_fields(type(part)):
        value = getattr(part, f.name)
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            values[f.name] = value
            continue
        if _numeric(value) and _numeric(default):
            same = np.array_equal(*np.broadcast_arrays(np.asarray(value, dtype=float), np.asarray(default, dtype=float)))
        else:
            same = value == default
        if not same or (isinstance(part, Material) and f.name in ALWAYS_WRITTEN):
            values[f.name] = value
    return values


def _numeric(value):
    return isinstance(value, (int, float, np.ndarray, list, tuple)) and not isinstance(value, bool)


RGB_KEYS = ("intensity", "color", "specular_color", "background")


def _section(name, values):
    """A TOML table; ``name`` = "[objects]" gives an element of an array of tables. An RGB value
    with three equal channels is written as one number."""
    body = [f"{key(k)} = {_toml(v[0] if k in RGB_KEYS and np.ndim(v) == 1 and np.all(v == v[0]) else v)}"
            for k, v in values.items() if v is not None]
    return "\n".join([f"[{name}]"] + body) + "\n"


def _toml(value):
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return repr(value) if math.isfinite(value) else ("inf" if value > 0 else "-inf") if value == value else "nan"
    if isinstance(value, (str, Path)):
        return quoted(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml(v) for v in list(value)) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")
