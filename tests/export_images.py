"""What the export tests that render another tool's image share: shadelab's own image in 8-bit
levels, the pixels where two rasterizers must agree, and the comparison within one level."""

import math

import numpy as np

import shadelab
from shadelab.model import surface_arrays
from shadelab.packed import pack
from shadelab.raster import rasterize


def shadelab_image(scene):
    return 255 * np.clip(np.asarray(shadelab.render(scene, progress=False), dtype=np.float64), 0, 1)


CONE_MARGIN = 1e-5      # |cos - cos cutoff| within which a single-precision vertex may see the other side


def interior(scene):
    """(H, W) bool: the pixels where both rasterizers must agree: their 3 x 3 neighbourhood in
    shadelab's visibility buffer shows one material (or only background; flat shading: one
    triangle) and, per fragment, one side of every spot's cone edge, so that no edge of a
    triangle or of a cone moves a boundary; and no vertex or centroid where Gouraud or flat
    shading evaluates the model lies within CONE_MARGIN of a cone's edge."""
    packed = pack(scene, "raster")
    buffer = rasterize(packed, scene.render.width, scene.render.height)
    ids, hit, shading = buffer.ids, buffer.ids >= 0, scene.render.shading
    label = ids.astype(np.int64) if shading == "flat" else np.where(hit, packed.material_ids[np.maximum(ids, 0)], -1)
    if shading == "phong":
        points = surface_arrays(ids[hit], buffer.b1[hit], buffer.b2[hit], packed)[0][:, None]
    else:       # flat: the centroid; gouraud: the three corners
        corners = packed.triangles[ids[hit]]
        points = corners.mean(axis=1, keepdims=True) if shading == "flat" else corners
    near_edge = np.zeros(label.shape, bool)
    spots = [light for light in scene.lights if isinstance(light, shadelab.SpotLight)]
    for k, light in enumerate(spots):
        towards = points - light.position
        cosine = towards @ (light.direction / np.linalg.norm(light.direction)) / np.linalg.norm(towards, axis=-1)
        beyond = cosine - math.cos(math.radians(light.cutoff))
        near_edge[hit] |= np.any(np.abs(beyond) < CONE_MARGIN, axis=1)
        if shading == "phong":
            label[hit] += (beyond[:, 0] >= 0) << (40 + k)
    same = ~near_edge
    padded = np.pad(label, 1, mode="edge")
    for dr in (0, 1, 2):
        for dc in (0, 1, 2):
            same &= padded[dr:dr + label.shape[0], dc:dc + label.shape[1]] == label
    return same


def within_a_level(theirs, ours, inside, subpixel_bits):
    """The largest difference inside, in 8-bit levels, beyond one level and what the samples'
    shift explains: a rasterizer of ``subpixel_bits`` (GL_SUBPIXEL_BITS) snaps each vertex to
    within 2^-(bits + 1) of a pixel in x and in y, so by at most 2^-bits of the image's largest
    step to a 4-neighbour there."""
    padded = np.pad(ours, ((1, 1), (1, 1), (0, 0)), mode="edge")
    slope = np.max([np.abs(padded[1 + dr:1 + dr + ours.shape[0], 1 + dc:1 + dc + ours.shape[1]] - ours)
                    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1))], axis=0)
    excess = np.abs(theirs - ours) - 1.0 - 2.0 ** -subpixel_bits * slope
    return float(np.max(excess.max(axis=-1)[inside], initial=-1.0))


def assert_within_a_level(theirs, scene, subpixel_bits):
    """Another renderer's image of ``scene`` agrees with shadelab's inside (``interior``): within
    one level but for the sample shift (``within_a_level``), and within one level at 99 % of them."""
    ours, inside = shadelab_image(scene), interior(scene)
    assert inside.mean() > 0.6
    assert within_a_level(theirs, ours, inside, subpixel_bits) <= 0
    assert np.mean(np.abs(theirs - ours).max(axis=-1)[inside] <= 1) > 0.99


def reference_scene(material, light, shading="phong", subdivisions=5):
    """The reference sphere (radius 1 about look_at), finely tessellated, alone under ``light``, Ia 0.2."""
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=128, height=128, shading=shading),
        camera=shadelab.Camera(position=[0, 0, 6], look_at=[0, 0, 0], fov=25), ambient=0.2, lights=[light],
        materials={"m": material}, objects=[shadelab.Sphere(center=[0, 0, 0], radius=1.0, subdivisions=subdivisions,
                                                            material="m")])
