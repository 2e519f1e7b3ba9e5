"""The package run uncompiled, beside the compiled one, as the readable reference.

The compiled modules of shadelab are Cython in pure-Python mode: the same .py files are also
plain Python. ``load_pure()`` imports that source as a second package, ``shadelab_pure``, in
the same process, so a test can run a kernel both ways on the same input and compare:

    pure = load_pure()         # and with it every module that is compiled, e.g. pure.raster.fill
    pure.model.shade(...)      # the .py source, run by the interpreter
    shadelab.model.shade(...)  # the compiled extension built from it

Two import rules make this work, both in one meta-path finder:

- ``shadelab_pure.X`` is loaded from the source file of ``shadelab.X`` (X.py, or X/__init__.py),
  never from the extension module beside it;
- ``cython.cimports.shadelab.X`` (the cimports of the source) is the module ``shadelab_pure.X``,
  so uncompiled code calls the uncompiled helpers it cimports.

Uncompiled, ``cython.cimports`` is a mock module of Cython's; Python imports submodules through
it only once it has a ``__spec__`` (None will do).
"""

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from pathlib import Path

import cython  # noqa: F401  (installs Cython's mock of cython.cimports)

import shadelab

NAME = "shadelab_pure"
CIMPORTS = "cython.cimports.shadelab"
SOURCE = Path(shadelab.__file__).resolve().parent      # src/shadelab: the .py files beside the .so files


class _PureFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name == NAME or name.startswith(NAME + "."):
            return _source_spec(name)
        if name == CIMPORTS or name.startswith(CIMPORTS + "."):
            return importlib.util.spec_from_loader(name, _Alias(NAME + name[len(CIMPORTS):]))
        return None


def _source_spec(name):
    """The spec of ``shadelab_pure.X``: the source file of ``shadelab.X``."""
    parts = name.split(".")[1:]
    folder = SOURCE.joinpath(*parts)
    if (folder / "__init__.py").is_file():
        file, folders = folder / "__init__.py", [str(folder)]
    elif folder.with_suffix(".py").is_file():
        file, folders = folder.with_suffix(".py"), None
    else:
        return None
    return importlib.util.spec_from_file_location(name, file, submodule_search_locations=folders)   # a .py: source


class _Alias(importlib.abc.Loader):
    """Loads a name as another, already importable module (the module itself, not a copy)."""

    def __init__(self, target):
        self.target = target

    def create_module(self, spec):
        module = importlib.import_module(self.target)
        self.spec = module.__spec__
        return module

    def exec_module(self, module):
        # the import system has just stamped the alias's spec on the module: give it its own back
        module.__spec__ = self.spec


def load_pure():
    """The package ``shadelab_pure``: shadelab imported from its .py source, uncompiled."""
    if not any(isinstance(finder, _PureFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _PureFinder())
        mock = sys.modules["cython.cimports"]
        if not hasattr(mock, "__spec__"):
            mock.__spec__ = None
    package = importlib.import_module(NAME)
    for name in compiled_modules():
        assert not importlib.import_module(f"{NAME}.{name}").cython.compiled
    return package


def compiled_modules():
    """The dotted names (under the package) of the modules built as extensions, e.g. "raster.fill"."""
    extensions = tuple(importlib.machinery.EXTENSION_SUFFIXES)
    return sorted(".".join(path.relative_to(SOURCE).parent.parts + (path.name.split(".")[0],))
                  for path in SOURCE.rglob("*") if path.name.endswith(extensions))
