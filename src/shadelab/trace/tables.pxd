# The C declarations of tables.py, for the modules that cimport them.

ctypedef struct tables_t:
    size_t triangles                     # the Embree scene (embree.Triangles.address), 0 for none
    Py_ssize_t n_triangles, n_spheres, n_planes
    const double *corners                # (T, 3, 3)
    const double *vertex_normals         # (T, 3, 3)
    const double *face_normals           # (T, 3)
    const unsigned char *two_sided       # (T,)
    const long long *triangle_materials  # (T,)
    const double *triangle_kt            # (T,)
    bint transparent                     # any triangle_kt > 0
    const double *spheres                # (S, SPHERE_COLUMNS)
    const long long *sphere_materials    # (S,)
    const double *sphere_kt              # (S,)
    const double *planes                 # (Q, PLANE_COLUMNS)
    const double *plane_tests            # (Q, TEST_COLUMNS): see tables.plane_tests
    const long long *plane_materials     # (Q,)
    const double *plane_kt               # (Q,)
    const double *materials              # (M, MATERIAL_COLUMNS)

cdef Py_ssize_t SPHERE_COLUMNS, PLANE_COLUMNS, TEST_COLUMNS, TEST_A, TEST_B

cdef class Tables:
    cdef tables_t c
    cdef object arrays

cdef tables_t *tables_of(Tables tables) noexcept
