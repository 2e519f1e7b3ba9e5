"""Build: the modules below are Cython in pure-Python mode, compiled to C when the package is
built (``pip install .``), with OpenMP for their ``prange`` loops where the compiler has it.
Everything else in the package is plain Python.

The compiled kernels index arrays without bounds or negative-index checks and divide as C does:
DIRECTIVES, for every module."""

import os
import sys
import tempfile

from Cython.Build import cythonize
from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

COMPILED = [
    "shadelab.process",
    "shadelab.vec",
    "shadelab.pointers",
    "shadelab.model",
    "shadelab.raster.fill",
    "shadelab.raster.modes",
    "shadelab.trace.embree",
    "shadelab.trace.tables",
    "shadelab.trace.shapes",
    "shadelab.trace.queries",
    "shadelab.trace.rays",
    "shadelab.trace.paths",
    "shadelab.trace.tree",
    "shadelab.radiosity.hemicube",
    "shadelab.radiosity.solve",
]


class BuildWithOpenMP(build_ext):
    """OpenMP flags for the compiler, when it takes them (else the prange loops run serially);
    the modules compile in parallel, one per core."""

    def finalize_options(self):
        super().finalize_options()
        if self.parallel is None:
            self.parallel = os.cpu_count() or 1

    def build_extensions(self):
        flags = ["-O3", "-fno-math-errno"]
        # GCC's inliner otherwise leaves the lighting model a call, with its arrays copied, per pixel
        inline = ["--param=max-inline-insns-single=1000"]
        if self.compiler.compiler_type != "msvc" and self._compiles(inline):
            flags += inline
        openmp = ["/openmp"] if self.compiler.compiler_type == "msvc" else ["-fopenmp"]
        if self._compiles(openmp):
            flags += openmp
            link = [] if self.compiler.compiler_type == "msvc" else ["-fopenmp"]
        else:
            link = []
            print("shadelab: the compiler has no OpenMP; the kernels will run on one core", file=sys.stderr)
        if self.compiler.compiler_type == "msvc":
            flags = [f for f in flags if f.startswith("/")] + ["/O2"]
        for extension in self.extensions:
            extension.extra_compile_args += flags
            extension.extra_link_args += link
        super().build_extensions()

    def _compiles(self, flags):
        with tempfile.TemporaryDirectory() as folder:
            source = os.path.join(folder, "omp.c")
            with open(source, "w") as file:
                file.write("#include <omp.h>\nint main(void) { return omp_get_max_threads() > 0 ? 0 : 1; }\n")
            try:
                objects = self.compiler.compile([source], output_dir=folder, extra_postargs=flags)
                self.compiler.link_executable(objects, os.path.join(folder, "omp"), extra_postargs=flags)
            except Exception:
                return False
        return True


DIRECTIVES = {"boundscheck": False, "wraparound": False, "initializedcheck": False, "cdivision": True}

extensions = [Extension(name, [os.path.join("src", *name.split(".")) + ".py"]) for name in COMPILED]
setup(
    ext_modules=cythonize(extensions, language_level=3, compiler_directives=DIRECTIVES,
                          nthreads=os.cpu_count() or 1),
    cmdclass={"build_ext": BuildWithOpenMP},
)
