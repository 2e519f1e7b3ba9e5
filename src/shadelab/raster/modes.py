"""The three shading modes of lecture 9.5 over a visibility buffer.

They differ only in where the lighting model runs (``model.shade_hits``, once per frame):

    flat     at each visible triangle's centroid, with its face normal; every pixel of the
             triangle takes that one value
    gouraud  at each vertex of the visible triangles, with its vertex normal; the values are
             interpolated across each triangle with the pixel's perspective-correct barycentrics
    phong    at every covered pixel, with the interpolated, renormalized normal

Each returns ``(terms, factors)``: terms (H*W, T, 3), with T = 1 the float32 image (the
background where no surface is), with ``split`` the model's T = term_count(J) separate terms
in float64 (zero there); factors (H*W, J, FACTORS) with ``factors``, else None (see
``model.shade``); with ``derivs`` a third, the forward derivatives dI/dp (H*W, D, 3) (zero
where no surface is; ``model.deriv_names``). Gouraud and flat interpolate or copy the factors
and derivatives like the terms, in the terms' dtype (the derivative of an interpolated
intensity is the interpolated derivative). With ``pixels`` (P,), flat indices row * W + col, each gives those P pixels
only, each exactly as the whole image has it (Gouraud's vertices keep the sides and the
triangles they take in the whole buffer), evaluating the model only where those pixels need
it: so a probe reads one pixel, and an edit of one material shades its pixels again.
"""

from __future__ import annotations

import cython
import numpy as np
from cython.parallel import prange

from ..model import FACTORS, shade_hits

real = cython.fused_type(cython.float, cython.double)


def phong(buffer, packed, background, split=False, factors=False, vis=None, pixels=None, derivs=False):
    """Normals interpolated and renormalized, the model evaluated at every covered pixel.

    ``vis`` (H*W or P, K): visibility of each light row per pixel, or None."""
    ids, b1, b2 = _pixel_hits(buffer, pixels)
    image, terms, fac, *d = shade_hits(ids.reshape(-1), b1.reshape(-1), b2.reshape(-1), packed, True, vis=vis,
                                       split=split, factors=factors, background=background, derivs=derivs)
    return ((terms if split else image[:, None]), fac, *d)


def gouraud(buffer, packed, background, split=False, factors=False, vis=None, pixels=None, derivs=False):
    """The model evaluated once at each vertex of the visible triangles with its vertex normal,
    the resulting intensities interpolated (perspective-correct) across each triangle. On a
    two-sided surface a vertex takes its side from the first visible triangle that uses it.

    ``vis`` (U, K): visibility per shaded vertex (see ``sample_points``)."""
    index, corner_rows, ids, b1, b2 = _shaded_vertices(buffer, packed, pixels)
    values, empty, shape = _model_values(ids, b1, b2, True, packed, background, split, factors, vis, derivs)
    pixel_ids, pixel_b1, pixel_b2 = _pixel_hits(buffer, pixels)
    out = np.empty((pixel_ids.size, values.shape[1]), np.float64 if split else np.float32)
    interpolate_corners(pixel_ids, pixel_b1, pixel_b2, index, corner_rows, values, empty, out)
    return _unflatten(out, shape)


def flat(buffer, packed, background, split=False, factors=False, vis=None, pixels=None, derivs=False):
    """One intensity per triangle: the model at its centroid with the face normal.

    ``vis`` (V, K): visibility per centroid of the visible triangles (see ``sample_points``)."""
    pixel_ids = _pixel_hits(buffer, pixels)[0]
    visible, index = visible_triangles(pixel_ids, len(packed.triangles))
    values, empty, shape = _model_values(*sample_points(buffer, packed, "flat", visible), packed, background, split,
                                         factors, vis, derivs)
    out = np.empty((pixel_ids.size, values.shape[1]), np.float64 if split else np.float32)
    gather_faces(pixel_ids, index, values, empty, out)
    return _unflatten(out, shape)


SHADERS = {"flat": flat, "gouraud": gouraud, "phong": phong}


def sample_points(buffer, packed, mode, visible=None, pixels=None):
    """Where shading ``mode`` evaluates the model, as hits (ids, b1, b2) and whether it uses the
    interpolated normals, in the order its ``vis`` takes: every pixel for phong (id -1 where
    empty), the vertices of the visible triangles for gouraud, their centroids for flat.
    ``visible``: the visible triangles, if already known; ``pixels``: only where those pixels
    need the model (see the module)."""
    if mode == "phong":
        return (*(a.reshape(-1) for a in _pixel_hits(buffer, pixels)), True)
    if mode == "gouraud":
        return (*_shaded_vertices(buffer, packed, pixels)[2:], True)
    if visible is None:
        visible = visible_triangles(_pixel_hits(buffer, pixels)[0], len(packed.triangles))[0]
    third = np.full(len(visible), 1.0 / 3.0)
    return visible, third, third, False


def _pixel_hits(buffer, pixels):
    """(ids, b1, b2) of the buffer, (H, W) each, or of its ``pixels`` only, (1, P) each."""
    if pixels is None:
        return buffer.ids, buffer.b1, buffer.b2
    return tuple(np.ascontiguousarray(a.reshape(-1)[pixels]).reshape(1, -1) for a in buffer[:3])


def _shaded_vertices(buffer, packed, pixels):
    """Gouraud's vertices: (index, corner_rows, ids, b1, b2), ``visible_triangles``' index of the
    whole buffer, each visible triangle's corner rows among the vertices, and the vertices as
    hits (see ``shared_vertices``); with ``pixels`` only the corners of their triangles, the
    rows renumbered into them (-1 for the corners of the other triangles)."""
    visible, index = visible_triangles(buffer.ids, len(packed.triangles))
    corner_rows, ids, b1, b2 = shared_vertices(visible, packed.vertex_ids)
    if pixels is None:
        return index, corner_rows, ids, b1, b2
    triangles = buffer.ids.reshape(-1)[pixels]
    used = np.unique(corner_rows[index[triangles[triangles >= 0]]])
    renumbered = np.full(len(ids), -1, np.int32)
    renumbered[used] = np.arange(len(used), dtype=np.int32)
    return index, renumbered[corner_rows], ids[used], b1[used], b2[used]


def _model_values(ids, b1, b2, smooth, packed, background, split, factors, vis, derivs=False):
    """The model at hits, terms, factors and derivatives side by side in the columns of values
    (P, C) float64; what an empty pixel holds, (C,): the background in a summed image (zero
    factors and derivatives), zeros in separate terms; and the shape for ``_unflatten``."""
    image, terms, fac, *d = shade_hits(ids, b1, b2, packed, smooth, vis=vis, split=split, factors=factors,
                                       derivs=derivs)
    terms = terms if split else image[:, None]
    count, n_terms = len(ids), terms.shape[1]
    columns = [terms.reshape(count, n_terms * 3)]
    if factors:
        columns.append(fac.reshape(count, packed.n_lights * FACTORS))
    if derivs:
        columns.append(d[0].reshape(count, -1))
    values = np.concatenate(columns, axis=1, dtype=np.float64)
    empty = np.zeros(values.shape[1])
    if not split:
        empty[:3] = background
    return values, empty, (n_terms, packed.n_lights if factors else None, d[0].shape[1] if derivs else None)


def _unflatten(values, shape):
    n_terms, n_lights, n_derivs = shape
    terms = values[:, :n_terms * 3].reshape(-1, n_terms, 3)
    end = n_terms * 3 + (n_lights or 0) * FACTORS
    fac = values[:, n_terms * 3:end].reshape(len(values), n_lights, FACTORS) if n_lights is not None else None
    if n_derivs is None:
        return terms, fac
    return terms, fac, values[:, end:].reshape(len(values), n_derivs, 3)


def visible_triangles(ids: cython.int[:, ::1], count: cython.Py_ssize_t):
    """The triangles owning at least one pixel of the id buffer (H, W): visible (V,) int64, in
    order, and index (count,) int32, each triangle's position in that list (-1 where not
    visible). Rows are marked in parallel: two threads marking one triangle write the same value."""
    r: cython.Py_ssize_t
    x: cython.Py_ssize_t
    t: cython.Py_ssize_t
    n: cython.int = 0
    marks = np.zeros(count, np.uint8)
    marked: cython.uchar[::1] = marks
    for r in prange(ids.shape[0], nogil=True):
        for x in range(ids.shape[1]):
            if ids[r, x] >= 0:
                marked[ids[r, x]] = 1
    positions = np.empty(count, np.int32)
    index: cython.int[::1] = positions
    for t in range(count):
        index[t] = n if marked[t] else -1
        n += cython.cast(cython.int, marked[t])
    visible = np.empty(n, np.int64)
    listed: cython.longlong[::1] = visible
    for t in prange(count, nogil=True):
        if index[t] >= 0:
            listed[index[t]] = t
    return visible, positions


def shared_vertices(visible: cython.longlong[::1], vertex_ids: cython.longlong[:, ::1]):
    """Each vertex used by the visible triangles (V,), once: returns corner_rows (V, 3) int32,
    the row of each visible triangle's corners among them, and the vertices as hits (ids, b1,
    b2) (U,), each on the first visible triangle that uses it (at its corner: b1, b2 0 or 1)."""
    n: cython.Py_ssize_t = visible.shape[0]
    count: cython.Py_ssize_t = 0
    v: cython.Py_ssize_t
    t: cython.Py_ssize_t
    corner: cython.Py_ssize_t
    vertex: cython.Py_ssize_t
    used: cython.int = 0
    for v in range(n):
        for corner in range(3):
            count = max(count, vertex_ids[visible[v], corner] + 1)
    rows = np.full(count, -1, np.int32)
    corners, hits, weights = np.empty((n, 3), np.int32), np.empty(3 * n, np.int64), np.empty((2, 3 * n))
    row_of: cython.int[::1] = rows
    corner_rows: cython.int[:, ::1] = corners
    ids: cython.longlong[::1] = hits
    b: cython.double[:, ::1] = weights
    for v in range(n):
        t = visible[v]
        for corner in range(3):
            vertex = vertex_ids[t, corner]
            if row_of[vertex] < 0:
                row_of[vertex] = used
                ids[used] = t
                b[0, used] = 1.0 if corner == 1 else 0.0
                b[1, used] = 1.0 if corner == 2 else 0.0
                used += 1
            corner_rows[v, corner] = row_of[vertex]
    return corners, hits[:used], weights[0, :used], weights[1, :used]


def interpolate_corners(ids: cython.int[:, ::1], b1: cython.double[:, ::1], b2: cython.double[:, ::1],
                        visible_index: cython.int[::1], corner_rows: cython.int[:, ::1],
                        values: cython.double[:, ::1], empty: cython.double[::1], out: real[:, ::1]):
    """Gouraud: out[pixel] = b0 C0 + b1 C1 + b2 C2 (pixel k = row * W + col), the corner values
    C of triangle t being the rows corner_rows[visible_index[t]] of values (U, C); ``empty``
    (C,) where no triangle is."""
    width: cython.Py_ssize_t = ids.shape[1]
    channels: cython.Py_ssize_t = values.shape[1]
    r: cython.Py_ssize_t
    x: cython.Py_ssize_t
    k: cython.Py_ssize_t
    c: cython.Py_ssize_t
    v: cython.Py_ssize_t
    r0: cython.Py_ssize_t
    r1: cython.Py_ssize_t
    r2: cython.Py_ssize_t
    t: cython.int
    w0: cython.double
    w1: cython.double
    w2: cython.double
    for r in prange(ids.shape[0], nogil=True):
        for x in range(width):
            k = r * width + x
            t = ids[r, x]
            if t < 0:
                for c in range(channels):
                    out[k, c] = empty[c]
                continue
            w1, w2 = b1[r, x], b2[r, x]
            w0 = 1.0 - w1 - w2
            v = visible_index[t]
            r0, r1, r2 = corner_rows[v, 0], corner_rows[v, 1], corner_rows[v, 2]
            for c in range(channels):
                out[k, c] = w0 * values[r0, c] + w1 * values[r1, c] + w2 * values[r2, c]


def planes(values: cython.double[:, :, :]):
    """(P, D, 3) float64, any strides -> (D, P, 3) float32: each of the D slots (derivatives)
    a contiguous image, copied in parallel (NumPy's transposing copy takes several times longer)."""
    out = np.empty((values.shape[1], values.shape[0], 3), np.float32)
    planar: cython.float[:, :, ::1] = out
    k: cython.Py_ssize_t
    s: cython.Py_ssize_t
    c: cython.Py_ssize_t
    for k in prange(values.shape[0], nogil=True):
        for s in range(values.shape[1]):
            for c in range(3):
                planar[s, k, c] = cython.cast(cython.float, values[k, s, c])
    return out


def gather_faces(ids: cython.int[:, ::1], face_index: cython.int[::1], face_values: cython.double[:, ::1],
                 empty: cython.double[::1], out: real[:, ::1]):
    """Flat: out[pixel] = face_values[face_index[triangle at that pixel]], face_values (V, C);
    ``empty`` (C,) where no triangle is."""
    width: cython.Py_ssize_t = ids.shape[1]
    channels: cython.Py_ssize_t = face_values.shape[1]
    r: cython.Py_ssize_t
    x: cython.Py_ssize_t
    k: cython.Py_ssize_t
    c: cython.Py_ssize_t
    f: cython.Py_ssize_t
    t: cython.int
    for r in prange(ids.shape[0], nogil=True):
        for x in range(width):
            k = r * width + x
            t = ids[r, x]
            if t < 0:
                for c in range(channels):
                    out[k, c] = empty[c]
                continue
            f = face_index[t]
            for c in range(channels):
                out[k, c] = face_values[f, c]
