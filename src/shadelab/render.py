"""``render``: a Scene in, a float image (and, on request, each term of the model) out."""

import numpy as np

from .image import Image
from .raster import SHADERS, rasterize
from .shading import AMBIENT, INTRINSIC, diffuse_slot
from .surface import surface_arrays

FACTOR_NAMES = ("n_dot_l", "r_dot_v", "fatt", "spot")


def render(scene, *, aovs=False, shading=None, width=None, height=None, packed=None):
    """Render ``scene``; returns an ``Image`` (H, W, 3) float32, linear and unclamped.

    With ``aovs=True`` returns ``(image, aovs)``, aovs a dict of (H, W, 3) or (H, W) float32
    arrays: ``intrinsic``, ``ambient``, ``diffuse``, ``specular`` (summed over lights) and
    ``diffuse_j``, ``specular_j`` for light j; per light the factors ``n_dot_l_j``,
    ``r_dot_v_j``, ``fatt_j``, ``spot_j``; ``normal`` (unit, world space), ``depth`` (eye-space
    distance along the view axis, inf where nothing is hit), ``coverage`` (1 where a surface
    is) and ``clipped`` (1 where some channel of the image exceeds 1). Their sum
    intrinsic + ambient + diffuse + specular is the image wherever a surface is.
    ``shading``, ``width`` and ``height`` override the scene's render settings; ``packed``
    reuses the arrays of an earlier ``scene.pack()``.
    """
    settings = scene.render
    mode = shading or settings.shading
    width, height = width or settings.width, height or settings.height
    packed = packed if packed is not None else scene.pack()
    buffer = rasterize(packed, scene.camera, width, height)
    terms, factors = SHADERS[mode](buffer, packed, scene.camera, settings.background, split=aovs, factors=aovs)
    if aovs:
        image = Image(terms.sum(axis=1).reshape(height, width, 3), settings.gamma)
        image[buffer.ids < 0] = settings.background
    else:
        image = Image(terms.reshape(height, width, 3), settings.gamma)
    if not aovs:
        return image
    return image, _aovs(image, terms, factors, buffer, packed, scene, mode, (height, width))


def _aovs(image, terms, factors, buffer, packed, scene, mode, shape):
    covered = buffer.ids >= 0
    grid = terms.reshape(shape + terms.shape[1:])
    out = {"intrinsic": grid[:, :, INTRINSIC], "ambient": grid[:, :, AMBIENT]}
    lights = range(packed.n_lights)
    out["diffuse"] = sum((grid[:, :, diffuse_slot(j)] for j in lights), np.zeros(shape + (3,)))
    out["specular"] = sum((grid[:, :, diffuse_slot(j) + 1] for j in lights), np.zeros(shape + (3,)))
    for j in lights:
        out[f"diffuse_{j}"] = grid[:, :, diffuse_slot(j)]
        out[f"specular_{j}"] = grid[:, :, diffuse_slot(j) + 1]
        for f, name in enumerate(FACTOR_NAMES):
            out[f"{name}_{j}"] = factors[:, j, f].reshape(shape)
    ids = buffer.ids.ravel()
    points, normals, _ = surface_arrays(ids, buffer.b1.ravel(), buffer.b2.ravel(), packed, scene.camera,
                                        smooth=mode != "flat")
    out["normal"] = normals.reshape(shape + (3,))
    depth = (points - scene.camera.position) @ scene.camera.basis()[2]
    out["depth"] = np.where(covered, depth.reshape(shape), np.inf)
    out["coverage"] = covered.astype(np.float32)
    out["clipped"] = np.any(np.asarray(image) > 1.0, axis=2).astype(np.float32)
    return {name: np.asarray(value, dtype=np.float32) for name, value in out.items()}
