"""The Reflectance panel's numbers: ``shadelab.reflectance`` for one material of the scene.

The plane of incidence holds N and L at theta_L from N (azimuth phi_L about N); the view angle
theta_V runs from -90 to 90 degrees in it, positive on the light's side, so the mirror
direction R is at -theta_L. Given the probed point's N, L and V (world directions), theta_L is
the angle N to L and V is marked at its angle in the plane, out of it by ``out`` degrees; its
value is the model's at V itself. Values are I / IL, channels averaged.
"""

import math

import numpy as np

from .. import reflectance as rf
from ..plot import COLOURS
from ..scene.fields import SceneError
from .protocol import choice

POLAR_COUNT = 181            # view angles of the polar plot, -90 to 90 degrees
ALBEDO_ANGLES = np.radians(np.linspace(0.0, 88.0, 45))     # theta_i of the albedo curve
ALBEDO_NODES = 48            # the hemisphere's quadrature (``reflectance.hemisphere``)
_albedos = {}                # (model, the material's fields) -> its albedo reply, the panel's last few
ALBEDOS_KEPT = 64


def own_model(material):
    """The name in ``reflectance.MODELS`` of the model the material's own fields choose."""
    return material.specular + ("_energy" if material.normalization == "energy" else "")


def _vector(value, field):
    if (not isinstance(value, list) or len(value) != 3 or
            not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise SceneError(f"expected 3 numbers, got {value!r}"[:80], field)
    vector = np.array(value, dtype=np.float64)
    with np.errstate(over="ignore"):
        length = np.linalg.norm(vector)
    if not 0 < length < math.inf:
        raise SceneError(f"expected a direction, got a vector of length {length:g}", field)
    return vector / length


def _angle(value, field, low, high):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        raise SceneError(f"expected a number of degrees from {low:g} to {high:g}, got {value!r}", field)
    return math.radians(value)


def _grey(values):
    return np.asarray(values).mean(axis=1)


def albedo_of(material, model):
    """{diffuse, specular}: the albedo's parts (channels averaged) at ALBEDO_ANGLES, kept."""
    key = (model, repr(material))
    if key not in _albedos:
        if len(_albedos) >= ALBEDOS_KEPT:
            _albedos.pop(next(iter(_albedos)))
        a = rf.albedo(material, ALBEDO_ANGLES, model, ALBEDO_NODES)
        _albedos[key] = {"diffuse": _grey(a.diffuse), "specular": _grey(a.specular)}
    return _albedos[key]


def reflection_reply(scene, message):
    """The panel's reply (JSON-ready values) to a ``reflectance`` message: ``material`` (a name
    of the scene's materials, default the first), ``models`` (of ``reflectance.MODELS``, default
    all), and either ``N``, ``L``, ``V`` (the probed point's) or ``theta_l`` and
    ``phi_l`` (degrees). Returns material, model (its own), models, theta_l, phi_l, theta_v
    (degrees), colours {model: "#rrggbb", the figures' own}, polar {model: I / IL}, albedo {theta_i (degrees), model: {diffuse, specular}},
    and with V, view {theta, out (degrees), value {model: I / IL at V}}."""
    names = list(scene.materials)
    name = message.get("material")
    if name is None:
        if not names:
            raise SceneError("the scene names no material", "material")
        name = names[0]
    material = scene.materials.get(name) if isinstance(name, str) else None
    if material is None:
        raise SceneError(f"expected one of {', '.join(names) or '(none)'}, got {name!r}"[:120], "material")
    models = message.get("models") or list(rf.MODELS)
    if not isinstance(models, list):
        raise SceneError(f"expected a list of models, got {models!r}"[:80], "models")
    for model in models:
        choice(model, "models", rf.MODELS)
    view = None
    if message.get("N") is not None:
        N, L, V = (_vector(message.get(key), key) for key in ("N", "L", "V"))
        theta_l = math.acos(float(np.clip(N @ L, -1.0, 1.0)))
        # the plane's axes: z along N, x towards L (any direction across N when L is along it)
        across = L - (N @ L) * N
        if np.linalg.norm(across) < 1e-9:
            across = np.cross(N, [1.0, 0.0, 0.0] if abs(N[0]) < 0.9 else [0.0, 1.0, 0.0])
        x = across / np.linalg.norm(across)
        y = np.cross(N, x)
        local = np.array([V @ x, V @ y, V @ N])
        view = {"theta": math.degrees(math.atan2(local[0], local[2])),
                "out": math.degrees(math.asin(float(np.clip(local[1], -1.0, 1.0)))),
                "value": {model: float(_grey(rf.reflection(material, L, V, model, N=N).intensity)[0])
                          for model in models}}
        phi_l = 0.0
    else:
        theta_l = _angle(message.get("theta_l", 45.0), "theta_l", 0.0, 90.0)
        phi_l = _angle(message.get("phi_l", 0.0), "phi_l", -180.0, 180.0)
    polar = {}
    for model in models:
        theta_v, r = rf.polar(material, theta_l, model, POLAR_COUNT, phi_l)
        polar[model] = _grey(r.intensity)
    colours = {model: "#%02x%02x%02x" % COLOURS[rf.MODELS.index(model) % len(COLOURS)] for model in models}
    reply = {"material": name, "materials": names, "model": own_model(material), "models": models, "colours": colours,
             "theta_l": math.degrees(theta_l), "phi_l": math.degrees(phi_l), "theta_v": np.degrees(theta_v),
             "polar": polar, "albedo": {"theta_i": np.degrees(ALBEDO_ANGLES),
                                        **{model: albedo_of(material, model) for model in models}}}
    if view is not None:
        reply["view"] = view
    return reply
