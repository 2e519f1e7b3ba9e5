"""Scene: what a user describes, and ``pack()``, which flattens it into the arrays renderers read.

Renderers never see the objects, names or degrees of a Scene, only a ``PackedScene``.
"""

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .camera import Camera
from .errors import SceneError, choice, integer, rgb
from .lights import LIGHT_COLUMNS, OWNER, Light
from .material import Material
from .mesh import face_normals
from .objects import SceneObject

SHADING_MODES = ("flat", "gouraud", "phong")
GAMMAS = ("linear", "srgb")


@dataclass(kw_only=True)
class RenderSettings:
    """Image size, shading mode, background and output encoding.

    ``gamma = "linear"`` writes PNG value = clamp(I, 0, 1) * 255, the lecture's convention;
    ``"srgb"`` applies the sRGB transfer curve first.

    Scene file::

        [render]
        width = 640
        height = 480
        shading = "phong"
        background = [0, 0, 0]
        gamma = "linear"
    """

    width: int = 640
    height: int = 480
    shading: str = "phong"
    background: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gamma: str = "linear"

    def __post_init__(self):
        self.width = integer(self.width, "width", 1, 16384)
        self.height = integer(self.height, "height", 1, 16384)
        self.shading = choice(self.shading, "shading", SHADING_MODES)
        self.background = rgb(self.background, "background")
        self.gamma = choice(self.gamma, "gamma", GAMMAS)


class PackedScene(NamedTuple):
    """The flat arrays every renderer reads (T triangles, M materials, K light rows, J lights).

    triangles : (T, 3, 3) float64, world space corners, counter-clockwise seen from outside.
    vertex_normals : (T, 3, 3) float64 unit normals at the corners; face_normals : (T, 3).
    material_ids : (T,) int64 rows of ``materials`` (M, MATERIAL_COLUMNS).
    two_sided : (T,) bool, open surfaces (N turned towards the viewer, never culled).
    lights : (K, LIGHT_COLUMNS) packed light rows; ``n_lights`` = J scene lights.
    ambient : (3,) Ia.
    """

    triangles: np.ndarray
    vertex_normals: np.ndarray
    face_normals: np.ndarray
    material_ids: np.ndarray
    two_sided: np.ndarray
    materials: np.ndarray
    lights: np.ndarray
    n_lights: int
    ambient: np.ndarray


@dataclass(kw_only=True)
class Scene:
    """A whole scene: render settings, camera, ambient light Ia, lights, named materials, objects.

    ``materials`` maps names to Material; an object names one (or holds one). An object with
    none uses its mesh file's own materials, else ``Material()``.
    """

    render: RenderSettings = field(default_factory=RenderSettings)
    camera: Camera = field(default_factory=Camera)
    ambient: np.ndarray = 0.0
    lights: list = field(default_factory=list)
    materials: dict = field(default_factory=dict)
    objects: list = field(default_factory=list)

    def __post_init__(self):
        self.ambient = rgb(self.ambient, "ambient.intensity")
        for index, light in enumerate(self.lights):
            if not isinstance(light, Light):
                raise SceneError(f"expected a light, got {light!r}", f"lights[{index}]")
        for index, obj in enumerate(self.objects):
            if not isinstance(obj, SceneObject):
                raise SceneError(f"expected a scene object, got {obj!r}", f"objects[{index}]")
            if isinstance(obj.material, str) and obj.material not in self.materials:
                known = ", ".join(f'"{m}"' for m in self.materials) or "none are defined"
                raise SceneError(f'unknown material "{obj.material}" (known: {known})',
                                 f"objects[{index}].material")

    def pack(self, seed=0):
        """Flatten into a PackedScene; area lights are sampled with ``seed``."""
        table, index_of = [Material().packed()], {}
        triangles, normals, ids, two_sided = [], [], [], []
        for obj in self.objects:
            mesh = obj.world_mesh()
            if isinstance(obj.material, str):
                obj_material = _material_row(table, index_of, obj.material, self.materials[obj.material])
            elif isinstance(obj.material, Material):
                obj_material = _material_row(table, index_of, id(obj.material), obj.material)
            else:
                obj_material = 0
            face_ids = np.full(len(mesh.faces), obj_material)
            if obj.material is None and mesh.face_groups is not None:
                rows = np.array([_material_row(table, index_of, id(m), m) for m in mesh.materials] + [0])
                face_ids = rows[mesh.face_groups]
            triangles.append(mesh.vertices[mesh.faces])
            normals.append(mesh.normals[mesh.faces])
            ids.append(face_ids)
            two_sided.append(np.full(len(mesh.faces), not mesh.closed))
        triangles = np.concatenate(triangles) if triangles else np.zeros((0, 3, 3))
        light_rows = [np.zeros((0, LIGHT_COLUMNS))]
        for owner, light in enumerate(self.lights):
            rows = light.rows(seed + owner)
            rows[:, OWNER] = owner
            light_rows.append(rows)
        return PackedScene(
            triangles=np.ascontiguousarray(triangles, dtype=np.float64),
            vertex_normals=np.ascontiguousarray(np.concatenate(normals) if normals else np.zeros((0, 3, 3))),
            face_normals=face_normals(triangles),
            material_ids=np.concatenate(ids).astype(np.int64) if ids else np.zeros(0, np.int64),
            two_sided=np.concatenate(two_sided) if two_sided else np.zeros(0, bool),
            materials=np.array(table),
            lights=np.concatenate(light_rows),
            n_lights=len(self.lights),
            ambient=self.ambient,
        )

    def _repr_png_(self):
        from .image import png_bytes
        from .render import render

        return png_bytes(render(self), self.render.gamma)


def _material_row(table, index_of, key, material):
    if key not in index_of:
        index_of[key] = len(table)
        table.append(material.packed())
    return index_of[key]
