"""Scene files uploaded from the user's computer: one TOML scene and the mesh files it names.

    {"op": "upload", "files": [{"name": "scene.toml", "data": "<base64>"},
                               {"name": "bunny.obj", "data": "<base64>"}]}

At most MAX_UPLOAD_FILES files of MAX_UPLOAD bytes together (``protocol.py``); each name is a
file's own name (whatever folders the page puts before it are dropped), of printable
characters, with a suffix of SUFFIXES. The files are written into a new folder inside the
session's own temporary folder, and only there; the scene is parsed with the command line's
checks (``parse_scene``), and each mesh path it names is read from that folder by its file
name, so nothing outside the folder is read. A refused upload changes nothing: its one-line
error names the file and the field (``scene.toml: objects[0].radius: must be ...``). The
session's folder is deleted when the session ends.
"""

import base64
import binascii
import itertools
import shutil
import tempfile
import weakref
from pathlib import Path, PurePosixPath

from ..scene.fields import SceneError, describe, quoted
from ..scene.file import parse_scene
from .caps import check_caps
from .protocol import MAX_UPLOAD, MAX_UPLOAD_FILES, shown_value

SUFFIXES = (".toml", ".obj", ".mtl", ".ply", ".stl", ".off", ".glb", ".gltf", ".bin")
MAX_NAME = 128          # characters of a file's name
UNSAFE = set('/\\:*?"<>|')


class Uploads:
    """The temporary folder of one session's uploads (made with the first one, deleted by
    ``close`` or, failing that, when the interpreter exits)."""

    def __init__(self):
        self.folder, self.deleted = None, None
        self.count = itertools.count(1)

    def check(self, files):
        """The upload message's ``files`` as [(name, bytes)], checked; a SceneError naming the
        file's key (``files[1].name``) otherwise."""
        if not isinstance(files, list) or not files:
            raise SceneError('expected a list of files, as [{"name": "scene.toml", "data": "<base64>"}]', "files")
        if len(files) > MAX_UPLOAD_FILES:
            raise SceneError(f"{len(files)} files, at most {MAX_UPLOAD_FILES}", "files")
        checked, total, names = [], 0, set()
        for i, item in enumerate(files):
            where = f"files[{i}]"
            if not isinstance(item, dict) or set(item) != {"name", "data"}:
                raise SceneError('expected {"name": ..., "data": "<base64>"}', where)
            name = _name(item["name"], f"{where}.name")
            if name.lower() in names:
                raise SceneError(f"{quoted(name)} is given twice", f"{where}.name")
            names.add(name.lower())
            data = item["data"]
            if not isinstance(data, str):
                raise SceneError(f"expected the file's bytes in base64, got {shown_value(data)}", f"{where}.data")
            larger = SceneError(f"{quoted(name)} is larger than {MAX_UPLOAD:,} bytes", f"{where}.data")
            if len(data) > 4 * ((MAX_UPLOAD + 2) // 3):
                raise larger
            try:
                content = base64.b64decode(data, validate=True)
            except (binascii.Error, ValueError):
                raise SceneError(f"{quoted(name)}: not base64", f"{where}.data") from None
            if len(content) > MAX_UPLOAD:
                raise larger
            total += len(content)
            if total > MAX_UPLOAD:
                raise SceneError(f"the files are larger than {MAX_UPLOAD:,} bytes together", "files")
            checked.append((name, content))
        scenes = [name for name, _ in checked if name.lower().endswith(".toml")]
        if len(scenes) != 1:
            raise SceneError(f"expected one scene file (*.toml) and the mesh files it names, got {len(scenes)} "
                             "scene files", "files")
        return checked

    def scene(self, files):
        """The Scene of the checked ``files`` (``check``), written into a new folder of the
        session's; the folder of the upload before goes, or this one if it is refused."""
        if self.folder is None:
            self.folder = Path(tempfile.mkdtemp(prefix="shadelab-upload-")).resolve()
            self.deleted = weakref.finalize(self, shutil.rmtree, self.folder, ignore_errors=True)
        folder = self.folder / str(next(self.count))
        folder.mkdir()
        try:
            for name, content in files:
                with open(folder / name, "xb") as file:
                    file.write(content)
            (name, content), = [(n, c) for n, c in files if n.lower().endswith(".toml")]
            try:
                text = content.decode("utf-8")
            except UnicodeDecodeError:
                raise SceneError("cannot read the file: it is not UTF-8 text", source=name) from None
            uploaded = {n for n, _ in files}

            def mesh_path(base, path, field):
                if not isinstance(path, str):
                    raise SceneError(f"expected the path of a mesh file, got {describe(path)}", field)
                own = PurePosixPath(path.replace("\\", "/")).name
                if own not in uploaded:
                    raise SceneError(f"names the mesh file {quoted(path)}, which was not uploaded (choose it "
                                     "with the scene file)", field)
                return folder / own

            try:
                scene = parse_scene(text, source=name, base=folder, mesh_path=mesh_path)
                check_caps(scene)
            except SceneError as error:
                raise SceneError(self.shown(error.reason), error.field, name) from None
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        for old in self.folder.iterdir():
            if old != folder:
                shutil.rmtree(old, ignore_errors=True)
        return scene

    def shown(self, text):
        """``text`` with the paths of the uploaded files as their names (as the user knows them)."""
        if self.folder is None:
            return text
        for folder in self.folder.iterdir():
            text = text.replace(f"{folder}/", "")
        return text

    def close(self):
        if self.deleted is not None:
            self.deleted()
        self.folder = self.deleted = None


def _name(name, field):
    """An uploaded file's own name (without the folders a page may put before it), refused
    unless printable, of at most MAX_NAME characters, not hidden, with a suffix of SUFFIXES."""
    if not isinstance(name, str):
        raise SceneError(f"expected a file name, got {shown_value(name)}", field)
    own = name.replace("\\", "/").rsplit("/", 1)[-1].strip()
    if not own or not own.isprintable() or len(own) > MAX_NAME or own.startswith(".") or UNSAFE & set(own):
        raise SceneError(f"refused: {shown_value(name)} is not a file name (printable, at most {MAX_NAME} "
                         "characters, not starting with a dot)", field)
    if not own.lower().endswith(SUFFIXES):
        raise SceneError(f"refused: {quoted(own)} is neither a scene file nor a mesh file (expected "
                         f"{', '.join('*' + s for s in SUFFIXES)})", field)
    return own
