"""Material: the surface coefficients of the lecture's lighting model.

``BOUNDS`` is the one statement of each coefficient's range: the checks below and the explorer's
sliders both read it.
"""

from dataclasses import dataclass, field

import numpy as np

from .fields import EXPONENT, RADIANCE, SceneError, choice, number, rgb

SPECULAR_MODELS = ("phong", "blinn")
NORMALIZATIONS = ("none", "energy")
# (low, high) of each number; None is unbounded above. ki is bounded as every radiance is.
BOUNDS = {"ki": (0.0, RADIANCE), "ka": (0.0, 1.0), "kd": (0.0, 1.0), "ks": (0.0, 1.0), "n": (0.0, EXPONENT),
          "kr": (0.0, 1.0), "kt": (0.0, 1.0), "ior": (0.0, None)}


@dataclass(kw_only=True)
class Material:
    """Surface coefficients (lecture 9.2 and 9.3).

    ``color`` is Od and ``specular_color`` Os, each a scalar or [r, g, b] in [0, 1]; ``ki`` the
    intrinsic intensity (from 0 to ``fields.RADIANCE``: the path tracer and radiosity take ki Od
    as the radiance a surface emits, and an emitter is usually far brighter than 1); ``ka``,
    ``kd``, ``ks`` the ambient, diffuse and specular coefficients in [0, 1], ``n`` the specular
    exponent (from 0 to ``fields.EXPONENT``). ``specular = "blinn"`` uses (N.H)^n instead of
    the lecture's (R.V)^n. ``normalization = "energy"`` scales kd by 1/pi and ks by (n + 2) / (2 pi)
    (Phong) or (n + 8) / (8 pi) (Blinn), so that the diffuse albedo is kd Od and Phong's specular
    albedo at normal incidence ks (see ``reflectance``); ``"none"`` is the lecture's model.
    ``kr`` and ``kt`` weight mirror reflection and transmission (ray tracer); ``ior`` is the
    index of refraction.

    Scene file::

        [materials.left]
        color = [1, 1, 1]
        ka = 0.4
        kd = 0.4
        ks = 0.8
        n = 20
    """

    color: np.ndarray = field(default_factory=lambda: np.ones(3))
    specular_color: np.ndarray = field(default_factory=lambda: np.ones(3))
    ki: float = 0.0
    ka: float = 0.2
    kd: float = 0.6
    ks: float = 0.2
    n: float = 20.0
    specular: str = "phong"
    normalization: str = "none"
    kr: float = 0.0
    kt: float = 0.0
    ior: float = 1.5

    def __post_init__(self):
        self.color = rgb(self.color, "color", 0.0, 1.0)
        self.specular_color = rgb(self.specular_color, "specular_color", 0.0, 1.0)
        for name, (low, high) in BOUNDS.items():
            setattr(self, name, number(getattr(self, name), name, low, high, low_open=name == "ior"))
        self.specular = choice(self.specular, "specular", SPECULAR_MODELS)
        self.normalization = choice(self.normalization, "normalization", NORMALIZATIONS)
        if self.kr + self.kt > 1.0:
            raise SceneError(f"kr + kt must be at most 1, got {self.kr:g} + {self.kt:g}", "kt")

    @classmethod
    def from_mtl(cls, ka_rgb, kd_rgb, ks_rgb, ns, illum=2, ke_rgb=(0, 0, 0), ni=1.5, dissolve=1.0,
                 name="an MTL material"):
        """A Wavefront MTL material: Ka, Kd, Ks, Ke map onto ka Od, kd Od, ks Os, ki Od, Ns onto n.

        kd is the largest channel of Kd and Od = Kd / kd; ks and Os likewise from Ks; ka and ki
        are the largest channels of Ka and Ke, exact when those are multiples of Kd (else a
        one-line warning names the material). ``illum`` (the MTL illumination model):

        - 0 colour only: I = Kd, as ki = 1 with ka = kd = ks = 0;
        - 1 ambient and diffuse, no highlight (ks = 0); 2 and 10 Blinn's highlight (N.H)^Ns;
        - 3, 5 and 8 (reflection) also kr = the largest channel of Ks (Fresnel is not modelled);
        - 4, 6, 7 and 9 (glass, refraction) also kt = 1 - d (dissolve, at most 1 - kr), ior = Ni.
        """
        import warnings

        kd_rgb, ks_rgb = np.clip(kd_rgb, 0, 1), np.clip(ks_rgb, 0, 1)
        kd, ks = float(np.max(kd_rgb)), float(np.max(ks_rgb))
        color = kd_rgb / kd if kd > 0 else np.ones(3)
        ka = float(np.clip(np.max(ka_rgb), 0, 1))
        ki = float(np.clip(np.max(ke_rgb), 0, RADIANCE))
        for key, value, k in (("Ka", ka_rgb, ka), ("Ke", ke_rgb, ki)):
            if not np.allclose(k * color, value, atol=1e-6):
                warnings.warn(f"{name}: {key} {_text(value)} is not a multiple of Kd {_text(kd_rgb)}; "
                              f"taken as {k:g} times Od = Kd / {kd:g} = {_text(k * color)}", stacklevel=2)
        illum = int(illum)
        kr = ks if illum in (3, 4, 5, 6, 7, 8, 9) else 0.0
        kt = min(max(1.0 - float(dissolve), 0.0), 1.0 - kr) if illum in (4, 6, 7, 9) else 0.0
        if illum == 0:
            ki, ka, kd, ks = 1.0, 0.0, 0.0, 0.0
        return cls(color=color, specular_color=ks_rgb / ks if ks > 0 else np.ones(3), ki=ki, ka=ka, kd=kd,
                   ks=ks if illum >= 2 else 0.0, n=max(float(ns), 0.0), specular="blinn", kr=kr, kt=kt,
                   ior=float(ni) if float(ni) > 0 else 1.5)


def _text(rgb_value):
    return "[" + ", ".join(f"{float(c):g}" for c in np.ravel(rgb_value)) + "]"
