# The C declarations of vec.py, for the modules that cimport them. dot, cross and normalize
# are written here, inline, so that every compiled module inlines them (a call into another
# module cannot be); vec.py gives the same three to uncompiled code.
from libc.math cimport sqrt

ctypedef (double, double, double) vec3


cdef inline double dot(vec3 a, vec3 b) noexcept nogil:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


cdef inline vec3 cross(vec3 a, vec3 b) noexcept nogil:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


cdef inline vec3 normalize(vec3 a) noexcept nogil:
    """a / |a|; the zero vector stays zero."""
    cdef double length = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if length == 0.0:
        return (0.0, 0.0, 0.0)
    return (a[0] / length, a[1] / length, a[2] / length)
