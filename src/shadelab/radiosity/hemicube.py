"""Form factors by the hemicube (Cohen and Greenberg 1985): for each patch, five z-buffer
renders of every other patch from its centre, each pixel keeping the nearest patch's id.

The form factor F_ij is the share of the light leaving patch i that reaches patch j (for a
small patch i: the share of its cosine-weighted hemisphere that j fills). Patch i's frame has
its centre c as origin, its unit normal N as z and two unit axes u, v in its plane as x, y.
Around c stands the half of a cube of side 2: the top face z = 1 (|x|, |y| <= 1) of
2h x 2h pixels and four side faces x = +-1, y = +-1 (0 <= z <= 1) of 2h x h pixels,
2h = ``hemicube`` rounded up to an even number. A pixel of area dA centred at (x, y, 1) on
the top face, or at (1, y, z) on a side face, covers the delta form factor, to first order in dA,

    top:   dF = dA / (pi (x^2 + y^2 + 1)^2)        side:  dF = z dA / (pi (y^2 + z^2 + 1)^2)

and exactly the form factor of its square (Lambert's formula), which dF is: the pixels' dF sum
to 1 with nothing scaled. F_ij is the sum of dF over the pixels where j is nearest,
and sky_i the sum over the pixels that see nothing: the share of the hemisphere open to the
environment. Each row: sum_j F_ij + sky_i = 1.

For patch i every other patch is taken into its frame once and dropped when it lies wholly on
or behind i's plane (z <= NEAR times the scene's diagonal: i's own plane included). Back faces
are not culled: a hemicube pixel sees the first surface in its direction, whichever side of
it faces the patch, as a ray would. (From outside a closed object its front faces hide its
back faces; a patch inside one, such as a floor patch under a block, sees the block's inner
sides and not the room through them.) Each face then takes the patch into its own view (depth d
along the face's axis, image coordinates a / d, b / d), drops it when its three corners lie
outside one plane of the face's pyramid, clips it against the near plane d >= NEAR times the
diagonal (leaving a triangle or a quadrilateral, drawn as one or two triangles) and
scan-converts it: a pixel is covered when its centre lies inside, or on a left or top edge
(as in the camera's rasterizer, so patches sharing an edge leave no pixel between them), and
keeps the patch of the largest 1/d, which is linear across the face.

The rows are computed in parallel over patches, each thread with its own z-buffer, in
batches (one progress step each). The matrix is stored transposed, ``FT[j, i] = F_ij``, so
that the solver reads what a shot from j gives every patch from one contiguous row.
"""

from __future__ import annotations

import math
import time
from typing import NamedTuple

import cython
import numpy as np
from cython.cimports.shadelab.raster.fill import clip_vertex, fill_nearest, vertex
from cython.parallel import prange, threadid

from ..progress import progress_bar
from .direct import point_polygon

FACES = cython.declare(cython.Py_ssize_t, 5)
NEAR = 1e-6          # the near plane and the patch's own plane, in units of the scene's diagonal
BATCH = 256          # patches per progress step
BLOCK = 32           # patches per block of ``FormFactors.blocks``

# a point in one face's view: depth d along the face's axis, image coordinates a, b
view3 = cython.typedef(tuple[cython.double, cython.double, cython.double])


class FormFactors(NamedTuple):
    """The hemicube's result for n patches: FT (n, n) float32 with FT[j, i] = F_ij; sky
    (n,) float64, the share of each patch's hemisphere that sees no patch; blocks
    (n, ceil(n / BLOCK)) uint8, whether row j of FT has a nonzero entry among patches
    b BLOCK .. (b + 1) BLOCK - 1 (the shots skip the others)."""

    FT: np.ndarray
    sky: np.ndarray
    blocks: np.ndarray

    @property
    def F(self):
        """(n, n) float32 view: F[i, j] = F_ij, the form factor from patch i to patch j."""
        return self.FT.T


def form_factor_bytes(n, hemicube=128):
    """Bytes that computing the form factors of n patches holds at most: the FormFactors
    and, per thread, the patches in the frame of the patch at hand and its z-buffer."""
    h = (int(hemicube) + 1) // 2
    per_thread = n * (9 * 8 + 4 + 8) + 12 * h * h * (4 + 8)
    return 4 * n * n + 8 * n + n * -(-n // BLOCK) + team_size() * per_thread


def form_factors(patches, hemicube=128, quiet=True):
    """The FormFactors of ``patches`` (a ``patches.Patches``) by hemicubes of ``hemicube``
    pixels on a side of the top face; a progress bar on the terminal unless ``quiet``."""
    job = FormFactorJob(patches, hemicube)
    with progress_bar(job.n, job.description, unit="patch", quiet=quiet) as bar:
        while not job.done:
            bar.update(job.step())
    return job.result()


class FormFactorJob:
    """The form factors of ``patches`` computed a batch of patches at a time, so that a caller
    can do other work between the batches: ``step()`` computes the next one (and returns how
    many patches it did), ``done`` says all are, and ``result()`` gives the FormFactors;
    ``seconds`` the time the steps took."""

    def __init__(self, patches, hemicube=128):
        n = self.n = len(patches.areas)
        self.patches, self.first = patches, 0
        self.h = (int(hemicube) + 1) // 2
        self.dff = delta_form_factors(self.h)
        self.F, self.sky = np.zeros((n, n), np.float32), np.zeros(n)
        self.threads = threads = team_size()
        self.local, self.candidates = np.empty((threads, n, 9)), np.empty((threads, n), np.int32)
        self.ids, self.depth = np.empty((threads, len(self.dff)), np.int32), np.empty((threads, len(self.dff)))
        self.row = np.zeros((threads, n))
        self.u, self.v = tangents(patches.normals)
        self.near = NEAR * max(patches.diagonal, 1e-300)
        self.seconds = 0.0       # spent in ``step`` so far

    @property
    def done(self):
        return self.first >= self.n

    @property
    def description(self):
        """What the progress line says: "form factors (3,938 patches, hemicube 128)"."""
        return f"form factors ({self.n:,} patches, hemicube {2 * self.h})"

    def step(self, batch=BATCH):
        """The hemicubes of the next ``batch`` patches; returns how many were done."""
        started = time.perf_counter()
        first, last = self.first, min(self.n, self.first + batch)
        p = self.patches
        _hemicube_rows(first, last, p.corners, p.centers, p.normals, self.u, self.v, self.h, self.dff, self.near,
                       self.threads, self.F, self.sky, self.local, self.candidates, self.ids, self.depth, self.row)
        self.first = last
        self.seconds += time.perf_counter() - started
        return last - first

    def result(self):
        """The FormFactors, once ``done`` (the job's arrays are given up to them)."""
        F, n = self.F, self.n
        _transpose(F)
        blocks = np.zeros((n, -(-n // BLOCK)), np.uint8)
        _mark_blocks(F, blocks, BLOCK)
        self.local = self.candidates = self.ids = self.depth = self.row = None
        return FormFactors(F, self.sky, blocks)


def delta_form_factors(h):
    """(12 h^2,) float64: the delta form factor of every pixel, the top face's 2h x 2h row by
    row, then each side face's h x 2h (rows z, columns the face's in-plane axis): each the exact
    form factor from the centre to its square (``direct.point_polygon``), so that they sum to 1
    without being scaled."""
    edges = np.arange(2 * h + 1) / h - 1.0                 # x (or y) at the pixel edges
    ups = np.arange(h + 1) / h                             # z on a side face
    x0, y0 = np.meshgrid(edges[:-1], edges[:-1], indexing="xy")
    x1, y1 = np.meshgrid(edges[1:], edges[1:], indexing="xy")
    top = np.stack([np.c_[x0.ravel(), y0.ravel()], np.c_[x1.ravel(), y0.ravel()], np.c_[x1.ravel(), y1.ravel()],
                    np.c_[x0.ravel(), y1.ravel()]], axis=1)                          # (4 h^2, 4, 2)
    top = np.concatenate([top, np.ones(top.shape[:2] + (1,))], axis=2)
    a0, z0 = np.meshgrid(edges[:-1], ups[:-1], indexing="xy")
    a1, z1 = np.meshgrid(edges[1:], ups[1:], indexing="xy")
    side = np.stack([np.c_[a0.ravel(), z0.ravel()], np.c_[a1.ravel(), z0.ravel()], np.c_[a1.ravel(), z1.ravel()],
                     np.c_[a0.ravel(), z1.ravel()]], axis=1)                         # (2 h^2, 4, 2): (y, z)
    side = np.concatenate([np.ones(side.shape[:2] + (1,)), side], axis=2)            # the face x = 1
    squares = np.concatenate([top, side])
    quads = len(squares)
    halves = np.concatenate([squares[:, [0, 1, 2]], squares[:, [0, 2, 3]]])
    origin, up = np.zeros((2 * quads, 3)), np.broadcast_to([0.0, 0.0, 1.0], (2 * quads, 3))
    F = point_polygon(origin, up, halves)
    F = F[:quads] + F[quads:]
    return np.concatenate([F[:4 * h * h]] + [F[4 * h * h:]] * 4)


def tangents(normals):
    """(n, 3), (n, 3): unit u, v with (u, v, N) right-handed and orthonormal."""
    normals = np.asarray(normals, dtype=np.float64)
    helper = np.zeros_like(normals)
    helper[np.arange(len(normals)), np.argmin(np.abs(normals), axis=1)] = 1.0
    u = np.cross(helper, normals)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return np.ascontiguousarray(u), np.ascontiguousarray(np.cross(normals, u))


def team_size():
    """The threads a parallel loop of this module runs on (1 uncompiled)."""
    seen = np.zeros(4096, np.uint8)
    _mark_threads(seen)
    return max(1, int(seen.sum()))


def _mark_threads(seen: cython.uchar[::1]):
    k: cython.Py_ssize_t
    for k in prange(seen.shape[0], nogil=True, schedule="static", chunksize=1):
        seen[threadid()] = 1


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _in_frame(i: cython.Py_ssize_t, corners: cython.double[:, :, ::1], centers: cython.double[:, ::1],
              normals: cython.double[:, ::1], u: cython.double[:, ::1], v: cython.double[:, ::1], near: cython.double,
              local: cython.double[:, :, ::1], candidates: cython.int[:, ::1],
              tid: cython.Py_ssize_t) -> cython.Py_ssize_t:
    """Every patch that patch i may see, in i's frame: their corners (x, y, z) * 3 into
    local[tid, m] and their ids into candidates[tid, m], m counting up; returns the count."""
    cx: cython.double = centers[i, 0]
    cy: cython.double = centers[i, 1]
    cz: cython.double = centers[i, 2]
    m: cython.Py_ssize_t = 0
    j: cython.Py_ssize_t
    k: cython.Py_ssize_t
    px: cython.double
    py: cython.double
    pz: cython.double
    z: cython.double
    above: cython.bint
    for j in range(corners.shape[0]):
        if j == i:
            continue
        above = False
        for k in range(3):
            px, py, pz = corners[j, k, 0] - cx, corners[j, k, 1] - cy, corners[j, k, 2] - cz
            z = px * normals[i, 0] + py * normals[i, 1] + pz * normals[i, 2]
            local[tid, m, 3 * k] = px * u[i, 0] + py * u[i, 1] + pz * u[i, 2]
            local[tid, m, 3 * k + 1] = px * v[i, 0] + py * v[i, 1] + pz * v[i, 2]
            local[tid, m, 3 * k + 2] = z
            if z > near:
                above = True
        if above:
            candidates[tid, m] = cython.cast(cython.int, j)
            m += 1
    return m


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _face_view(f: cython.Py_ssize_t, x: cython.double, y: cython.double, z: cython.double) -> view3:
    """(d, a, b) of the point (x, y, z) in face f's view: f = 0 the top (d = z), 1 to 4 the
    sides x = 1, x = -1, y = 1, y = -1 (b = z)."""
    if f == 0:
        return z, x, y
    if f == 1:
        return x, y, z
    if f == 2:
        return -x, -y, z
    if f == 3:
        return y, -x, z
    return -y, x, z


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _outside(p: view3, low: cython.double, near: cython.double) -> cython.int:
    """Bits of the face pyramid's planes p lies outside: a <= d, -a <= d, b <= d, b >= -low d
    (low 1 on the top face, 0 on a side), and the near plane d >= near."""
    code: cython.int = 0
    if p[1] > p[0]:
        code |= 1
    if -p[1] > p[0]:
        code |= 2
    if p[2] > p[0]:
        code |= 4
    if -p[2] > low * p[0]:
        code |= 8
    if p[0] < near:
        code |= 16
    return code


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _view_corner(p0: view3, p1: view3, p2: view3, i: cython.Py_ssize_t) -> view3:
    return p0 if i == 0 else (p1 if i == 1 else p2)


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _clipped(p0: view3, p1: view3, p2: view3, near: cython.double, k: cython.Py_ssize_t) -> view3:
    """Vertex k of the triangle (p0, p1, p2) clipped against d >= near (raster's ``clip_vertex``)."""
    a: cython.Py_ssize_t
    b: cython.Py_ssize_t
    s: cython.double
    a, b, s = clip_vertex(p0[0] - near, p1[0] - near, p2[0] - near, k)
    pa: view3 = _view_corner(p0, p1, p2, a)
    pb: view3
    if b < 0:
        return pa
    pb = _view_corner(p0, p1, p2, b)
    return near, pa[1] + s * (pb[1] - pa[1]), pa[2] + s * (pb[2] - pa[2])


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _project(p: view3, h: cython.Py_ssize_t, low: cython.double) -> vertex:
    """A point (d >= near) as pixel column X = (a / d + 1) h, row Y = (b / d + low) h and depth
    z = -Q, Q = 1 / d (the nearest patch keeps the smallest z, the largest Q)."""
    q: cython.double = 1.0 / p[0]
    return (p[1] * q + 1.0) * h, (p[2] * q + low) * h, -q, 0.0, 0.0, 0.0


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _fill(p0: vertex, p1: vertex, p2: vertex, j: cython.int, ids: cython.int[:, ::1], depth: cython.double[:, ::1],
          tid: cython.Py_ssize_t, offset: cython.Py_ssize_t, rows: cython.Py_ssize_t,
          cols: cython.Py_ssize_t) -> cython.void:
    """Scan-convert the projected triangle (p0, p1, p2) of patch j into the face of rows x
    cols pixels at ``offset`` of thread tid's buffers with raster's scan converter."""
    fill_nearest(p0, p1, p2, j, rows, cols, depth, ids, tid, offset)


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _pyramid(x: cython.double, y: cython.double, z: cython.double) -> cython.int:
    """The face whose pyramid holds the point (x, y, z) (see ``_face_view``), -1 below the horizon."""
    if z < 0.0:
        return -1
    if z >= abs(x) and z >= abs(y):
        return 0
    if abs(x) >= abs(y):
        return 1 if x > 0.0 else 2
    return 3 if y > 0.0 else 4


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _draw(f: cython.Py_ssize_t, c: cython.Py_ssize_t, h: cython.Py_ssize_t, near: cython.double,
          local: cython.double[:, :, ::1], candidates: cython.int[:, ::1], ids: cython.int[:, ::1],
          depth: cython.double[:, ::1], tid: cython.Py_ssize_t) -> cython.void:
    """Draw candidate c of thread tid into hemicube face f."""
    low: cython.double = 1.0 if f == 0 else 0.0
    rows: cython.Py_ssize_t = 2 * h if f == 0 else h
    offset: cython.Py_ssize_t = 0 if f == 0 else 4 * h * h + (f - 1) * 2 * h * h
    j: cython.int = candidates[tid, c]
    p0: view3 = _face_view(f, local[tid, c, 0], local[tid, c, 1], local[tid, c, 2])
    p1: view3 = _face_view(f, local[tid, c, 3], local[tid, c, 4], local[tid, c, 5])
    p2: view3 = _face_view(f, local[tid, c, 6], local[tid, c, 7], local[tid, c, 8])
    code0: cython.int = _outside(p0, low, near)
    code1: cython.int = _outside(p1, low, near)
    code2: cython.int = _outside(p2, low, near)
    inside: cython.Py_ssize_t
    s0: vertex
    s2: vertex
    if code0 & code1 & code2:
        return         # wholly outside one plane of the face's pyramid
    if not ((code0 | code1 | code2) & 16):
        _fill(_project(p0, h, low), _project(p1, h, low), _project(p2, h, low), j, ids, depth, tid, offset, rows,
              2 * h)
        return
    inside = (0 if code0 & 16 else 1) + (0 if code1 & 16 else 1) + (0 if code2 & 16 else 1)
    s0 = _project(_clipped(p0, p1, p2, near, 0), h, low)
    s2 = _project(_clipped(p0, p1, p2, near, 2), h, low)
    _fill(s0, _project(_clipped(p0, p1, p2, near, 1), h, low), s2, j, ids, depth, tid, offset, rows, 2 * h)
    if inside == 2:       # a quadrilateral: the second triangle of its fan
        _fill(s0, s2, _project(_clipped(p0, p1, p2, near, 3), h, low), j, ids, depth, tid, offset, rows, 2 * h)


@cython.cfunc
@cython.inline
@cython.nogil
@cython.exceptval(check=False)
def _render(m: cython.Py_ssize_t, h: cython.Py_ssize_t, near: cython.double, local: cython.double[:, :, ::1],
            candidates: cython.int[:, ::1], ids: cython.int[:, ::1], depth: cython.double[:, ::1],
            tid: cython.Py_ssize_t) -> cython.void:
    """Draw the m candidates of thread tid into the hemicube: into the one face whose pyramid
    holds all three corners (the pyramids are convex, so it holds the whole patch), else into
    every face."""
    c: cython.Py_ssize_t
    f: cython.Py_ssize_t
    face: cython.int
    for c in range(m):
        face = _pyramid(local[tid, c, 0], local[tid, c, 1], local[tid, c, 2])
        if (face >= 0 and face == _pyramid(local[tid, c, 3], local[tid, c, 4], local[tid, c, 5])
                and face == _pyramid(local[tid, c, 6], local[tid, c, 7], local[tid, c, 8])):
            _draw(face, c, h, near, local, candidates, ids, depth, tid)
        else:
            for f in range(FACES):
                _draw(f, c, h, near, local, candidates, ids, depth, tid)


def _hemicube_rows(first: cython.Py_ssize_t, last: cython.Py_ssize_t, corners: cython.double[:, :, ::1],
                   centers: cython.double[:, ::1], normals: cython.double[:, ::1], u: cython.double[:, ::1],
                   v: cython.double[:, ::1], h: cython.Py_ssize_t, dff: cython.double[::1], near: cython.double,
                   threads: cython.int, F: cython.float[:, ::1], sky: cython.double[::1],
                   local: cython.double[:, :, ::1], candidates: cython.int[:, ::1], ids: cython.int[:, ::1],
                   depth: cython.double[:, ::1], row: cython.double[:, ::1]):
    """Rows first..last - 1 of F (n, n) and sky (n,), in parallel over patches; each thread
    owns its slice of the scratch arrays local (T, n, 9), candidates (T, n), ids and depth
    (T, 12 h^2) and row (T, n), zero on entry and on return."""
    n: cython.Py_ssize_t = corners.shape[0]
    pixels: cython.Py_ssize_t = dff.shape[0]
    i: cython.Py_ssize_t
    j: cython.Py_ssize_t
    p: cython.Py_ssize_t
    m: cython.Py_ssize_t
    tid: cython.Py_ssize_t
    open_sky: cython.double
    for i in prange(first, last, nogil=True, schedule="dynamic", num_threads=threads):
        tid = threadid()
        m = _in_frame(i, corners, centers, normals, u, v, near, local, candidates, tid)
        for p in range(pixels):
            ids[tid, p] = -1
            depth[tid, p] = 0.0
        _render(m, h, near, local, candidates, ids, depth, tid)
        open_sky = 0.0
        for p in range(pixels):
            j = ids[tid, p]
            if j >= 0:
                row[tid, j] += dff[p]
            else:
                open_sky = open_sky + dff[p]
        sky[i] = open_sky
        for j in range(n):
            F[i, j] = cython.cast(cython.float, row[tid, j])
            row[tid, j] = 0.0


def _transpose(A: cython.float[:, ::1]):
    """A (n, n) transposed in place, in blocks of 64 x 64 (each pair swapped by one thread)."""
    n: cython.Py_ssize_t = A.shape[0]
    blocks: cython.Py_ssize_t = (n + 63) // 64
    bi: cython.Py_ssize_t
    bj: cython.Py_ssize_t
    i: cython.Py_ssize_t
    j: cython.Py_ssize_t
    t: cython.float
    for bi in prange(blocks, nogil=True, schedule="dynamic"):
        for bj in range(bi, blocks):
            for i in range(bi * 64, min(n, bi * 64 + 64)):
                for j in range(max(bj * 64, i + 1), min(n, bj * 64 + 64)):
                    t = A[i, j]
                    A[i, j] = A[j, i]
                    A[j, i] = t


def _mark_blocks(FT: cython.float[:, ::1], blocks: cython.uchar[:, ::1], block: cython.Py_ssize_t):
    """blocks[j, b] = 1 where FT[j] has a nonzero entry in block b of ``block`` patches."""
    j: cython.Py_ssize_t
    i: cython.Py_ssize_t
    for j in prange(FT.shape[0], nogil=True):
        for i in range(FT.shape[1]):
            if FT[j, i] != 0.0:
                blocks[j, i // block] = 1
