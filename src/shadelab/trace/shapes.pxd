# The C declarations of shapes.py, for the modules that cimport them.
from shadelab.vec cimport vec3

cdef (double, long long) nearest_shape(vec3 o, vec3 d, double[:, ::1] spheres, double[:, ::1] planes,
                                       Py_ssize_t first_id, double t, long long prim) noexcept nogil
cdef void shape_visibility(vec3 p, vec3 N, vec3 G, double[:, ::1] lights, double[:, ::1] bounds,
                           double[:, ::1] spheres, double[::1] sphere_kt, double[:, ::1] planes,
                           double[::1] plane_kt, double[:, ::1] vis, Py_ssize_t k) noexcept nogil
