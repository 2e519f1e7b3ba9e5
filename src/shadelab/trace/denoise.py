"""Denoising a path-traced image with Intel Open Image Denoise (the ``pyoidn`` package, the
``denoise`` extra), guided by the albedo (kd Od) and normal AOVs of its primary hits."""

import numpy as np

from ..scene.fields import SceneError


def denoise(color, albedo, normal):
    """color, albedo, normal (H, W, 3) float -> the denoised color (H, W, 3) float32, linear
    and unclamped (OIDN's HDR mode)."""
    pyoidn = denoiser()
    return pyoidn.denoise(_float32(color), albedo=_float32(np.clip(albedo, 0, 1)), normal=_float32(normal), hdr=True)


def denoiser():
    """The ``pyoidn`` module, or the SceneError saying what to install (a command asks before
    it renders)."""
    try:
        import pyoidn
    except ImportError:
        raise SceneError('denoising needs Intel Open Image Denoise: pip install "shadelab[denoise]"',
                         "denoise") from None
    return pyoidn


def _float32(image):
    return np.ascontiguousarray(image, dtype=np.float32)
