"""Mitsuba 3 as the path tracer's anchor: a shadelab scene as a Mitsuba scene of the same model.

The mapping onto Mitsuba's physical units is shadelab's own export
(``shadelab.convention.mitsuba``: kd Od a ``diffuse`` reflectance, ki Od an ``area`` radiance,
a point light of IL with attenuation [0, 0, 1] a ``point`` intensity pi IL, a directional light
an irradiance pi IL, Ia a ``constant`` environment, max_depth d the ``path`` integrator's
d + 2); this module hands it to Mitsuba's Python API. Mitsuba is not a dependency of shadelab;
install it (and the LLVM its ``llvm_ad_rgb`` variant compiles kernels with) with

    pip install mitsuba                  # into the project's venv
    apt-get install libllvm19            # DRJIT_LIBLLVM_PATH defaults to its libLLVM-19.so

Where the two cannot agree the conversion refuses with ValueError (every term the export marks
approximate or dropped: a highlight, mirror or transmission, spot lights, other attenuations,
orthographic cameras). One difference remains: Mitsuba's emitters are one-sided (a surface emits
on the side its normal faces), shadelab's two-sided. The two agree where an emitter's back sees
nothing that could send its light back, as the Cornell box's light set into the ceiling; a quad
hung just below a ceiling does not (its back lights the ceiling, and 0.01 below a 2 x 2 ceiling
that is 6% of the box's light).
"""

import os
import time
from pathlib import Path

import numpy as np

VARIANT = "llvm_ad_rgb"
LIBLLVM = Path("/usr/lib/x86_64-linux-gnu/libLLVM-19.so")


def mitsuba(variant=VARIANT):
    """The ``mitsuba`` module with ``variant`` set (``DRJIT_LIBLLVM_PATH`` defaults to LIBLLVM)."""
    if LIBLLVM.exists():
        os.environ.setdefault("DRJIT_LIBLLVM_PATH", str(LIBLLVM))
    import mitsuba as mi

    if mi.variant() != variant:
        mi.set_variant(variant)
    return mi


def mitsuba_scene(scene, width=None, height=None, spp=None, seed=None, emitters=True, sampler="independent"):
    """A shadelab Scene as a Mitsuba 3 scene dict (for ``mi.load_dict``) of the same model:
    ``shadelab.convention.mitsuba.description`` (see there for each mapping; ``sampler`` is
    Mitsuba's plugin name: ``independent``, or ``ldsampler``, its scrambled (0, 2)-sequence, the
    kind of numbers shadelab's path tracer draws) with its transforms and meshes made Mitsuba
    objects. A term the description does not write exactly is a ValueError naming it, but for
    the background, which ``mitsuba_render`` puts in.
    """
    from shadelab.convention.mitsuba import description

    mi = mitsuba()
    result, terms = description(scene, width, height, spp, seed, emitters, sampler)
    for term in terms:
        if term.status != "exact" and term.term != "background":
            raise ValueError(f"{term.part}: {term.term} has no exact mapping onto Mitsuba ({term.mapping})")

    def made(name, value):
        if isinstance(value, dict) and value.get("type") == "triangles":
            appearance = {k: v for k, v in value.items() if k in ("bsdf", "emitter")}
            return _mesh(mi, name, value["positions"], value["normals"], appearance)
        if name == "to_world":
            if "look_at" in value:
                origin, target, up = value["look_at"]
                return mi.ScalarTransform4f().look_at(origin=origin, target=target, up=up)
            return mi.ScalarTransform4f(value["matrix"])
        if isinstance(value, dict):
            return {k: made(k, v) for k, v in value.items()}
        return value

    return {name: made(name, value) for name, value in result.items()}


def escaped(scene, width=None, height=None, spp=None, seed=None):
    """(H, W) float32: the fraction of each pixel's primary rays that hit nothing (Mitsuba, the
    scene's geometry under a constant environment of radiance 1, emission seen directly only)."""
    mi = mitsuba()
    description = mitsuba_scene(scene, width, height, spp, seed, emitters=False)
    description["integrator"] = {"type": "path", "max_depth": 1}
    description["environment"] = {"type": "constant", "radiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}}
    return np.array(mi.render(mi.load_dict(description), spp=spp or scene.render.samples, seed=seed or 0),
                    dtype=np.float32)[..., 0]


def mitsuba_render(scene, spp=None, seed=0, width=None, height=None, sampler="independent"):
    """(image, seconds): ``scene`` rendered by Mitsuba's path tracer, image (H, W, 3) float32
    linear, unclamped; seconds from the scene dict to the image in memory (loading, which
    builds Mitsuba's acceleration structure, and rendering), the variant's setup excluded.
    The first render of a scene's shape compiles Mitsuba's kernels: time a warm-up first.

    Primary rays that escape show Ia in Mitsuba but ``render.background`` in shadelab: where
    the two differ, the escaped share of each pixel (``escaped``, a second render, not
    timed) is given the background instead.
    """
    mi = mitsuba()
    spp = spp or scene.render.samples
    description = mitsuba_scene(scene, width, height, spp, seed, sampler=sampler)
    start = time.perf_counter()
    image = np.array(mi.render(mi.load_dict(description), spp=spp, seed=seed), dtype=np.float32)
    seconds = time.perf_counter() - start
    ambient, background = np.asarray(scene.ambient, float), np.asarray(scene.render.background, float)
    if not np.array_equal(ambient, background):
        image += escaped(scene, width, height, spp, seed + 1)[..., None] * (background - ambient).astype(np.float32)
    return image, seconds


def _mesh(mi, name, positions, normals, appearance):
    """A Mitsuba Mesh of (3T, 3) triangle corners with their vertex normals, three vertices per
    triangle, and the BSDF (and emitter) of ``appearance``."""
    props = mi.Properties()
    for key, value in appearance.items():
        props[key] = mi.load_dict(value)
    mesh = mi.Mesh(name, vertex_count=len(positions), face_count=len(positions) // 3, props=props,
                   has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(positions.astype(np.float32).ravel())
    params["vertex_normals"] = mi.Float(normals.astype(np.float32).ravel())
    params["faces"] = mi.UInt32(np.arange(len(positions), dtype=np.uint32))
    params.update()
    return mesh
