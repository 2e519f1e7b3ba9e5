cdef extern from *:
    """
    #ifdef _OPENMP
    #include <omp.h>
    static void shadelab_set_threads(int n) { omp_set_num_threads(n); }
    #else
    static void shadelab_set_threads(int n) { (void)n; }
    #endif
    """
    void shadelab_set_threads(int n) nogil
