"""The rasterizer's compiled inner loops: near-plane clipping, triangle setup, binning into
rows of the image, scan-line fill with a z-buffer, and the per-pixel loops of the shading modes.

Coverage follows the top-left rule: a pixel is covered when its centre (x + 0.5, y + 0.5) lies
inside the triangle, or on a left or top edge, so two triangles sharing an edge draw each of its
pixels exactly once. Depth and the perspective-correct attributes 1/w, b1/w, b2/w are linear in
screen space; each span steps them by their x gradient.
"""

import math

import numpy as np
from numba import njit, prange

from .shading import shade_point
from .surface import surface_point

BAND_ROWS = 16       # image rows per work unit of the parallel fill
SETUP_CHUNKS = 256   # work units of the parallel triangle setup, each with its own scratch arrays
# A setup record per sub-triangle: the corners sorted top to bottom (x, y) * 3, then for each of
# the attributes z_ndc, 1/w, b1/w, b2/w its value at the top corner and its x and y gradients.
ATTRS = 4
SETUP_SIZE = 6 + 3 * ATTRS


@njit(cache=True, inline="always")
def _edge_x(xa, ya, xb, yb, y):
    """x where the edge from (xa, ya) to (xb, yb), ya < yb, crosses row centre y."""
    return xa + (y - ya) * (xb - xa) / (yb - ya)


@njit(cache=True, inline="always")
def _clip_near(clip, out, bary):
    """Sutherland-Hodgman clip of one (3, 4) clip-space triangle against z >= -w.

    Writes up to 4 vertices into out (4, 4) with their barycentrics relative to the original
    corners into bary (4, 3); returns their count. The crossing point of an edge is computed
    from its inside corner, so the neighbour sharing that edge computes the same point and no
    crack opens.
    """
    bary[:] = 0.0
    count = 0
    for i in range(3):
        j = (i + 1) % 3
        di = clip[i, 2] + clip[i, 3]
        dj = clip[j, 2] + clip[j, 3]
        if di >= 0.0:
            out[count] = clip[i]
            bary[count, i] = 1.0
            count += 1
        if (di >= 0.0) != (dj >= 0.0):
            a, b, da, db = (i, j, di, dj) if di >= 0.0 else (j, i, dj, di)
            s = da / (da - db)
            out[count] = clip[a] + s * (clip[b] - clip[a])
            bary[count, a] = 1.0 - s
            bary[count, b] = s
            count += 1
    return count


@njit(cache=True, parallel=True)
def count_triangles(triangles, to_clip, cull, width, height, counts):
    """How many sub-triangles of each triangle survive clipping, culling and the screen bounds:
    counts (T,) in 0..2."""
    _each_triangle(triangles, to_clip, cull, width, height, counts, np.zeros(0, np.int64),
                   np.empty((0, SETUP_SIZE)), np.empty(0, np.int64), np.empty((0, 2), np.int64))


@njit(cache=True, parallel=True)
def setup_triangles(triangles, to_clip, cull, width, height, offsets, setup, owner, rows):
    """Set up the surviving sub-triangles: triangle t's go to records offsets[t] onwards
    (offsets (T + 1,) from count_triangles), each with setup (R, SETUP_SIZE), its triangle
    owner (R,) and its covered rows (R, 2) as [first, end)."""
    _each_triangle(triangles, to_clip, cull, width, height, np.empty(triangles.shape[0], np.int64),
                   offsets, setup, owner, rows)


@njit(cache=True, inline="always")
def _each_triangle(triangles, to_clip, cull, width, height, counts, offsets, setup, owner, rows):
    write = offsets.shape[0] > 0
    chunk = -(-triangles.shape[0] // SETUP_CHUNKS)
    for part in prange(SETUP_CHUNKS):
        tri, poly, bary = np.empty((3, 4)), np.empty((4, 4)), np.empty((4, 3))
        screen = np.empty((4, 2 + ATTRS))
        for t in range(part * chunk, min(triangles.shape[0], (part + 1) * chunk)):
            if write and offsets[t + 1] == offsets[t]:
                continue
            base = offsets[t] if write else 0
            counts[t] = _setup_one(t, triangles, to_clip, cull, width, height, write, base, setup, owner, rows,
                                   tri, poly, bary, screen)


@njit(cache=True, inline="always")
def _setup_one(t, triangles, to_clip, cull, width, height, write, base, setup, owner, rows, tri, poly, bary, screen):
    """Transform, clip, project and cull triangle t (scratch arrays tri, poly, bary, screen);
    with ``write``, set up its sub-triangles as records base, base + 1. Returns their count."""
    count = 0
    for i in range(3):
        for r in range(4):
            tri[i, r] = (to_clip[r, 0] * triangles[t, i, 0] + to_clip[r, 1] * triangles[t, i, 1]
                         + to_clip[r, 2] * triangles[t, i, 2] + to_clip[r, 3])
            if not math.isfinite(tri[i, r]):
                return 0
    n = _clip_near(tri, poly, bary)
    for v in range(n):
        inv_w = 1.0 / poly[v, 3]
        screen[v, 0] = (poly[v, 0] * inv_w + 1.0) * 0.5 * width
        screen[v, 1] = (1.0 - poly[v, 1] * inv_w) * 0.5 * height
        screen[v, 2] = poly[v, 2] * inv_w
        screen[v, 3] = inv_w
        screen[v, 4] = bary[v, 1] * inv_w
        screen[v, 5] = bary[v, 2] * inv_w
    for s in range(n - 2):
        corners = (0, s + 1, s + 2)
        x0, y0 = screen[corners[0], 0], screen[corners[0], 1]
        x1, y1 = screen[corners[1], 0], screen[corners[1], 1]
        x2, y2 = screen[corners[2], 0], screen[corners[2], 1]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        # counter-clockwise in NDC (front facing) is clockwise with rows growing downwards
        if area == 0.0 or (cull[t] and area > 0.0):
            continue
        first = max(0, int(math.ceil(min(y0, y1, y2) - 0.5)))
        end = min(height, int(math.ceil(max(y0, y1, y2) - 0.5)))
        x_first = int(math.ceil(min(x0, x1, x2) - 0.5))
        x_end = int(math.ceil(max(x0, x1, x2) - 0.5))
        if first >= end or x_end <= 0 or x_first >= width:
            continue
        if write:
            _write_record(screen, corners, area, setup, base + count)
            owner[base + count] = t
            rows[base + count, 0] = first
            rows[base + count, 1] = end
        count += 1
    return count


@njit(cache=True, inline="always")
def _write_record(screen, corners, area, setup, e):
    """Record e of ``setup``: the sub-triangle ``corners`` of the projected polygon ``screen``.
    (The table and an index, not a row view, here and in the fill: a view per triangle would
    take a reference on the table, which the parallel threads then contend for.)"""
    x0, y0 = screen[corners[0], 0], screen[corners[0], 1]
    x1, y1 = screen[corners[1], 0], screen[corners[1], 1]
    x2, y2 = screen[corners[2], 0], screen[corners[2], 1]
    order = (corners[0], corners[1], corners[2])
    # sort the corners top to bottom (ties left to right) so a shared edge is always walked
    # from the same end, whichever triangle walks it
    if screen[order[0], 1] > screen[order[1], 1] or (
            screen[order[0], 1] == screen[order[1], 1] and screen[order[0], 0] > screen[order[1], 0]):
        order = (order[1], order[0], order[2])
    if screen[order[1], 1] > screen[order[2], 1] or (
            screen[order[1], 1] == screen[order[2], 1] and screen[order[1], 0] > screen[order[2], 0]):
        order = (order[0], order[2], order[1])
    if screen[order[0], 1] > screen[order[1], 1] or (
            screen[order[0], 1] == screen[order[1], 1] and screen[order[0], 0] > screen[order[1], 0]):
        order = (order[1], order[0], order[2])
    for v in range(3):
        setup[e, 2 * v] = screen[order[v], 0]
        setup[e, 2 * v + 1] = screen[order[v], 1]
    top = order[0]
    for a in range(ATTRS):
        a0 = screen[corners[0], 2 + a]
        a1 = screen[corners[1], 2 + a]
        a2 = screen[corners[2], 2 + a]
        setup[e, 6 + 3 * a] = screen[top, 2 + a]
        setup[e, 7 + 3 * a] = ((a1 - a0) * (y2 - y0) - (a2 - a0) * (y1 - y0)) / area
        setup[e, 8 + 3 * a] = ((a2 - a0) * (x1 - x0) - (a1 - a0) * (x2 - x0)) / area


@njit(cache=True)
def bin_rows(rows, n_bands):
    """Lists of records per band of BAND_ROWS rows: (starts (n_bands + 1,), entries), the
    records of band b being entries[starts[b]:starts[b + 1]], in record order."""
    per_band = np.zeros(n_bands + 1, np.int64)
    for e in range(rows.shape[0]):
        for b in range(rows[e, 0] // BAND_ROWS, (rows[e, 1] - 1) // BAND_ROWS + 1):
            per_band[b + 1] += 1
    starts = np.cumsum(per_band)
    fill = starts[:-1].copy()
    entries = np.empty(starts[-1], np.int64)
    for e in range(rows.shape[0]):
        for b in range(rows[e, 0] // BAND_ROWS, (rows[e, 1] - 1) // BAND_ROWS + 1):
            entries[fill[b]] = e
            fill[b] += 1
    return starts, entries


@njit(cache=True)
def _fill_triangle(setup, e, t, row_first, row_end, depth, ids, b1, b2):
    """Scan-line fill of one set-up sub-triangle over rows [row_first, row_end)."""
    width = depth.shape[1]
    xa, ya, xb, yb, xc, yc = setup[e, 0], setup[e, 1], setup[e, 2], setup[e, 3], setup[e, 4], setup[e, 5]
    z_dx, inv_w_dx, b1w_dx, b2w_dx = setup[e, 7], setup[e, 10], setup[e, 13], setup[e, 16]
    for r in range(row_first, row_end):
        y = r + 0.5
        x_long = _edge_x(xa, ya, xc, yc, y)
        x_short = _edge_x(xa, ya, xb, yb, y) if y < yb else _edge_x(xb, yb, xc, yc, y)
        x_left, x_right = min(x_long, x_short), max(x_long, x_short)
        first = max(0, int(math.ceil(x_left - 0.5)))
        end = min(width, int(math.ceil(x_right - 0.5)))
        if first >= end:
            continue
        dx, dy = first + 0.5 - xa, y - ya
        z = setup[e, 6] + z_dx * dx + setup[e, 8] * dy
        inv_w = setup[e, 9] + inv_w_dx * dx + setup[e, 11] * dy
        b1w = setup[e, 12] + b1w_dx * dx + setup[e, 14] * dy
        b2w = setup[e, 15] + b2w_dx * dx + setup[e, 17] * dy
        for x in range(first, end):
            if z < depth[r, x]:
                depth[r, x] = z
                ids[r, x] = t
                b1[r, x] = b1w / inv_w
                b2[r, x] = b2w / inv_w
            z += z_dx
            inv_w += inv_w_dx
            b1w += b1w_dx
            b2w += b2w_dx


@njit(cache=True, parallel=True)
def fill_bands(setup, owner, rows, starts, entries, depth, ids, b1, b2):
    """Fill every band's records in parallel (bands share no pixel)."""
    height = depth.shape[0]
    for band in prange(starts.shape[0] - 1):
        band_first = band * BAND_ROWS
        band_end = min(height, band_first + BAND_ROWS)
        for e in range(starts[band], starts[band + 1]):
            record = entries[e]
            first = max(band_first, rows[record, 0])
            end = min(band_end, rows[record, 1])
            _fill_triangle(setup, record, owner[record], first, end, depth, ids, b1, b2)


@njit(cache=True, parallel=True)
def shade_pixels(ids, b1, b2, triangles, vertex_normals, face_normals, two_sided, material_ids, materials,
                 Ia, lights, eye, forward, ortho, vis, background, out, factors):
    """Phong: the lighting model at every covered pixel k = row * W + col, with interpolated
    normals; vis (H*W, K) per pixel and light row, or empty for all visible. out (H*W, T, 3)
    need not be zeroed: with T = 1 it receives the image, ``background`` where nothing is."""
    width = ids.shape[1]
    for r in prange(ids.shape[0]):
        for x in range(width):
            k = r * width + x
            t = ids[r, x]
            _clear(out, k, background, t < 0)
            if t < 0:
                continue
            p, N, V = surface_point(t, b1[r, x], b2[r, x], True, triangles, vertex_normals, face_normals,
                                    two_sided, eye, forward, ortho)
            shade_point(p, N, V, materials, material_ids[t], Ia, lights, vis, out, k, factors)


@njit(cache=True, inline="always")
def _clear(out, k, background, empty):
    """out[k] = 0, or the background colour for an empty pixel of a summed (T = 1) image."""
    for term in range(out.shape[1]):
        for c in range(out.shape[2]):
            out[k, term, c] = background[c] if empty and out.shape[1] == 1 else 0.0


@njit(cache=True, parallel=True)
def shade_samples(tri_ids, b1, b2, smooth, triangles, vertex_normals, face_normals, two_sided, material_ids,
                  materials, Ia, lights, eye, forward, ortho, vis, out, factors):
    """The lighting model at hits (tri_ids, b1, b2) (P,): corners for Gouraud, centroids with
    face normals (``smooth`` False) for flat; vis (P, K) or empty."""
    for k in prange(tri_ids.shape[0]):
        t = tri_ids[k]
        out[k] = 0.0
        p, N, V = surface_point(t, b1[k], b2[k], smooth, triangles, vertex_normals, face_normals,
                                two_sided, eye, forward, ortho)
        shade_point(p, N, V, materials, material_ids[t], Ia, lights, vis, out, k, factors)


@njit(cache=True)
def shared_vertices(visible, vertex_ids):
    """Each vertex used by the visible triangles, once: returns corner_rows (V, 3), the row of
    each visible triangle's corners among them, and the vertices as hits (ids, b1, b2) (U,),
    each on the first visible triangle that uses it."""
    count = 0
    if vertex_ids.shape[0] > 0:
        count = vertex_ids.max() + 1
    row_of = np.full(count, -1, np.int64)
    corner_rows = np.empty((visible.shape[0], 3), np.int64)
    ids = np.empty(3 * visible.shape[0], np.int64)
    b1, b2 = np.zeros(3 * visible.shape[0]), np.zeros(3 * visible.shape[0])
    used = 0
    for v in range(visible.shape[0]):
        t = visible[v]
        for corner in range(3):
            vertex = vertex_ids[t, corner]
            if row_of[vertex] < 0:
                row_of[vertex] = used
                ids[used] = t
                b1[used] = 1.0 if corner == 1 else 0.0
                b2[used] = 1.0 if corner == 2 else 0.0
                used += 1
            corner_rows[v, corner] = row_of[vertex]
    return corner_rows, ids[:used], b1[:used], b2[:used]


@njit(cache=True, parallel=True)
def interpolate_corners(ids, b1, b2, visible_index, corner_rows, values, background, out):
    """Gouraud: out[pixel] = b0 C0 + b1 C1 + b2 C2, the corner values C of triangle t being the
    rows corner_rows[visible_index[t]] of values (U, C). Empty pixels get ``background`` in
    their first channels (zeros for none)."""
    width = ids.shape[1]
    for r in prange(ids.shape[0]):
        for x in range(width):
            k = r * width + x
            t = ids[r, x]
            if t < 0:
                _empty(out, k, background)
                continue
            w1, w2 = b1[r, x], b2[r, x]
            w0 = 1.0 - w1 - w2
            v = visible_index[t]
            r0, r1, r2 = corner_rows[v, 0], corner_rows[v, 1], corner_rows[v, 2]
            for c in range(values.shape[1]):
                out[k, c] = w0 * values[r0, c] + w1 * values[r1, c] + w2 * values[r2, c]


@njit(cache=True, parallel=True)
def gather_faces(ids, face_index, face_values, background, out):
    """Flat: out[pixel] = face_values[face_index[triangle at that pixel]], face_values (V, C);
    empty pixels as in interpolate_corners."""
    width = ids.shape[1]
    for r in prange(ids.shape[0]):
        for x in range(width):
            k = r * width + x
            t = ids[r, x]
            if t < 0:
                _empty(out, k, background)
                continue
            for c in range(face_values.shape[1]):
                out[k, c] = face_values[face_index[t], c]


@njit(cache=True, inline="always")
def _empty(out, k, background):
    for c in range(out.shape[1]):
        out[k, c] = background[c] if c < background.shape[0] else 0.0


@njit(cache=True, parallel=True)
def visible_triangles(ids, count):
    """(V,) int64 the triangles owning at least one pixel of the id buffer, in order, and (count,)
    int64 each triangle's position in that list (-1 where not visible). Rows are marked in
    parallel: two threads marking one triangle write the same value."""
    index = np.full(count, -1, np.int64)
    for r in prange(ids.shape[0]):
        for x in range(ids.shape[1]):
            if ids[r, x] >= 0:
                index[ids[r, x]] = 0
    visible = np.flatnonzero(index == 0)
    for v in prange(visible.shape[0]):
        index[visible[v]] = v
    return visible, index
