"""Material: the surface coefficients of the lecture's lighting model, and their packed table.

Packed, a material is one row of ``MATERIAL_COLUMNS`` floats; the named column indices below are
what the compiled shading code reads.
"""

from dataclasses import dataclass, field

import numpy as np

from .errors import SceneError, choice, number, rgb

# Column layout of a packed material row.
OD, OS = 0, 3                      # Od (3), Os (3): diffuse and specular colour
KI, KA, KD, KS, N_EXP = 6, 7, 8, 9, 10
MODEL = 11                         # 0 = Phong (R.V)^n, 1 = Blinn-Phong (N.H)^n
KR, KT, IOR = 12, 13, 14           # mirror reflection, transmission, index of refraction
MATERIAL_COLUMNS = 15

SPECULAR_MODELS = ("phong", "blinn")


@dataclass(kw_only=True)
class Material:
    """Surface coefficients (lecture 9.2 and 9.3).

    ``color`` is Od and ``specular_color`` Os, each a scalar or [r, g, b] in [0, 1]; ``ki`` the
    intrinsic intensity, ``ka``, ``kd``, ``ks`` the ambient, diffuse and specular coefficients in
    [0, 1], ``n`` the specular exponent (n >= 0). ``specular = "blinn"`` uses (N.H)^n instead of
    the lecture's (R.V)^n. ``kr`` and ``kt`` weight mirror reflection and transmission (ray
    tracer); ``ior`` is the index of refraction.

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
    kr: float = 0.0
    kt: float = 0.0
    ior: float = 1.5

    def __post_init__(self):
        self.color = rgb(self.color, "color", 0.0, 1.0)
        self.specular_color = rgb(self.specular_color, "specular_color", 0.0, 1.0)
        self.ki = number(self.ki, "ki", 0.0, 1.0)
        for name in ("ka", "kd", "ks", "kr", "kt"):
            setattr(self, name, number(getattr(self, name), name, 0.0, 1.0))
        self.n = number(self.n, "n", 0.0)
        self.specular = choice(self.specular, "specular", SPECULAR_MODELS)
        self.ior = number(self.ior, "ior", 0.0, low_open=True)
        if self.kr + self.kt > 1.0:
            raise SceneError(f"kr + kt must be at most 1, got {self.kr:g} + {self.kt:g}", "kt")

    def packed(self):
        """(MATERIAL_COLUMNS,) float64: this material as one row of the material table."""
        row = np.zeros(MATERIAL_COLUMNS)
        row[OD:OD + 3], row[OS:OS + 3] = self.color, self.specular_color
        row[[KI, KA, KD, KS, N_EXP]] = self.ki, self.ka, self.kd, self.ks, self.n
        row[MODEL] = SPECULAR_MODELS.index(self.specular)
        row[[KR, KT, IOR]] = self.kr, self.kt, self.ior
        return row

    @classmethod
    def from_mtl(cls, ka_rgb, kd_rgb, ks_rgb, ns):
        """A Wavefront MTL material (illum 2): Ka, Kd, Ks map onto ka*Od, kd*Od, ks*Os, Ns onto n.

        kd is the largest channel of Kd and Od = Kd / kd; ks and Os likewise from Ks; ka is the
        largest channel of Ka, exact when Ka is a multiple of Kd (the usual case).
        """
        kd_rgb, ks_rgb = np.clip(kd_rgb, 0, 1), np.clip(ks_rgb, 0, 1)
        kd, ks = float(np.max(kd_rgb)), float(np.max(ks_rgb))
        return cls(
            color=kd_rgb / kd if kd > 0 else np.ones(3),
            specular_color=ks_rgb / ks if ks > 0 else np.ones(3),
            ka=float(np.clip(np.max(ka_rgb), 0, 1)), kd=kd, ks=ks, n=max(float(ns), 0.0),
        )
