# The C declarations of shapes.py, for the modules that cimport them.
from shadelab.vec cimport vec3
from shadelab.trace.tables cimport tables_t

cdef (double, long long) nearest_shape(vec3 o, vec3 d, tables_t *S, Py_ssize_t first_id, double t,
                                       long long prim) noexcept nogil
cdef bint shape_blocks(vec3 o, vec3 d, tables_t *S, double t_max) noexcept nogil
cdef void shape_visibility(vec3 p, vec3 N, vec3 G, double[:, ::1] lights, double[:, ::1] bounds, tables_t *S,
                           double[:, ::1] vis, Py_ssize_t k) noexcept nogil
