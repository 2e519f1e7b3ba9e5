"""Settings for a shadelab process (the ``shadelab`` command's, a Dask worker's, a thread's):
``set_threads(n)``, how many cores the compiled loops use, for the parallel loops that the
calling thread starts from now on (each thread has its own setting, as in OpenMP), and
``tune_process``, its memory allocator, made before any kernel runs."""

import os

import cython


def set_threads(n=None):
    """Use n cores (default: all) in the parallel loops this thread runs; a no-op uncompiled."""
    n = max(1, int(n or os.cpu_count() or 1))
    if cython.compiled:
        shadelab_set_threads(n)  # noqa: F821 (declared in process.pxd)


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
