# The C declarations of rays.py, for the modules that cimport them.
from shadelab.vec cimport vec3
from shadelab.trace.tables cimport tables_t

ctypedef (vec3, vec3, vec3, vec3, bint, long long) hit_surface_t   # p, N, V, G, open, material

cdef double OFFSET
cdef Py_ssize_t CENTER, RADIUS, CORNER, NORMAL, KR, KT, IOR
cdef signed char PRIMARY, REFLECTED, TRANSMITTED

cpdef vec3 offset_origin(vec3 p, vec3 G, vec3 d) noexcept nogil
cpdef (vec3, bint) refract(vec3 V, vec3 N, double eta) noexcept nogil
cdef (vec3, vec3) camera_ray(Py_ssize_t pixel, Py_ssize_t width, Py_ssize_t height, double fx, double fy,
                             double[:, ::1] frame, bint ortho) noexcept nogil
cdef hit_surface_t surface_at(tables_t *S, vec3 o, vec3 d, double t, Py_ssize_t i, double b1,
                              double b2) noexcept nogil
