"""A packing's triangles and rectangles in Embree, queried from compiled loops: the nearest hit
and the any-hit test along a ray, one ray at a time on any thread, without the GIL.

Why Embree's own C API: Embree 4 is the best-kept BVH for CPUs (SAH builds, watertight triangle
tests in its robust mode, SIMD traversal), and the embreex wheel already ships its library. What
embreex's Python API cannot do is answer from inside a ``prange``: it takes arrays from Python,
holds the GIL and calls ``rtcIntersect1`` one ray after another (a path tracer that went through
it spent most of its time there). So shadelab declares the twelve functions and two structs it
calls (embree.pxd), resolves them from that library the first time a scene is built, and the
compiled loops of the tracers call ``rtcIntersect1`` and ``rtcOccluded1`` directly. Building
still needs only a C compiler, and installing only PyPI. A BVH of shadelab's own was the other
route; Embree's is faster than one written here would be, and is already installed.

Geometry 0 is the triangles, geometry 1 the rectangles (the exact planes, as Embree's quads,
so that one query finds the nearest of both: the ray tracer refines a rectangle's t in double
precision, ``queries.closest``). A scene shares its buffers with Embree, copied nowhere else:
the corners in float32, three per triangle and four per rectangle (one conversion of the
packing's float64 corners, which takes a tenth of the time that numbering shared vertices
would), plus a last row of padding for Embree's 16-byte loads, and their indices uint32 (T, 3)
or (Q, 4). Triangle t of the packing is Embree's primitive t of geometry 0, and Embree's (u, v)
are its barycentrics b1, b2; rectangle q has the hit-record id T + S + q (``rays``). The scene
is built in robust mode (rays that meet an edge or a vertex shared by two triangles hit one of
them) and is kept for as long as the geometry is (``Geometry.with_materials``).

Uncompiled, the same queries go through embreex's Python API one ray at a time: the readable
reference that the tests compare the compiled queries with.
"""

from __future__ import annotations

import math
from pathlib import Path

import cython
import numpy as np
from cython.cimports.shadelab.model import INF

from .. import packed as pk

if not cython.compiled:
    vec3 = hit_t = tuple

_device = cython.declare(cython.p_void, cython.NULL)


def library_path():
    """The libembree4 of the embreex wheel: ImportError naming what is missing where it is not."""
    try:
        import embreex
    except ImportError as error:   # pragma: no cover - embreex is a dependency
        raise ImportError("ray tracing meshes needs the embreex package (pip install embreex)") from error
    package = Path(embreex.__file__).resolve().parent
    for folder, pattern in ((package.parent / "embreex.libs", "*embree4*"), (package / ".dylibs", "*embree4*"),
                            (package, "*embree4*.dll")):
        found = sorted(folder.glob(pattern))
        if found:
            return found[0]
    raise ImportError(f"the embreex package in {package} ships no libembree4 library: reinstall it (pip install "
                      "--force-reinstall embreex)")


def _open_device():
    """Embree's device for this process, its functions resolved from the embreex wheel's library."""
    global _device
    if _device == cython.NULL:
        path = str(library_path()).encode()
        missing: cython.p_const_char = sl_rtc_load(path)
        if missing != cython.NULL:
            raise ImportError(f"cannot use {path.decode()}: {missing.decode(errors='replace')}")
        _device = sl_rtc_new_device(cython.NULL)
        if _device == cython.NULL:
            raise RuntimeError("Embree could not create a device")


@cython.cclass
class Surfaces:
    """The triangles and rectangles of a packing (``packed.triangles`` and ``planes``) in one
    committed Embree scene; ``address`` is what the compiled queries take (0 for a scene with
    neither)."""

    def __init__(self, packed):
        count = len(packed.triangles)
        vertices = np.zeros((3 * count + 1, 3), np.float32)
        vertices[:3 * count] = packed.triangles.reshape(-1, 3)
        indices = np.arange(3 * count, dtype=np.uint32).reshape(count, 3)
        corner, e1, e2 = pk.rectangle_edges(packed.planes)
        quads = len(packed.planes)
        corners = np.zeros((4 * quads + 1, 3), np.float32)
        corners[:4 * quads] = np.stack([corner, corner + e1, corner + e1 + e2, corner + e2], axis=1).reshape(-1, 3)
        sides = np.arange(4 * quads, dtype=np.uint32).reshape(quads, 4)
        self.buffers = (vertices, indices, corners, sides)
        self.first_rectangle = count + len(packed.spheres)
        if not cython.compiled:
            self.reference = _reference_scenes(vertices[:len(vertices) - 1], indices, corners[:4 * quads], sides)
            return
        self.handle.scene = cython.NULL
        if count == 0 and quads == 0:
            return
        _open_device()
        scene: cython.p_void = sl_rtc_new_scene(_device)
        sl_rtc_set_scene_flags(scene, SL_RTC_SCENE_FLAG_ROBUST)
        sl_rtc_set_build_quality(scene, SL_RTC_BUILD_QUALITY_MEDIUM)
        if count:
            _attach(scene, 0, SL_RTC_GEOMETRY_TYPE_TRIANGLE, vertices, indices, SL_RTC_FORMAT_UINT3)
        if quads:
            _attach(scene, 1, SL_RTC_GEOMETRY_TYPE_QUAD, corners, sides, SL_RTC_FORMAT_UINT4)
        with cython.nogil:
            sl_rtc_commit_scene(scene)
        error: cython.int = sl_rtc_device_error(_device)
        if error != 0:
            sl_rtc_release_scene(scene)
            raise MemoryError(f"Embree could not build the scene of {count} triangles and {quads} rectangles "
                              f"(error {error})")
        sl_surfaces_init(cython.address(self.handle), scene, self.first_rectangle)

    def __dealloc__(self):
        if cython.compiled and self.handle.scene != cython.NULL:
            sl_rtc_release_scene(self.handle.scene)

    @property
    def address(self):
        """The scene as the compiled queries take it (uncompiled: this object itself)."""
        if not cython.compiled:
            return self if any(scene is not None for scene in self.reference) else 0
        if self.handle.scene == cython.NULL:
            return 0
        return cython.cast(cython.size_t, cython.address(self.handle))

    def reference_hit(self, o, d, t_max):
        """``surface_hit`` through embreex's Python API (the uncompiled reference)."""
        best = (math.inf, -1, 0.0, 0.0)
        args = (np.array([o], np.float32), np.array([d], np.float32),
                np.array([min(t_max, np.finfo(np.float32).max)], np.float32))
        for scene, first, per in zip(self.reference, (0, self.first_rectangle), (1, 2)):
            if scene is None:
                continue
            found = scene.run(*args, output=1)
            if found["geomID"][0] >= 0 and found["tfar"][0] < best[0]:
                best = (float(found["tfar"][0]), first + int(found["primID"][0]) // per, float(found["u"][0]),
                        float(found["v"][0]))
        return best


@cython.cfunc
def _attach(scene: cython.p_void, geometry_id: cython.uint, kind: cython.int, vertices, indices,
            index_format: cython.int) -> cython.void:
    """Geometry ``geometry_id`` of ``scene``: vertices (V + 1, 3) float32 and indices (N, 3 or 4)
    uint32, shared with Embree (they live as long as the Surfaces that holds them)."""
    v: cython.float[:, ::1] = vertices
    f: cython.uint[:, ::1] = indices
    geometry: cython.p_void = sl_rtc_new_geometry(_device, kind)
    sl_rtc_set_shared_buffer(geometry, SL_RTC_BUFFER_TYPE_VERTEX, 0, SL_RTC_FORMAT_FLOAT3, cython.address(v[0, 0]), 0,
                             12, v.shape[0] - 1)
    sl_rtc_set_shared_buffer(geometry, SL_RTC_BUFFER_TYPE_INDEX, 0, index_format, cython.address(f[0, 0]), 0,
                             4 * f.shape[1], f.shape[0])
    sl_rtc_commit_geometry(geometry)
    sl_rtc_attach_geometry(scene, geometry, geometry_id)
    sl_rtc_release_geometry(geometry)


def _reference_scenes(vertices, indices, corners, sides):
    """embreex scenes of the triangles and of the rectangles (two triangles each), or None."""
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scenes = []
    for points, faces in ((vertices, indices), (corners, np.c_[sides[:, :3], sides[:, [0, 2, 3]]].reshape(-1, 3))):
        if len(faces) == 0:
            scenes.append(None)
            continue
        scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene, np.ascontiguousarray(points), np.ascontiguousarray(faces, dtype=np.int32))
        scenes.append(scene)
    return scenes


@cython.cfunc
@cython.exceptval(check=False)
@cython.nogil
def surface_hit(surfaces: cython.size_t, o: vec3, d: vec3, t_max: cython.double) -> hit_t:
    """The nearest triangle or rectangle along o + t d, 0 <= t <= t_max: (t, prim, b1, b2) as
    float32 Embree gives them (b1, b2 a triangle's barycentrics), or (inf, -1, 0, 0)."""
    if not surfaces:
        return INF, -1, 0.0, 0.0
    if not cython.compiled:
        return surfaces.reference_hit(o, d, t_max)
    t: cython.float
    prim: cython.uint
    u: cython.float
    v: cython.float
    if sl_surfaces_hit(cython.cast(cython.pointer(sl_surfaces), surfaces), o[0], o[1], o[2], d[0], d[1], d[2], t_max,
                       cython.address(t), cython.address(prim), cython.address(u), cython.address(v)):
        return t, prim, u, v
    return INF, -1, 0.0, 0.0


@cython.cfunc
@cython.exceptval(check=False)
@cython.nogil
def surface_blocked(surfaces: cython.size_t, o: vec3, d: vec3, t_max: cython.double) -> cython.bint:
    """Whether a triangle or rectangle lies on o + t d, 0 <= t <= t_max."""
    if not surfaces:
        return False
    if not cython.compiled:
        return surfaces.reference_hit(o, d, t_max)[1] >= 0
    return sl_surfaces_blocked(cython.cast(cython.pointer(sl_surfaces), surfaces), o[0], o[1], o[2], d[0], d[1], d[2],
                               t_max)
