"""Scene: what a user describes, and ``pack()``, which flattens it into the arrays renderers read.

Renderers never see the objects, names or degrees of a Scene, only a ``PackedScene``.
"""

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .camera import Camera
from .errors import SceneError, boolean, choice, integer, rgb
from .lights import LIGHT_COLUMNS, OWNER, Light
from .material import Material
from .mesh import face_normals
from .objects import Plane, SceneObject, Sphere

SHADING_MODES = ("flat", "gouraud", "phong")
GAMMAS = ("linear", "srgb")
RENDERERS = ("raster", "raytrace")
MAX_DEPTH = 64        # bounces of reflection and refraction
MAX_SAMPLES = 1024    # rays per pixel
# Columns of the exact shapes' tables (``pack(exact=True)``).
CENTER, RADIUS, SPHERE_COLUMNS = 0, 3, 4
CORNER, NORMAL, AXIS_A, AXIS_B, PLANE_COLUMNS = 0, 3, 6, 9, 12


@dataclass(kw_only=True)
class RenderSettings:
    """Image size, shading mode, background, output encoding, and the renderer.

    ``gamma = "linear"`` writes PNG value = clamp(I, 0, 1) * 255, the lecture's convention;
    ``"srgb"`` applies the sRGB transfer curve first.

    ``renderer = "raytrace"`` ray traces the scene instead of rasterizing it: ``max_depth``
    bounces of mirror reflection and refraction (0 = primary rays only), ``samples`` rays per
    pixel (1 = through the pixel centre; more are jittered within strata, seeded by ``seed``).
    ``shadows`` switches shadow rays on or off in either renderer; left out, the ray tracer
    casts them and the rasterizer does not.

    Scene file::

        [render]
        width = 640
        height = 480
        shading = "phong"
        background = [0, 0, 0]
        gamma = "linear"
        renderer = "raytrace"
        max_depth = 5
        samples = 1
        seed = 0
        shadows = true
    """

    width: int = 640
    height: int = 480
    shading: str = "phong"
    background: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gamma: str = "linear"
    renderer: str = "raster"
    max_depth: int = 5
    samples: int = 1
    seed: int = 0
    shadows: bool | None = None

    def __post_init__(self):
        self.width = integer(self.width, "width", 1, 16384)
        self.height = integer(self.height, "height", 1, 16384)
        self.shading = choice(self.shading, "shading", SHADING_MODES)
        self.background = rgb(self.background, "background")
        self.gamma = choice(self.gamma, "gamma", GAMMAS)
        self.renderer = choice(self.renderer, "renderer", RENDERERS)
        self.max_depth = integer(self.max_depth, "max_depth", 0, MAX_DEPTH)
        self.samples = integer(self.samples, "samples", 1, MAX_SAMPLES)
        self.seed = integer(self.seed, "seed", 0)
        self.shadows = None if self.shadows is None else boolean(self.shadows, "shadows")

    def casts_shadows(self, renderer=None):
        """Whether a render with ``renderer`` (default: this one) casts shadow rays:
        ``shadows``, or when that is left out, the renderer's default."""
        renderer = renderer or self.renderer
        return renderer == "raytrace" if self.shadows is None else self.shadows


class PackedScene(NamedTuple):
    """The flat arrays every renderer reads (T triangles, M materials, K light rows, J lights).

    triangles : (T, 3, 3) float64, world space corners, counter-clockwise seen from outside.
    vertex_normals : (T, 3, 3) float64 unit normals at the corners; face_normals : (T, 3).
    material_ids : (T,) int64 rows of ``materials`` (M, MATERIAL_COLUMNS).
    two_sided : (T,) bool, open surfaces (N turned towards the viewer, never culled).
    lights : (K, LIGHT_COLUMNS) packed light rows; ``n_lights`` = J scene lights.
    ambient : (3,) Ia.
    vertex_ids : (T, 3) int64, each corner's vertex in its mesh, numbered across the scene, so
    corners that share a vertex (and its normal) share a number.
    spheres : (S, SPHERE_COLUMNS) centre and radius, world space; planes : (Q, PLANE_COLUMNS)
    rectangles (a corner, the unit normal, and the two dual axes that give a point's (a, b) in
    [0, 1]^2 over the rectangle); sphere_material_ids (S,), plane_material_ids (Q,). Only
    ``pack(exact=True)`` fills these, for the ray tracer, which intersects them exactly;
    otherwise spheres and planes are triangles like any mesh.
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
    spheres: np.ndarray = np.zeros((0, 4))
    planes: np.ndarray = np.zeros((0, 12))
    sphere_material_ids: np.ndarray = np.zeros(0, np.int64)
    plane_material_ids: np.ndarray = np.zeros(0, np.int64)
    vertex_ids: np.ndarray = np.zeros((0, 3), np.int64)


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

    def pack(self, seed=0, exact=False):
        """Flatten into a PackedScene; area lights are sampled with ``seed``. With ``exact``,
        spheres (of uniform scale) and planes go to the exact tables, not tessellated."""
        table, index_of = [Material().packed()], {}
        triangles, normals, ids, two_sided, vertex_ids, vertex_count = [], [], [], [], [], 0
        shapes = {Sphere: ([], []), Plane: ([], [])}
        for obj in self.objects:
            if isinstance(obj.material, str):
                obj_material = _material_row(table, index_of, obj.material, self.materials[obj.material])
            elif isinstance(obj.material, Material):
                obj_material = _material_row(table, index_of, id(obj.material), obj.material)
            else:
                obj_material = 0
            row = _exact_row(obj) if exact else None
            if row is not None:
                shapes[type(obj)][0].append(row)
                shapes[type(obj)][1].append(obj_material)
                continue
            mesh = obj.world_mesh()
            face_ids = np.full(len(mesh.faces), obj_material)
            if obj.material is None and mesh.face_groups is not None:
                rows = np.array([_material_row(table, index_of, id(m), m) for m in mesh.materials] + [0])
                face_ids = rows[mesh.face_groups]
            triangles.append(mesh.vertices[mesh.faces])
            normals.append(mesh.normals[mesh.faces])
            ids.append(face_ids)
            two_sided.append(np.full(len(mesh.faces), not mesh.closed))
            vertex_ids.append(mesh.faces + vertex_count)
            vertex_count += len(mesh.vertices)
        triangles = np.concatenate(triangles) if triangles else np.zeros((0, 3, 3))
        (spheres, sphere_ids), (planes, plane_ids) = shapes[Sphere], shapes[Plane]
        return PackedScene(
            triangles=np.ascontiguousarray(triangles, dtype=np.float64),
            vertex_normals=np.ascontiguousarray(np.concatenate(normals) if normals else np.zeros((0, 3, 3))),
            face_normals=face_normals(triangles),
            material_ids=np.concatenate(ids).astype(np.int64) if ids else np.zeros(0, np.int64),
            two_sided=np.concatenate(two_sided) if two_sided else np.zeros(0, bool),
            materials=np.array(table),
            lights=self.light_rows(seed),
            n_lights=len(self.lights),
            ambient=self.ambient,
            spheres=np.array(spheres, dtype=np.float64).reshape(-1, SPHERE_COLUMNS),
            planes=np.array(planes, dtype=np.float64).reshape(-1, PLANE_COLUMNS),
            sphere_material_ids=np.array(sphere_ids, dtype=np.int64),
            plane_material_ids=np.array(plane_ids, dtype=np.int64),
            vertex_ids=np.concatenate(vertex_ids).astype(np.int64) if vertex_ids else np.zeros((0, 3), np.int64),
        )

    def light_rows(self, seed=0):
        """(K, LIGHT_COLUMNS): every light's packed rows, area lights sampled with ``seed``."""
        light_rows = [np.zeros((0, LIGHT_COLUMNS))]
        for owner, light in enumerate(self.lights):
            rows = light.rows(seed + owner)
            rows[:, OWNER] = owner
            light_rows.append(rows)
        return np.concatenate(light_rows)

    def _repr_png_(self):
        from .image import png_bytes
        from .render import render

        return png_bytes(render(self), self.render.gamma)


def _exact_row(obj):
    """A Sphere or Plane as one row of its exact table, world space; None for any other object
    and for a sphere scaled unevenly (an ellipsoid, left to the tessellation)."""
    matrix = obj.transform()
    linear = matrix[:3, :3]
    if isinstance(obj, Sphere):
        gram = linear.T @ linear
        if not np.allclose(gram, gram[0, 0] * np.eye(3), rtol=1e-12, atol=0):
            return None
        return np.r_[linear @ obj.center + matrix[:3, 3], obj.radius * np.sqrt(gram[0, 0])]
    if isinstance(obj, Plane):
        u, v = obj.axes()[:2]
        corner = obj.point - 0.5 * obj.size[0] * u - 0.5 * obj.size[1] * v
        e1, e2 = linear @ (obj.size[0] * u), linear @ (obj.size[1] * v)
        normal = np.cross(e1, e2)
        area = np.linalg.norm(normal)
        normal = normal / area
        # p = corner + a e1 + b e2 has a = (p - corner).f1 and b = (p - corner).f2
        f1, f2 = np.cross(e2, normal) / area, np.cross(normal, e1) / area
        return np.r_[linear @ corner + matrix[:3, 3], normal, f1, f2]
    return None


def _material_row(table, index_of, key, material):
    if key not in index_of:
        index_of[key] = len(table)
        table.append(material.packed())
    return index_of[key]
