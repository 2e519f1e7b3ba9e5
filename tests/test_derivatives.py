"""The forward derivatives dI/dp that the model computes with I, against central finite
differences of the same renders, in the three shading modes; the AOVs and their refusals."""

import numpy as np
import pytest

import shadelab
from shadelab import packed as pk
from shadelab.cli import main
from shadelab.model import DERIV_NAMES, deriv_names, deriv_slot
from shadelab.raster import SHADERS
from shadelab.rendering import visibility

SCENE = """
ambient = [0.3, 0.25, 0.2]
[render]
width = 48
height = 32
[camera]
position = [0, 0.6, 6]
look_at = [0, 0, 0]
fov = 28
[[lights]]
type = "point"
position = [2, 2, 3]
intensity = [0.9, 0.8, 0.7]
attenuation = [1, 0.05, 0.02]
[[lights]]
type = "spot"
position = [-2, 3, 2]
direction = [0.5, -0.8, -0.4]
cutoff = 40
exponent = 3
intensity = 0.6
attenuation = [1, 0.1, 0]
[[lights]]
type = "sphere"
position = [0, 3, 1]
radius = 0.5
samples = 4
intensity = 0.5
attenuation = [1, 0, 0.03]
[materials.a]
color = [0.9, 0.5, 0.3]
specular_color = [1, 0.9, 0.8]
ki = 0.05
ka = 0.3
kd = 0.5
ks = 0.7
n = 20
[materials.b]
color = [0.3, 0.6, 0.9]
ka = 0.2
kd = 0.6
ks = 0.5
n = 7.5
specular = "blinn"
normalization = "energy"
[materials.c]
color = [0.8, 0.8, 0.8]
ka = 0.4
kd = 0.4
ks = 0.3
n = 40
normalization = "energy"
[[objects]]
type = "sphere"
center = [-1.1, 0, 0]
radius = 0.8
material = "a"
subdivisions = 3
[[objects]]
type = "sphere"
center = [1.1, 0, 0]
radius = 0.8
material = "b"
subdivisions = 3
[[objects]]
type = "plane"
point = [0, -0.8, 0]
normal = [0, 1, 0]
size = 6
material = "c"
"""


@pytest.fixture(scope="module")
def setup():
    scene = shadelab.parse_scene(SCENE)
    packed = shadelab.pack(scene, "raster")
    return scene, packed, visibility(packed, scene.render.width, scene.render.height)


def _image(packed, buffer, mode):
    """The image in float64: the terms summed."""
    terms, _ = SHADERS[mode](buffer, packed, np.zeros(3), split=True)
    return terms.sum(axis=1)


def _nudged(packed, name, h):
    """``packed`` with parameter ``name`` (one of deriv_names) moved by h, in every material
    row (each pixel has one) or every channel (each channel's derivative is its own)."""
    materials, lights = packed.materials.copy(), packed.lights.copy()
    columns = {"ka": [pk.KA], "kd": [pk.KD], "ks": [pk.KS], "n": [pk.N_EXP], "Od": [0, 1, 2], "Os": [3, 4, 5]}
    if name == "Ia":
        return packed._replace(ambient=packed.ambient + h)
    if name in columns:
        materials[:, columns[name]] += h
        return packed._replace(materials=materials)
    name, j = name.rsplit("_", 1)
    rows = lights[:, pk.OWNER] == int(j)
    if name == "IL":
        lights[rows, pk.IL:pk.IL + 3] += h * lights[rows, pk.WEIGHT][:, None]
    else:
        column = {"c1": pk.ATT, "c2": pk.ATT + 1, "c3": pk.ATT + 2, "exponent": pk.SPOT_EXP, "position_x": pk.POS,
                  "position_y": pk.POS + 1, "position_z": pk.POS + 2}[name]
        lights[rows, column] += h
    return packed._replace(lights=lights)


NOT_SPOTS = {"d_exponent_0", "d_exponent_2"}    # a point and a sphere light: no spot exponent


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_every_derivative_is_the_central_finite_difference(setup, mode):
    scene, packed, buffer = setup
    terms, _, d = SHADERS[mode](buffer, packed, np.zeros(3), split=True, derivs=True)
    assert np.allclose(terms.sum(axis=1), _image(packed, buffer, mode), rtol=0, atol=0)
    names = deriv_names(packed.n_lights)
    assert d.shape == (terms.shape[0], len(names), 3) == (48 * 32, 7 + 3 * 8, 3)
    for slot, name in enumerate(names):
        h = 1e-4 if name[2:] == "n" else 1e-6
        key = name[2:]
        fd = (_image(_nudged(packed, key, h), buffer, mode) - _image(_nudged(packed, key, -h), buffer, mode)) / (2 * h)
        scale = np.abs(fd).max()
        assert (scale == 0) == (name in NOT_SPOTS), name
        assert np.allclose(d[:, slot], fd, rtol=1e-4, atol=1e-7 * scale), name


def test_the_exponent_s_and_a_light_s_derivatives_at_one_point_are_their_formulas():
    """d_n = ks IL Os x^n ln x for the lecture, ks IL Os x^n (1 + (n + 2) ln x) / (2 pi) with the
    energy normalization (x = R.V); d_IL = kd' (N.L) Od + ks' x^n Os, kd' and ks' normalized."""
    from shadelab.model import shade

    N, V = np.array([[0, 0, 1.0]]), np.array([[0.3, 0, 1.0]]) / np.hypot(0.3, 1)
    L = np.array([0, 0.2, 1.0]) / np.hypot(0.2, 1)
    light = pk.light_rows(shadelab.DirectionalLight(direction=-L, intensity=0.8))
    x = (2 * L[2] * N[0] - L) @ V[0]
    for normalization, kd_norm, ks_norm, d_n in (
            ("none", 1.0, 1.0, 0.7 * 0.8 * x ** 12 * np.log(x)),
            ("energy", 1 / np.pi, 14 / (2 * np.pi), 0.7 * 0.8 * x ** 12 * (1 + 14 * np.log(x)) / (2 * np.pi))):
        row = pk.material_row(shadelab.Material(kd=0.6, ks=0.7, n=12, normalization=normalization))[None]
        _, _, d = shade(np.zeros((1, 3)), N, V, np.zeros(1, np.int64), row, np.zeros(3), light, 1, derivs=True)
        assert d[0, DERIV_NAMES.index("n")] == pytest.approx(np.full(3, d_n), rel=1e-12)
        expected = 0.6 * kd_norm * L[2] + 0.7 * ks_norm * x ** 12
        assert d[0, deriv_slot(0)] == pytest.approx(np.full(3, expected), rel=1e-12)


def test_render_gives_the_derivative_aovs_in_every_raster_mode(setup):
    scene, _, _ = setup
    image, aovs = shadelab.render(scene, aovs=True, derivs=True, progress=False)
    names = deriv_names(3)
    assert all(aovs[name].shape == (32, 48, 3) and aovs[name].dtype == np.float32 for name in names)
    # dI_c / dIa_c = ka Od_c: times Ia it is the ambient term
    assert np.allclose(aovs["d_Ia"] * np.array([0.3, 0.25, 0.2], np.float32), aovs["ambient"], rtol=1e-6, atol=0)
    _, plain = shadelab.render(scene, aovs=True, progress=False)
    assert set(aovs) - set(plain) == set(names)
    for name in plain:
        assert np.array_equal(aovs[name], plain[name]), name


def test_derivatives_of_the_path_tracer_and_radiosity_are_refused_in_one_line(setup):
    scene, _, _ = setup
    for renderer in ("pathtrace", "radiosity"):
        with pytest.raises(shadelab.SceneError) as error:
            shadelab.render(scene, aovs=True, derivs=True, renderer=renderer, progress=False)
        assert str(error.value) == ("derivs: derivative AOVs come with aovs=True, from the rasterizer and the ray "
                                    f'tracer only (the renderer is "{renderer}")')


@pytest.fixture(scope="module")
def traced():
    scene = shadelab.parse_scene(SCENE)
    return scene, shadelab.pack(scene, "raytrace")


def _traced_image(packed, derivs=False):
    """The ray tracer's image in float64 (its primary hits' terms summed: no mirror here), and
    its derivatives; without shadows, whose edges are gates of the light's position."""
    from shadelab.trace import trace_image

    traced = trace_image(packed, 48, 32, shadows=False, aovs=True, quiet=True, derivs=derivs)
    return traced.terms.sum(axis=1), traced.derivs


def test_the_ray_tracers_derivatives_are_the_central_finite_differences(traced):
    """At the ray tracer's primary hits, on the exact spheres and plane, every derivative is the
    central finite difference of the traced image."""
    _, packed = traced
    image, d = _traced_image(packed, derivs=True)
    names = deriv_names(packed.n_lights)
    assert d.shape == (48 * 32, len(names), 3)
    for slot, name in enumerate(names):
        h = 1e-4 if name[2:] == "n" else 1e-6
        key = name[2:]
        fd = (_traced_image(_nudged(packed, key, h))[0] - _traced_image(_nudged(packed, key, -h))[0]) / (2 * h)
        scale = np.abs(fd).max()
        assert (scale == 0) == (name in NOT_SPOTS), name
        assert np.allclose(d[:, slot], fd, rtol=1e-4, atol=1e-7 * scale), name


def test_render_gives_the_ray_tracers_derivative_aovs_beside_its_other_aovs(traced):
    scene, _ = traced
    image, aovs = shadelab.render(scene, renderer="raytrace", aovs=True, derivs=["d_ks", "d_IL_1"], progress=False)
    plain_image, plain = shadelab.render(scene, renderer="raytrace", aovs=True, progress=False)
    assert set(aovs) - set(plain) == {"d_ks", "d_IL_1"}
    assert aovs["d_ks"].shape == (32, 48, 3) and aovs["d_ks"].dtype == np.float32
    assert np.array_equal(image, plain_image)
    for name in plain:
        assert np.array_equal(aovs[name], plain[name]), name
    # dI_c / dIa_c = ka Od_c at the primary hits: times Ia it is the ambient term
    _, every = shadelab.render(scene, renderer="raytrace", aovs=True, derivs=["d_Ia"], progress=False)
    assert np.allclose(every["d_Ia"] * np.array([0.3, 0.25, 0.2], np.float32), every["ambient"], rtol=1e-6, atol=0)


def test_the_command_line_writes_derivative_aovs_as_values_and_pictures(tmp_path, capsys, setup):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    assert main(["render", str(path), "-o", str(tmp_path / "out.npy"), "--aov", "d_ks,d_n,d_IL_0", "-q"]) == 0
    _, aovs = shadelab.render(setup[0], aovs=True, derivs=True, progress=False)
    for name in ("d_ks", "d_n", "d_IL_0"):
        assert np.array_equal(np.load(tmp_path / f"out_{name}.npy"), aovs[name])
    assert main(["render", str(path), "-o", str(tmp_path / "out.png"), "--aov", "d_n", "-q"]) == 0
    from PIL import Image

    picture = np.asarray(Image.open(tmp_path / "out_d_n.png")).astype(int)
    # the lecture's d_n = ks IL Os x^n ln x < 0 around a highlight: blue there; white where it is 0
    assert (picture[..., 2] - picture[..., 0] > 60).any()
    assert (picture == 247).all(axis=-1).any()


def test_derivative_aovs_from_the_path_tracer_exit_2(tmp_path, capsys):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    status = main(["render", str(path), "-o", str(tmp_path / "out.png"), "--aov", "d_ks", "--renderer", "pathtrace"])
    assert status == 2
    assert capsys.readouterr().err == ('shadelab: --aov: derivative AOVs come from the rasterizer and the ray tracer '
                                       'only (the renderer is "pathtrace")\n')
    assert not (tmp_path / "out.png").exists()


def test_the_command_line_writes_the_ray_tracers_derivative_aovs(tmp_path, traced):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    assert main(["render", str(path), "-o", str(tmp_path / "out.npy"), "--aov", "d_kd", "--renderer", "raytrace",
                 "-q"]) == 0
    _, aovs = shadelab.render(traced[0], renderer="raytrace", aovs=True, derivs=["d_kd"], progress=False)
    assert np.array_equal(np.load(tmp_path / "out_d_kd.npy"), aovs["d_kd"])


def test_derivatives_asked_for_by_name_are_those_of_the_whole_set_alone(setup):
    _, packed, buffer = setup
    _, _, every = SHADERS["gouraud"](buffer, packed, np.zeros(3), split=True, derivs=True)
    wanted = ["d_position_y_1", "d_ks", "d_c2_0"]
    _, _, some = SHADERS["gouraud"](buffer, packed, np.zeros(3), split=True, derivs=wanted)
    names = deriv_names(packed.n_lights)
    assert some.shape == (every.shape[0], 3, 3)
    assert np.array_equal(some, every[:, [names.index(n) for n in wanted]])
    with pytest.raises(ValueError) as error:
        SHADERS["phong"](buffer, packed, np.zeros(3), derivs=["d_shine"])
    assert str(error.value) == f"derivs: no derivative 'd_shine' (known: {', '.join(names)})"


def test_an_unknown_derivative_exits_2_naming_those_the_scene_has(tmp_path, capsys):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    status = main(["render", str(path), "-o", str(tmp_path / "out.png"), "--aov", "d_ks,d_IL_5"])
    assert status == 2
    assert capsys.readouterr().err == ("shadelab: --aov: unknown derivative 'd_IL_5' (this scene has: "
                                       f"{', '.join(deriv_names(3))})\n")


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_a_band_of_rows_has_the_whole_image_s_derivatives(setup, mode):
    scene, _, _ = setup
    names = ["d_n", "d_position_z_1"]
    _, whole = shadelab.render(scene, aovs=True, derivs=names, shading=mode, progress=False)
    _, band = shadelab.render(scene, aovs=True, derivs=names, shading=mode, progress=False, rows=(5, 17))
    for name in names:
        assert np.array_equal(whole[name][5:17], band[name]), name
