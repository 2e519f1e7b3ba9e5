"""shadelab in the other tools' conventions: a scene written for POV-Ray, Mitsuba, as OBJ/MTL, glTF, a
three.js page or OpenGL's fixed-function state, every term of the lecture's model marked exact,
approximate (with its error) or dropped.

    shadelab.export(scene, "out.pov")   # .pov POV-Ray 3.7, .xml Mitsuba 3, .obj Wavefront OBJ + MTL, .gltf / .glb,
                                        # .html three.js, .gl.json OpenGL's fixed function

One module per target (``pov``, ``mitsuba``, ``obj``, ``gltf``, ``three``, ``gl``), each with
``convert``; ``terms`` holds the records and the reference sphere on which approximate terms are measured.
"""

import importlib
from pathlib import Path
from typing import NamedTuple

TARGETS = {".pov": "pov", ".xml": "mitsuba", ".obj": "obj", ".gltf": "gltf", ".glb": "gltf", ".html": "three",
           ".gl.json": "gl"}


class Export(NamedTuple):
    """What ``export`` did: the paths written, the [Term] of ``--explain`` and the target's name."""

    files: list
    terms: list
    target: str


def target(path):
    """The target module for the end of ``path``'s name (a key of TARGETS, the longest that
    fits), or the SceneError (field "output") naming it."""
    from ..image import check_output

    path = Path(path)
    ends = [key for key in TARGETS if path.name.lower().endswith(key) and len(path.name) > len(key)]
    if not ends:
        check_output(path, TARGETS, "an export format")      # raises: no target's suffix
    key = max(ends, key=len)
    return check_output(path, [path.suffix.lower()], "an export format"), importlib.import_module(
        f".{TARGETS[key]}", __name__)


def import_scene(path):
    """The Scene of a file: a glTF 2.0 file (.gltf, .glb: ``gltf.read_scene``, its lights,
    camera and materials), an OBJ file (.obj: its triangles and its MTL's materials by
    ``Material.from_mtl``, no lights), or else a shadelab scene file (TOML)."""
    from ..scene.file import load_scene
    from ..scene.objects import MeshObject
    from ..scene.scene import Scene
    from .gltf import read_scene

    suffix = Path(path).suffix.lower()
    if suffix in (".gltf", ".glb"):
        return read_scene(path)
    if suffix == ".obj":
        from ..scene.fields import SceneError

        try:
            return Scene(objects=[MeshObject(path=str(path))])
        except SceneError as error:
            raise (error if error.source else SceneError(error.reason, error.field, Path(path))) from None
    return load_scene(path)


def export(scene, path):
    """Write ``scene`` (a Scene, a scene file, or a file ``import_scene`` reads) for the target
    ``path``'s suffix names; files beside it where the target needs them (the .mtl of an .obj,
    a Mitsuba scene's meshes). The output path is checked before the scene is read, and every
    file's before any is written. Returns an Export."""
    from ..image import check_output, replace_file
    from ..scene.scene import Scene

    path, module = target(path)
    scene = scene if isinstance(scene, Scene) else import_scene(scene)
    files, terms = module.convert(scene, path.name)
    written = [check_output(path.with_name(name), [Path(name).suffix.lower()], "an export format") for name in files]
    for beside, content in zip(written, files.values()):
        replace_file(beside, lambda stream, content=content: stream.write(content))
    return Export(written, terms, module.TARGET)

