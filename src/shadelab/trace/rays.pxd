# The C declarations of rays.py, for the modules that cimport them.
from shadelab.vec cimport vec3

ctypedef (vec3, double, vec3, double) bounce_t     # R, weight along R, T, weight along T

cdef double OFFSET
cdef Py_ssize_t CENTER, RADIUS, CORNER, NORMAL, KR, KT, IOR
cdef signed char PRIMARY, REFLECTED, TRANSMITTED

cpdef vec3 offset_origin(vec3 p, vec3 G, vec3 d) noexcept nogil
cpdef (vec3, bint) refract(vec3 V, vec3 N, double eta) noexcept nogil
