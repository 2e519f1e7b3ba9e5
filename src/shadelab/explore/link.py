"""The page's state as a link: a query string a teacher can read, share and open again.

    lesson=slide14_specular&materials.right.n=200&view=specular

First the base: ``lesson=NAME`` (and ``panel=K`` past the first panel), ``scene=FILE`` (a scene
file under the root folder), or nothing for the scene the explorer started with; then
``lights=N`` where lights were added or removed; then every field whose value differs from the
base's, as ``ExplorerState.set`` names it, ``field=value`` (the value as JSON, a string bare
where it reads as no other value; every number, the camera's too, in the shortest form that
reads back as the same float, so the link restores the picture exactly); then the display
keys that differ from what the base shows (not the viewport: the size is the page's own).
Restoring opens the base and applies each field through ``ExplorerState.set``, so a bad value
gets the same one-line error as an edit, and the state is unchanged by a link that is refused.
An uploaded scene has no link (None): it is on no one else's disk.
"""

import json
from urllib.parse import parse_qsl, quote

from ..scene.edit import field_name, locate
from ..scene.fields import SceneError
from ..scene.file import RGB_KEYS, file_fields
from . import lessons
from .caps import MAX_LIGHTS
from .display import DISPLAY_KEYS
from .protocol import MAX_WHOLE, check_json, parse_json, shown_value
from .state import MESH_MATERIAL, UPLOADED, ExplorerState, mesh_materials, value_of

MAX_LINK = 8192             # characters of a link's query string
MAX_LINK_FIELDS = 256       # its key=value pairs
BASE_KEYS = ("lesson", "panel", "scene")
LINK_DISPLAY = tuple(key for key in DISPLAY_KEYS if key != "viewport")
IGNORED = ("token",)        # the page's own key, which it keeps in the address


def query(state):
    """The link of ``state`` (an ExplorerState): its query string, without a leading "?"; None
    for an uploaded scene."""
    if state.base == UPLOADED:
        return None
    pairs = []
    if state.base is not None:
        kind, *where = state.base
        pairs.append((kind, where[0]))
        if kind == "lesson" and where[1]:
            pairs.append(("panel", where[1]))
    scratch = _opened_like(state)
    scene = state.scene
    if len(scene.lights) != len(scratch.scene.lights):
        pairs.append(("lights", len(scene.lights)))
        _light_count(scratch, len(scene.lights), "lights")
    for fields in _fields(scene):
        whole = fields[0] == "ambient.intensity" or MESH_MATERIAL.fullmatch(fields[0])   # no part of locate's
        at = None if whole else locate(scene, fields[0])
        if at is not None and at.part is locate(scratch.scene, fields[0]).part:
            continue                # a part left as it was opened (edits replace parts, never change them)
        for field in fields:
            value = value_of(scene, field)
            if value != value_of(scratch.scene, field):
                value = _grey(field.rpartition(".")[2], value)
                pairs.append((field, value))
                scratch.set(field, parse_value(_text(value), field))
    display, opened = state.display, scratch.display
    for key in LINK_DISPLAY:
        value, base = getattr(display, key), getattr(opened, key)
        if value != base:
            pairs.append((key, "all" if key == "light" and value is None else list(value) if key == "pair" else value))
    return "&".join(f"{quote(key, safe='[]*')}={quote(_text(value), safe='[],:')}" for key, value in pairs)


def restore(state, text):
    """Put ``state`` in the state of the link ``text`` (a query string, "?" optional); returns
    True (the controls change). A SceneError names the key of the first refused pair, and
    leaves ``state`` as it was."""
    pairs = _pairs(text)
    saved = state.saved()
    try:
        _open_base(state, pairs)
        display = {}
        for key, value in pairs.items():
            if key in BASE_KEYS:
                continue
            if key == "lights":
                _light_count(state, value, key)
            elif key in LINK_DISPLAY:
                display[key] = value
            else:
                state.set(key, value)
        state.set_display(**display)
    except SceneError:
        state.restore(saved)
        raise
    return True


def parse_value(text, field):
    """The value of a link's ``text`` for ``field``: JSON, or else the text itself (a bare
    string), its numbers checked as a message's are."""
    try:
        value = parse_json(text)
    except json.JSONDecodeError:
        return text
    except RecursionError:
        raise SceneError("nested too deeply", field) from None
    check_json(value, field)
    return value


def _pairs(text):
    """{key: value} of a link's query string, each key once, within MAX_LINK and MAX_LINK_FIELDS."""
    if not isinstance(text, str):
        raise SceneError(f"expected the query string of a link, got {shown_value(text)}", "query")
    if len(text) > MAX_LINK:
        raise SceneError(f"too long ({len(text)} characters, at most {MAX_LINK})", "query")
    try:
        raw = parse_qsl(text.removeprefix("?"), keep_blank_values=True, max_num_fields=MAX_LINK_FIELDS)
    except ValueError:
        raise SceneError(f"more than {MAX_LINK_FIELDS} fields", "query") from None
    pairs = {}
    for key, value in raw:
        if key in IGNORED:
            continue
        name = field_name(key)
        if key in pairs:
            raise SceneError("given twice", name)
        pairs[key] = parse_value(value, name)
    return pairs


def _open_base(state, pairs):
    if "lesson" in pairs and "scene" in pairs:
        raise SceneError("a link has one base: lesson= or scene=", "scene")
    if "panel" in pairs and "lesson" not in pairs:
        raise SceneError("only with lesson=", "panel")
    if "lesson" in pairs:
        try:
            lessons.open_lesson(state, pairs["lesson"], pairs.get("panel"))
        except SceneError as error:
            raise SceneError(error.reason, "lesson" if error.field == "name" else error.field) from None
    elif "scene" in pairs:
        if not isinstance(pairs["scene"], str):
            raise SceneError(f"expected the path of a scene file, got {shown_value(pairs['scene'])}", "scene")
        try:
            state.open(pairs["scene"])
        except SceneError as error:
            raise SceneError(error.reason, "scene", error.source) from None
    else:
        state.open_scene(*state.first)


def _opened_like(state):
    """A state of the scene and display ``state`` opened with, to compare and edit."""
    scratch = ExplorerState(state.initial, state.root)
    scratch.display = state.initial_display
    return scratch


def _light_count(state, count, key):
    """Add lights (as the page's button does) or remove the last ones until there are ``count``."""
    if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= MAX_LIGHTS:
        raise SceneError(f"expected a number of lights from 0 to {MAX_LIGHTS}, got {shown_value(count)}", key)
    while len(state.scene.lights) < count:
        state.handle({"op": "add_light"})
    while len(state.scene.lights) > count:
        state.handle({"op": "remove_light", "index": len(state.scene.lights) - 1})


def _fields(scene):
    """Every field of ``scene`` a link may set, part by part (a list of fields for each), in
    the order a link sets them: the renderer first (it brings its own sample count), a light's
    kind before its other fields."""
    groups = [["render.renderer"] + [f"render.{f.name}" for f in file_fields(type(scene.render))
                                     if f.name != "renderer"]]
    groups += [[f"{part}.{f.name}" for f in file_fields(type(getattr(scene, part)))]
               for part in ("radiosity", "camera")]
    groups.append(["ambient.intensity"])
    groups += [[f"lights[{j}].type"] + [f"lights[{j}].{f.name}" for f in file_fields(type(light))]
               for j, light in enumerate(scene.lights)]
    groups += [[f"materials.{name}.{f.name}" for f in file_fields(type(material))]
               for name, material in scene.materials.items()]
    groups += [[f"objects[{k}].{f.name}" for f in file_fields(type(obj))] for k, obj in enumerate(scene.objects)]
    groups += [[f"objects[{k}].materials[{i}].{f.name}" for f in file_fields(type(material))]
               for k, i, material, _ in mesh_materials(scene)]
    return groups


def _grey(key, value):
    """An RGB value (of a field ``key``) of three equal channels as one number (as a scene file
    writes it)."""
    if key in RGB_KEYS and isinstance(value, list) and len(set(value)) == 1:
        return value[0]
    return value


def _text(value):
    """A link's text of ``value``: a string bare where it reads as no other value, else JSON
    (a whole number without its ".0")."""
    if isinstance(value, str):
        try:
            json.loads(value)
        except json.JSONDecodeError:
            return value
    return json.dumps(_whole(value), separators=(",", ":"))


def _whole(value):
    if isinstance(value, list):
        return [_whole(v) for v in value]
    if isinstance(value, float) and value.is_integer() and abs(value) <= MAX_WHOLE:
        return int(value)
    return value
