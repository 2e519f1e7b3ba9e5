"""One page's explorer state: a Scene, its packed arrays, what the page shows, and the edits.

Every browser tab (and every notebook widget) owns one ``ExplorerState``. An edit names a field
by its scene-file path and gives the new value::

    {"op": "set", "field": "materials.left.ks", "value": 0.5}
    {"op": "set", "field": "lights[0].attenuation", "value": [1, 0.1, 0]}
    {"op": "set", "field": "render.shading", "value": "gouraud"}
    {"op": "set", "field": "objects[0].materials[1].kd", "value": 0.2}

(the last a mesh's own material, from its MTL file: ``mesh_materials``).

The path is read and the part rebuilt through its own constructor by ``scene/edit.py``, within
the explorer's caps (``caps.py``), so a bad value is refused with the same SceneError a scene
file would get (``materials.left.ks: must be between 0 and 1, got 2``) and the state stays as
it was; a mesh's path is confined to the root folder (``access.py``). Parts are replaced,
never changed in place, so a snapshot taken for a render stays valid while later edits arrive.

Besides the edits, ``display`` says what the page shows (and the device pixels it has for the
picture, ``viewport``) and ``camera`` turns, moves and magnifies the camera (``move_camera``);
lessons (``lessons.py``), links (``link.py``) and uploads (``upload.py``) open scenes
(``open_scene``), as ``open`` opens a scene file of the root folder.

Packing is done once per geometry: an edit of a material, a light, the ambient light or the
camera is patched into the packed arrays (``packed.repack``); an edit of an object (its
tessellation, its placement, its material) or of what the packing depends on (the renderer,
the seed) marks them stale and ``packed_arrays`` packs again.
"""

import dataclasses
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..packed import PackedScene, pack, repack
from ..scene.edit import FORMS as SCENE_FORMS
from ..scene.edit import edited, field_value, locate, rebuilt
from ..scene.fields import SceneError, quoted
from ..scene.file import check_known_keys, file_fields, load_scene, parse_scene
from ..scene.lights import LIGHT_TYPES, PointLight
from ..scene.material import Material
from ..scene.objects import MeshObject, Sphere
from ..scene.scene import SHADING_MODES, Scene
from ..vec import unit
from .access import confined
from .caps import CAPS, MAX_LIGHTS, check_cap, check_caps, samples_for
from .display import DISPLAY_KEYS, GAINS, MAX_VIEWPORT, VIEWS, Display
from .protocol import choice, jsonable, required, shown_value, unknown_operation

ORBIT_MAX, PAN_MAX, ZOOM_MAX = 360, 10, 100      # one camera message's degrees, picture heights and factor
ALL_SUBDIVISIONS = "objects[*].subdivisions"      # the field of every sphere's tessellation at once
MESH_MATERIALS = "objects[K].materials[I].*"      # the fields of a mesh's own materials (from its file)
MESH_MATERIAL = re.compile(r"objects\[(\d{1,9})\]\.materials\[(\d{1,9})\]\.(\w+)", re.ASCII)
FORMS = f"{SCENE_FORMS}, {ALL_SUBDIVISIONS}, {MESH_MATERIALS}"      # the fields ``ExplorerState.set`` takes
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
            return self.set(required(message, "field", str), required(message, "value", object))
        if op == "display":
            self.set_display(**{k: message[k] for k in DISPLAY_KEYS if k in message})
            return False
        if op == "add_light":
            if len(self.scene.lights) >= MAX_LIGHTS:
                raise SceneError(f"the explorer allows at most {MAX_LIGHTS} lights", "lights")
            self._replace_scene(lights=self.scene.lights + [PointLight(position=[2, 2, 2], intensity=0.5)])
            return True
        if op == "remove_light":
            index = self._index(required(message, "index", int), self.scene.lights, "lights")
            self._replace_scene(lights=self.scene.lights[:index] + self.scene.lights[index + 1:])
            if self.display.light is not None and self.display.light >= len(self.scene.lights):
                self.display = dataclasses.replace(self.display, light=None)
            return True
        if op == "open":
            self.open(required(message, "path", str))
            return True
        if op == "reset":
            self.reset()
            return True
        if op == "camera":
            self.move_camera(**{k: message[k] for k in ("orbit", "pan", "zoom", "reset") if k in message})
            return message.get("preview") is not True      # the camera's controls show where it went
        raise unknown_operation(op)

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
                check_cap(objects[i], "subdivisions", value, f"objects[{i}].subdivisions")
                objects[i] = rebuilt(objects[i], {"subdivisions": value}, f"objects[{i}]")
            self._replace_scene(objects=objects)
            return False
        own = mesh_material(scene, field)
        if own is not None:         # a material of a mesh file: the mesh object with it replaced
            k, i, material, key = own
            check_cap(material, key, value, field)
            new = rebuilt(material, {key: value}, f"objects[{k}].materials[{i}]")
            obj = scene.objects[k]
            mesh = dataclasses.replace(obj.mesh, materials=obj.mesh.materials[:i] + (new,) + obj.mesh.materials[i + 1:])
            objects = scene.objects[:k] + [dataclasses.replace(obj, mesh=mesh)] + scene.objects[k + 1:]
            self._replace_scene(objects=objects)
            return False
        at = locate(scene, field, FORMS)
        if at.holder == "lights" and at.key == "type":
            new = _light_of_kind(at.part, value, at.where)
        else:
            check_cap(at.part, at.key, value, f"{at.where}.{at.key}")
            new = edited(at, value, lambda path: confined(self.root, path, f"{at.where}.path"))
        if at.key == "renderer":
            new = samples_for(new)
        self._replace_scene(**at.changes(scene, new))
        return at.key in ("type", "material", "renderer")      # the controls of another kind come and go

    def set_display(self, view=None, light=None, compare=None, pair=None, gain=None, viewport=None):
        """Change what the page shows; any argument left None keeps its value (light = "all"
        chooses all lights)."""
        display = self.display
        if view is not None:
            display = dataclasses.replace(display, view=choice(view, "view", VIEWS))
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
            display = dataclasses.replace(display, pair=tuple(choice(m, "pair", SHADING_MODES) for m in pair))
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

    def _index(self, index, parts, name):
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < len(parts):
            raise SceneError(f"no such index {index!r} (there are {len(parts)})", name)
        return index

    def _replace_scene(self, **changes):
        """Swap in a scene with ``changes``, updating or dropping the packed arrays to match."""
        scene = dataclasses.replace(self.scene, **changes)
        packed = None if self.packed is None else repack(self.packed, self.scene, scene)
        self.scene, self.packed = scene, packed
        self.version += 1


def value_of(scene, field):
    """The value (as ``jsonable`` gives it) of ``field`` in ``scene``, the field named as
    ``ExplorerState.set`` takes it (a light's ``type`` is its kind's name); a SceneError if
    ``scene`` has no such field."""
    own = mesh_material(scene, field)
    if own is not None:
        return jsonable(getattr(own[2], own[3]))
    if field.endswith(".type"):
        at = locate(scene, field, FORMS)
        kinds = {cls: kind for kind, cls in LIGHT_TYPES.items()}
        if type(at.part) in kinds:
            return kinds[type(at.part)]
    return jsonable(field_value(scene, field))


def mesh_materials(scene):
    """[(k, i, material, name)] of every material a mesh object of ``scene`` has of its own (from
    its file; an object given a material of the scene uses that one instead), ``name`` the file's
    (or "material i")."""
    found = []
    for k, obj in enumerate(scene.objects):
        if isinstance(obj, MeshObject) and obj.material is None:
            names = obj.mesh.material_names
            found += [(k, i, material, (names[i] if i < len(names) else "") or f"material {i}")
                      for i, material in enumerate(obj.mesh.materials)]
    return found


def mesh_material(scene, field):
    """(k, i, material, key) of a field of a mesh's own material, ``objects[K].materials[I].key``;
    None for a field of another form; a SceneError where object K has no material I of its own."""
    match = MESH_MATERIAL.fullmatch(field) if isinstance(field, str) else None
    if not match:
        return None
    k, i, key = int(match[1]), int(match[2]), match[3]
    own = {(a, b): material for a, b, material, _ in mesh_materials(scene)}
    if (k, i) not in own:
        raise SceneError(f"object {k} has no material {i} of its own (a mesh file's)", field)
    check_known_keys({key: None}, [f.name for f in file_fields(Material)], f"objects[{k}].materials[{i}]")
    return k, i, own[k, i], key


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
