"""What rays can hit, as the compiled per-ray functions take it: the packed scene's tables
behind one C struct of pointers (tables.pxd's ``tables_t``).

A per-ray function (``queries.closest``, ``rays.surface_at``, ...) runs millions of times a
frame; given the tables as NumPy views, each call would copy every view's shape, strides and
pointer (over 200 bytes a table) and count its use. Given one pointer, it reads the rows it
needs: ``spheres[s * SPHERE_COLUMNS + CENTER]`` is column CENTER of sphere s, triangle t's
corner c, coordinate x is ``corners[9 t + 3 c + x]``.

Uncompiled, ``tables_of`` gives an object with the same fields, the tables flattened to 1-D
arrays, so the same indexing runs as plain Python.
"""

from __future__ import annotations

from types import SimpleNamespace

import cython
import numpy as np

from .. import packed as pk

if not cython.compiled:
    tables_t = object

SPHERE_COLUMNS = cython.declare(cython.Py_ssize_t, pk.SPHERE_COLUMNS)
PLANE_COLUMNS = cython.declare(cython.Py_ssize_t, pk.PLANE_COLUMNS)
# columns of a row of plane_tests: n, n.q from column 0, f1, f1.q from TEST_A, f2, f2.q from TEST_B
TEST_A = cython.declare(cython.Py_ssize_t, 4)
TEST_B = cython.declare(cython.Py_ssize_t, 8)
TEST_COLUMNS = cython.declare(cython.Py_ssize_t, 12)


def _flat(array, dtype):
    return np.ascontiguousarray(array, dtype=dtype).reshape(-1)


def plane_tests(planes):
    """(Q, TEST_COLUMNS): per rectangle (corner q, unit normal n, dual axes f1, f2), n, n.q, f1,
    f1.q, f2, f2.q: the ray o + t d meets its plane at t = (n.q - n.o) / n.d, at the point whose
    coordinates over the rectangle are a = f1.o - f1.q + t f1.d and b alike."""
    planes = np.asarray(planes, dtype=np.float64).reshape(-1, pk.PLANE_COLUMNS)
    corner = planes[:, pk.CORNER:pk.CORNER + 3]
    rows = np.empty((len(planes), 12))
    for at, column in ((0, pk.NORMAL), (4, pk.AXIS_A), (8, pk.AXIS_B)):
        vector = planes[:, column:column + 3]
        rows[:, at:at + 3] = vector
        rows[:, at + 3] = np.einsum("ij,ij->i", vector, corner)
    return rows


@cython.cclass
class Tables:
    """The tables of a packed scene for the per-ray functions: its Embree scene ``triangles``
    (``embree.Triangles.address``), its geometry and materials, and the kt of each triangle,
    sphere and plane (the materials' transmission, which the shadow rays filter by). The arrays are held here for as long as the
    pointers to them are."""

    def __init__(self, packed, triangles, triangle_kt, sphere_kt, plane_kt):
        arrays = {
            "corners": _flat(packed.triangles, np.float64),
            "vertex_normals": _flat(packed.vertex_normals, np.float64),
            "face_normals": _flat(packed.face_normals, np.float64),
            "two_sided": _flat(packed.two_sided, np.uint8),
            "triangle_materials": _flat(packed.material_ids, np.int64),
            "triangle_kt": _flat(triangle_kt, np.float64),
            "spheres": _flat(packed.spheres, np.float64),
            "sphere_materials": _flat(packed.sphere_material_ids, np.int64),
            "sphere_kt": _flat(sphere_kt, np.float64),
            "planes": _flat(packed.planes, np.float64),
            "plane_tests": _flat(plane_tests(packed.planes), np.float64),
            "plane_materials": _flat(packed.plane_material_ids, np.int64),
            "plane_kt": _flat(plane_kt, np.float64),
            "materials": _flat(packed.materials, np.float64),
        }
        self.arrays = arrays
        counts = {"n_triangles": len(packed.triangles), "n_spheres": len(packed.spheres),
                  "n_planes": len(packed.planes)}
        transparent = bool(np.any(arrays["triangle_kt"] > 0.0))
        if not cython.compiled:
            self.c = SimpleNamespace(triangles=triangles, transparent=transparent, **counts, **arrays)
            return
        self.c.triangles = triangles
        self.c.n_triangles, self.c.n_spheres, self.c.n_planes = (counts["n_triangles"], counts["n_spheres"],
                                                                 counts["n_planes"])
        self.c.transparent = transparent
        self.c.corners = _doubles(arrays["corners"])
        self.c.vertex_normals = _doubles(arrays["vertex_normals"])
        self.c.face_normals = _doubles(arrays["face_normals"])
        self.c.triangle_kt = _doubles(arrays["triangle_kt"])
        self.c.spheres = _doubles(arrays["spheres"])
        self.c.sphere_kt = _doubles(arrays["sphere_kt"])
        self.c.planes = _doubles(arrays["planes"])
        self.c.plane_tests = _doubles(arrays["plane_tests"])
        self.c.plane_kt = _doubles(arrays["plane_kt"])
        self.c.materials = _doubles(arrays["materials"])
        self.c.triangle_materials = _ids(arrays["triangle_materials"])
        self.c.sphere_materials = _ids(arrays["sphere_materials"])
        self.c.plane_materials = _ids(arrays["plane_materials"])
        self.c.two_sided = _bytes(arrays["two_sided"])


@cython.cfunc
def _doubles(array: cython.double[::1]) -> cython.p_double:
    return cython.address(array[0]) if array.shape[0] else cython.NULL


@cython.cfunc
def _ids(array: cython.longlong[::1]) -> cython.pointer(cython.longlong):
    return cython.address(array[0]) if array.shape[0] else cython.NULL


@cython.cfunc
def _bytes(array: cython.uchar[::1]) -> cython.p_uchar:
    return cython.address(array[0]) if array.shape[0] else cython.NULL


@cython.cfunc
@cython.exceptval(check=False)
def tables_of(tables: Tables) -> cython.pointer(tables_t):
    """The struct the per-ray functions take (uncompiled: its stand-in)."""
    return cython.address(tables.c)


if not cython.compiled:
    def tables_of(tables):
        return tables.c
