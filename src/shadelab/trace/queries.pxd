# The C declarations of queries.py, for the modules that cimport them.
from shadelab.vec cimport vec3
from shadelab.trace.embree cimport hit_t
from shadelab.trace.tables cimport tables_t

cdef hit_t closest(tables_t *S, vec3 o, vec3 d) noexcept nogil
cdef bint blocked(tables_t *S, vec3 o, vec3 d, double t_max) noexcept nogil
cdef bint sees(tables_t *S, vec3 p, vec3 G, vec3 y, double margin) noexcept nogil
cdef void point_visibility(tables_t *S, vec3 p, vec3 N, vec3 G, double[:, ::1] lights, double[:, ::1] bounds,
                           double[:, ::1] vis, Py_ssize_t k) noexcept nogil
