"""The reflection as a function of directions: a material's light sent back, per unit IL.

For unit directions L (towards the light) and V (towards the eye) at a surface of normal N,
a model gives the reflected intensity per unit IL, split into its diffuse and specular parts,

    I / IL = diffuse + specular        (the lecture: kd Od max(N.L, 0) + ks Os max(R.V, 0)^n, 0 where N.L <= 0)

and the BRDF f = I / (IL cos(theta_i)), cos(theta_i) = N.L (0 where N.L <= 0). The albedo
(directional-hemispherical reflectance) is rho(theta_i) = integral over the hemisphere of
f cos(theta_o) dw_o, the fraction of the light arriving from L that leaves in any direction.

Models (``MODELS``):

- ``phong``, ``blinn``: the lecture's model (9.2) with (R.V)^n or (N.H)^n, evaluated by
  ``model.shade``; ``phong_energy``, ``blinn_energy`` the same with the material's
  ``normalization = "energy"`` (kd / pi; ks (n + 2) / (2 pi), Phong, or (n + 8) / (8 pi), Blinn).
- ``opengl_local``, ``opengl_infinite``: OpenGL 1.x fixed-function lighting (the OpenGL 1.5
  specification, section 2.14.1): diffuse (n . VP) dcm dcli, specular f (n . h)^srm scm scli
  with f = 1 where n . VP > 0 and h = VP + VPe normalized, VPe the direction to the eye with
  GL_LIGHT_MODEL_LOCAL_VIEWER true, else (0, 0, 1) (``axis`` here); GL_SHININESS srm must lie
  in [0, 128], so n is capped at 128. That is ``blinn`` with n capped and, for the infinite
  viewer, V replaced by the axis: it is evaluated by ``model.shade`` too, with dcm = kd Od and
  scm = ks Os.
- ``threejs``: three.js ``MeshPhongMaterial`` (``bsdfs.glsl.js`` and
  ``lights_phong_pars_fragment.glsl.js``, r155 and later), ``threejs_phong``.
"""

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from . import packed as pk
from .model import diffuse_slot, shade
from .scene.lights import PointLight

MODELS = ("phong", "blinn", "phong_energy", "blinn_energy", "opengl_local", "opengl_infinite", "threejs")
GL_MAX_SHININESS = 128.0          # OpenGL 1.x: GL_SHININESS in [0, 128]
Z = np.array([0.0, 0.0, 1.0])
_UNIT_LIGHT = pk.light_rows(PointLight(position=[0, 0, 0], intensity=1.0))   # at the origin, fatt = 1 at d = 1


class Reflection(NamedTuple):
    """diffuse, specular : (P, 3) the reflected intensity per unit IL; cos_i : (P,) max(N.L, 0)."""

    diffuse: np.ndarray
    specular: np.ndarray
    cos_i: np.ndarray

    @property
    def intensity(self):
        """(P, 3): I / IL, the diffuse and specular parts summed."""
        return self.diffuse + self.specular

    @property
    def brdf(self):
        """(P, 3): f = I / (IL cos(theta_i)), 0 where cos(theta_i) = 0."""
        cos = self.cos_i[:, None]
        return np.divide(self.intensity, cos, out=np.zeros_like(self.diffuse), where=cos > 0)


def _directions(A, count=None):
    A = np.asarray(A, dtype=np.float64)
    A = A / np.linalg.norm(A, axis=-1, keepdims=True)
    return np.array(np.broadcast_to(A, (count if count is not None else len(A.reshape(-1, 3)), 3)))


def reflection(material, L, V, model="phong", N=Z, axis=Z):
    """What ``material`` reflects from unit directions L to V at a surface of normal N.

    material : scene Material (its ka and ki are left out: light from L only). L, V : (P, 3)
    or (3,), broadcast together; N : (3,) or (P, 3); axis : (3,) the eye's direction for
    ``opengl_infinite``. model : one of ``MODELS``. Returns a Reflection, per unit IL.
    """
    if model not in MODELS:
        raise ValueError(f"model: expected one of {', '.join(MODELS)}, got {model!r}")
    L, V = np.broadcast_arrays(np.asarray(L, dtype=np.float64), np.asarray(V, dtype=np.float64))
    count = len(L.reshape(-1, 3))
    L, V, N = _directions(L, count), _directions(V, count), _directions(N, count)
    cos_i = np.maximum(np.einsum("ij,ij->i", N, L), 0.0)
    if model == "threejs":
        return threejs_phong(material, L, V, N, cos_i)
    specular = "phong" if model.startswith("phong") else "blinn"
    normalization = "energy" if model.endswith("_energy") else "none"
    n = min(material.n, GL_MAX_SHININESS) if model.startswith("opengl") else material.n
    if model == "opengl_infinite":
        V = _directions(axis, count)
    lecture = dataclasses.replace(material, ki=0.0, ka=0.0, n=n, specular=specular, normalization=normalization,
                                  kr=0.0, kt=0.0)
    # the unit light at the origin and the points at -L: the direction towards it is L, d = 1
    terms, _ = shade(-L, N, V, np.zeros(count, np.int64), pk.material_row(lecture)[None], np.zeros(3),
                     _UNIT_LIGHT, 1, split=True)
    slot = diffuse_slot(0)
    return Reflection(terms[:, slot], terms[:, slot + 1], cos_i)


def threejs_phong(material, L, V, N, cos_i):
    """three.js MeshPhongMaterial under a light of colour 1 (``RE_Direct_BlinnPhong``), with
    diffuseColor = kd Od, specular = ks Os, shininess = n, specularStrength = 1:

        diffuse  = (N.L) diffuseColor / pi                                   (BRDF_Lambert)
        specular = (N.L) F(V.H) G D(N.H),  G = 1/4,  D = (shininess / 2 + 1) / pi (N.H)^shininess
        F = specular + (1 - specular) 2^((-5.55473 (V.H) - 6.98316) (V.H))  (Schlick, Epic's fit)

    with H = (L + V) / |L + V| and each dot clamped to [0, 1] (N.L gates both terms).
    """
    diffuse_color = material.kd * material.color
    specular_color = material.ks * material.specular_color
    shininess = material.n
    H = L + V
    length = np.linalg.norm(H, axis=1, keepdims=True)
    H = np.divide(H, length, out=np.zeros_like(H), where=length > 0)
    dot_nh = np.clip(np.einsum("ij,ij->i", N, H), 0.0, 1.0)
    dot_vh = np.clip(np.einsum("ij,ij->i", V, H), 0.0, 1.0)
    fresnel = np.exp2((-5.55473 * dot_vh - 6.98316) * dot_vh)[:, None]
    F = specular_color * (1.0 - fresnel) + fresnel
    with np.errstate(divide="ignore", invalid="ignore"):
        lobe = np.where(dot_nh > 0, dot_nh ** shininess, 1.0 if shininess == 0 else 0.0)
    D = (shininess * 0.5 + 1.0) / math.pi * lobe
    return Reflection(cos_i[:, None] * diffuse_color / math.pi, cos_i[:, None] * F * (0.25 * D)[:, None], cos_i)


def in_plane(theta, phi=0.0):
    """(A, 3): unit directions at angles theta (radians, from N = +z, signed) in the plane of
    incidence of azimuth phi (the x-z plane for phi = 0)."""
    theta = np.atleast_1d(np.asarray(theta, dtype=np.float64))
    return np.stack([np.sin(theta) * math.cos(phi), np.sin(theta) * math.sin(phi), np.cos(theta)], axis=1)


def polar(material, theta_l, model="phong", count=361, phi_l=0.0):
    """The reflection in the plane of incidence: the light at theta_l (radians, from N = +z,
    azimuth phi_l), the eye at view angles theta_v from -pi/2 to pi/2 (``count``) in the same
    plane, theta_v > 0 on the light's side. Returns (theta_v (count,), Reflection)."""
    theta_v = np.linspace(-math.pi / 2, math.pi / 2, count)
    L = in_plane([theta_l], phi_l)[0]
    return theta_v, reflection(material, L, in_plane(theta_v, phi_l), model)


class Albedo(NamedTuple):
    """theta_i : (A,) radians; diffuse, specular : (A, 3) the albedo's parts (their sum the albedo)."""

    theta_i: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray


def hemisphere(nodes=96):
    """Quadrature over the hemisphere about +z: (directions (Q, 3), weights (Q,)) with
    sum of weights g(w) ~ integral of g(w) cos(theta) dw: Gauss-Legendre in mu = cos(theta) on
    [0, 1] (``nodes``; exact for polynomials in mu of degree below 2 nodes), the trapezoid
    rule over 2 nodes azimuths (spectral for periodic integrands)."""
    x, w = np.polynomial.legendre.leggauss(nodes)
    mu, w_mu = (x + 1) / 2, w / 2
    phi = np.arange(2 * nodes) * (math.pi / nodes)
    s = np.sqrt(1 - mu * mu)
    directions = np.stack(np.broadcast_arrays(s[:, None] * np.cos(phi), s[:, None] * np.sin(phi), mu[:, None]),
                          axis=-1).reshape(-1, 3)
    weights = (w_mu * mu)[:, None] * np.full(2 * nodes, math.pi / nodes)
    return directions, weights.reshape(-1)


def albedo(material, theta_i, model="phong", nodes=96):
    """The directional-hemispherical reflectance rho(theta_i) = integral of f cos(theta_o) dw_o
    for light arriving at each theta_i (radians, (A,)), by the quadrature of ``hemisphere``;
    split into its diffuse and specular parts. Lambert's diffuse albedo is pi kd Od for the
    lecture's kd, kd Od for the normalized kd / pi; the lecture's Phong specular albedo at
    normal incidence is ks Os 2 pi / (n + 2), the normalized one ks Os."""
    theta_i = np.atleast_1d(np.asarray(theta_i, dtype=np.float64))
    directions, weights = hemisphere(nodes)
    parts = np.zeros((2, len(theta_i), 3))
    for a, theta in enumerate(theta_i):
        r = reflection(material, in_plane([theta])[0], directions, model)
        cos = r.cos_i[0]
        if cos > 0:
            parts[0, a] = weights @ r.diffuse / cos
            parts[1, a] = weights @ r.specular / cos
    return Albedo(theta_i, parts[0], parts[1])


def furnace(material, model="phong", nodes=96, V=Z):
    """The white furnace: the intensity sent towards V (default N) by a surface lit by unit
    IL from every direction of the hemisphere, the integral over L of I(L, V) / IL dw_L,
    (diffuse (3,), specular (3,))."""
    directions, weights = hemisphere(nodes)
    mu = directions[:, 2]
    r = reflection(material, directions, V, model)
    return (weights / mu) @ r.diffuse, (weights / mu) @ r.specular


# --- pictures (no plotting library: ``plot`` draws with Pillow) -------------------------------

def _grey(values, channel=None):
    """(P, 3) -> (P,): the mean of the channels (a plot draws one curve per model), or one
    channel (0, 1, 2: red, green, blue)."""
    values = np.asarray(values)
    return values.mean(axis=1) if channel is None else values[:, channel]


LOG_DECADES = 3       # a log-scale polar plot shows the top three decades of I / IL


def polar_image(material, theta_l, models=("phong",), size=(480, 300), view=None, radius=None, title=None,
                channel=None, log=False):
    """A picture (H, W, 3) float of the reflected intensity per unit IL against the view angle
    in the plane of incidence, one curve per model (channels averaged, or ``channel`` alone),
    light at theta_l (radians), with N, the mirror direction R, L and, given, the view angle
    ``view`` marked. ``radius``: the value at the rim (default the largest); ``log``: the
    radius is log10(I / IL), the rim at that value and the centre LOG_DECADES decades below."""
    from .plot import COLOURS, INK, polar_plot

    curves = []
    for model, colour in zip(models, COLOURS):
        theta_v, r = polar(material, theta_l, model)
        curves.append((model, theta_v, _grey(r.intensity, channel), colour))
    top = radius or max(max(float(c[2].max()) for c in curves), 1e-6)
    rings = None
    if log:
        floor = top * 10.0 ** -LOG_DECADES
        curves = [(m, t, np.log10(np.maximum(r, floor) / floor), c) for m, t, r, c in curves]
        rings = [(k, f"{floor * 10.0 ** k:.2g}") for k in range(1, LOG_DECADES + 1)]
        top = LOG_DECADES
    marks = [(0.0, "N", INK), (-theta_l, "R", (90, 90, 90)), (theta_l, "L", (200, 150, 0))]
    if view is not None:
        marks.append((view, "V", (0, 120, 160)))
    text = title or (f"I / IL in the plane of incidence, theta_L = {math.degrees(theta_l):.0f} deg, "
                     f"n = {material.n:g}{', log scale' if log else ''}")
    return polar_plot(curves, top, size, text, marks, rings)


def albedo_image(material, models=("phong", "phong_energy"), size=(600, 320), count=90, title=None, channel=None):
    """A picture (H, W, 3) float of the albedo against theta_i (degrees), one curve per model's
    total and a dashed one for its specular part (channels averaged, or ``channel`` alone); the
    axis reaches 1.5 times the largest value below 60 degrees (the lecture's specular, having
    no N.L, grows as 1 / cos(theta_i) towards grazing light)."""
    from .plot import COLOURS, line_plot

    theta = np.radians(np.linspace(0, 89, count))
    curves, top = [], 0.0
    for model, colour in zip(models, COLOURS):
        a = albedo(material, theta, model)
        total = _grey(a.diffuse + a.specular, channel)
        curves.append((model, np.degrees(theta), total, colour))
        curves.append((f"{model} specular", np.degrees(theta), _grey(a.specular, channel), colour, True))
        top = max(top, 1.5 * float(total[theta <= math.radians(60)].max()))
    text = title or f"albedo against theta_i: kd = {material.kd:g}, ks = {material.ks:g}, n = {material.n:g}"
    return line_plot(curves, (0, 90), (0, top or 1.0), size, text, "theta_i (degrees)", "albedo",
                     legend_outside=True)


FURNACE_EXPONENTS = (0, 1, 2, 4, 8, 16, 32, 64, 128, 256)


def furnace_image(material, exponents=FURNACE_EXPONENTS, size=(480, 320), title=None):
    """The white furnace against n: the intensity sent along N under unit IL from the whole
    hemisphere (``furnace``), diffuse and specular summed (channels averaged), for the
    lecture's Phong and the energy-normalized one. A picture (H, W, 3) float, n on a
    log2(1 + n) axis."""
    from .plot import COLOURS, line_plot

    exponents = np.asarray(exponents, dtype=np.float64)
    x = np.log2(1 + exponents)
    curves = []
    for model, colour, label in zip(("phong", "phong_energy"), COLOURS,
                                    ('normalization = "none"', 'normalization = "energy"')):
        values = [float(np.mean(sum(furnace(dataclasses.replace(material, n=n), model)))) for n in exponents]
        curves.append((label, x, np.array(values), colour))
    top = max(float(c[2].max()) for c in curves) * 1.1
    text = title or f"white furnace: light returned along N, kd = {material.kd:g}, ks = {material.ks:g}"
    return line_plot(curves, (0, float(x[-1])), (0, top), size, text, "n", "returned",
                     x_ticks=[(v, f"{n:g}") for v, n in zip(x, exponents)])


def lobe_mesh(material, theta_l, model="phong", resolution=48, phi_l=0.0):
    """The lobe as a surface: over the hemisphere about N = +z, the point at distance I / IL
    (channels averaged) in each view direction w, the light at theta_l, phi_l (radians).
    Returns vertices (Q, 3) and faces (F, 3) of a (resolution x 4 resolution) grid in
    (theta, phi), counter-clockwise seen from outside, the pole one vertex."""
    theta = np.linspace(0, math.pi / 2, resolution + 1)[1:]
    phi = np.arange(4 * resolution) * (math.pi / (2 * resolution))
    s = np.sin(theta)[:, None]
    directions = np.stack(np.broadcast_arrays(s * np.cos(phi), s * np.sin(phi), np.cos(theta)[:, None]), axis=-1)
    directions = np.concatenate([[[0.0, 0.0, 1.0]], directions.reshape(-1, 3)])
    L = in_plane([theta_l], phi_l)[0]
    r = _grey(reflection(material, L, directions, model).intensity)
    ring = 4 * resolution
    index = 1 + np.arange(resolution * ring).reshape(resolution, ring)
    after = np.roll(index, -1, axis=1)
    cap = np.stack([np.zeros(ring, np.int64), index[0], after[0]], axis=1)
    lower = np.stack([index[:-1], index[1:], after[1:]], axis=-1).reshape(-1, 3)
    upper = np.stack([index[:-1], after[1:], after[:-1]], axis=-1).reshape(-1, 3)
    return directions * np.maximum(r, 1e-9)[:, None], np.concatenate([cap, lower, upper])


def lobe_image(material, theta_l, model="phong", size=(320, 240), azimuth=-60.0, elevation=25.0, resolution=48):
    """The 3D lobe rendered by shadelab's rasterizer (Phong shading, a white light at the
    camera): ``lobe_mesh`` seen from ``azimuth`` and ``elevation`` degrees about N, the light
    at theta_l in the x-z plane. Returns the Image (H, W, 3)."""
    from .rendering import render
    from .scene.camera import Camera
    from .scene.lights import DirectionalLight
    from .scene.material import Material
    from .scene.objects import MeshObject
    from .scene.scene import RenderSettings, Scene

    vertices, faces = lobe_mesh(material, theta_l, model, resolution)
    centre = (vertices.min(axis=0) + vertices.max(axis=0)) / 2
    extent = float(np.linalg.norm(vertices - centre, axis=1).max())
    a, e = math.radians(azimuth), math.radians(elevation)
    toward = np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    camera = Camera(position=centre + 3.0 * extent * toward, look_at=centre, up=[0, 0, 1], fov=40)
    lobe = MeshObject.from_arrays(vertices, faces, closed=False,
                                  material=Material(color=[0.85, 0.45, 0.3], ka=0.35, kd=0.65, ks=0.2, n=30))
    scene = Scene(render=RenderSettings(width=size[0], height=size[1], background=[0.98, 0.98, 0.97]),
                  camera=camera, ambient=1.0, lights=[DirectionalLight(direction=-toward, intensity=0.8)],
                  objects=[lobe])
    return render(scene, progress=False)
