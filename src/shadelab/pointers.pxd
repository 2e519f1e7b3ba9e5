# The C declarations of pointers.py, for the modules that cimport them.

cdef const double *table(double[:, ::1] a) noexcept
cdef const double *table3(double[:, :, ::1] a) noexcept
