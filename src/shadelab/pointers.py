"""Tables as the compiled per-point functions take them: a pointer to the first element of a
C-contiguous float64 table, rows one after another (NULL for an empty table).

A function called once per point or per ray (``model.surface_point``, ``model.albedo``, the
ray queries) reads a few elements of tables it is given; given them as NumPy views, each call
would copy every view's shape, strides and pointer (over 200 bytes a table). Given the
pointer, element (r, c) of a table of C columns is ``a[r * C + c]``, and (t, i, x) of a
(T, 3, 3) table ``a[9 t + 3 i + x]``.

Uncompiled, these give the table flattened to 1-D, which the same indexing reads.
"""

from __future__ import annotations

import cython
import numpy as np


@cython.cfunc
@cython.exceptval(check=False)
def table(a: cython.double[:, ::1]) -> cython.p_const_double:
    """The first element of a (R, C) table."""
    return cython.address(a[0, 0]) if a.shape[0] > 0 and a.shape[1] > 0 else cython.NULL


@cython.cfunc
@cython.exceptval(check=False)
def table3(a: cython.double[:, :, ::1]) -> cython.p_const_double:
    """The first element of a (R, M, C) table."""
    return cython.address(a[0, 0, 0]) if a.shape[0] > 0 and a.shape[1] > 0 and a.shape[2] > 0 else cython.NULL


if not cython.compiled:
    def table(a):
        return np.asarray(a).reshape(-1)

    table3 = table
