"""Material: the surface coefficients of the lecture's lighting model.

``BOUNDS`` is the one statement of each coefficient's range: the checks below and the explorer's
sliders both read it.
"""

from dataclasses import dataclass, field

import numpy as np

from .fields import EXPONENT, RADIANCE, SceneError, choice, number, rgb

SPECULAR_MODELS = ("phong", "blinn")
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
        for name, (low, high) in BOUNDS.items():
            setattr(self, name, number(getattr(self, name), name, low, high, low_open=name == "ior"))
        self.specular = choice(self.specular, "specular", SPECULAR_MODELS)
        if self.kr + self.kt > 1.0:
            raise SceneError(f"kr + kt must be at most 1, got {self.kr:g} + {self.kt:g}", "kt")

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
