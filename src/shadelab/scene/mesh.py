"""Triangle meshes: vertex and face arrays, vertex normals, transforms, and mesh files.

Faces wind counter-clockwise seen from outside, so the face normal is
(v1 - v0) x (v2 - v0) / |...|. Mesh files are read by trimesh (OBJ with MTL, PLY, STL, glTF);
what it reads is checked (``mesh_arrays``) before any computation uses it.
"""

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fields import LENGTH, SceneError, describe, quoted
from .material import Material
from ..vec import unit


@dataclass
class Mesh:
    """vertices (V, 3) float, faces (F, 3) int, normals (V, 3) unit float.

    ``closed``: a watertight surface seen only from outside (its back faces are culled); an open
    one is lit two-sided. ``face_groups`` (F,) int indexes ``materials``, the mesh's own
    materials (from an MTL or glTF file), or is None; ``material_names`` are their names in the
    file ("" where it gives none).
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    closed: bool = True
    face_groups: np.ndarray | None = None
    materials: tuple = ()
    material_names: tuple = ()

    def transformed(self, matrix):
        """This mesh under the (4, 4) affine ``matrix``; normals by its inverse transpose."""
        linear = matrix[:3, :3]
        if np.array_equal(linear, np.eye(3)):          # a translation (or nothing): normals as they are
            return Mesh(self.vertices + matrix[:3, 3], self.faces, self.normals, self.closed, self.face_groups,
                        self.materials, self.material_names)
        vertices = self.vertices @ linear.T + matrix[:3, 3]
        normals = unit(self.normals @ np.linalg.inv(linear))
        faces = self.faces if np.linalg.det(linear) > 0 else self.faces[:, ::-1]
        return Mesh(vertices, faces, normals, self.closed, self.face_groups, self.materials, self.material_names)


@functools.lru_cache(maxsize=16)
def icosphere(subdivisions):
    """The unit sphere as an icosahedron refined ``subdivisions`` times: each triangle split in
    four at its edge midpoints, pushed out onto the sphere. Returns vertices (V, 3), faces
    (20 * 4^k, 3), counter-clockwise seen from outside.

    (Written here rather than taken from trimesh so that a scene of spheres needs no trimesh
    import, which costs a command-line run about 0.3 s. Kept per subdivision, read-only.)
    """
    phi = (1 + 5 ** 0.5) / 2
    vertices = unit(np.array([[-1, phi, 0], [1, phi, 0], [-1, -phi, 0], [1, -phi, 0], [0, -1, phi], [0, 1, phi],
                              [0, -1, -phi], [0, 1, -phi], [phi, 0, -1], [phi, 0, 1], [-phi, 0, -1], [-phi, 0, 1]],
                             dtype=np.float64))
    faces = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
                      [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
                      [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]])
    for _ in range(subdivisions):
        edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
        # each edge once: unique keys low * V + high (a 1-D sort, far faster than unique rows)
        keys, midpoint = np.unique(edges[:, 0] * len(vertices) + edges[:, 1], return_inverse=True)
        low, high = np.divmod(keys, len(vertices))
        midpoint = midpoint.reshape(3, -1) + len(vertices)          # per face: midpoints of 01, 12, 20
        vertices = np.concatenate([vertices, unit(vertices[low] + vertices[high])])
        a, b, c = faces.T
        ab, bc, ca = midpoint
        faces = np.concatenate([np.c_[a, ab, ca], np.c_[ab, b, bc], np.c_[ca, bc, c], np.c_[ab, bc, ca]])
    vertices.flags.writeable = faces.flags.writeable = False
    return vertices, faces


def vertex_normals(vertices, faces):
    """(V, 3), (F, 3) -> (V, 3): each vertex's area-weighted mean of its faces' normals.

    The cross product (v1 - v0) x (v2 - v0) has length twice the face's area, so summing it
    unnormalized weights each face by its area.
    """
    corners = vertices[faces]
    weighted = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    sums = np.zeros_like(vertices, dtype=np.float64)
    for corner in range(3):
        np.add.at(sums, faces[:, corner], weighted)
    return unit(sums)


def mesh_arrays(vertices, faces, normals=None, field="mesh", source=""):
    """(vertices (V, 3) float64, faces (F, 3) int64, normals (V, 3) float64 or None) from array-likes,
    or SceneError naming ``field``: each face must index three vertices that exist. Read from
    ``source``, a mesh file (named in the reason), vertices and normals must also be finite and
    each vertex coordinate at most ``fields.LENGTH`` in size; arrays from Python may hold
    non-finite triangles, which the renderers skip."""
    prefix = f"mesh file {quoted(source)}: " if source else ""
    try:
        vertices = np.asarray(vertices, dtype=np.float64)
        normals = None if normals is None else np.asarray(normals, dtype=np.float64)
        indices = np.asarray(faces)
    except (TypeError, ValueError) as error:
        raise SceneError(f"{prefix}expected arrays of numbers ({error})", field) from None
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise SceneError(f"{prefix}expected vertices of shape (V, 3), got {vertices.shape}", field)
    if indices.ndim != 2 or indices.shape[1] != 3 or (indices.size and indices.dtype.kind not in "iu"):
        raise SceneError(f"{prefix}expected faces of shape (F, 3) of vertex indices, got {indices.shape} "
                         f"of {indices.dtype}", field)
    if normals is not None and normals.shape != vertices.shape:
        raise SceneError(f"{prefix}expected normals of the vertices' shape {vertices.shape}, got {normals.shape}",
                         field)
    outside = (indices < 0) | (indices >= len(vertices))
    if np.any(outside):
        face = int(np.flatnonzero(outside.any(axis=1))[0])
        index = int(indices[face][outside[face]][0])
        exist = f"{len(vertices)} vertices (0 to {len(vertices) - 1})" if len(vertices) else "no vertices"
        raise SceneError(f"{prefix}face {face} indexes vertex {index}, but there are {exist}", field)
    if not source:
        return vertices, indices.astype(np.int64), normals
    for name, values in (("vertex", vertices), ("the normal of vertex", normals)):
        if values is not None and not np.all(np.isfinite(values)):
            row = int(np.flatnonzero(~np.isfinite(values).all(axis=1))[0])
            raise SceneError(f"{prefix}{name} {row} is not finite: {describe(values[row])}", field)
    if np.any(np.abs(vertices) > LENGTH):
        row = int(np.flatnonzero((np.abs(vertices) > LENGTH).any(axis=1))[0])
        raise SceneError(f"{prefix}vertex {row} has a coordinate larger than {LENGTH:g} in size: "
                         f"{describe(vertices[row])}", field)
    return vertices, indices.astype(np.int64), normals


def load_mesh(path):
    """Read a mesh file into one Mesh, with the file's normals and materials where it has them."""
    import trimesh

    path = Path(path)
    try:
        found = path.is_file()
    except (OSError, ValueError) as error:   # a name too long, a NUL byte
        raise SceneError(f"cannot read mesh file {quoted(path)}: {error}", "path") from None
    if not found:
        raise SceneError(f"mesh file {quoted(path)} does not exist", "path")
    if path.suffix.lower() == ".stl":
        _check_stl(path)
    try:
        with np.errstate(all="ignore"):     # what it computes from bad numbers is checked below
            loaded = trimesh.load(str(path), process=False, force="scene")
    except Exception as error:  # trimesh raises many kinds for unreadable files
        raise SceneError(f"cannot read mesh file {quoted(path)}: {error}", "path") from None
    parts, materials, names, groups = [], [], [], []
    for node in loaded.graph.nodes_geometry:
        transform, name = loaded.graph[node]
        geometry = loaded.geometry[name]
        if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
            continue
        has_normals = "vertex_normals" in geometry._cache.cache
        mesh_arrays(geometry.vertices, geometry.faces, geometry.vertex_normals if has_normals else None, "path", path)
        transform = np.asarray(transform, dtype=np.float64)
        if not (np.all(np.isfinite(transform)) and abs(np.linalg.det(transform[:3, :3])) > 0):
            raise SceneError(f"mesh file {quoted(path)}: the transform of {quoted(node)} is not invertible", "path")
        if not has_normals:
            geometry = geometry.copy()
            geometry.merge_vertices(merge_tex=True, merge_norm=True)
        vertices = np.asarray(geometry.vertices, dtype=np.float64)
        faces = np.asarray(geometry.faces, dtype=np.int64)
        normals = (np.asarray(geometry.vertex_normals, dtype=np.float64) if has_normals
                   else vertex_normals(vertices, faces))
        mesh = Mesh(vertices, faces, normals).transformed(transform)
        material = _file_material(geometry, path)
        groups.append(np.full(len(faces), len(materials) if material else -1))
        if material:
            materials.append(material)
            names.append(getattr(geometry.visual.material, "name", None) or "")
        parts.append(mesh)
    if not parts:
        raise SceneError(f"mesh file {quoted(path)} holds no triangles", "path")
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
    vertices, faces, normals = mesh_arrays(     # the nodes' transforms may have moved vertices out of range
        np.concatenate([p.vertices for p in parts]), np.concatenate([p.faces + o for p, o in zip(parts, offsets)]),
        np.concatenate([p.normals for p in parts]), "path", path)
    group_array = np.concatenate(groups)
    return Mesh(vertices, faces, normals, _is_closed(vertices, faces),
                group_array if materials else None, tuple(materials), tuple(names))


STL_HEADER = 84        # a binary STL: 80 bytes, the triangle count (uint32), then 50 bytes a triangle
STL_TRIANGLE = 50


def _check_stl(path):
    """SceneError naming the STL file ``path`` where it is neither a binary STL whose size
    is 84 + 50 n for its count n, nor text (an ASCII STL starts with ``solid``, and has no NUL
    byte)."""
    try:
        size = path.stat().st_size
        with open(path, "rb") as stream:
            start = stream.read(4096)
    except OSError as error:
        raise SceneError(f"cannot read mesh file {quoted(path)}: {(error.strerror or 'unreadable').lower()}",
                         "path") from None
    count = int.from_bytes(start[80:84], "little") if size >= STL_HEADER else None
    if count is not None and size == STL_HEADER + STL_TRIANGLE * count:
        return
    if not start.strip() or start.lstrip().startswith(b"solid") and b"\0" not in start:
        return                          # text, or empty: trimesh reads it, or finds no triangles
    if count is None:
        raise SceneError(f"mesh file {quoted(path)} is not an STL: {size} bytes, shorter than a binary STL's "
                         f"{STL_HEADER}-byte header, and not text", "path")
    raise SceneError(f"mesh file {quoted(path)} is not a whole binary STL: its header counts {count:,} triangles, "
                     f"{STL_HEADER + STL_TRIANGLE * count:,} bytes, but it has {size:,}", "path")


def _file_material(geometry, path):
    """The Material a trimesh geometry of mesh file ``path`` carries (MTL, by ``Material.from_mtl``,
    or a glTF base colour), or None."""
    material = getattr(getattr(geometry, "visual", None), "material", None)
    if material is None:
        return None
    mtl = getattr(material, "kwargs", {}) or {}
    if "kd" in mtl or "ka" in mtl or "ks" in mtl:
        def channel(key, default):
            return np.asarray(mtl.get(key, default), dtype=np.float64)[:3]

        def value(key, default):       # trimesh keeps the keys it does not know as lists of strings
            return float(np.ravel(np.asarray(mtl.get(key, default), dtype=np.float64))[0])
        return Material.from_mtl(channel("ka", [0, 0, 0]), channel("kd", [0.8, 0.8, 0.8]),
                                 channel("ks", [0, 0, 0]), value("ns", 0), illum=value("illum", 2),
                                 ke_rgb=channel("ke", [0, 0, 0]), ni=value("ni", 1.5), dissolve=value("d", 1),
                                 name=f"mesh file {quoted(path)}, material {quoted(material.name or '')}")
    base = getattr(material, "baseColorFactor", None)
    if base is not None:
        return Material(color=np.clip(np.asarray(base[:3], dtype=np.float64) / (255 if np.max(base) > 1 else 1), 0, 1))
    diffuse = getattr(material, "diffuse", None)
    if diffuse is not None:
        return Material(color=np.asarray(diffuse[:3], dtype=np.float64) / 255)
    return None


def _is_closed(vertices, faces):
    """True for a watertight, consistently wound mesh whose normals point outwards."""
    import trimesh

    merged = trimesh.Trimesh(vertices, faces, process=True)
    return bool(merged.is_watertight and merged.is_winding_consistent and merged.volume > 0)
