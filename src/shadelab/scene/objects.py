"""The scene's object kinds. Each one tessellates to a Mesh in its own frame; ``transform``
places it in the object's own frame: p_world = c + T + Rz Ry Rx S (p - c), with c the object's
pivot (its ``center``, a plane's ``point``, the origin of a mesh's file): scaled, then turned
about x, y, z (degrees) about its own centre, then translated. Coordinates, lengths and scales
are at most ``fields.LENGTH`` in size, and a scale at least 1 / LENGTH, so that the transform
and its inverse transpose (for the normals) stay well within floating point.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .fields import LENGTH, SceneError, describe, integer, length, number, vector3
from .material import Material
from .mesh import Mesh, icosphere, load_mesh, mesh_arrays, vertex_normals
from ..vec import unit


@dataclass(kw_only=True)
class SceneObject:
    """What every object has: a material (a name from ``[materials]`` or a Material) and a
    placement (``translate`` [x, y, z], ``rotate`` [x, y, z] degrees, ``scale`` s or [x, y, z])."""

    material: str | Material | None = None
    translate: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rotate: np.ndarray = field(default_factory=lambda: np.zeros(3))
    scale: np.ndarray = 1.0

    def __post_init__(self):
        if self.material is not None and not isinstance(self.material, (str, Material)):
            raise SceneError(f"expected the name of a material, got {describe(self.material)}", "material")
        self.translate = vector3(self.translate, "translate")
        self.rotate = vector3(self.rotate, "rotate")
        if isinstance(self.scale, (int, float)) and not isinstance(self.scale, bool):
            self.scale = np.full(3, number(self.scale, "scale", -LENGTH, LENGTH))
        else:
            self.scale = vector3(self.scale, "scale")
        if np.any(self.scale == 0):
            raise SceneError("must not be 0 in any axis (the object would be flat)", "scale")
        if np.any(np.abs(self.scale) < 1 / LENGTH):
            raise SceneError(f"must be at least {1 / LENGTH:g} in size in each axis, got {describe(self.scale)}",
                             "scale")

    def pivot(self):
        """(3,) the point that ``rotate`` and ``scale`` keep fixed: the object's own centre."""
        return getattr(self, "center", np.zeros(3))

    def transform(self):
        """(4, 4) float: object space -> world space, p_world = c + T + Rz Ry Rx S (p - c)."""
        rx, ry, rz = np.radians(self.rotate)
        cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
        rot_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        rot_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        rot_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        matrix = np.eye(4)
        linear = rot_z @ rot_y @ rot_x @ np.diag(self.scale)
        pivot = self.pivot()
        matrix[:3, :3] = linear
        matrix[:3, 3] = pivot + self.translate - linear @ pivot
        return matrix

    def tessellate(self):
        """The object as a Mesh in its own frame."""
        raise NotImplementedError

    def triangle_count(self):
        """How many triangles ``tessellate`` makes, known before it makes them."""
        raise NotImplementedError

    def world_mesh(self):
        return self.tessellate().transformed(self.transform())


@dataclass(kw_only=True)
class Sphere(SceneObject):
    """A sphere; the rasterizer sees an icosahedron refined ``subdivisions`` times (20 * 4^k
    triangles) with its vertices on the exact sphere and exact radial normals.

    Scene file: ``type = "sphere"``, ``center``, ``radius``, ``subdivisions = 4``.
    """

    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 1.0
    subdivisions: int = 4

    def __post_init__(self):
        super().__post_init__()
        self.center = vector3(self.center, "center")
        self.radius = length(self.radius, "radius")
        self.subdivisions = integer(self.subdivisions, "subdivisions", 0, 8)

    def tessellate(self):
        normals, faces = icosphere(self.subdivisions)
        return Mesh(self.center + self.radius * normals, faces, normals)

    def triangle_count(self):
        return 20 * 4 ** self.subdivisions


@dataclass(kw_only=True)
class Plane(SceneObject):
    """A square (or ``size = [w, h]`` rectangle) through ``point`` facing ``normal``, lit two-sided,
    split into ``subdivisions`` x ``subdivisions`` cells of two triangles.

    Scene file: ``type = "plane"``, ``point = [0, 0, 0]``, ``normal = [0, 1, 0]``, ``size = 10``.
    """

    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    normal: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    size: np.ndarray = 10.0
    subdivisions: int = 1

    def __post_init__(self):
        super().__post_init__()
        self.point = vector3(self.point, "point")
        self.normal = vector3(self.normal, "normal", nonzero=True)
        if isinstance(self.size, (list, tuple, np.ndarray)):
            if len(self.size) != 2:
                raise SceneError("expected a number or [width, height]", "size")
            self.size = np.array([length(s, "size") for s in self.size])
        else:
            self.size = np.full(2, length(self.size, "size"))
        self.subdivisions = integer(self.subdivisions, "subdivisions", 1, 1024)

    def pivot(self):
        return self.point

    def axes(self):
        """(u, v, n): unit in-plane axes and the unit normal, u x v = n."""
        normal = unit(self.normal)
        helper = np.array([0.0, 0.0, 1.0]) if abs(normal[1]) > 0.9 else np.array([0.0, 1.0, 0.0])
        u = unit(np.cross(helper, normal))
        return u, np.cross(normal, u), normal

    def tessellate(self):
        u, v, normal = self.axes()
        k = self.subdivisions
        s, t = np.meshgrid(np.linspace(-0.5, 0.5, k + 1), np.linspace(-0.5, 0.5, k + 1), indexing="ij")
        vertices = (self.point + (s.reshape(-1, 1) * self.size[0]) * u
                    + (t.reshape(-1, 1) * self.size[1]) * v)
        index = np.arange((k + 1) ** 2).reshape(k + 1, k + 1)
        a, b, c, d = index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:]
        faces = np.concatenate([np.c_[a.ravel(), b.ravel(), c.ravel()], np.c_[a.ravel(), c.ravel(), d.ravel()]])
        return Mesh(vertices, faces, np.tile(normal, (len(vertices), 1)), closed=False)

    def triangle_count(self):
        return 2 * self.subdivisions ** 2


@dataclass(kw_only=True)
class Box(SceneObject):
    """An axis-aligned box of ``size`` [x, y, z] about ``center``, with flat faces.

    Scene file: ``type = "box"``, ``center = [0, 0, 0]``, ``size = [1, 1, 1]``.
    """

    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    size: np.ndarray = field(default_factory=lambda: np.ones(3))

    def __post_init__(self):
        super().__post_init__()
        self.center = vector3(self.center, "center")
        self.size = vector3(self.size, "size")
        if np.any(self.size <= 0):
            raise SceneError("each side must be greater than 0", "size")
        if np.any(self.size < 1 / LENGTH):
            raise SceneError(f"each side must be at least {1 / LENGTH:g}, got {describe(self.size)}", "size")

    def tessellate(self):
        vertices, normals, faces = [], [], []
        for axis in range(3):
            for sign in (-1.0, 1.0):
                normal = np.zeros(3)
                normal[axis] = sign
                a, b = (axis + 1) % 3, (axis + 2) % 3
                if sign < 0:
                    a, b = b, a
                corners = []
                for da, db in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                    corner = normal.copy()
                    corner[a], corner[b] = da, db
                    corners.append(corner)
                base = len(vertices)
                vertices += corners
                normals += [normal] * 4
                faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
        vertices = self.center + 0.5 * np.array(vertices) * self.size
        return Mesh(vertices, np.array(faces), np.array(normals))

    def triangle_count(self):
        return 12


@dataclass(kw_only=True)
class Cylinder(SceneObject):
    """A capped cylinder about ``center``, axis along y, with ``segments`` sides.

    Scene file: ``type = "cylinder"``, ``center``, ``radius``, ``height``, ``segments = 64``.
    """

    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.5
    height: float = 1.0
    segments: int = 64

    def __post_init__(self):
        super().__post_init__()
        self.center = vector3(self.center, "center")
        self.radius = length(self.radius, "radius")
        self.height = length(self.height, "height")
        self.segments = integer(self.segments, "segments", 3, 4096)

    def tessellate(self):
        k = self.segments
        angle = 2 * np.pi * np.arange(k) / k
        ring = np.c_[np.cos(angle), np.zeros(k), -np.sin(angle)]
        half = np.array([0.0, self.height / 2, 0.0])
        side = np.concatenate([ring * self.radius - half, ring * self.radius + half])
        i = np.arange(k)
        j = (i + 1) % k
        side_faces = np.concatenate([np.c_[i, j, j + k], np.c_[i, j + k, i + k]])
        vertices, normals, faces = [side], [np.concatenate([ring, ring])], [side_faces]
        for sign in (-1.0, 1.0):
            base = sum(len(v) for v in vertices)
            cap = np.concatenate([[sign * half], ring * self.radius + sign * half])
            vertices.append(cap)
            normals.append(np.tile([0.0, sign, 0.0], (k + 1, 1)))
            fan = np.c_[np.zeros(k, int), i + 1, j + 1] if sign > 0 else np.c_[np.zeros(k, int), j + 1, i + 1]
            faces.append(fan + base)
        return Mesh(self.center + np.concatenate(vertices), np.concatenate(faces), np.concatenate(normals))

    def triangle_count(self):
        return 4 * self.segments           # two per side, one per cap sector on each cap


@dataclass(kw_only=True)
class Torus(SceneObject):
    """A torus about ``center`` in the xz plane: a tube of ``minor_radius`` around a circle of
    ``major_radius``, with ``segments`` steps around the ring and ``tube_segments`` around the tube.

    Scene file: ``type = "torus"``, ``center``, ``major_radius``, ``minor_radius``.
    """

    center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    major_radius: float = 1.0
    minor_radius: float = 0.25
    segments: int = 96
    tube_segments: int = 48

    def __post_init__(self):
        super().__post_init__()
        self.center = vector3(self.center, "center")
        self.major_radius = length(self.major_radius, "major_radius")
        self.minor_radius = length(self.minor_radius, "minor_radius")
        self.segments = integer(self.segments, "segments", 3, 4096)
        self.tube_segments = integer(self.tube_segments, "tube_segments", 3, 4096)

    def tessellate(self):
        m, n = self.segments, self.tube_segments
        u, v = np.meshgrid(2 * np.pi * np.arange(m) / m, 2 * np.pi * np.arange(n) / n, indexing="ij")
        axis = np.stack([np.cos(u), np.zeros_like(u), -np.sin(u)], axis=-1)
        normals = np.cos(v)[..., None] * axis + np.sin(v)[..., None] * np.array([0.0, 1.0, 0.0])
        vertices = self.center + self.major_radius * axis + self.minor_radius * normals
        index = np.arange(m * n).reshape(m, n)
        a, b = index, np.roll(index, -1, axis=0)
        c, d = np.roll(b, -1, axis=1), np.roll(a, -1, axis=1)
        faces = np.concatenate([np.c_[a.ravel(), b.ravel(), c.ravel()], np.c_[a.ravel(), c.ravel(), d.ravel()]])
        return Mesh(vertices.reshape(-1, 3), faces, normals.reshape(-1, 3))

    def triangle_count(self):
        return 2 * self.segments * self.tube_segments


@dataclass(kw_only=True)
class MeshObject(SceneObject):
    """A mesh from a file (OBJ with its MTL, PLY, STL, glTF), or from arrays.

    Scene file: ``type = "mesh"``, ``path = "bunny.obj"`` (relative to the scene file). In Python,
    ``MeshObject(mesh=Mesh(...))`` or ``MeshObject.from_arrays(vertices, faces)`` also work. Either
    way the arrays are checked (``mesh.mesh_arrays``) before anything reads them.
    """

    path: str | None = None
    mesh: Mesh | None = None

    def __post_init__(self):
        super().__post_init__()
        if self.mesh is None:
            if not isinstance(self.path, (str, Path)):
                raise SceneError("expected the path of a mesh file", "path")
            self.mesh = load_mesh(self.path)
        elif not isinstance(self.mesh, Mesh):
            raise SceneError(f"expected a Mesh, got {describe(self.mesh)}", "mesh")
        else:
            mesh_arrays(self.mesh.vertices, self.mesh.faces, self.mesh.normals, "mesh")

    @classmethod
    def from_arrays(cls, vertices, faces, normals=None, closed=True, **placement):
        vertices, faces, normals = mesh_arrays(vertices, faces, normals, "mesh")
        if normals is None:
            normals = vertex_normals(vertices, faces)
        return cls(mesh=Mesh(vertices, faces, unit(normals), closed), **placement)

    def tessellate(self):
        return self.mesh

    def triangle_count(self):
        return len(self.mesh.faces)


OBJECT_TYPES = {
    "sphere": Sphere,
    "plane": Plane,
    "box": Box,
    "cylinder": Cylinder,
    "torus": Torus,
    "mesh": MeshObject,
}
