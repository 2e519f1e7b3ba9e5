"""reflectance: closed-form albedos, the polar plot against the model, every model against its
formula written out here, and the energy normalization through the scene file and renderers."""

import math

import numpy as np
import pytest

import shadelab
from shadelab import packed as pk
from shadelab import reflectance as rf
from shadelab.model import shade
from shadelab.scene.material import Material

EXPONENTS = (1, 10, 100)


@pytest.mark.parametrize("n", EXPONENTS)
def test_normalized_phong_albedo_at_normal_incidence_is_ks(n):
    material = Material(kd=0, ks=0.7, n=n, specular_color=[1, 0.5, 0.25])
    a = rf.albedo(material, [0.0], "phong_energy")
    assert np.allclose(a.specular[0], 0.7 * np.array([1, 0.5, 0.25]), rtol=1e-12, atol=0)
    assert np.all(a.diffuse == 0)


@pytest.mark.parametrize("n", EXPONENTS)
def test_lecture_phong_albedo_at_normal_incidence_is_ks_2pi_over_n_plus_2(n):
    material = Material(kd=0, ks=0.7, n=n)
    a = rf.albedo(material, [0.0], "phong")
    assert np.allclose(a.specular[0], 0.7 * 2 * math.pi / (n + 2), rtol=1e-12, atol=0)


@pytest.mark.parametrize("theta", [0.0, 0.5, 1.2])
def test_lambert_albedo_is_kd_od_normalized_and_pi_kd_od_as_the_lecture_writes_it(theta):
    material = Material(kd=0.6, ks=0, color=[1, 0.8, 0.2])
    expected = 0.6 * np.array([1, 0.8, 0.2])
    assert np.allclose(rf.albedo(material, [theta], "phong_energy").diffuse[0], expected, rtol=1e-12, atol=0)
    assert np.allclose(rf.albedo(material, [theta], "phong").diffuse[0], math.pi * expected, rtol=1e-12, atol=0)


def test_lecture_albedo_falls_with_n_while_the_normalized_one_stays():
    lecture = [rf.albedo(Material(kd=0, ks=1, n=n), [0.0]).specular[0, 0] for n in EXPONENTS]
    normalized = [rf.albedo(Material(kd=0, ks=1, n=n), [0.0], "phong_energy").specular[0, 0] for n in EXPONENTS]
    assert lecture[0] > lecture[1] > lecture[2]
    assert np.allclose(normalized, 1.0, rtol=1e-12)


@pytest.mark.parametrize("specular", ["phong", "blinn"])
def test_polar_values_equal_model_shade_at_those_directions(specular):
    """The polar plot's light is a directional light here, the point at the origin."""
    material = Material(kd=0.4, ks=0.8, n=20, specular=specular, color=[1, 0.5, 0.2])
    theta_l = math.radians(35)
    theta_v, r = rf.polar(material, theta_l, specular, count=37)
    V = np.stack([np.sin(theta_v), np.zeros_like(theta_v), np.cos(theta_v)], axis=1)
    L = np.array([math.sin(theta_l), 0, math.cos(theta_l)])
    light = pk.light_rows(shadelab.DirectionalLight(direction=-L, intensity=1.0))
    count = len(V)
    row = pk.material_row(Material(kd=0.4, ks=0.8, n=20, specular=specular, color=[1, 0.5, 0.2], ka=0))[None]
    I, _ = shade(np.zeros((count, 3)), np.tile([0, 0, 1.0], (count, 1)), V, np.zeros(count, np.int64), row,
                 np.zeros(3), light, 1)
    assert np.allclose(r.intensity, I[:, 0], rtol=1e-12, atol=1e-15)
    assert np.allclose(r.brdf * math.cos(theta_l), r.intensity, rtol=1e-12)


def _formula(model, m, L, V, N):
    """Each model's value at one pair of directions, written out from its documentation."""
    n_dot_l = max(N @ L, 0.0)
    if n_dot_l == 0:
        return np.zeros(3)
    R = 2 * (N @ L) * N - L
    H = (L + V) / np.linalg.norm(L + V)
    kd, ks, n = m.kd, m.ks, m.n
    if model == "phong":
        return kd * m.color * n_dot_l + ks * m.specular_color * max(R @ V, 0) ** n
    if model == "blinn":
        return kd * m.color * n_dot_l + ks * m.specular_color * max(N @ H, 0) ** n
    if model == "phong_energy":
        return kd / math.pi * m.color * n_dot_l + ks * (n + 2) / (2 * math.pi) * m.specular_color * max(R @ V, 0) ** n
    if model == "blinn_energy":
        return kd / math.pi * m.color * n_dot_l + ks * (n + 8) / (8 * math.pi) * m.specular_color * max(N @ H, 0) ** n
    if model in ("opengl_local", "opengl_infinite"):
        h = L + (V if model == "opengl_local" else np.array([0, 0, 1.0]))
        h = h / np.linalg.norm(h)
        return kd * m.color * n_dot_l + ks * m.specular_color * max(N @ h, 0) ** min(n, 128)
    if model == "threejs":
        f0 = ks * m.specular_color
        v_dot_h = min(max(V @ H, 0), 1)
        fresnel = 2 ** ((-5.55473 * v_dot_h - 6.98316) * v_dot_h)
        F = f0 * (1 - fresnel) + fresnel
        D = (n / 2 + 1) / math.pi * min(max(N @ H, 0), 1) ** n
        return n_dot_l * (kd * m.color / math.pi + F * 0.25 * D)
    raise AssertionError(model)


@pytest.mark.parametrize("model", rf.MODELS)
@pytest.mark.parametrize("n", [5, 200])
def test_every_model_at_a_few_directions_is_its_formula(model, n):
    m = Material(kd=0.5, ks=0.6, n=n, color=[0.9, 0.6, 0.3], specular_color=[1, 0.9, 0.8])
    N = np.array([0, 0, 1.0])
    pairs = [((0.3, 0.1, 0.9), (-0.2, 0.0, 1.0)), ((0.8, 0.0, 0.3), (-0.7, 0.1, 0.4)),
             ((0.0, 0.0, 1.0), (0.1, -0.1, 1.0)), ((0.5, 0.5, 0.2), (0.3, -0.6, 0.7)), ((0.2, 0.0, -0.3), (0, 0, 1.0))]
    L = np.array([p[0] for p in pairs], dtype=float)
    V = np.array([p[1] for p in pairs], dtype=float)
    L /= np.linalg.norm(L, axis=1, keepdims=True)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    got = rf.reflection(m, L, V, model).intensity
    expected = np.array([_formula(model, m, l, v, N) for l, v in zip(L, V)])
    assert np.allclose(got, expected, rtol=1e-10, atol=1e-14)
    assert np.all(got[-1] == 0)          # the light below the surface: nothing


def test_unknown_model_is_one_line():
    with pytest.raises(ValueError) as error:
        rf.reflection(Material(), [0, 0, 1], [0, 0, 1], "cook")
    assert str(error.value) == ("model: expected one of phong, blinn, phong_energy, blinn_energy, opengl_local, "
                                "opengl_infinite, threejs, got 'cook'")


def test_furnace_of_the_normalized_lambert_is_kd_od_and_of_the_lecture_pi_times_that():
    material = Material(kd=0.5, ks=0, color=[1, 0.5, 0.25])
    assert np.allclose(rf.furnace(material, "phong_energy")[0], 0.5 * np.array([1, 0.5, 0.25]), rtol=1e-12)
    assert np.allclose(rf.furnace(material, "phong")[0], 0.5 * math.pi * np.array([1, 0.5, 0.25]), rtol=1e-12)


def test_furnace_of_the_lecture_phong_along_n_is_ks_2pi_over_n_plus_1():
    """Along V = N, R.V = N.L: the integral of cos^n over the hemisphere is 2 pi / (n + 1)."""
    for n in EXPONENTS:
        assert np.allclose(rf.furnace(Material(kd=0, ks=1, n=n))[1], 2 * math.pi / (n + 1), rtol=1e-12)


# --- the material field normalization, through the file, the packing and the model --------------

@pytest.mark.parametrize("value, message", [
    ('"physical"',
     'scene.toml: materials.m.normalization: expected one of "none" | "energy", got the string "physical"'),
    ("1", 'scene.toml: materials.m.normalization: expected one of "none" | "energy", got 1'),
    ("true", 'scene.toml: materials.m.normalization: expected one of "none" | "energy", got the boolean true'),
])
def test_bad_normalization_is_one_line_naming_the_file_and_field(value, message):
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.parse_scene(f"[materials.m]\nnormalization = {value}", source="scene.toml")
    assert str(error.value) == message


def test_bad_normalization_exits_2_from_the_command_line(tmp_path, capsys):
    from shadelab.cli import main

    scene = tmp_path / "bad.toml"
    scene.write_text('[materials.m]\nnormalization = "half"\n')
    status = main(["render", str(scene), "-o", str(tmp_path / "out.png"), "-q"])
    err = capsys.readouterr().err
    assert status == 2
    assert err == (f'shadelab: {scene}: materials.m.normalization: expected one of "none" | "energy", '
                   'got the string "half"\n')
    assert not (tmp_path / "out.png").exists()


def test_normalization_round_trips_through_the_scene_file_and_packs():
    scene = shadelab.parse_scene('[materials.m]\nnormalization = "energy"\n')
    assert scene.materials["m"].normalization == "energy"
    again = shadelab.parse_scene(shadelab.dump_scene(scene))
    assert again.materials["m"].normalization == "energy"
    assert pk.material_row(again.materials["m"])[pk.NORMALIZATION] == 1
    assert pk.material_row(Material())[pk.NORMALIZATION] == 0


PLANE_SCENE = """
ambient = 0.25
[render]
width = 16
height = 16
shading = "{shading}"
renderer = "{renderer}"
[camera]
position = [0, 0, 3]
look_at = [0, 0, 0]
fov = 20
[[lights]]
type = "directional"
direction = [-0.6, 0, -0.8]
intensity = 0.9
[materials.m]
ka = 0.3
kd = 0.7
ks = 0
normalization = "{normalization}"
[[objects]]
type = "plane"
point = [0, 0, 0]
normal = [0, 0, 1]
size = 10
material = "m"
"""


@pytest.mark.parametrize("renderer, shading", [("raster", "flat"), ("raster", "gouraud"), ("raster", "phong"),
                                                ("raytrace", "phong")])
@pytest.mark.parametrize("normalization, factor", [("none", 1.0), ("energy", 1 / math.pi)])
def test_a_plane_under_a_directional_light_is_ia_ka_plus_il_kd_cos_with_the_normalization(
        renderer, shading, normalization, factor):
    scene = shadelab.parse_scene(PLANE_SCENE.format(renderer=renderer, shading=shading, normalization=normalization))
    image = shadelab.render(scene, progress=False)
    expected = 0.25 * 0.3 + 0.9 * 0.7 * factor * 0.8
    assert np.allclose(image, expected, rtol=1e-6, atol=0)


# --- pictures --------------------------------------------------------------------------------------

@pytest.mark.parametrize("theta_l", [30, 45, 60])
def test_the_polar_picture_reaches_farthest_along_the_mirror_direction(theta_l):
    """n = 100 with no diffuse: the lobe's tip, the curve's pixel farthest from the centre, lies
    at the angle of R = -theta_L, and at the radius of the rim (its peak sets the scale)."""
    from shadelab.plot import COLOURS

    size = (480, 300)
    picture = rf.polar_image(Material(kd=0, ks=0.8, n=100), math.radians(theta_l), ("phong",), size)
    assert picture.shape == (300, 480, 3) and picture.min() >= 0 and picture.max() <= 1
    ys, xs = np.nonzero(np.abs(picture * 255 - COLOURS[0]).max(axis=2) < 40)
    keep = (ys > 60) | (xs > 60)                   # not the legend
    ys, xs = ys[keep], xs[keep]
    dx, dy = xs + 0.5 - size[0] / 2, size[1] - 26 - (ys + 0.5)
    tip = np.argmax(dx * dx + dy * dy)
    assert math.degrees(math.atan2(dx[tip], dy[tip])) == pytest.approx(-theta_l, abs=2)
    rim = min(size[0] / 2 - 20, size[1] - 60)
    assert math.hypot(dx[tip], dy[tip]) == pytest.approx(rim, abs=3)


def test_the_albedo_picture_shows_each_model_and_its_specular_part():
    from shadelab.plot import COLOURS

    picture = rf.albedo_image(Material(kd=0.4, ks=0.8, n=10), ("phong", "phong_energy", "threejs"))
    for colour in COLOURS[:3]:
        assert (np.abs(picture * 255 - colour).max(axis=2) < 20).sum() > 200


def test_the_lobe_mesh_lies_at_the_reflected_intensity_in_each_direction():
    m = Material(kd=0.4, ks=0.8, n=10)
    vertices, faces = rf.lobe_mesh(m, math.radians(40), "blinn", resolution=12)
    directions = vertices / np.linalg.norm(vertices, axis=1, keepdims=True)
    expected = rf.reflection(m, rf.in_plane([math.radians(40)])[0], directions, "blinn").intensity.mean(axis=1)
    assert np.allclose(np.linalg.norm(vertices, axis=1), expected, rtol=1e-12)
    assert len(vertices) == 1 + 12 * 48 and faces.min() == 0 and faces.max() == len(vertices) - 1
    # counter-clockwise seen from outside: each face's normal points away from the origin
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    assert np.all(np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) > 0)


def test_the_lobe_image_is_rendered_by_shadelab():
    image = rf.lobe_image(Material(kd=0.4, ks=0.8, n=10), math.radians(45), size=(64, 48), resolution=12)
    assert image.shape == (48, 64, 3)
    background = np.all(np.isclose(image, [0.98, 0.98, 0.97]), axis=-1)
    assert 0.05 < 1 - background.mean() < 0.9


def test_a_picture_of_one_channel_draws_that_channel_s_lobe():
    """Os = (1, 0, 0): the red channel's lobe fills the rim, the blue one's is the diffuse alone."""
    m = Material(kd=0.2, ks=0.8, n=50, color=[1, 1, 1], specular_color=[1, 0, 0])
    red = rf.polar_image(m, math.radians(30), channel=0, radius=1.0)
    blue = rf.polar_image(m, math.radians(30), channel=2, radius=1.0)
    from shadelab.plot import COLOURS

    def reach(picture):
        ys, xs = np.nonzero(np.abs(picture * 255 - COLOURS[0]).max(axis=2) < 40)
        keep = (ys > 60) | (xs > 60)
        return np.hypot(xs[keep] + 0.5 - 240, 300 - 26 - (ys[keep] + 0.5)).max()

    rim = min(480 / 2 - 20, 300 - 60)
    assert reach(red) == pytest.approx(rim * (0.8 + 0.2 * math.cos(math.radians(30))), abs=3)
    assert reach(blue) == pytest.approx(rim * 0.2 * math.cos(math.radians(30)), abs=3)


def test_the_log_scale_polar_picture_puts_the_diffuse_floor_at_its_decade():
    """kd = 0.4, ks = 0.8, n = 100, light at 30 degrees: the lobe's tip at the rim, and at 60
    degrees, where the highlight is gone, the diffuse 0.4 cos 30 at log10(its value / floor)
    / LOG_DECADES of the way out."""
    from shadelab.plot import COLOURS

    def reach(picture, angle=None):
        ys, xs = np.nonzero(np.abs(picture * 255 - COLOURS[0]).max(axis=2) < 40)
        keep = (ys > 60) | (xs > 60)
        dx, dy = xs[keep] + 0.5 - 240, 300 - 26 - (ys[keep] + 0.5)
        if angle is not None:
            near = np.abs(np.degrees(np.arctan2(dx, dy)) - angle) < 1.5
            dx, dy = dx[near], dy[near]
        return np.hypot(dx, dy).max()

    rim = min(480 / 2 - 20, 300 - 60)
    theta = math.radians(30)
    m = Material(kd=0.4, ks=0.8, n=100)
    picture = rf.polar_image(m, theta, log=True)
    top = 0.4 * math.cos(theta) + 0.8
    assert reach(picture) == pytest.approx(rim, abs=3)
    floor = top * 10.0 ** -rf.LOG_DECADES
    expected = math.log10(0.4 * math.cos(theta) / floor) / rf.LOG_DECADES * rim
    assert reach(picture, angle=60) == pytest.approx(expected, abs=3)
