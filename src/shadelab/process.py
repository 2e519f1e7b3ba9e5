"""Settings for a shadelab process (the ``shadelab`` command's, a Dask worker's), made before any
kernel runs."""


def tune_process():
    """glibc keeps the memory a render frees instead of handing it back to the kernel: the ray
    tracer allocates and frees the arrays of each tile and bounce, and the rasterizer those of
    each frame, and by default each freed block is unmapped or trimmed and the next tile or
    frame faults the same pages in again (some 10^5 page faults, a quarter of a 1920x1080 ray
    trace on a 2-core machine, a fifth of a rasterized frame). (The package itself has the
    kernels' OpenMP workers sleep between loops.)"""
    import ctypes

    try:
        libc = ctypes.CDLL("libc.so.6")
    except OSError:
        return
    m_trim_threshold, m_mmap_threshold = -1, -3
    libc.mallopt(m_mmap_threshold, 32 << 20)
    libc.mallopt(m_trim_threshold, 1 << 30)
