# The C declarations of vec.py, for the modules that cimport them.
ctypedef (double, double, double) vec3

cdef double dot(vec3 a, vec3 b) noexcept nogil
cdef vec3 cross(vec3 a, vec3 b) noexcept nogil
cdef vec3 normalize(vec3 a) noexcept nogil
