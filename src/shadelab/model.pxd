# The C declarations of model.py, for the modules that cimport them.
from shadelab.vec cimport vec3

ctypedef (vec3, double, double, double) incident_t    # L, d, fatt, spot
ctypedef (vec3, vec3, vec3) surface_t                  # p, N, V

cdef Py_ssize_t KIND, POS, DIR, IL, ATT, COS_CUTOFF, SPOT_EXP, OWNER, WEIGHT
cdef Py_ssize_t OD, OS, KI, KA, KD, KS, N_EXP, MODEL, NORMALIZATION, MATERIAL_COLUMNS
cdef Py_ssize_t D_KA, D_KD, D_KS, D_N, D_IA, D_OD, D_OS, LIGHT_DERIVS
cdef int DIRECTIONAL, SPOT
cdef Py_ssize_t INTRINSIC_SLOT, AMBIENT_SLOT, LIGHT_STRIDE
cdef double INF, PI

cpdef Py_ssize_t diffuse_slot(Py_ssize_t j) noexcept nogil
cpdef Py_ssize_t deriv_slot(Py_ssize_t j) noexcept nogil
cdef vec3 emitted(const double *materials, Py_ssize_t m) noexcept nogil
cdef vec3 albedo(const double *materials, Py_ssize_t m) noexcept nogil
cdef vec3 reflect(vec3 A, vec3 N) noexcept nogil
cdef incident_t incident(double[:, ::1] lights, Py_ssize_t i, vec3 p) noexcept nogil
cdef surface_t surface_point(Py_ssize_t t, double b1, double b2, bint smooth, const double *triangles,
                             const double *vertex_normals, const double *face_normals, bint two_sided, vec3 eye,
                             vec3 forward, bint ortho) noexcept nogil
cdef vec3 shade_point(vec3 p, vec3 N, vec3 V, double[:, ::1] materials, Py_ssize_t m, double[::1] Ia,
                      double[:, ::1] lights, double[:, ::1] vis, Py_ssize_t k, double[:, :, ::1] terms,
                      double[:, :, ::1] factors) noexcept nogil
cdef vec3 shade_point_derivs(vec3 p, vec3 N, vec3 V, double[:, ::1] materials, Py_ssize_t m, double[::1] Ia,
                             double[:, ::1] lights, double[:, ::1] vis, Py_ssize_t k, double[:, :, ::1] terms,
                             double[:, :, ::1] factors, double[:, :, ::1] derivs, double[::1] rows,
                             bint differentiate) noexcept nogil
