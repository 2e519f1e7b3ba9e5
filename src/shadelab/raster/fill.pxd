# The C declarations of fill.py's scan converter, for the modules that cimport it (the hemicube).
# (A call from another module is not inlined and copies its arguments: the hemicube calls it once
# per patch and face, with the fewest arguments.)

# a projected vertex: pixel x, y and the screen-linear attributes z (the depth tested), 1/w, b1/w, b2/w
ctypedef (double, double, double, double, double, double) vertex
# a set-up triangle: its corners sorted top to bottom (x, y) * 3, then per attribute its value
# at the top corner and its x and y gradients
ctypedef (double, double, double, double, double, double, double, double, double, double, double, double,
          double, double, double, double, double, double) record
# a vertex of a clipped polygon: corner a, or (1 - s) a + s b where b >= 0
ctypedef (Py_ssize_t, Py_ssize_t, double) crossing

cdef crossing clip_vertex(double d0, double d1, double d2, Py_ssize_t k) noexcept nogil
cdef void fill_nearest(vertex p0, vertex p1, vertex p2, int t, Py_ssize_t rows, Py_ssize_t cols, double[:, ::1] depth,
                       int[:, ::1] ids, Py_ssize_t plane, Py_ssize_t base) noexcept nogil
