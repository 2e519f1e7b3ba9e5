"""Scan conversion (lecture 9.5): world triangles in, a visibility buffer out.

Each triangle is taken to clip space, clipped against the near plane z >= -w (which leaves a
triangle or a quadrilateral, drawn as one or two sub-triangles), projected to pixels, culled if
it is a back face of a closed object, and set up as a compact record: its corners sorted top to
bottom and, for each attribute z_ndc, 1/w, b1/w, b2/w, the value at the top corner and the x
and y gradients. Those attributes are linear in screen space, so each span steps them by their
x gradient, and b1 = (b1/w) / (1/w) is perspective-correct.

This module is the one scan converter: ``clip_vertex`` (the near clip), ``set_up`` (sort and
gradients) and ``fill_rows`` (the edge walk, the spans and the depth test, the smaller z
winning). The hemicube's faces (radiosity.hemicube) are drawn with it too, through
``clip_vertex`` and ``fill_nearest``, declared for them in fill.pxd.

The records are binned into bands of BAND_ROWS image rows and the bands filled in parallel
(they share no pixel), each pixel keeping the nearest record (the z-buffer). Coverage follows
the top-left rule: a pixel is covered when its centre (x + 0.5, y + 0.5) lies inside the
triangle, or on a left or top edge, so two triangles sharing an edge draw each of its pixels
exactly once.
"""

from __future__ import annotations

import math

import cython
import numpy as np
from cython.cimports.libc.math import isfinite
from cython.parallel import prange

from .buffer import VisibilityBuffer

if not cython.compiled:        # C types that fill.pxd declares for the compiler
    vertex = record = crossing = tuple

BAND_ROWS = cython.declare(cython.Py_ssize_t, 16)         # image rows per work unit of the fill
# A setup record: the corners sorted top to bottom (x, y) * 3, then for each of the ATTRS
# attributes z, 1/w, b1/w, b2/w its value at the top corner and its x and y gradients.
ATTRS = cython.declare(cython.Py_ssize_t, 4)
SETUP_SIZE = cython.declare(cython.Py_ssize_t, 6 + 3 * ATTRS)
INF = cython.declare(cython.double, math.inf)

# a corner in clip space (x, y, z, w)
clip4 = cython.typedef(tuple[cython.double, cython.double, cython.double, cython.double])
# a ``vertex`` (fill.pxd) of the clipped polygon: clip space x, y, z, w and its barycentrics b1,
# b2 relative to the triangle's corners; once projected, pixel x, y and the screen-linear
# attributes z (z_ndc here), 1/w, b1/w, b2/w. A ``record`` is a set-up triangle (see SETUP_SIZE).


def rasterize(packed, width, height):
    """Scan-convert every triangle of ``packed``, seen from packed.camera, into a
    VisibilityBuffer of height x width."""
    triangles = packed.triangles
    count = len(triangles)
    to_clip = np.ascontiguousarray(packed.camera.world_to_clip(width, height), dtype=np.float64)
    two_sided = packed.two_sided.view(np.uint8)
    counts = np.empty(count, np.uint8)
    _set_up(triangles, to_clip, two_sided, width, height, counts, np.empty(0, np.int64), np.empty((0, SETUP_SIZE)),
            np.empty(0, np.int32), np.empty((0, 2), np.int32))
    offsets = _running_sum(counts)
    records = int(offsets[count])
    setup, owner, rows = np.empty((records, SETUP_SIZE)), np.empty(records, np.int32), np.empty((records, 2), np.int32)
    _set_up(triangles, to_clip, two_sided, width, height, counts, offsets, setup, owner, rows)
    starts, entries = _bin_rows(rows, -(-height // BAND_ROWS))
    depth, ids = np.empty((1, height * width)), np.empty((1, height * width), np.int32)
    b1, b2 = np.empty((1, height * width)), np.empty((1, height * width))
    _fill_bands(setup, owner, starts, entries, width, height, depth, ids, b1, b2)
    return VisibilityBuffer(*(a.reshape(height, width) for a in (ids, b1, b2, depth)))


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _to_clip(to_clip: cython.double[:, ::1], triangles: cython.double[:, :, ::1], t: cython.Py_ssize_t,
             i: cython.Py_ssize_t) -> clip4:
    """Corner i of triangle t in clip space: to_clip (4, 4) times (x, y, z, 1)."""
    x: cython.double = triangles[t, i, 0]
    y: cython.double = triangles[t, i, 1]
    z: cython.double = triangles[t, i, 2]
    return (to_clip[0, 0] * x + to_clip[0, 1] * y + to_clip[0, 2] * z + to_clip[0, 3],
            to_clip[1, 0] * x + to_clip[1, 1] * y + to_clip[1, 2] * z + to_clip[1, 3],
            to_clip[2, 0] * x + to_clip[2, 1] * y + to_clip[2, 2] * z + to_clip[2, 3],
            to_clip[3, 0] * x + to_clip[3, 1] * y + to_clip[3, 2] * z + to_clip[3, 3])


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _finite(c: clip4) -> cython.bint:
    return isfinite(c[0]) and isfinite(c[1]) and isfinite(c[2]) and isfinite(c[3])


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _inside(c: clip4) -> cython.Py_ssize_t:
    """1 if the corner is on the visible side of the near plane, z >= -w, else 0."""
    return 1 if c[2] + c[3] >= 0.0 else 0


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _corner(c0: clip4, c1: clip4, c2: clip4, i: cython.Py_ssize_t) -> clip4:
    return c0 if i == 0 else (c1 if i == 1 else c2)


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _clipped_vertex(c0: clip4, c1: clip4, c2: clip4, k: cython.Py_ssize_t) -> vertex:
    """Vertex k of the triangle (c0, c1, c2) clipped against z >= -w (``clip_vertex``), with
    its barycentrics b1, b2."""
    a: cython.Py_ssize_t
    b: cython.Py_ssize_t
    s: cython.double
    a, b, s = clip_vertex(c0[2] + c0[3], c1[2] + c1[3], c2[2] + c2[3], k)
    ca: clip4 = _corner(c0, c1, c2, a)
    cb: clip4
    if b < 0:
        return ca[0], ca[1], ca[2], ca[3], (1.0 if a == 1 else 0.0), (1.0 if a == 2 else 0.0)
    cb = _corner(c0, c1, c2, b)
    return (ca[0] + s * (cb[0] - ca[0]), ca[1] + s * (cb[1] - ca[1]), ca[2] + s * (cb[2] - ca[2]),
            ca[3] + s * (cb[3] - ca[3]), (1.0 - s) if a == 1 else (s if b == 1 else 0.0),
            (1.0 - s) if a == 2 else (s if b == 2 else 0.0))


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _project(v: vertex, width: cython.Py_ssize_t, height: cython.Py_ssize_t) -> vertex:
    """A clipped vertex in pixels (rows growing downwards) with its screen-linear attributes."""
    inv_w: cython.double = 1.0 / v[3]
    return ((v[0] * inv_w + 1.0) * 0.5 * width, (1.0 - v[1] * inv_w) * 0.5 * height, v[2] * inv_w, inv_w,
            v[4] * inv_w, v[5] * inv_w)


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _setup_one(t: cython.Py_ssize_t, triangles: cython.double[:, :, ::1], to_clip: cython.double[:, ::1],
               cull: cython.bint, width: cython.Py_ssize_t, height: cython.Py_ssize_t, write: cython.bint,
               base: cython.Py_ssize_t, setup: cython.double[:, ::1], owner: cython.int[::1],
               rows: cython.int[:, ::1]) -> cython.Py_ssize_t:
    """Transform, clip, project and cull triangle t; with ``write``, set up its sub-triangles
    (the fan of the clipped polygon) as records base, base + 1. Returns their count."""
    c0: clip4 = _to_clip(to_clip, triangles, t, 0)
    c1: clip4 = _to_clip(to_clip, triangles, t, 1)
    c2: clip4 = _to_clip(to_clip, triangles, t, 2)
    if not (_finite(c0) and _finite(c1) and _finite(c2)):
        return 0
    inside: cython.Py_ssize_t = _inside(c0) + _inside(c1) + _inside(c2)
    if inside == 0:
        return 0
    p0: vertex = _project(_clipped_vertex(c0, c1, c2, 0), width, height)
    p1: vertex = _project(_clipped_vertex(c0, c1, c2, 1), width, height)
    p2: vertex = _project(_clipped_vertex(c0, c1, c2, 2), width, height)
    count: cython.Py_ssize_t = _sub_triangle(p0, p1, p2, t, cull, width, height, write, base, setup, owner, rows)
    if inside == 2:    # a quadrilateral: the second sub-triangle of its fan
        count += _sub_triangle(p0, p2, _project(_clipped_vertex(c0, c1, c2, 3), width, height), t, cull, width,
                               height, write, base + count, setup, owner, rows)
    return count


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _sub_triangle(p0: vertex, p1: vertex, p2: vertex, t: cython.Py_ssize_t, cull: cython.bint,
                  width: cython.Py_ssize_t, height: cython.Py_ssize_t, write: cython.bint, e: cython.Py_ssize_t,
                  setup: cython.double[:, ::1], owner: cython.int[::1], rows: cython.int[:, ::1]) -> cython.Py_ssize_t:
    """1 if the projected sub-triangle (p0, p1, p2) of triangle t survives culling and covers
    some row of pixel centres on screen (then, with ``write``, set up as record e), else 0."""
    area: cython.double = signed_area(p0, p1, p2)
    # counter-clockwise in NDC (front facing) is clockwise with rows growing downwards
    if area == 0.0 or (cull and area > 0.0):
        return 0
    first: cython.Py_ssize_t = max(0, _ceil(min(p0[1], p1[1], p2[1]) - 0.5))
    end: cython.Py_ssize_t = min(height, _ceil(max(p0[1], p1[1], p2[1]) - 0.5))
    if first >= end or _ceil(max(p0[0], p1[0], p2[0]) - 0.5) <= 0 or _ceil(min(p0[0], p1[0], p2[0]) - 0.5) >= width:
        return 0
    if write:
        _store(set_up(p0, p1, p2, area, True), setup, e)
        owner[e] = cython.cast(cython.int, t)
        rows[e, 0] = cython.cast(cython.int, first)
        rows[e, 1] = cython.cast(cython.int, end)
    return 1


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _store(rec: record, setup: cython.double[:, ::1], e: cython.Py_ssize_t) -> cython.void:
    """Row e of ``setup`` (R, SETUP_SIZE): the record."""
    setup[e, 0], setup[e, 1], setup[e, 2], setup[e, 3], setup[e, 4], setup[e, 5] = (rec[0], rec[1], rec[2], rec[3],
                                                                                    rec[4], rec[5])
    setup[e, 6], setup[e, 7], setup[e, 8], setup[e, 9], setup[e, 10], setup[e, 11] = (rec[6], rec[7], rec[8], rec[9],
                                                                                      rec[10], rec[11])
    setup[e, 12], setup[e, 13], setup[e, 14], setup[e, 15], setup[e, 16], setup[e, 17] = (rec[12], rec[13], rec[14],
                                                                                          rec[15], rec[16], rec[17])


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _load(setup: cython.double[:, ::1], e: cython.Py_ssize_t) -> record:
    """The record in row e of ``setup``."""
    return (setup[e, 0], setup[e, 1], setup[e, 2], setup[e, 3], setup[e, 4], setup[e, 5], setup[e, 6], setup[e, 7],
            setup[e, 8], setup[e, 9], setup[e, 10], setup[e, 11], setup[e, 12], setup[e, 13], setup[e, 14],
            setup[e, 15], setup[e, 16], setup[e, 17])


# --- the scan converter: near clip, set-up, edge walk, spans and depth test --------------------

@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _ceil(v: cython.double) -> cython.Py_ssize_t:
    """The smallest integer >= v (v well inside the range of Py_ssize_t), without a call to libm."""
    i: cython.Py_ssize_t = cython.cast(cython.Py_ssize_t, v)
    return i + 1 if i < v else i


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _edge_x(xa: cython.double, ya: cython.double, xb: cython.double, yb: cython.double,
            y: cython.double) -> cython.double:
    """x where the edge from (xa, ya) to (xb, yb), ya < yb, crosses row centre y."""
    return xa + (y - ya) * (xb - xa) / (yb - ya)


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _below(u: vertex, v: vertex) -> cython.bint:
    """Whether u comes after v top to bottom, ties left to right."""
    return u[1] > v[1] or (u[1] == v[1] and u[0] > v[0])


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def clip_vertex(d0: cython.double, d1: cython.double, d2: cython.double, k: cython.Py_ssize_t) -> crossing:
    """Vertex k of a triangle clipped against a plane, d0, d1, d2 its corners' signed distances
    (d >= 0 kept), by Sutherland-Hodgman: each corner inside in turn, then where its edge to the
    next corner crosses the plane. Returns (a, -1, 0) for corner a, (a, b, s) for the crossing
    (1 - s) a + s b of the edge from its inside corner a to b, s = d_a / (d_a - d_b): computed
    from the inside corner, it is the same for the neighbour sharing that edge, so no crack opens.
    The polygon has 3 vertices where two corners are inside, 4 where one is."""
    emitted: cython.Py_ssize_t = 0
    i: cython.Py_ssize_t
    j: cython.Py_ssize_t
    di: cython.double
    dj: cython.double
    for i in range(3):
        j = (i + 1) % 3
        di = d0 if i == 0 else (d1 if i == 1 else d2)
        dj = d0 if j == 0 else (d1 if j == 1 else d2)
        if di >= 0.0:
            if emitted == k:
                return i, -1, 0.0
            emitted += 1
        if (di >= 0.0) != (dj >= 0.0):
            if emitted == k:
                if di >= 0.0:
                    return i, j, di / (di - dj)
                return j, i, dj / (dj - di)
            emitted += 1
    return 0, -1, 0.0     # not reached: k is below the polygon's vertex count


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def signed_area(p0: vertex, p1: vertex, p2: vertex) -> cython.double:
    """Twice the signed area of the projected triangle, (p1 - p0) x (p2 - p0); positive when it
    runs clockwise on screen (rows growing downwards)."""
    return (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1])


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _gradients(a0: cython.double, a1: cython.double, a2: cython.double, p0: vertex, p1: vertex, p2: vertex,
               area: cython.double) -> tuple[cython.double, cython.double]:
    """(d/dx, d/dy) of the attribute taking a0, a1, a2 at the corners, linear on screen."""
    return (((a1 - a0) * (p2[1] - p0[1]) - (a2 - a0) * (p1[1] - p0[1])) / area,
            ((a2 - a0) * (p1[0] - p0[0]) - (a1 - a0) * (p2[0] - p0[0])) / area)


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def set_up(p0: vertex, p1: vertex, p2: vertex, area: cython.double, perspective: cython.bint) -> record:
    """The record of the projected triangle (p0, p1, p2), ``area`` its nonzero ``signed_area``:
    the corners sorted top to bottom, ties left to right (so a shared edge is always walked from
    the same end, whichever triangle walks it), then per attribute z, 1/w, b1/w, b2/w its value
    at the top corner and its x and y gradients; without ``perspective`` only z (the rest 0)."""
    o0: vertex = p0
    o1: vertex = p1
    o2: vertex = p2
    z_dx: cython.double
    z_dy: cython.double
    q_dx: cython.double = 0.0
    q_dy: cython.double = 0.0
    u_dx: cython.double = 0.0
    u_dy: cython.double = 0.0
    v_dx: cython.double = 0.0
    v_dy: cython.double = 0.0
    if _below(o0, o1):
        o0, o1 = o1, o0
    if _below(o1, o2):
        o1, o2 = o2, o1
    if _below(o0, o1):
        o0, o1 = o1, o0
    z_dx, z_dy = _gradients(p0[2], p1[2], p2[2], p0, p1, p2, area)
    if perspective:
        q_dx, q_dy = _gradients(p0[3], p1[3], p2[3], p0, p1, p2, area)
        u_dx, u_dy = _gradients(p0[4], p1[4], p2[4], p0, p1, p2, area)
        v_dx, v_dy = _gradients(p0[5], p1[5], p2[5], p0, p1, p2, area)
    return (o0[0], o0[1], o1[0], o1[1], o2[0], o2[1], o0[2], z_dx, z_dy, o0[3], q_dx, q_dy, o0[4], u_dx, u_dy,
            o0[5], v_dx, v_dy)


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def fill_rows(rec: record, t: cython.int, row_first: cython.Py_ssize_t, row_end: cython.Py_ssize_t,
              cols: cython.Py_ssize_t, depth: cython.double[:, ::1], ids: cython.int[:, ::1],
              b1: cython.double[:, ::1], b2: cython.double[:, ::1], plane: cython.Py_ssize_t,
              base: cython.Py_ssize_t, perspective: cython.bint) -> cython.void:
    """Scan-line fill of triangle t's record over rows [row_first, row_end) of a window of
    ``cols`` columns, pixel (r, x) being element base + r cols + x of row ``plane`` of the
    buffers. A pixel whose centre is covered (inside, or on a left or top edge) and whose z is
    below its depth takes z and the id t and, with ``perspective``, b1 = (b1/w) / (1/w) and b2
    (without, b1 and b2 are not touched)."""
    xa: cython.double = rec[0]
    ya: cython.double = rec[1]
    xb: cython.double = rec[2]
    yb: cython.double = rec[3]
    xc: cython.double = rec[4]
    yc: cython.double = rec[5]
    z_dx: cython.double = rec[7]
    inv_w_dx: cython.double = rec[10]
    b1w_dx: cython.double = rec[13]
    b2w_dx: cython.double = rec[16]
    r: cython.Py_ssize_t
    x: cython.Py_ssize_t
    first: cython.Py_ssize_t
    end: cython.Py_ssize_t
    pixel: cython.Py_ssize_t
    y: cython.double
    x_long: cython.double
    x_short: cython.double
    dx: cython.double
    dy: cython.double
    z: cython.double
    inv_w: cython.double
    b1w: cython.double
    b2w: cython.double
    for r in range(max(row_first, _ceil(ya - 0.5)), min(row_end, _ceil(yc - 0.5))):
        y = r + 0.5
        x_long = _edge_x(xa, ya, xc, yc, y)
        x_short = _edge_x(xa, ya, xb, yb, y) if y < yb else _edge_x(xb, yb, xc, yc, y)
        first = max(0, _ceil(min(x_long, x_short) - 0.5))
        end = min(cols, _ceil(max(x_long, x_short) - 0.5))
        if first >= end:
            continue
        dx, dy = first + 0.5 - xa, y - ya
        z = rec[6] + z_dx * dx + rec[8] * dy
        pixel = base + r * cols + first
        if not perspective:
            for x in range(first, end):
                if z < depth[plane, pixel]:
                    depth[plane, pixel] = z
                    ids[plane, pixel] = t
                z += z_dx
                pixel += 1
            continue
        inv_w = rec[9] + inv_w_dx * dx + rec[11] * dy
        b1w = rec[12] + b1w_dx * dx + rec[14] * dy
        b2w = rec[15] + b2w_dx * dx + rec[17] * dy
        for x in range(first, end):
            if z < depth[plane, pixel]:
                depth[plane, pixel] = z
                ids[plane, pixel] = t
                b1[plane, pixel] = b1w / inv_w
                b2[plane, pixel] = b2w / inv_w
            z += z_dx
            inv_w += inv_w_dx
            b1w += b1w_dx
            b2w += b2w_dx
            pixel += 1


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def fill_nearest(p0: vertex, p1: vertex, p2: vertex, t: cython.int, rows: cython.Py_ssize_t, cols: cython.Py_ssize_t,
                 depth: cython.double[:, ::1], ids: cython.int[:, ::1], plane: cython.Py_ssize_t,
                 base: cython.Py_ssize_t) -> cython.void:
    """The projected triangle (p0, p1, p2) of id t filled by depth alone (``fill_rows`` without
    ``perspective``) over a window of rows x cols pixels; nothing where its area is zero."""
    area: cython.double = signed_area(p0, p1, p2)
    if area != 0.0:
        fill_rows(set_up(p0, p1, p2, area, False), t, 0, rows, cols, depth, ids, depth, depth, plane, base, False)


# --- the rasterizer's passes -------------------------------------------------------------------

def _set_up(triangles: cython.double[:, :, ::1], to_clip: cython.double[:, ::1], two_sided: cython.uchar[::1],
            width: cython.Py_ssize_t, height: cython.Py_ssize_t, counts: cython.uchar[::1],
            offsets: cython.longlong[::1], setup: cython.double[:, ::1], owner: cython.int[::1],
            rows: cython.int[:, ::1]):
    """Without ``offsets`` (empty): count each triangle's surviving sub-triangles into counts
    (T,) (0 to 2). With offsets (T + 1,), their running sum: set up triangle t's sub-triangles
    as records offsets[t] onwards, each with setup (R, SETUP_SIZE), its triangle owner (R,) and
    its covered rows (R, 2) as [first, end)."""
    write: cython.bint = offsets.shape[0] > 0
    t: cython.Py_ssize_t
    count: cython.Py_ssize_t
    for t in prange(triangles.shape[0], nogil=True, schedule="guided"):
        if write and counts[t] == 0:
            continue
        count = _setup_one(t, triangles, to_clip, not two_sided[t], width, height, write, offsets[t] if write else 0,
                           setup, owner, rows)
        if not write:
            counts[t] = cython.cast(cython.uchar, count)


def _running_sum(counts: cython.uchar[::1]):
    """(T + 1,) int64: 0, counts[0], counts[0] + counts[1], ..., the sum of all T counts."""
    total: cython.longlong = 0
    t: cython.Py_ssize_t
    offsets = np.empty(counts.shape[0] + 1, np.int64)
    running: cython.longlong[::1] = offsets
    for t in range(counts.shape[0]):
        running[t] = total
        total += cython.cast(cython.longlong, counts[t])
    running[counts.shape[0]] = total
    return offsets


def _bin_rows(rows: cython.int[:, ::1], n_bands: cython.Py_ssize_t):
    """Lists of records per band of BAND_ROWS rows: (starts (n_bands + 1,) int64, entries
    int32), the records of band b being entries[starts[b]:starts[b + 1]], in record order."""
    e: cython.Py_ssize_t
    b: cython.Py_ssize_t
    per_band = np.zeros(n_bands + 1, np.int64)
    counted: cython.longlong[::1] = per_band
    for e in range(rows.shape[0]):
        for b in range(rows[e, 0] // BAND_ROWS, (rows[e, 1] - 1) // BAND_ROWS + 1):
            counted[b + 1] += 1
    starts = np.cumsum(per_band)
    next_free = starts[:n_bands].copy()
    entries = np.empty(starts[n_bands], np.int32)
    fill: cython.longlong[::1] = next_free
    listed: cython.int[::1] = entries
    for e in range(rows.shape[0]):
        for b in range(rows[e, 0] // BAND_ROWS, (rows[e, 1] - 1) // BAND_ROWS + 1):
            listed[fill[b]] = cython.cast(cython.int, e)
            fill[b] += 1
    return starts, entries


def _fill_bands(setup: cython.double[:, ::1], owner: cython.int[::1], starts: cython.longlong[::1],
                entries: cython.int[::1], width: cython.Py_ssize_t, height: cython.Py_ssize_t,
                depth: cython.double[:, ::1], ids: cython.int[:, ::1], b1: cython.double[:, ::1],
                b2: cython.double[:, ::1]):
    """Clear and fill every band in parallel (bands share no pixel) of the buffers (1, H*W),
    pixel (r, x) at r * width + x: depth inf, ids -1 and b1, b2 0 where no record covers a pixel."""
    band: cython.Py_ssize_t
    band_first: cython.Py_ssize_t
    band_end: cython.Py_ssize_t
    k: cython.Py_ssize_t
    i: cython.Py_ssize_t
    e: cython.Py_ssize_t
    for band in prange(starts.shape[0] - 1, nogil=True, schedule="dynamic"):
        band_first = band * BAND_ROWS
        band_end = min(height, band_first + BAND_ROWS)
        for k in range(band_first * width, band_end * width):
            depth[0, k] = INF
            ids[0, k] = -1
            b1[0, k] = 0.0
            b2[0, k] = 0.0
        for i in range(starts[band], starts[band + 1]):
            e = entries[i]
            fill_rows(_load(setup, e), owner[e], band_first, band_end, width, depth, ids, b1, b2, 0, 0, True)
