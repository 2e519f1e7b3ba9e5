"""One page's explorer state: a Scene, its packed arrays, what the page shows, and the edits.

Every browser tab (and every notebook widget) owns one ``ExplorerState``. An edit names a field
by its scene-file path and gives the new value::

    {"op": "set", "field": "materials.left.ks", "value": 0.5}
    {"op": "set", "field": "lights[0].attenuation", "value": [1, 0.1, 0]}
    {"op": "set", "field": "render.shading", "value": "gouraud"}

The part is rebuilt through its own constructor, so a bad value is refused with the same
SceneError a scene file would get (``materials.left.ks: must be between 0 and 1, got 2``) and
the state stays as it was. Parts are replaced, never changed in place, so a snapshot taken for a
render stays valid while later edits arrive.

Besides the edits, ``display`` says what the page shows (and the device pixels it has for the
picture, ``viewport``) and ``camera`` turns, moves and magnifies the camera (``move_camera``);
lessons (``lessons.py``), links (``link.py``) and uploads (``upload.py``) open scenes
(``open_scene``), as ``open`` opens a scene file of the root folder.

Packing is done once per geometry: an edit of a material, a light, the ambient light or the
camera goes through the PackedScene's own ``with_material``, ``with_lights`` and
``with_camera``; an edit of an object (its tessellation, its placement, its material) or of
what the packing depends on (the renderer, the seed) marks it stale and ``packed_arrays``
packs again.
"""

import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..model import FACTOR_NAMES
from ..packed import PackedScene, pack, packing
from ..scene.edit import FIELD_PATH, rebuilt
from ..scene.fields import SceneError, quoted
from ..scene.file import check_known_keys, file_fields, load_scene, parse_scene
from ..scene.lights import LIGHT_TYPES, PointLight
from ..scene.material import BOUNDS, SPECULAR_MODELS, Material
from ..scene.objects import MeshObject, Plane, Sphere
from ..scene.scene import GAMMAS, RENDERERS, SHADING_MODES, RenderSettings, Scene
from ..vec import unit

# What a request may ask for: more would stall the page (and every other tab of the server).
CAPS = {"width": 2048, "height": 2048, "samples": 64, "max_depth": 8, "depth": 8,
        "subdivisions": 7, "segments": 2048, "tube_segments": 1024, "hemicube": 512}
CAPS_BY_KIND = {(Plane, "subdivisions"): 512}
MAX_LIGHTS = 16         # lights a page may add up to
DEFAULT_SUBDIVISIONS = 2    # of the default scene's spheres: 320 triangles, facets a class can see
MAX_VIEWPORT = 65536    # device pixels a page may say it has on a side (the picture stays within CAPS)
SAMPLE_CAPS = {"raytrace": 16, "pathtrace": 4096}       # render.samples by renderer (others: the ray tracer's)
PATH_SAMPLES = 256      # paths per pixel the path tracer refines to, at least, when the page switches to it

VIEWS = ("image", "ambient", "diffuse", "specular", "normal", *FACTOR_NAMES, "clipped", "depth")
PER_LIGHT = FACTOR_NAMES                                      # views that need one light
SPLIT_BY_LIGHT = ("diffuse", "specular")                      # views of all lights or one
GAINS = (1, 2, 4, 8, 16, 32)
DISPLAY_KEYS = ("view", "light", "compare", "pair", "gain", "viewport")
MAX_MESSAGE = 64 * 1024      # characters of a message
MAX_UPLOAD = 16 * 1024 * 1024      # bytes of the files of one upload, together (and so of each)
MAX_UPLOAD_FILES = 16              # files in one upload
MAX_UPLOAD_MESSAGE = 4 * MAX_UPLOAD // 3 + MAX_MESSAGE     # characters of an upload's message (base64)
ORBIT_MAX, PAN_MAX, ZOOM_MAX = 360, 10, 100      # one camera message's degrees, picture heights and factor
MAX_NESTING = 3              # levels of lists and objects in a message, the message itself the first
MAX_WHOLE = 2 ** 53          # the largest whole number of a message (every one up to it is exact as a float)
# The keys each operation's message may hold, besides "op" and "seq" (the page's count of its
# messages, given back in the replies).
MESSAGES = {"set": ("field", "value", "preview"), "display": DISPLAY_KEYS, "add_light": (),
            "remove_light": ("index",), "open": ("path",), "reset": (), "probe": ("x", "y", "shading"),
            "scene_toml": (), "png": (), "camera": ("orbit", "pan", "zoom", "reset", "preview"),
            "lessons": (), "lesson": ("name", "panel"), "upload": ("files",), "link": ("query",), "hello": ()}
ALL_SUBDIVISIONS = "objects[*].subdivisions"      # the field of every sphere's tessellation at once



@dataclasses.dataclass(frozen=True)
class Display:
    """What the page shows: the final image or one term (``view``, of light ``light`` or all
    lights when None), or with ``compare`` flat, Gouraud and Phong side by side and the
    difference of the shading modes ``pair`` times ``gain``. ``viewport``: the device pixels
    (width, height) the page has for the picture, or None (the scene's own render size)."""

    view: str = "image"
    light: int | None = None
    compare: bool = False
    pair: tuple = ("gouraud", "phong")
    gain: int = 4
    viewport: tuple | None = None


SAVED = ("scene", "packed", "display", "initial", "initial_packed", "initial_display", "base")   # ExplorerState.saved
UPLOADED = ("upload",)      # the base of a scene the page uploaded


class Snapshot(NamedTuple):
    """An immutable view of a state at one moment, for a render in another thread."""

    scene: Scene
    packed: PackedScene | None
    display: Display
    version: int
    buffers: dict


class ExplorerState:
    """The scene of one page and what it shows; ``root`` is the only folder it reads files from.

    ``initial`` is the scene as opened and ``initial_display`` what it showed (``reset`` returns
    to them); ``base`` says where it came from, for the page's link (``link.py``): None (the
    scene the state was made with, ``first``), ("scene", a path relative to the root),
    ("lesson", name, panel) or UPLOADED."""

    def __init__(self, scene, root=".", packed=None):
        self.root = Path(root).resolve()
        self.first = scene, packed          # the scene the state was made with
        self.version = 0
        self.buffers = {}       # the rasterizer's visibility buffers, kept for re-shading (views.py)
        self.display = Display()
        self.open_scene(scene, packed)

    @classmethod
    def from_file(cls, path):
        """The state of a scene file; its folder becomes the root."""
        path = Path(path)
        return cls(load_scene(path), path.resolve().parent)

    def reset(self):
        """Back to the scene and display as opened (the page's viewport stays)."""
        self.scene, self.packed = self.initial, self.initial_packed
        self.display = dataclasses.replace(self.initial_display, viewport=self.display.viewport)
        self.version += 1

    def open_scene(self, scene, packed=None, base=None, display=None):
        """Replace the scene by ``scene`` (its packed arrays ``packed`` if known), opened from
        ``base`` (see the class), showing ``display`` (a dict of ``set_display``'s keys)."""
        self.initial, self.initial_packed, self.base = named_materials(scene), packed, base
        self.scene, self.packed = self.initial, packed
        self.display = Display(viewport=self.display.viewport)
        self.set_display(**display or {})
        self.initial_display = dataclasses.replace(self.display, viewport=None)

    def saved(self):
        """What ``restore`` needs to put the state back as it is now."""
        return {key: getattr(self, key) for key in SAVED}

    def restore(self, saved):
        """Put the state back as it was when ``saved`` was taken."""
        self.__dict__.update(saved)
        self.version += 1

    def snapshot(self):
        return Snapshot(self.scene, self.packed, self.display, self.version, self.buffers)

    def packed_arrays(self):
        """The packed arrays of the current scene, packing it if an edit made them stale."""
        if self.packed is None:
            self.packed = pack(self.scene)
        return self.packed

    # --- the protocol ----------------------------------------------------------------------

    def handle(self, message):
        """Apply one edit message (a dict, see ``parse_message``); returns True when the
        controls must be rebuilt (a light added, removed or of another kind, a scene opened)."""
        op = message.get("op")
        if op == "set":
            return self.set(_required(message, "field", str), _required(message, "value", object))
        if op == "display":
            self.set_display(**{k: message[k] for k in DISPLAY_KEYS if k in message})
            return False
        if op == "add_light":
            if len(self.scene.lights) >= MAX_LIGHTS:
                raise SceneError(f"the explorer allows at most {MAX_LIGHTS} lights", "lights")
            self._replace_scene(lights=self.scene.lights + [PointLight(position=[2, 2, 2], intensity=0.5)])
            return True
        if op == "remove_light":
            index = self._index(_required(message, "index", int), self.scene.lights, "lights")
            self._replace_scene(lights=self.scene.lights[:index] + self.scene.lights[index + 1:])
            if self.display.light is not None and self.display.light >= len(self.scene.lights):
                self.display = dataclasses.replace(self.display, light=None)
            return True
        if op == "open":
            self.open(_required(message, "path", str))
            return True
        if op == "reset":
            self.reset()
            return True
        if op == "camera":
            self.move_camera(**{k: message[k] for k in ("orbit", "pan", "zoom", "reset") if k in message})
            return message.get("preview") is not True      # the camera's controls show where it went
        raise _unknown_operation(op)

    def move_camera(self, orbit=None, pan=None, zoom=None, reset=None):
        """Turn the camera about look_at (``orbit``: [yaw, pitch] degrees, Camera.orbit), move it
        (``pan``: [dx, dy] in picture heights, positive moving the scene right and up) and
        magnify (``zoom``: a factor, > 1 nearer), in that order; or (``reset``: true) go back
        to the camera of the scene as opened."""
        camera = self.scene.camera
        if reset is not None:
            if reset is not True or orbit is not None or pan is not None or zoom is not None:
                raise SceneError("expected true, alone (the camera of the scene as opened)", "reset")
            camera = self.initial.camera
        if orbit is not None:
            yaw, pitch = _pair(orbit, "orbit", "[yaw, pitch] in degrees", ORBIT_MAX)
            camera = camera.orbit(yaw, pitch)
        if pan is not None:
            dx, dy = _pair(pan, "pan", "[dx, dy] in picture heights", PAN_MAX)
            height = camera.view_height()
            camera = _moved(camera.pan, -dx * height, -dy * height)
        if zoom is not None:
            if isinstance(zoom, bool) or not isinstance(zoom, (int, float)) or not 1 / ZOOM_MAX <= zoom <= ZOOM_MAX:
                raise SceneError(f"expected a factor between {1 / ZOOM_MAX:g} and {ZOOM_MAX}, got {shown_value(zoom)}",
                                 "zoom")
            camera = _moved(camera.zoom, zoom)
        self._replace_scene(camera=camera)

    def set(self, field, value):
        """Set one field (its scene-file path) to ``value``; see the module docstring."""
        scene = self.scene
        if field == "ambient.intensity":
            self._replace_scene(ambient=value)
            return False
        if field == ALL_SUBDIVISIONS:
            spheres = [i for i, obj in enumerate(scene.objects) if isinstance(obj, Sphere)]
            if not spheres:
                raise SceneError("the scene has no sphere", field)
            objects = list(scene.objects)
            for i in spheres:
                objects[i] = _rebuilt(objects[i], "subdivisions", value, f"objects[{i}]")
            self._replace_scene(objects=objects)
            return False
        match = FIELD_PATH.fullmatch(field)
        if not match:
            raise SceneError("unknown field (expected ambient.intensity, render.*, radiosity.*, camera.*, "
                             f"materials.NAME.*, lights[J].*, objects[K].*, {ALL_SUBDIVISIONS})", field_name(field))
        many, index, key, material, material_key, single, single_key = match.groups()
        if single:
            part = getattr(scene, single)
            new = _rebuilt(part, single_key, value, single)
            if single_key == "renderer":
                new = _samples_for(new)
            self._replace_scene(**{single: new})
            return single_key == "renderer"             # each renderer's own controls come and go
        if material is not None:
            if material not in scene.materials:
                raise SceneError(f'no material named "{material}"', field)
            old = scene.materials[material]
            new = _rebuilt(old, material_key, value, f"materials.{material}")
            self._replace_scene(materials={**scene.materials, material: new}, patch_material=(material, new))
            return False
        parts = getattr(scene, many)
        index = self._index(int(index), parts, many)
        where = f"{many}[{index}]"
        if many == "lights":
            new = _light_of_kind(parts[index], value, where) if key == "type" else _rebuilt(parts[index], key, value, where)
        else:
            new = self._object(parts[index], key, value, where)
        self._replace_scene(**{many: parts[:index] + [new] + parts[index + 1:]})
        return key in ("type", "material")

    def set_display(self, view=None, light=None, compare=None, pair=None, gain=None, viewport=None):
        """Change what the page shows; any argument left None keeps its value (light = "all"
        chooses all lights)."""
        display = self.display
        if view is not None:
            display = dataclasses.replace(display, view=_choice(view, "view", VIEWS))
        if light is not None:
            if light == "all":
                display = dataclasses.replace(display, light=None)
            else:
                display = dataclasses.replace(display, light=self._index(light, self.scene.lights, "light"))
        if compare is not None:
            if not isinstance(compare, bool):
                raise SceneError(f"expected true or false, got {compare!r}", "compare")
            display = dataclasses.replace(display, compare=compare)
        if pair is not None:
            if not isinstance(pair, list) or len(pair) != 2:
                raise SceneError("expected two shading modes, as [\"gouraud\", \"phong\"]", "pair")
            display = dataclasses.replace(display, pair=tuple(_choice(m, "pair", SHADING_MODES) for m in pair))
        if gain is not None:
            if gain not in GAINS or isinstance(gain, bool):
                raise SceneError(f"expected one of {', '.join(map(str, GAINS))}, got {gain!r}", "gain")
            display = dataclasses.replace(display, gain=int(gain))
        if viewport is not None:
            display = dataclasses.replace(display, viewport=_viewport(viewport))
        self.display = display
        self.version += 1

    def open(self, path):
        """Replace the scene by the scene file ``path`` (inside the root folder)."""
        file = confined(self.root, path, "path")
        if file.suffix != ".toml":
            raise SceneError(f"refused: {quoted(path)} is not a scene file (*.toml)", "path")
        try:
            text = file.read_text(encoding="utf-8")
        except OSError as error:       # the cause, not the server's own path to the file
            raise SceneError(f"cannot read the file: {(error.strerror or 'unreadable').lower()}", "path",
                             source=path) from None
        except UnicodeDecodeError:
            raise SceneError("cannot read the file: it is not UTF-8 text", "path", source=path) from None
        scene = parse_scene(text, source=path, base=file.parent,
                            mesh_path=lambda folder, mesh, field: confined(self.root, folder / mesh, field, shown=mesh))
        try:
            check_caps(scene)
        except SceneError as error:
            raise error.in_file(path) from None
        self.open_scene(scene, base=("scene", file.relative_to(self.root).as_posix()))

    def scene_files(self):
        """The scene files a page may open: *.toml in the root folder, by name."""
        try:
            return sorted(p.name for p in self.root.glob("*.toml") if p.is_file())[:200]
        except OSError:
            return []

    # --- the parts -------------------------------------------------------------------------

    def _object(self, obj, key, value, where):
        if key == "path":
            if not isinstance(obj, MeshObject):
                raise SceneError("only a mesh object has a path", f"{where}.path")
            if not isinstance(value, str):
                raise SceneError(f"expected the path of a mesh file, got {value!r}", f"{where}.path")
            file = confined(self.root, value, f"{where}.path")
            try:
                return dataclasses.replace(obj, path=str(file), mesh=None)
            except SceneError as error:
                raise error.within(where) from None
        return _rebuilt(obj, key, value, where)

    def _index(self, index, parts, name):
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(parts):
            raise SceneError(f"no such index {index!r} (there are {len(parts)})", name)
        return index

    def _replace_scene(self, patch_material=None, **changes):
        """Swap in a scene with ``changes``, updating or dropping the packed arrays to match."""
        scene = dataclasses.replace(self.scene, **changes)
        packed = self.packed
        if packed is not None:
            if "objects" in changes or ("render" in changes and packing(scene) != packing(self.scene)):
                packed = None
            elif "lights" in changes or "ambient" in changes:
                packed = packed.with_lights(scene.lights, scene.ambient)
            elif "camera" in changes:
                packed = packed.with_camera(scene.camera)
            elif patch_material is not None:
                packed = packed.with_material(*patch_material)
        self.scene, self.packed = scene, packed
        self.version += 1


def value_of(scene, field):
    """The value (as ``jsonable`` gives it) of ``field`` in ``scene``, the field named as
    ``ExplorerState.set`` takes it (a light's ``type`` is its kind's name); a SceneError if
    ``scene`` has no such field."""
    if field == "ambient.intensity":
        return jsonable(scene.ambient)
    part, key = part_of(scene, field)
    kinds = {cls: kind for kind, cls in LIGHT_TYPES.items()}
    if key == "type" and type(part) in kinds:
        return kinds[type(part)]
    if part is None or key not in [f.name for f in file_fields(type(part))]:
        raise SceneError("no such field in the scene", field)
    return jsonable(getattr(part, key))


def part_of(scene, field):
    """(the part of ``scene`` that holds ``field``, the field's key in it): the part None when
    ``scene`` has none of that name or index (and for ambient.intensity, which is no part)."""
    match = FIELD_PATH.fullmatch(field)
    if not match:
        if field == "ambient.intensity":
            return None, "intensity"
        raise SceneError("unknown field", field_name(field))
    many, index, key, material, material_key, single, single_key = match.groups()
    if single:
        return getattr(scene, single), single_key
    if material is not None:
        return scene.materials.get(material), material_key
    parts = getattr(scene, many)
    return (parts[int(index)] if int(index) < len(parts) else None), key


def default_scene():
    """The lecture's three spheres with the first row of slide 14's parameters (the specular
    figure): ka = 0.4, ks = 0.8 and n = 20, 5, 40 from left to right, Ia = 0.5, IL = 0.8; each
    sphere of DEFAULT_SUBDIVISIONS (320 triangles), so that flat shading shows its facets and
    Gouraud its Mach bands beside Phong (as in the section 9.5 figure)."""
    from ..figures import slide14_specular

    scene = slide14_specular().rows[0][0].scene
    return dataclasses.replace(scene, objects=[dataclasses.replace(obj, subdivisions=DEFAULT_SUBDIVISIONS)
                                               for obj in scene.objects])


def named_materials(scene):
    """``scene`` with every material an object holds given a name in ``scene.materials`` (as
    ``dump_scene`` names them), so the page can address each one as ``materials.NAME``."""
    materials, objects = dict(scene.materials), []
    for index, obj in enumerate(scene.objects):
        if isinstance(obj.material, Material):
            name = next((n for n, m in materials.items() if m is obj.material), None)
            if name is None:
                name = f"object{index}"
                while name in materials:
                    name += "_"
                materials[name] = obj.material
            obj = dataclasses.replace(obj, material=name)
        objects.append(obj)
    return dataclasses.replace(scene, materials=materials, objects=objects)


def confined(root, path, field, shown=None):
    """``path`` (relative to ``root`` unless absolute) resolved, refused unless inside ``root``
    (and refused if it holds a character that is not printable, a NUL or a line break)."""
    if any(not c.isprintable() for c in str(path)):
        raise SceneError(f"refused: {quoted(shown or path)} holds a character that is not printable", field)
    root = Path(root).resolve()
    resolved = (root / path).resolve()
    if not resolved.is_relative_to(root):
        raise SceneError(f"refused: {quoted(shown or path)} is outside the scene folder {quoted(root)} "
                         "(the explorer reads no file outside it)", field)
    return resolved


def parse_message(text):
    """One text message of the page -> a dict with an "op" and only the keys of that operation
    (``MESSAGES``), its numbers within what a float holds (a whole number within 2^53), nested
    at most MAX_NESTING deep, at most MAX_MESSAGE characters long (an upload MAX_UPLOAD_MESSAGE);
    a SceneError naming the field otherwise."""
    if not isinstance(text, str):
        raise SceneError("expected a text message holding a JSON object", "message")
    if len(text) > MAX_UPLOAD_MESSAGE:
        raise SceneError(f"too long ({len(text)} characters, at most {MAX_MESSAGE}, an upload at most "
                         f"{MAX_UPLOAD_MESSAGE})", "message")
    try:
        message = parse_json(text)
    except json.JSONDecodeError as error:
        raise SceneError(f"malformed JSON: {error}", "message") from None
    except RecursionError:
        raise SceneError(f"nested too deeply (at most {MAX_NESTING} levels)", "message") from None
    if len(text) > MAX_MESSAGE and not (isinstance(message, dict) and message.get("op") == "upload"):
        raise SceneError(f"too long ({len(text)} characters, at most {MAX_MESSAGE})", "message")
    if not isinstance(message, dict) or not isinstance(message.get("op"), str):
        raise SceneError('expected a JSON object with an "op", as {"op": "set", "field": ..., "value": ...}',
                         "message")
    op = message["op"]
    if op not in MESSAGES:
        raise _unknown_operation(op)
    for key, value in message.items():
        field = field_name(message["field"] if key == "value" and isinstance(message.get("field"), str) else key)
        if key not in MESSAGES[op] and key not in ("op", "seq"):
            raise SceneError(f"unknown key (expected one of {', '.join(('op', 'seq', *MESSAGES[op]))})", field)
        check_json(value, field)
    for key, kind in (("seq", int), ("preview", bool)):
        if message.get(key) is not None and (not isinstance(message[key], kind) or
                                              (kind is int and isinstance(message[key], bool))):
            raise SceneError(f"expected {'a whole number' if kind is int else 'true or false'}, got "
                             f"{shown_value(message[key])}", key)
    if message.get("shading") is not None:
        _choice(message["shading"], "shading", SHADING_MODES)
    return message


def parse_json(text):
    """The value of JSON ``text``, a number that no float holds left as an _Unrepresentable (its
    text) for ``check_json`` to refuse; json.JSONDecodeError or RecursionError otherwise."""
    return json.loads(text, parse_int=_whole, parse_float=_real, parse_constant=_Unrepresentable)


class _Unrepresentable(str):
    """A number of a message that no float holds (its text), which ``check_json`` refuses."""


def _whole(text):
    digits = len(text.lstrip("-"))
    return int(text) if digits <= 16 and abs(int(text)) <= MAX_WHOLE else _Unrepresentable(text)


def _real(text):
    value = float(text)
    return value if math.isfinite(value) else _Unrepresentable(text)


def check_json(value, field):
    """SceneError naming ``field`` for a number in ``value`` that no float holds, or for
    lists and objects nested deeper than MAX_NESTING (the message itself the first level)."""
    stack = [(value, 2)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, _Unrepresentable):
            digits = len(value.lstrip("-"))
            if value.lstrip("-").isdigit():
                raise SceneError(f"a whole number of {digits} digits is too large to compute with "
                                 f"(at most 2^53 = {MAX_WHOLE})", field)
            if value[-1:].isdigit():
                raise SceneError(f"{shown_value(str(value))} is too large a number (at most {sys.float_info.max:g})",
                                 field)
            raise SceneError(f"expected a finite number, got {value}", field)
        if isinstance(value, (list, dict)):
            if depth > MAX_NESTING:
                raise SceneError(f"nested too deeply (at most {MAX_NESTING} levels)", field)
            stack.extend((item, depth + 1) for item in (value.values() if isinstance(value, dict) else value))


def field_name(name):
    """``name`` (from a message) as an error names a field: itself where it is printable text,
    else quoted (``"ks\\n"``, ``""``)."""
    return name if name.isprintable() and name.strip() == name and name else quoted(name)


def _unknown_operation(op):
    return SceneError(f"unknown operation {shown_value(op)} (expected one of {', '.join(MESSAGES)})", "op")


def shown_value(value):
    """A value of a message as an error shows it, on one line: as JSON writes it (a string
    quoted and escaped), at most 60 characters of it."""
    text = value if isinstance(value, str) else json.dumps(value)
    text = text[:60] + ("..." if len(text) > 60 else "")
    return quoted(text) if isinstance(value, str) else text


def _required(message, key, kind):
    if key not in message:
        raise SceneError("missing", key)
    if not isinstance(message[key], kind) or (kind is int and isinstance(message[key], bool)):
        raise SceneError(f"expected {'a whole number' if kind is int else 'a string'}, got "
                         f"{shown_value(message[key])}", key)
    return message[key]


def _choice(value, field, options):
    if not isinstance(value, str) or value not in options:
        raise SceneError(f"expected one of {' | '.join(options)}, got {shown_value(value)}", field)
    return value


def _viewport(value):
    """A display's viewport: [width, height], whole device pixels from 1 to MAX_VIEWPORT, as a
    tuple within CAPS (the largest picture of the scene's aspect in it is within CAPS too)."""
    if (not isinstance(value, list) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, int) for v in value)):
        raise SceneError(f"expected [width, height] in device pixels, got {shown_value(value)}", "viewport")
    for v, side in zip(value, ("width", "height")):
        if not 1 <= v <= MAX_VIEWPORT:
            raise SceneError(f"the {side} must be between 1 and {MAX_VIEWPORT}, got {v}", "viewport")
    return tuple(min(v, CAPS[side]) for v, side in zip(value, ("width", "height")))


def _pair(value, field, what, bound):
    """Two numbers of a camera message, each within +-``bound``."""
    if (not isinstance(value, list) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise SceneError(f"expected {what}, got {shown_value(value)}", field)
    if any(abs(v) > bound for v in value):
        raise SceneError(f"each must be between -{bound} and {bound}, got {shown_value(value)}", field)
    return value


def _moved(move, *args):
    """The camera ``move(*args)`` makes, its refusal naming the camera's field."""
    try:
        return move(*args)
    except SceneError as error:
        raise error.within("camera") from None


def _cap(part, key):
    """The most the explorer allows for field ``key`` of ``part`` (None: no cap)."""
    if isinstance(part, RenderSettings) and key == "samples":
        return SAMPLE_CAPS.get(part.renderer, SAMPLE_CAPS["raytrace"])
    return CAPS_BY_KIND.get((type(part), key), CAPS.get(key))


def check_caps(scene):
    """SceneError naming the first field of ``scene`` (a scene file the page opens) beyond what
    the explorer allows (``CAPS``, ``MAX_LIGHTS``)."""
    if len(scene.lights) > MAX_LIGHTS:
        raise SceneError(f"the explorer allows at most {MAX_LIGHTS} lights, got {len(scene.lights)}", "lights")
    parts = [(scene.render, "render"), (scene.radiosity, "radiosity")]
    parts += [(part, f"{many}[{i}]") for many in ("lights", "objects") for i, part in enumerate(getattr(scene, many))]
    for part, where in parts:
        for f in file_fields(type(part)):
            _check_cap(part, f.name, getattr(part, f.name), f"{where}.{f.name}")


def _check_cap(part, key, value, field):
    cap = _cap(part, key)
    if cap is not None and isinstance(value, (int, float)) and not isinstance(value, bool) and value > cap:
        raise SceneError(f"the explorer allows at most {cap}, got {value:g} (more would take too long to render)",
                         field)


def _samples_for(settings):
    """``settings`` (of a renderer just chosen) with samples within its cap, and at least
    PATH_SAMPLES for the path tracer."""
    samples = min(settings.samples, _cap(settings, "samples"))
    if settings.renderer == "pathtrace":
        samples = max(samples, PATH_SAMPLES)
    return dataclasses.replace(settings, samples=samples)


def _rebuilt(part, key, value, where):
    """``part`` with field ``key`` set to ``value``, through its constructor (its checks),
    within the explorer's caps."""
    check_known_keys({key: value}, [f.name for f in file_fields(type(part))], where)
    _check_cap(part, key, value, f"{where}.{key}")
    return rebuilt(part, {key: value}, where)


def _light_of_kind(light, kind, where):
    """``light`` as another kind, keeping what the kinds share and placing what they do not."""
    if not isinstance(kind, str) or kind not in LIGHT_TYPES:
        raise SceneError(f"unknown type {kind!r} (expected one of {' | '.join(LIGHT_TYPES)})", f"{where}.type")
    values = {f.name: getattr(light, f.name) for f in file_fields(type(light))}
    position = values.get("position", values.get("start"))
    if position is None:
        position = -4.0 * np.asarray(values["direction"])
    direction = values.get("direction")
    if direction is None:
        direction = unit(-np.asarray(position)) if np.any(position) else np.array([0.0, 0.0, -1.0])
    values.update(position=position, direction=direction, radius=values.get("radius", 0.3),
                  start=np.asarray(position) - [0.5, 0, 0], end=np.asarray(position) + [0.5, 0, 0])
    cls = LIGHT_TYPES[kind]
    try:
        return cls(**{f.name: values[f.name] for f in file_fields(cls) if f.name in values})
    except SceneError as error:
        raise error.within(where) from None


# --- the controls ----------------------------------------------------------------------------

def _slider(name, top=None):
    """(min, max) of a material coefficient's slider: its bounds (material.BOUNDS), at most
    ``top`` where one is given (the typed value may go beyond, up to the bound)."""
    low, high = BOUNDS[name]
    return low, high if top is None else top if high is None else min(high, top)


# How the page shows a field: its label in the lecture's notation, a hint, and its widget.
# Widgets: number (min, max, step), int (min, max), choice (options), colour (Od, Os in [0, 1]),
# intensity (an RGB light, >= 0: a level and a colour), vector (x, y, z), triple (named numbers),
# optional (a number or, left empty, None: step).
FIELD_LOOK = {
    "ka": ("ka", "ambient reflection coefficient", "number", *_slider("ka"), 0.01),
    "kd": ("kd", "diffuse reflection coefficient", "number", *_slider("kd"), 0.01),
    "ks": ("ks", "specular reflection coefficient", "number", *_slider("ks"), 0.01),
    "ki": ("ki", "intrinsic (emitted) intensity", "number", *_slider("ki", 20.0), 0.01),
    "n": ("n", "specular exponent: larger is a smaller, sharper highlight", "number", *_slider("n", 200), 1),
    "kr": ("kr", "mirror reflection (ray tracer)", "number", *_slider("kr"), 0.01),
    "kt": ("kt", "transmission (ray tracer)", "number", *_slider("kt"), 0.01),
    "ior": ("ior", "index of refraction (ray tracer)", "number", 1, _slider("ior", 3)[1], 0.01),
    "color": ("Od", "diffuse colour of the object", "colour"),
    "specular_color": ("Os", "specular colour of the object", "colour"),
    "specular": ("highlight", "(R.V)^n, the lecture's, or Blinn's (N.H)^n", "choice", SPECULAR_MODELS),
    "intensity": ("IL", "intensity and colour of the light", "intensity", 0, 2, 0.01),
    "position": ("position", "where the light is", "vector", -10, 10, 0.1),
    "Camera.position": ("position", "where the eye is", "vector", -10, 10, 0.1),
    "direction": ("direction", "the direction the light travels", "vector", -1, 1, 0.01),
    "attenuation": ("c1 c2 c3", "fatt = min(1, 1 / (c1 + c2 d + c3 d^2))", "triple", 0, 2, 0.01),
    "cutoff": ("cutoff", "half-angle of the spot's cone, degrees", "number", 0.5, 90, 0.5),
    "exponent": ("p", "spot exponent: spot = (-L.D)^p inside the cone", "number", 0, 128, 1),
    "radius": ("radius", "", "number", 0.01, 3, 0.01),
    "samples": ("samples", "point lights the source is made of", "int", 1, CAPS["samples"]),
    "start": ("start", "", "vector", -10, 10, 0.1),
    "end": ("end", "", "vector", -10, 10, 0.1),
    "shading": ("shading", "where the model is evaluated: per triangle, per vertex, per pixel", "choice",
                SHADING_MODES),
    "RenderSettings.width": ("width", "of the image", "int", 16, CAPS["width"]),
    "RenderSettings.height": ("height", "of the image", "int", 16, CAPS["height"]),
    "background": ("background", "", "colour"),
    "gamma": ("encoding", "linear is the lecture's: pixel = I * 255", "choice", GAMMAS),
    "fov": ("fov", "vertical field of view, degrees", "number", 1, 120, 0.5),
    "projection": ("projection", "", "choice", ("perspective", "orthographic")),
    "look_at": ("look at", "", "vector", -10, 10, 0.1),
    "up": ("up", "", "vector", -1, 1, 0.01),
    "subdivisions": ("tessellation", "subdivisions of the primitive into triangles", "int", 0, CAPS["subdivisions"]),
    "spheres.subdivisions": ("tessellation", "of every sphere: 20 x 4^k triangles (1: 80, 3: 1,280, 5: 20,480)",
                             "int", 0, CAPS["subdivisions"]),
    "segments": ("segments", "tessellation around the axis", "int", 3, 512),
    "tube_segments": ("tube segments", "tessellation around the tube", "int", 3, 256),
    "center": ("center", "", "vector", -5, 5, 0.05),
    "size": ("size", "", "vector", 0.05, 20, 0.05),
    "point": ("point", "a point of the plane", "vector", -5, 5, 0.05),
    "normal": ("normal", "", "vector", -1, 1, 0.01),
    "translate": ("translate", "", "vector", -5, 5, 0.05),
    "rotate": ("rotate", "degrees about x, y, z", "vector", -180, 180, 1),
    "scale": ("scale", "", "vector", 0.05, 4, 0.05),
    "max_depth": ("depth", "reflection and refraction bounces (ray tracer)", "int", 0, CAPS["max_depth"]),
    "adc_bailout": ("adc bailout", "a mirror or refracted ray that would bring less than this share of its pixel "
                    "is not traced", "number", 0, 0.05, 0.0001),
    "RenderSettings.samples": ("samples", "rays per pixel (ray tracer)", "int", 1, SAMPLE_CAPS["raytrace"]),
    "renderer": ("renderer", ("raster: scan-line; raytrace: shadows and mirrors; pathtrace and radiosity: "
                              "the light other surfaces send"), "choice", RENDERERS),
    "shadows": ("shadows", "shadow rays", "choice", (None, True, False),
                ("the renderer's default", "on", "off")),
    "seed": ("seed", "of the jittered samples", "int", 0, 1000),
    "patch_size": ("patch size", "largest side of a patch, scene units (empty: 1/32 of the scene's diagonal)",
                   "optional", 0.001),
    "hemicube": ("hemicube", "pixels on a side of the hemicube's top face", "int", 8, CAPS["hemicube"]),
    "tolerance": ("tolerance", "shoot until the unshot power is below this share of the emitted", "number"),
    "max_shots": ("max shots", "stop after this many shots (empty: when converged)", "optional", 1),
    "denoise": ("denoise", "Intel Open Image Denoise, guided by the albedo and the normals", "bool"),
}
# The unit shown after a field's number boxes.
UNITS = {"cutoff": "\u00b0", "fov": "\u00b0", "rotate": "\u00b0", "RenderSettings.width": "px",
         "RenderSettings.height": "px", "radius": "scene units", "patch_size": "scene units"}
# How the path tracer and radiosity show a field where it means something else there.
LOOK_IN = {
    ("pathtrace", "RenderSettings.samples"): ("samples", "paths per pixel: the image refines up to this many",
                                              "int", 1, SAMPLE_CAPS["pathtrace"]),
    ("pathtrace", "max_depth"): ("depth", "light reaches the eye after at most depth + 1 reflections",
                                 "int", 0, CAPS["max_depth"]),
    ("pathtrace", "ki"): ("ki", "emission: the surface sends out radiance ki Od", "number", *_slider("ki", 20.0),
                          0.01),
    ("radiosity", "ki"): ("ki", "emission: the surface sends out radiance ki Od", "number", *_slider("ki", 20.0),
                          0.01),
    ("pathtrace", "ambient.intensity"): ("Ia", "radiance of the environment (what an escaping path sees)"),
    ("radiosity", "ambient.intensity"): ("Ia", "radiance of the environment (where a hemicube sees nothing)"),
}
# The word shown beside a lecture symbol.
SHORT = {"ka": "ambient", "kd": "diffuse", "ks": "specular", "ki": "intrinsic", "n": "exponent", "kr": "mirror",
         "kt": "transmission", "ior": "refraction", "color": "diffuse colour", "specular_color": "specular colour",
         "intensity": "light", "attenuation": "attenuation", "exponent": "spot exponent", "ambient.intensity": "ambient"}
SHORT_IN = {("pathtrace", "ki"): "emission", ("radiosity", "ki"): "emission",
            ("pathtrace", "ambient.intensity"): "environment", ("radiosity", "ambient.intensity"): "environment"}
HIDDEN = {"near", "far", "ortho_height", "mesh"}
TRACERS = ("raytrace", "pathtrace")
# The controls that only some renderers use, and which: the others do not show them. The path
# tracer and radiosity compute what Ia ka Od stands for (ka has no part there); the ray tracers
# evaluate the model where a ray hits, whatever the shading mode.
USED_BY = {"Material.kr": TRACERS, "Material.kt": TRACERS, "Material.ior": TRACERS,
           "Material.ka": ("raster", "raytrace"), "RenderSettings.shading": ("raster", "radiosity"),
           "RenderSettings.max_depth": TRACERS, "RenderSettings.adc_bailout": ("raytrace",), "RenderSettings.samples": TRACERS, "RenderSettings.seed": TRACERS,
           "RenderSettings.denoise": ("pathtrace",)}
# Controls in the lecture's order: the coefficients before the colours, the shading before the
# image size, an object's material and tessellation before its placement.
FIRST = ("ka", "kd", "ks", "n", "color", "specular_color", "specular", "position", "direction", "intensity",
         "shading", "renderer", "shadows", "material", "subdivisions", "segments", "tube_segments")


def controls(state):
    """The page's controls, grouped: [{"title", "controls": [{"field", "label", "hint",
    "widget", "value", ...}]}], built from the scene's own fields so every parameter has one
    (those the scene's renderer uses, see ``USED_BY``)."""
    scene = state.scene
    renderer = scene.render.renderer
    shading = _part_controls(scene.render, "render", renderer)
    spheres = [obj for obj in scene.objects if isinstance(obj, Sphere)]
    after = [i for i, control in enumerate(shading) if control["field"] == "render.shading"]
    if spheres and after:         # what flat and Gouraud shading look like depends on the triangles
        shading.insert(after[0] + 1, _control(ALL_SUBDIVISIONS, "subdivisions", spheres[0].subdivisions, renderer,
                                              part_kind="spheres"))
    groups = [{"title": "Shading and image", "controls": shading}]
    if renderer == "radiosity":
        groups.append({"title": "Radiosity", "controls": _part_controls(scene.radiosity, "radiosity", renderer)})
    groups.append({"title": "Ambient light", "controls": [
        _control("ambient.intensity", "intensity", scene.ambient, renderer, label="Ia",
                 hint="intensity of the environment light")]})
    kinds = {cls: kind for kind, cls in LIGHT_TYPES.items()}
    for j, light in enumerate(scene.lights):
        kind = _control(f"lights[{j}].type", "type", kinds[type(light)], renderer, label="kind",
                        options=tuple(LIGHT_TYPES))
        groups.append({"title": f"Light {j}", "light": j,
                       "controls": [kind] + _part_controls(light, f"lights[{j}]", renderer)})
    for name, material in scene.materials.items():
        users = [f"{type(o).__name__.lower()} {i}" for i, o in enumerate(scene.objects) if o.material == name]
        groups.append({"title": f"Material \u201c{name}\u201d" + (f" ({', '.join(users)})" if users else ""),
                       "controls": _part_controls(material, f"materials.{name}", renderer)})
    for i, obj in enumerate(scene.objects):
        rows = _part_controls(obj, f"objects[{i}]", renderer, options={"material": tuple(scene.materials)})
        groups.append({"title": f"Object {i}: {type(obj).__name__.lower()}", "closed": True, "controls": rows})
    groups.append({"title": "Camera", "closed": True, "controls": _part_controls(scene.camera, "camera", renderer)})
    return groups


def _part_controls(part, where, renderer, options=None):
    rows = []
    for f in sorted(file_fields(type(part)), key=lambda f: FIRST.index(f.name) if f.name in FIRST else len(FIRST)):
        if f.name in HIDDEN or renderer not in USED_BY.get(f"{type(part).__name__}.{f.name}", (renderer,)):
            continue
        value = getattr(part, f.name)
        choices = (options or {}).get(f.name)
        if f.name == "material" and value is None:
            continue
        rows.append(_control(f"{where}.{f.name}", f.name, value, renderer, options=choices,
                             part_kind=type(part).__name__))
    return rows


def _control(field, name, value, renderer, label=None, hint=None, options=None, part_kind=""):
    look = next((LOOK_IN[renderer, key] for key in (f"{part_kind}.{name}", name, field) if (renderer, key) in LOOK_IN),
                None)
    if look is not None and len(look) == 2:         # a label and hint of its own, the widget as elsewhere
        label, hint, look = look[0], look[1], None
    look = look or FIELD_LOOK.get(f"{part_kind}.{name}", FIELD_LOOK.get(name))
    if look and not options:
        label, hint = label or look[0], hint or look[1]
        widget, extra = look[2], look[3:]
    else:
        label, hint, extra = label or name.replace("_", " "), hint or "", ()
        widget = "choice" if options else _widget_of(value)
    short = next((table[key] for table, key in ((SHORT_IN, (renderer, field)), (SHORT_IN, (renderer, name)),
                                                 (SHORT, field), (SHORT, name)) if key in table), "")
    control = {"field": field, "label": label, "short": short if look else "",
               "hint": hint, "widget": widget, "value": jsonable(value)}
    if widget in ("number", "intensity", "vector", "triple"):
        control.update(zip(("min", "max", "step"), extra))
    elif widget == "int":
        control.update(zip(("min", "max"), extra))
    elif widget == "optional":
        control.update(step=extra[0], integer=isinstance(extra[0], int))
    elif widget == "choice":
        control["options"] = list(options or extra[0])
        if not options and len(extra) > 1:
            control["labels"] = list(extra[1])
    if widget == "triple":
        control["names"] = ["c1", "c2", "c3"]
    unit = UNITS.get(f"{part_kind}.{name}", UNITS.get(name))
    if unit is not None:
        control["unit"] = unit
    return control


def _widget_of(value):
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, (int, np.integer)):
        return "int"
    if isinstance(value, (float, np.floating)):
        return "number"
    if isinstance(value, np.ndarray) and value.ndim == 1:
        return "vector"
    return "text"


def jsonable(value):
    """``value`` with numpy arrays and numbers as lists and floats, ready for JSON; a number
    that is not finite (a directional light's distance) becomes the string "inf" or "nan"."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in list(value)]
    if isinstance(value, (np.integer, np.bool_)):
        return value.item()
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else ("nan" if value != value else "inf" if value > 0 else "-inf")
    if isinstance(value, Path):
        return str(value)
    return value
