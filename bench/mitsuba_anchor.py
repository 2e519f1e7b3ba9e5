"""Mitsuba 3 as the path tracer's anchor: a shadelab scene as a Mitsuba scene of the same model.

The path tracer's contract (issue: diffuse inter-reflection) maps onto Mitsuba's physical
units one to one: kd Od is a ``diffuse`` BSDF's reflectance, ki Od an ``area`` emitter's
radiance, a point light of intensity IL with attenuation [0, 0, 1] a ``point`` emitter of
intensity pi IL (fatt = 1/d^2, exact where d >= 1), a directional light of intensity IL a
``directional`` emitter of irradiance pi IL, Ia a ``constant`` environment of radiance Ia,
and shadelab's ``max_depth`` d is Mitsuba's ``path`` integrator's max_depth d + 2. Mitsuba is
not a dependency of shadelab; install it (and the LLVM its ``llvm_ad_rgb`` variant compiles
kernels with) with

    pip install mitsuba                  # into the project's venv
    apt-get install libllvm19            # DRJIT_LIBLLVM_PATH defaults to its libLLVM-19.so

Where the two cannot agree the conversion refuses with ValueError: a used material with a
highlight, mirror or transmission (ks, kr or kt > 0), spot and area lights, point lights with
other attenuation, orthographic cameras. One difference remains: Mitsuba's emitters are
one-sided (a surface emits on the side its normal faces), shadelab's two-sided. The two agree
where an emitter's back sees nothing that could send its light back, as the Cornell box's
light set into the ceiling; a quad hung just below a ceiling does not (its back lights the
ceiling, and 0.01 below a 2 x 2 ceiling that is 6% of the box's light).
"""

import math
import os
import time
from pathlib import Path

import numpy as np

VARIANT = "llvm_ad_rgb"
LIBLLVM = Path("/usr/lib/x86_64-linux-gnu/libLLVM-19.so")
RR_DEPTH = 5        # Mitsuba's default: Russian roulette from the fifth bounce on


def mitsuba(variant=VARIANT):
    """The ``mitsuba`` module with ``variant`` set (``DRJIT_LIBLLVM_PATH`` defaults to LIBLLVM)."""
    if LIBLLVM.exists():
        os.environ.setdefault("DRJIT_LIBLLVM_PATH", str(LIBLLVM))
    import mitsuba as mi

    if mi.variant() != variant:
        mi.set_variant(variant)
    return mi


def mitsuba_scene(scene, width=None, height=None, spp=None, seed=None, emitters=True, sampler="independent"):
    """A shadelab Scene as a Mitsuba 3 scene dict (for ``mi.load_dict``) of the same model.

    Packed for the path tracer (``shadelab.pack(scene, "pathtrace")``): exact spheres become
    ``sphere`` shapes, exact planes ``rectangle`` shapes (their corner and edges as to_world),
    the triangles one ``mesh`` per material with their vertex normals. Each used material is a
    two-sided ``diffuse`` BSDF of reflectance kd Od and, where ki > 0, an ``area`` emitter of
    radiance ki Od on the side the surface's normal faces (a plane's ``normal``, a sphere's
    outside, a triangle's counter-clockwise side). The camera is a ``perspective`` sensor of
    the same position, look-at point, up and vertical fov; the film ``width`` x ``height``
    (default: the scene's) with a box filter (shadelab jitters uniformly in the pixel); a
    ``sampler`` (Mitsuba's plugin name: ``independent``, or ``ldsampler``, its scrambled (0, 2)-
    sequence, the kind of numbers shadelab's path tracer draws) of ``spp`` (default: the
    scene's samples) seeded by ``seed``; the ``path`` integrator with max_depth = scene
    max_depth + 2. ``emitters=False`` leaves out every emitter and the lights (the geometry
    alone, for ``escaped``).
    """
    import shadelab
    from shadelab import packed as pk

    mi = mitsuba()
    settings = scene.render
    width, height = width or settings.width, height or settings.height
    packed = shadelab.pack(scene, "pathtrace")
    camera = packed.camera
    if camera.orthographic:
        raise ValueError("camera: only perspective cameras are mapped onto Mitsuba")
    table = packed.materials
    used = np.unique(np.concatenate([packed.material_ids, packed.sphere_material_ids, packed.plane_material_ids]))
    for m in used:
        for column, name in ((pk.KS, "ks"), (pk.KR, "kr"), (pk.KT, "kt")):
            if table[m, column] > 0:
                raise ValueError(f"material {_material_name(packed, m)}: {name} = {table[m, column]:g} has no "
                                 f"mapping onto Mitsuba's diffuse BSDF here (the anchor's scenes have {name} = 0)")
    result = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": settings.max_depth + 2, "rr_depth": RR_DEPTH},
        "sensor": {
            "type": "perspective",
            "fov": float(camera.fov),
            "fov_axis": "y",
            "to_world": mi.ScalarTransform4f().look_at(origin=camera.position.tolist(), target=camera.look_at.tolist(),
                                                       up=camera.up.tolist()),
            "sampler": {"type": sampler, "sample_count": spp or settings.samples, "seed": seed or 0},
            "film": {"type": "hdrfilm", "width": width, "height": height, "pixel_format": "rgb",
                     "rfilter": {"type": "box"}, "sample_border": False},
        },
    }
    if emitters:
        result.update(_lights(packed))

    def appearance(m):
        """The BSDF and emitter entries of material row m."""
        entries = {"bsdf": {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": _rgb(
            table[m, pk.KD] * table[m, pk.OD:pk.OD + 3])}}}
        if emitters and table[m, pk.KI] > 0:
            entries["emitter"] = {"type": "area", "radiance": _rgb(table[m, pk.KI] * table[m, pk.OD:pk.OD + 3])}
        return entries

    for i, (sphere, m) in enumerate(zip(packed.spheres, packed.sphere_material_ids)):
        result[f"sphere_{i}"] = {"type": "sphere", "center": sphere[pk.CENTER:pk.CENTER + 3].tolist(),
                                 "radius": float(sphere[pk.RADIUS]), **appearance(m)}
    for i, (plane, m) in enumerate(zip(packed.planes, packed.plane_material_ids)):
        corner, normal = plane[pk.CORNER:pk.CORNER + 3], plane[pk.NORMAL:pk.NORMAL + 3]
        # the dual axes: [f1; f2; N] e1 = (1, 0, 0) and [f1; f2; N] e2 = (0, 1, 0)
        edges = np.linalg.inv(np.array([plane[pk.AXIS_A:pk.AXIS_A + 3], plane[pk.AXIS_B:pk.AXIS_B + 3], normal]))
        e1, e2 = edges[:, 0], edges[:, 1]
        # Mitsuba's rectangle is [-1, 1]^2 in z = 0 facing +z; its normal is e1 x e2 = N
        to_world = np.eye(4)
        to_world[:3, 0], to_world[:3, 1], to_world[:3, 2] = e1 / 2, e2 / 2, normal
        to_world[:3, 3] = corner + (e1 + e2) / 2
        result[f"rectangle_{i}"] = {"type": "rectangle", "to_world": mi.ScalarTransform4f(to_world.tolist()),
                                    **appearance(m)}
    for m in np.unique(packed.material_ids):
        faces = np.flatnonzero(packed.material_ids == m)
        result[f"mesh_{m}"] = _mesh(mi, f"mesh_{m}", packed.triangles[faces], packed.vertex_normals[faces],
                                    appearance(m))
    return result


def escaped(scene, width=None, height=None, spp=None, seed=None):
    """(H, W) float32: the fraction of each pixel's primary rays that hit nothing (Mitsuba, the
    scene's geometry under a constant environment of radiance 1, emission seen directly only)."""
    mi = mitsuba()
    description = mitsuba_scene(scene, width, height, spp, seed, emitters=False)
    description["integrator"] = {"type": "path", "max_depth": 1}
    description["environment"] = {"type": "constant", "radiance": _rgb(np.ones(3))}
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


def _lights(packed):
    """The scene's lights and Ia as Mitsuba emitters: {name: emitter dict}."""
    import shadelab

    emitters = {}
    for j, light in enumerate(packed.sources):
        if type(light) is shadelab.PointLight:
            if not np.array_equal(light.attenuation, [0, 0, 1]):
                raise ValueError(f"lights[{j}]: only attenuation = [0, 0, 1] (fatt = 1/d^2) is a physical point "
                                 f"light, got {light.attenuation.tolist()}")
            emitters[f"light_{j}"] = {"type": "point", "position": light.position.tolist(),
                                      "intensity": _rgb(math.pi * light.intensity)}
        elif type(light) is shadelab.DirectionalLight:
            emitters[f"light_{j}"] = {"type": "directional", "direction": light.direction.tolist(),
                                      "irradiance": _rgb(math.pi * light.intensity)}
        else:
            raise ValueError(f"lights[{j}]: only point and directional lights are mapped onto Mitsuba here, "
                             f"got {type(light).__name__}")
    if np.any(packed.ambient > 0):
        emitters["environment"] = {"type": "constant", "radiance": _rgb(packed.ambient)}
    return emitters


def _mesh(mi, name, triangles, normals, appearance):
    """A Mitsuba Mesh of (T, 3, 3) corners with their (T, 3, 3) vertex normals, three vertices
    per triangle, and the BSDF (and emitter) of ``appearance``."""
    props = mi.Properties()
    for key, value in appearance.items():
        props[key] = mi.load_dict(value)
    mesh = mi.Mesh(name, vertex_count=3 * len(triangles), face_count=len(triangles), props=props,
                   has_vertex_normals=True)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(triangles.astype(np.float32).ravel())
    params["vertex_normals"] = mi.Float(normals.astype(np.float32).ravel())
    params["faces"] = mi.UInt32(np.arange(3 * len(triangles), dtype=np.uint32))
    params.update()
    return mesh


def _rgb(c):
    return {"type": "rgb", "value": [float(x) for x in c]}


def _material_name(packed, m):
    names = [name for name, row in packed.material_rows.items() if row == m]
    return f'"{names[0]}"' if names else f"row {m}"
