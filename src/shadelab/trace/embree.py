"""A packing's triangles in Embree, queried from compiled loops: the nearest hit and the any-hit
test along a ray, one ray at a time on any thread, without the GIL.

Why Embree's own C API: Embree 4 is the best-kept BVH for CPUs (SAH builds, watertight triangle
tests in its robust mode, SIMD traversal), and the embreex wheel already ships its library. What
embreex's Python API cannot do is answer from inside a ``prange``: it takes arrays from Python,
holds the GIL and calls ``rtcIntersect1`` one ray after another (a path tracer that went through
it spent most of its time there). So shadelab declares the fourteen functions and two structs it
calls (embree.pxd), resolves them from that library the first time a scene is built, and the
compiled loops of the tracers call ``rtcIntersect1`` and ``rtcOccluded1`` directly. Building
still needs only a C compiler, and installing only PyPI. A BVH of shadelab's own was the other
route, not taken: it would have to match Embree's SAH builds and SIMD traversal to be worth its
code, and Embree is already installed. ``bench/bench_trace.py`` gives the compiled queries'
rate on one and on two cores.

A scene shares its buffers with Embree, copied nowhere else: the corners in float32, three per
triangle (one conversion of the packing's float64 corners, a tenth of the time that numbering
shared vertices would take), plus a last row of padding for Embree's 16-byte loads, and their
indices uint32 (T, 3), so triangle t of the packing is Embree's primitive t and Embree's (u, v)
are its barycentrics b1, b2. The exact shapes stay out of Embree: for the few spheres and
planes of a scene, a loop over them costs less than one more Embree query per ray (a scene of
three spheres and a floor traced twice as long with its floor in Embree). The scene is built
in robust mode (rays that meet an edge or a vertex shared by two triangles hit one of them)
and is kept for as long as the geometry is (``Geometry.with_materials``).

Uncompiled, the same queries go through embreex's Python API one ray at a time: the readable
reference that the tests compare the compiled queries with.
"""

from __future__ import annotations

import math
from pathlib import Path

import cython
import numpy as np
from cython.cimports.shadelab.model import INF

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
class Triangles:
    """Triangles (T, 3, 3) float64 of a packing in one committed Embree scene; ``address`` is
    what the compiled queries take (0 for no triangles)."""

    def __init__(self, triangles):
        count = len(triangles)
        vertices = np.zeros((3 * count + 1, 3), np.float32)
        vertices[:3 * count] = triangles.reshape(-1, 3)
        indices = np.arange(3 * count, dtype=np.uint32).reshape(count, 3)
        self.vertices, self.indices = vertices, indices
        if not cython.compiled:
            self.reference = _reference_scene(vertices[:len(vertices) - 1], indices) if count else None
            return
        self.handle.scene = cython.NULL
        if count == 0:
            return
        _open_device()
        v: cython.float[:, ::1] = vertices
        f: cython.uint[:, ::1] = indices
        scene: cython.p_void = sl_rtc_new_scene(_device)
        sl_rtc_set_scene_flags(scene, SL_RTC_SCENE_FLAG_ROBUST)
        sl_rtc_set_build_quality(scene, SL_RTC_BUILD_QUALITY_MEDIUM)
        geometry: cython.p_void = sl_rtc_new_geometry(_device, SL_RTC_GEOMETRY_TYPE_TRIANGLE)
        sl_rtc_set_shared_buffer(geometry, SL_RTC_BUFFER_TYPE_VERTEX, 0, SL_RTC_FORMAT_FLOAT3,
                                 cython.address(v[0, 0]), 0, 12, v.shape[0] - 1)
        sl_rtc_set_shared_buffer(geometry, SL_RTC_BUFFER_TYPE_INDEX, 0, SL_RTC_FORMAT_UINT3,
                                 cython.address(f[0, 0]), 0, 12, f.shape[0])
        sl_rtc_commit_geometry(geometry)
        sl_rtc_attach_geometry(scene, geometry)
        sl_rtc_release_geometry(geometry)
        with cython.nogil:
            sl_rtc_commit_scene(scene)
        error: cython.int = sl_rtc_device_error(_device)
        if error != 0:
            sl_rtc_release_scene(scene)
            raise MemoryError(f"Embree could not build the scene of {count} triangles (error {error})")
        sl_triangles_init(cython.address(self.handle), scene)

    def __dealloc__(self):
        if cython.compiled and self.handle.scene != cython.NULL:
            sl_rtc_release_scene(self.handle.scene)

    @property
    def address(self):
        """The scene as the compiled queries take it (uncompiled: this object itself)."""
        if not cython.compiled:
            return self if self.reference is not None else 0
        if self.handle.scene == cython.NULL:
            return 0
        return cython.cast(cython.size_t, cython.address(self.handle))

    def reference_hit(self, o, d, t_max):
        """``triangle_hit`` through embreex's Python API (the uncompiled reference)."""
        found = self.reference.run(np.array([o], np.float32), np.array([d], np.float32),
                                   np.array([min(t_max, np.finfo(np.float32).max)], np.float32), output=1)
        if found["geomID"][0] < 0:
            return math.inf, -1, 0.0, 0.0
        return float(found["tfar"][0]), int(found["primID"][0]), float(found["u"][0]), float(found["v"][0])


def _reference_scene(vertices, indices):
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    scene = rtcore_scene.EmbreeScene()
    TriangleMesh(scene, np.ascontiguousarray(vertices), np.ascontiguousarray(indices, dtype=np.int32))
    return scene


@cython.cfunc
@cython.exceptval(check=False)
@cython.nogil
def triangle_hit(triangles: cython.size_t, o: vec3, d: vec3, t_max: cython.double) -> hit_t:
    """The nearest triangle along o + t d, 0 <= t <= t_max: (t, prim, b1, b2), or (inf, -1, 0, 0)."""
    if not triangles:
        return INF, -1, 0.0, 0.0
    if not cython.compiled:
        return triangles.reference_hit(o, d, t_max)
    t: cython.float
    prim: cython.uint
    u: cython.float
    v: cython.float
    if sl_triangles_hit(cython.cast(cython.pointer(sl_triangles), triangles), o[0], o[1], o[2], d[0], d[1], d[2],
                        t_max, cython.address(t), cython.address(prim), cython.address(u), cython.address(v)):
        return t, prim, u, v
    return INF, -1, 0.0, 0.0


@cython.cfunc
@cython.exceptval(check=False)
@cython.nogil
def triangle_blocked(triangles: cython.size_t, o: vec3, d: vec3, t_max: cython.double) -> cython.bint:
    """Whether a triangle lies on o + t d, 0 <= t <= t_max."""
    if not triangles:
        return False
    if not cython.compiled:
        return triangles.reference_hit(o, d, t_max)[1] >= 0
    return sl_triangles_blocked(cython.cast(cython.pointer(sl_triangles), triangles), o[0], o[1], o[2], d[0], d[1],
                                d[2], t_max)
