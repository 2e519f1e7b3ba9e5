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
from typing import NamedTuple

from .fields import SceneError, key, quoted
from .file import check_known_keys, file_fields
from .objects import MeshObject

# A field's path: (lights|objects)[index].key, materials.NAME.key or (render|radiosity|camera).key.
FORMS = "ambient.intensity, render.*, radiosity.*, camera.*, materials.NAME.*, lights[J].*, objects[K].*"
FIELD_PATH = re.compile(r"(lights|objects)\[(\d{1,9})\]\.(\w+)|materials\.(.+)\.(\w+)|(render|radiosity|camera)\.(\w+)",
                   re.ASCII)


class Located(NamedTuple):
    """Where a field is: ``part`` holds it under ``key``; ``where`` is the part's own path
    (``lights[1]``, ``materials.left``, ``camera``); the part is ``holder`` of the Scene
    (lights, objects, materials, render, radiosity or camera), at ``entry`` there (an index,
    a material's name, None for a single part)."""

    part: object
    key: str
    where: str
    holder: str
    entry: object

    def changes(self, scene, new):
        """The Scene's constructor arguments that put ``new`` in the part's place in ``scene``."""
        if self.entry is None:
            return {self.holder: new}
        if self.holder == "materials":
            return {"materials": {**scene.materials, self.entry: new}}
        parts = getattr(scene, self.holder)
        return {self.holder: parts[:self.entry] + [new] + parts[self.entry + 1:]}


def field_value(scene, field):
    """The value of ``field`` (its path) in ``scene``."""
    if field == "ambient.intensity":
        return scene.ambient
    at = locate(scene, field)
    check_known_keys({at.key: None}, [f.name for f in file_fields(type(at.part))], at.where)
    return getattr(at.part, at.key)


def with_field(scene, field, value, base="."):
    """``scene`` with ``field`` (its path) set to ``value``; a mesh object's ``path`` is
    relative to the folder ``base``. Raises SceneError naming the field."""
    if field == "ambient.intensity":
        return dataclasses.replace(scene, ambient=value)
    at = locate(scene, field)
    return dataclasses.replace(scene, **at.changes(scene, edited(at, value, lambda path: Path(base) / path)))


def edited(at, value, file):
    """The part of ``at`` (a Located) with its field set to ``value``; a mesh object's ``path``
    is the file ``file(value)``, read again when the mesh is packed."""
    if at.key == "path" and isinstance(at.part, MeshObject):
        if not isinstance(value, str):
            raise SceneError(f"expected the path of a mesh file, got {value!r}", f"{at.where}.path")
        return rebuilt(at.part, {"path": str(file(value)), "mesh": None}, at.where)
    check_known_keys({at.key: value}, [f.name for f in file_fields(type(at.part))], at.where)
    return rebuilt(at.part, {at.key: value}, at.where)


def rebuilt(part, changes, where):
    """``part`` with the fields ``changes`` (a dict) replaced, through its constructor (its
    checks); a SceneError names the field inside ``where`` (``lights[1]``)."""
    try:
        return dataclasses.replace(part, **changes)
    except SceneError as error:
        raise error.within(where) from None
    except TypeError as error:      # a constructor argument the checks did not foresee
        raise SceneError(str(error), f"{where}.{next(iter(changes))}") from None


def locate(scene, field, forms=FORMS):
    """The Located of ``field`` (a path) in ``scene``: the only reading of a field's path.
    ``forms``: the paths the caller takes, as the error for any other names them."""
    match = FIELD_PATH.fullmatch(field) if isinstance(field, str) else None
    if not match:
        named = field_name(field) if isinstance(field, str) else None
        raise SceneError(f"unknown field (expected one of {forms})", named)
    many, index, name, material, material_key, single, single_key = match.groups()
    if single:
        return Located(getattr(scene, single), single_key, single, single, None)
    if material is not None:
        material = _material_name(material, field)
        where = f"materials.{key(material)}"
        if material not in scene.materials:
            known = ", ".join(quoted(m) for m in scene.materials) or "none are defined"
            raise SceneError(f"no material named {quoted(material)} (known: {known})", where)
        return Located(scene.materials[material], material_key, where, "materials", material)
    parts, index = getattr(scene, many), int(index)
    where = f"{many}[{index}]"
    if index >= len(parts):
        raise SceneError(f"no such {many[:-1]} (the scene has {len(parts)})", where)
    return Located(parts[index], name, where, many, index)


def field_name(name):
    """``name`` (a field's path as given) as an error names a field: itself where it is
    printable text, else quoted (``"ks\\n"``, ``""``)."""
    return name if name.isprintable() and name.strip() == name and name else quoted(name)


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

