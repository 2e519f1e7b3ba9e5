"""``radiosity_render``: a packing in, the radiosity image and its parts out, with the
geometry's patches and form factors kept between calls.

The form factors depend on the geometry only, so they are kept for the last CACHED
geometries, keyed by a digest of the packing's triangles and material ids and by the patch
size and hemicube resolution: a change of a material, a light or the camera re-solves (or only
re-displays) without computing them again, whether it comes as an edited PackedScene or as a
scene packed anew.
"""

import hashlib
import sys
from collections import OrderedDict
from typing import NamedTuple

import numpy as np

from .. import packed as pk
from ..rendering.budget import refuse
from ..scene.fields import integer
from ..scene.scene import MAX_HEMICUBE
from .display import display
from ..progress import progress_bar
from .hemicube import BATCH, FormFactorJob, form_factor_bytes
from .patches import split
from .solve import opaque, solve

CACHED = 2          # geometries whose form factors are kept

_cache = OrderedDict()


class RadiosityGeometry(NamedTuple):
    """What one geometry keeps: its Patches, their FormFactors, the ray tracer's Geometry of
    its triangles (opaque, for shadow rays; built on first use), the arrays it was made from
    (so a key reused by another packing is never mistaken for it), the hemicube's resolution
    and the seconds the form factors took."""

    patches: object
    form_factors: object
    shadow_geometry: list
    triangles: np.ndarray
    material_ids: np.ndarray
    hemicube: int = 0
    seconds: float = 0.0

    def shadows(self, packed):
        """The opaque ``trace.Geometry`` of packed's triangles, built once."""
        if not self.shadow_geometry:
            from ..trace.geometry import Geometry

            self.shadow_geometry.append(Geometry(opaque(packed)))
        return self.shadow_geometry[0]


class RadiosityRender(NamedTuple):
    """shown : the Display (the image, its parts, the patches' VisibilityBuffer); solution :
    the Solution; patches : the Patches; geometry : the RadiosityGeometry."""

    shown: object
    solution: object
    patches: object
    geometry: object

    @property
    def stats(self):
        """What the render used: patches (their count), patch_size, hemicube (pixels on a side
        of its top face), form_factor_seconds (when they were computed, not kept), shots,
        converged."""
        return {"patches": len(self.patches.areas), "patch_size": self.patches.size,
                "hemicube": self.geometry.hemicube, "form_factor_seconds": self.geometry.seconds,
                "shots": self.solution.shots, "converged": self.solution.converged}


def radiosity_geometry(packed, patch_size=None, hemicube=128, quiet=True, max_memory=None):
    """The RadiosityGeometry of ``packed`` (triangles only), from the cache when it holds it;
    form factors that would need more than ``max_memory`` bytes (default: the memory free) are
    refused before they start. A progress bar on the terminal unless ``quiet``."""
    pending = pending_geometry(packed, patch_size, hemicube, max_memory)
    if isinstance(pending, RadiosityGeometry):
        return pending
    with progress_bar(pending.job.n, pending.job.description, unit="patch", quiet=quiet) as bar:
        while not pending.done:
            bar.update(pending.step())
    return pending.geometry()


def pending_geometry(packed, patch_size=None, hemicube=128, max_memory=None):
    """The kept RadiosityGeometry of ``packed``, or where there is none a PendingGeometry that
    computes it a batch of patches at a time (so that an explorer serves other pages between)."""
    hemicube = integer(hemicube, "radiosity.hemicube", 8, MAX_HEMICUBE)     # the scene key's own check
    key = (_digest(packed.triangles, packed.material_ids), patch_size, int(hemicube))
    kept = _cache.get(key)
    if kept is not None:
        _cache.move_to_end(key)
        return kept
    if len(packed.spheres) or len(packed.planes):
        raise ValueError('radiosity needs a packing of triangles only: pack(scene, "radiosity")')
    patches = split(packed, patch_size)
    _check_memory(len(patches.areas), hemicube, max_memory)
    return PendingGeometry(key, packed, patches, FormFactorJob(patches, hemicube))


class PendingGeometry:
    """A RadiosityGeometry whose form factors are being computed: ``step(batch)`` does the
    next ``batch`` patches (returns how many), ``done`` says all are, ``geometry()`` gives the
    RadiosityGeometry and keeps it as ``radiosity_geometry`` does."""

    def __init__(self, key, packed, patches, job):
        self.key, self.packed, self.patches, self.job = key, packed, patches, job

    @property
    def done(self):
        return self.job.done

    def step(self, batch=BATCH):
        return self.job.step(batch)

    def geometry(self):
        packed = self.packed
        kept = RadiosityGeometry(self.patches, self.job.result(), [], packed.triangles, packed.material_ids,
                                 2 * self.job.h, self.job.seconds)
        _cache[self.key] = kept
        while len(_cache) > CACHED:
            _cache.popitem(last=False)
        return kept


def _check_memory(n, hemicube, limit=None):
    """SceneError, before anything is allocated, where n patches' form factors would not fit
    in ``limit`` bytes (default: the memory the machine has free)."""
    needed = form_factor_bytes(n, hemicube)
    refuse(needed, needed, "radiosity.patch_size", f"the form factors of {n:,} patches", limit)


def clear_cache():
    """Forget every kept geometry (and the memory its form factors hold)."""
    _cache.clear()


def _digest(*arrays):
    """A key for arrays' contents (a geometry of 100,000 triangles hashes in a few ms)."""
    digest = hashlib.blake2b(digest_size=16)
    for array in arrays:
        digest.update(str((array.dtype.str, array.shape)).encode())
        digest.update(np.ascontiguousarray(array).data)
    return digest.hexdigest()


def radiosity_render(packed, width, height, *, patch_size=None, hemicube=128, tolerance=1e-3, shading="gouraud",
                     shadows=True, background=(0.0, 0.0, 0.0), max_shots=None, quiet=True, max_memory=None):
    """Radiosity of ``packed`` (``pack(scene, "radiosity")``) seen from packed.camera at
    width x height: patches no larger than ``patch_size``, form factors by hemicubes of
    ``hemicube`` pixels (both kept for the next call), shot until converged to ``tolerance``
    or ``max_shots``, displayed with ``shading`` ("gouraud", "flat"; "phong" is gouraud).
    ``shadows``: shadow rays for the lights' direct terms. Returns a RadiosityRender; prints
    one warning line to stderr, unless ``quiet``, when a material has kr or kt (ignored)."""
    geometry = radiosity_geometry(packed, patch_size, hemicube, quiet, max_memory)
    patches = geometry.patches
    used = np.unique(packed.material_ids[patches.source])
    if not quiet and np.any(packed.materials[used][:, [pk.KR, pk.KT]] > 0.0):
        print("shadelab: warning: radiosity ignores kr and kt (mirror reflection and transmission)", file=sys.stderr)
    solution = solve(packed, patches, geometry.form_factors, tolerance, shadows,
                     geometry.shadows(packed) if shadows and len(packed.lights) else None, max_shots)
    shown = display(packed, patches, solution, width, height, shading, shadows, background, quiet=quiet,
                    geometry=geometry.shadows(packed))
    return RadiosityRender(shown, solution, patches, geometry)
