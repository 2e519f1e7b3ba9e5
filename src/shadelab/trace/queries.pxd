# The C declarations of queries.py, for the modules that cimport them.
from shadelab.vec cimport vec3
from shadelab.trace.embree cimport hit_t

cdef hit_t closest(size_t triangles, Py_ssize_t n_triangles, vec3 o, vec3 d, double[:, ::1] spheres,
                   double[:, ::1] planes) noexcept nogil
cdef bint blocked(size_t triangles, vec3 o, vec3 d, double t_max, double[:, ::1] spheres,
                  double[:, ::1] planes) noexcept nogil
cdef bint sees(size_t triangles, vec3 p, vec3 G, vec3 y, double margin, double[:, ::1] spheres,
               double[:, ::1] planes) noexcept nogil
cdef void point_visibility(size_t triangles, vec3 p, vec3 N, vec3 G, double[:, ::1] lights, double[:, ::1] bounds,
                           double[:, ::1] spheres, double[::1] sphere_kt, double[:, ::1] planes,
                           double[::1] plane_kt, double[::1] triangle_kt, bint transparent,
                           double[:, ::1] face_normals, double[:, ::1] vis, Py_ssize_t k) noexcept nogil
