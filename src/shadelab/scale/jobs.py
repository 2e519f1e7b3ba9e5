"""What a worker receives and what it does with it.

A worker on another machine cannot read the client's disk, so a scene travels as a ``Job``: the
TOML text ``dump_scene`` writes, and the bytes of the mesh files it names (with the files they
name in turn: an OBJ's MTL files, a glTF's buffers). The worker writes those into a temporary
folder of its own, reads the scene back with ``parse_scene`` and keeps it for the next frames
of the same job; then it renders with ``render``, the function ``shadelab render`` calls, on
one core (a cluster's parallelism is its workers).
"""

import hashlib
import io
import json
import os
import re
import tempfile
import threading
import warnings
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .. import __version__
from ..image import PNG, encode, to_pil
from ..packed import pack, repack, repackable
from ..process import set_threads, tune_process
from ..rendering import render
from ..scene.edit import with_field
from ..scene.fields import SceneError, quoted
from ..scene.file import dump_scene, parse_scene
from ..scene.objects import MeshObject
from .sheet import shrunk

KEPT = 4        # jobs a worker keeps read, with their folders of mesh files


@dataclass(frozen=True, eq=False)
class Job:
    """A scene as a worker receives it: ``toml``, its text; ``files`` ((name, bytes), ...), the
    mesh files and the files they name, each by its path in the worker's folder; ``meshes``
    ((path as the text writes it, name among ``files``), ...); ``digest``, the SHA-256 of all
    of them (the scene's hash: a frame on disk rendered from another digest is rendered again)."""

    toml: str
    files: tuple
    meshes: tuple
    digest: str

    def __dask_tokenize__(self):
        return self.digest


class Rendered(NamedTuple):
    """What a worker sends back: ``data`` (as the work asked: a float Image, its 8-bit pixels,
    PNG bytes, or a render's band), the warnings the render gave, as lines, where asked for a
    frame's thumbnail for a contact sheet ((h, w, 3) uint8), and the version of shadelab that
    rendered it."""

    data: object
    warnings: tuple
    thumbnail: object = None
    version: str = __version__


def job_of(scene):
    """The Job of ``scene``; a SceneError where a mesh file cannot be read (or a mesh given as
    arrays, which no scene file can hold)."""
    toml = dump_scene(scene)
    files, meshes = [], {}
    for index, obj in enumerate(scene.objects):
        path = Path(obj.path).resolve() if isinstance(obj, MeshObject) else None
        if path is not None and str(path) not in meshes:
            folder = f"mesh{len(meshes)}"
            files += [(f"{folder}/{name}", data) for name, data in mesh_files(path, f"objects[{index}].path")]
            meshes[str(path)] = f"{folder}/{path.name}"
    digest = hashlib.sha256(toml.encode())
    for name, data in files:
        digest.update(f"\0{name}\0{len(data)}\0".encode())
        digest.update(data)
    return Job(toml, tuple(files), tuple(meshes.items()), digest.hexdigest())


def mesh_files(path, field):
    """[(name, bytes)]: the mesh file and the files it names that exist in its folder or below
    (as a mesh file's reader finds them), each by its path relative to that folder."""
    data = _read(path, field)
    named = [os.path.normpath(name) for name in _named(path, data)]
    below = [name for name in named
             if not (os.path.isabs(name) or name.startswith("..")) and (path.parent / name).is_file()]
    return [(path.name, data)] + [(name, _read(path.parent / name, field)) for name in below]


def _read(path, field):
    try:
        return Path(path).read_bytes()
    except OSError as error:
        raise SceneError(f"cannot read mesh file {quoted(path)}: {(error.strerror or 'unreadable').lower()}",
                         field) from None


def _named(path, data):
    """The relative paths a mesh file names: an OBJ's ``mtllib`` files, a glTF's buffers and
    images (not those inside the file as data: URIs)."""
    suffix = path.suffix.lower()
    if suffix == ".obj":
        lines = re.findall(rb"^[ \t]*mtllib[ \t]+(.+?)[ \t]*$", data, re.MULTILINE)
        return [name for line in lines for name in line.decode(errors="replace").split()]
    if suffix == ".gltf":
        try:
            document = json.loads(data)
        except ValueError:
            return []
        uris = [part.get("uri") for kind in ("buffers", "images") for part in document.get(kind, [])
                if isinstance(part, dict)]
        return [uri for uri in uris if isinstance(uri, str) and not uri.startswith("data:")]
    return []


class Base:
    """The scene the frames of a sweep or an animation are edits of, and its packing, made once:
    a frame whose edits leave the objects and how they are packed as they are (its materials,
    lights, ambient light, camera or render settings changed, not the renderer's kind or the
    seed) is rendered from that packing, its changes patched in (``packed.repack``), instead
    of packing its triangles again."""

    def __init__(self, scene):
        self.scene, self._packed = scene, None

    def packed(self, scene):
        """The packing that ``scene``, an edit of this one, renders with (None: its own)."""
        if not repackable(self.scene, scene):
            return None
        if self._packed is None:
            self._packed = pack(self.scene)
        return repack(self._packed, self.scene, scene)


_kept = OrderedDict()        # digest -> (Base, TemporaryDirectory), the jobs read last
_lock = threading.Lock()


def base_of(job):
    """The Base of ``job``'s scene, read once per worker process (its mesh files written into a
    temporary folder of the worker's own, removed when the job is forgotten)."""
    with _lock:
        if job.digest in _kept:
            _kept.move_to_end(job.digest)
            return _kept[job.digest][0]
        files = tempfile.TemporaryDirectory(prefix="shadelab-")
        for name, data in job.files:
            file = Path(files.name, name)
            file.parent.mkdir(parents=True, exist_ok=True)
            file.write_bytes(data)
        names = dict(job.meshes)
        base = Base(parse_scene(job.toml, mesh_path=lambda folder, path, field: Path(files.name, names[path])))
        _kept[job.digest] = (base, files)
        while len(_kept) > KEPT:
            _kept.popitem(last=False)[1][1].cleanup()
        return base


def rendered(base, scene):
    """(``render(scene)``, the warnings it gave as lines), ``scene`` an edit of the Base ``base``'s."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        image = render(scene, packed=base.packed(scene), progress=False)
    return image, tuple(str(w.message) for w in caught)


def finished(image, caught, kind, thumbnail=None):
    """A Rendered of the float Image ``image`` as ``kind`` asks: "image" the Image, "pixels" its
    8-bit pixels (H, W, 3) uint8, "png" the bytes of its PNG file; with the frame ``thumbnail``
    pixels wide at most (made where the frame is, not where the frames come together)."""
    picture = to_pil(image, image.gamma) if kind == "png" or thumbnail else None     # encoded once for both
    small = None if thumbnail is None else np.asarray(shrunk(picture, thumbnail))
    if kind == "pixels":
        image = encode(image, image.gamma)
    elif kind == "png":
        buffer = io.BytesIO()
        picture.save(buffer, format="PNG", **PNG)
        image = buffer.getvalue()
    return Rendered(image, caught, small)


def render_frame(job, edits, kind, thumbnail=None):
    """On a worker: the frame of ``job``'s scene with ``edits`` ((field, value), ...) made in
    order, rendered on one core and ``finished``."""
    _as_a_worker()
    base = base_of(job)
    scene = base.scene
    for field, value in edits:
        scene = with_field(scene, field, value)
    return finished(*rendered(base, scene), kind, thumbnail)


def band(base, rows, options):
    """``render(base.scene, rows=rows, **options)`` as a Rendered."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = render(base.scene, rows=rows, packed=base.packed(base.scene), progress=False, **options)
    return Rendered(result, tuple(str(w.message) for w in caught))


def render_band(job, rows, options):
    """On a worker: ``band`` of ``job``'s scene, on one core."""
    _as_a_worker()
    return band(base_of(job), rows, options)


def _as_a_worker():
    """A worker's settings: the compiled loops of its task on one core (the cluster's
    parallelism is its workers), its memory kept as the command keeps its own (Dask starts its
    workers with glibc trimming freed memory at 64 kB)."""
    set_threads(1)
    tune_process()


def warn_once(rendered, seen):
    """Give the warnings of a Rendered that ``seen`` (a set, updated) does not hold yet."""
    for message in rendered.warnings:
        if message not in seen:
            seen.add(message)
            warnings.warn(message, RuntimeWarning, stacklevel=2)
