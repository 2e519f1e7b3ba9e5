"""How many cores the compiled loops use: ``set_threads(n)`` for the parallel loops that the
calling thread starts from now on (each thread has its own setting, as in OpenMP)."""

import os

import cython


def set_threads(n=None):
    """Use n cores (default: all) in the parallel loops this thread runs; a no-op uncompiled."""
    n = max(1, int(n or os.cpu_count() or 1))
    if cython.compiled:
        shadelab_set_threads(n)  # noqa: F821 (declared in threads.pxd)
