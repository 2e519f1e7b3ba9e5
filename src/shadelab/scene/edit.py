"""One field of a Scene read or replaced by its path, written as errors name fields:
``ambient.intensity``, ``render.shading``, ``radiosity.hemicube``, ``camera.position``,
``materials.left.ks`` (a name that is not bare quoted as TOML writes it, ``materials."a b".ks``),
``lights[0].intensity``, ``objects[2].center``.

The part holding the field is rebuilt through its own constructor and the Scene around it
through its own, so a bad value gets the SceneError a scene file would
(``materials.left.ks: must be between 0 and 1, got 2``). Parts are replaced, never changed in
place: the Scene given stays as it was.
"""

import dataclasses
import re
import tomllib
from pathlib import Path

from .fields import SceneError, key, quoted
from .file import check_known_keys, file_fields
from .objects import MeshObject

# A field's path: (lights|objects)[index].key, materials.NAME.key or (render|radiosity|camera).key.
FORMS = "ambient.intensity, render.*, radiosity.*, camera.*, materials.NAME.*, lights[J].*, objects[K].*"
FIELD_PATH = re.compile(r"(lights|objects)\[(\d{1,9})\]\.(\w+)|materials\.(.+)\.(\w+)|(render|radiosity|camera)\.(\w+)",
                   re.ASCII)


def field_value(scene, field):
    """The value of ``field`` (its path) in ``scene``."""
    if field == "ambient.intensity":
        return scene.ambient
    part, name, where, _ = _locate(scene, field)
    check_known_keys({name: None}, [f.name for f in file_fields(type(part))], where)
    return getattr(part, name)


def with_field(scene, field, value, base="."):
    """``scene`` with ``field`` (its path) set to ``value``; a mesh object's ``path`` is
    relative to the folder ``base``. Raises SceneError naming the field."""
    if field == "ambient.intensity":
        return dataclasses.replace(scene, ambient=value)
    part, name, where, place = _locate(scene, field)
    if name == "path" and isinstance(part, MeshObject):
        if not isinstance(value, str):
            raise SceneError(f"expected the path of a mesh file, got {value!r}", field)
        return place(rebuilt(part, {"path": str(Path(base) / value), "mesh": None}, where))
    check_known_keys({name: value}, [f.name for f in file_fields(type(part))], where)
    return place(rebuilt(part, {name: value}, where))


def rebuilt(part, changes, where):
    """``part`` with the fields ``changes`` (a dict) replaced, through its constructor (its
    checks); a SceneError names the field inside ``where`` (``lights[1]``)."""
    try:
        return dataclasses.replace(part, **changes)
    except SceneError as error:
        raise error.within(where) from None
    except TypeError as error:      # a constructor argument the checks did not foresee
        raise SceneError(str(error), f"{where}.{next(iter(changes))}") from None


def _locate(scene, field):
    """(part, key, where, place) for ``field``: the part holding it, the key in that part,
    the part's own path, and ``place(new_part)``, the Scene with the part replaced."""
    match = FIELD_PATH.fullmatch(field) if isinstance(field, str) else None
    if not match:
        raise SceneError(f"unknown field (expected one of {FORMS})", field if isinstance(field, str) else None)
    many, index, name, material, material_key, single, single_key = match.groups()
    if single:
        return getattr(scene, single), single_key, single, lambda new: dataclasses.replace(scene, **{single: new})
    if material is not None:
        material = _material_name(material, field)
        where = f"materials.{key(material)}"
        if material not in scene.materials:
            known = ", ".join(quoted(m) for m in scene.materials) or "none are defined"
            raise SceneError(f"no material named {quoted(material)} (known: {known})", where)
        return (scene.materials[material], material_key, where,
                lambda new: dataclasses.replace(scene, materials={**scene.materials, material: new}))
    parts, index = getattr(scene, many), int(index)
    where = f"{many}[{index}]"
    if index >= len(parts):
        raise SceneError(f"no such {many[:-1]} (the scene has {len(parts)})", where)
    return (parts[index], name, where,
            lambda new: dataclasses.replace(scene, **{many: parts[:index] + [new] + parts[index + 1:]}))


def _material_name(text, field):
    """A material's name as a path writes it: bare, or a quoted TOML string."""
    if text[:1] not in "\"'":
        return text
    try:
        name = tomllib.loads(f"name = {text}")["name"]
    except tomllib.TOMLDecodeError:
        raise SceneError(f"malformed material name {text} (expected a bare name or a quoted TOML string)",
                         field) from None
    return name

