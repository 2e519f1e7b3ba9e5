"""``fit``: known parameters recovered from shadelab's own renders, exactly and under noise;
fields that cannot be told apart reported; the bounded least squares against brute force; bad
input exits 2 with one line."""

import itertools

import numpy as np
import pytest
from PIL import Image as PILImage

import shadelab
from shadelab.fitting import bounded_least_squares, fit
from shadelab.image import decode, encode, save_image
from shadelab.scene.edit import field_value, with_field
from shadelab.scene.file import load_scene, parse_scene

from conftest import run

BALL = """
[render]
width = 96
height = 72
gamma = "{gamma}"

[camera]
position = [0, 0, 4]
fov = 30

[ambient]
intensity = 0.5

[[lights]]
{light}
intensity = [0.9, 0.8, 0.7]

[materials.ball]
color = [0.9, 0.6, 0.3]
ka = 0.3
kd = 0.5
ks = 0.4
n = 25

[[objects]]
type = "sphere"
material = "ball"
radius = 0.9
subdivisions = 4
"""


LIGHTS = {"point": 'type = "point"\nposition = [2, 2, 3]',
          "spot": 'type = "spot"\nposition = [2, 2, 3]\ndirection = [-2, -2, -3]\ncutoff = 40\nexponent = 6'}


def ball(gamma="linear", light="point"):
    return parse_scene(BALL.format(gamma=gamma, light=LIGHTS[light]))


def target_of(scene):
    return np.asarray(shadelab.render(scene, progress=False), dtype=np.float64)


def moved(scene, changes):
    for field, value in changes.items():
        scene = with_field(scene, field, value)
    return scene


FOUR = {"materials.ball.ka": 0.1, "materials.ball.kd": 0.9, "materials.ball.ks": 0.05, "materials.ball.n": 4.0}


def test_four_fields_of_one_material_are_recovered_exactly():
    scene = ball()
    fitted, report = fit(moved(scene, FOUR), target_of(scene), list(FOUR))
    for field in FOUR:
        assert field_value(fitted, field) == pytest.approx(field_value(scene, field), rel=1e-6)
        assert report.errors[field] is not None
    assert report.rmse < 1e-3 and not report.held and not report.undetermined


@pytest.mark.parametrize("light, fields, rtol", [
    ("point", {"materials.ball.color": [0.5, 0.5, 0.5], "lights[0].intensity": [0.3, 0.3, 0.3]}, 1e-6),
    ("spot", {"lights[0].exponent": 1.0, "materials.ball.ks": 0.9}, 1e-6),
    # c1 + c2 d + c3 d^2 over the ball's distances, 3.1 to 4.1, from a float32 image: standard errors of 1e-6
    ("point", {"lights[0].attenuation": [1.0, 0.0, 0.0]}, 1e-5),
])
def test_colours_intensities_and_light_shapes_are_recovered_exactly(light, fields, rtol):
    scene = ball(light=light)
    if "lights[0].attenuation" in fields:
        scene = with_field(scene, "lights[0].attenuation", [0.5, 0.3, 0.1])
    fitted, report = fit(moved(scene, fields), target_of(scene), list(fields))
    for field in fields:
        assert np.allclose(field_value(fitted, field), field_value(scene, field), rtol=rtol, atol=1e-9), field


@pytest.mark.parametrize("shading", ["flat", "gouraud", "phong"])
def test_every_shading_mode_with_shadows_and_two_materials_is_recovered_exactly(shading):
    # the ball casts its shadow on a floor: a light's intensity scales both, the floor's kd only the floor
    floor = ('\n[materials.floor]\ncolor = 0.8\nkd = 0.7\n\n[[objects]]\ntype = "plane"\n'
             'point = [0, -0.9, 0]\nsize = 6\nsubdivisions = 8\nmaterial = "floor"\n')
    text = BALL.format(gamma="linear", light=LIGHTS["point"]) + floor
    scene = parse_scene(text.replace('gamma = "linear"', f'gamma = "linear"\nshading = "{shading}"\nshadows = true'))
    fields = {"materials.ball.ks": 0.1, "materials.ball.n": 60.0, "materials.floor.kd": 0.2,
              "lights[0].intensity": [0.4, 0.4, 0.4]}
    target = target_of(scene)
    unshadowed = np.asarray(shadelab.render(scene, shadows=False, progress=False))
    assert (np.abs(target - unshadowed).max(axis=2) > 0.05).sum() > 100       # the shadow shows
    fitted, report = fit(moved(scene, fields), target, list(fields))
    for field in fields:
        assert np.allclose(field_value(fitted, field), field_value(scene, field), rtol=1e-6), field
    assert report.other == 0 and report.pixels + report.clipped + report.background == 96 * 72


def test_one_percent_noise_leaves_the_fit_within_two_percent():
    scene = ball()
    target = target_of(scene)
    noisy = target * (1 + 0.01 * np.random.default_rng(7).standard_normal(target.shape))
    fitted, report = fit(moved(scene, FOUR), noisy, list(FOUR))
    for field in FOUR:
        assert field_value(fitted, field) == pytest.approx(field_value(scene, field), rel=0.02)


def test_standard_errors_measure_the_spread_of_fits_to_noisy_targets():
    scene = ball()
    target = target_of(scene)
    misses = []
    for seed in range(4):
        noisy = target + 0.005 * np.random.default_rng(seed).standard_normal(target.shape)
        fitted, report = fit(moved(scene, FOUR), noisy, list(FOUR))
        misses += [(field_value(fitted, f) - field_value(scene, f)) / report.errors[f] for f in FOUR]
    # 16 misses in units of their standard errors: near the unit normal's spread
    assert np.max(np.abs(misses)) < 4
    assert 0.3 < np.std(misses) < 2


def test_a_path_traced_target_gives_the_parameters_within_three_percent():
    # a lone ball under a point light: the path tracer's direct light is the model's diffuse and
    # specular terms, and the environment Ia reaches every point of the convex ball, reflected with
    # its albedo kd Od: the fitted ka stands for kd (9.2's ambient term is an estimate of just that)
    scene = ball()
    target = np.asarray(shadelab.render(scene, renderer="pathtrace", samples=256, progress=False), dtype=np.float64)
    fitted, report = fit(moved(scene, FOUR), target, list(FOUR))
    for field in ("materials.ball.kd", "materials.ball.ks", "materials.ball.n"):
        assert field_value(fitted, field) == pytest.approx(field_value(scene, field), rel=0.03)
    assert fitted.materials["ball"].ka == pytest.approx(scene.materials["ball"].kd, rel=0.03)


def test_ka_and_ia_on_one_material_are_reported_as_one_product():
    scene = ball()
    start = moved(scene, {"materials.ball.ka": 0.8})
    fitted, report = fit(start, target_of(scene), ["materials.ball.ka", "ambient.intensity"])
    assert report.held == {"ambient.intensity": ["materials.ball.ka"]}
    assert report.errors["ambient.intensity"] is None
    assert ("ambient.intensity = [0.5, 0.5, 0.5]  held: cannot be told apart from "
            "materials.ball.ka") in str(report).splitlines()
    # the product Ia ka is what the image shows: recovered exactly
    assert fitted.materials["ball"].ka * fitted.ambient[0] == pytest.approx(0.3 * 0.5, rel=1e-6)


def test_of_two_fields_told_apart_by_none_the_one_given_as_zero_is_fitted():
    scene = ball()
    start = moved(scene, {"ambient.intensity": 0.0, "materials.ball.ka": 0.6})
    fitted, report = fit(start, target_of(scene), ["materials.ball.ka", "ambient.intensity"])
    assert report.held == {"materials.ball.ka": ["ambient.intensity"]}
    assert fitted.materials["ball"].ka == 0.6
    assert fitted.ambient == pytest.approx([0.25, 0.25, 0.25], rel=1e-6)     # 0.6 Ia = 0.3 x 0.5


def test_kd_and_il_with_one_light_cannot_be_told_apart():
    scene = ball()
    fitted, report = fit(moved(scene, {"materials.ball.kd": 0.2}), target_of(scene),
                         ["materials.ball.kd", "lights[0].intensity"])
    # IL also scales the highlight, ks fixed: so IL is found, and kd with it
    assert not report.held
    assert fitted.materials["ball"].kd == pytest.approx(0.5, rel=1e-6)
    no_highlight = with_field(scene, "materials.ball.ks", 0.0)
    fitted, report = fit(moved(no_highlight, {"materials.ball.kd": 0.2}), target_of(no_highlight),
                         ["materials.ball.kd", "lights[0].intensity"])
    assert report.held == {"lights[0].intensity": ["materials.ball.kd"]}
    assert fitted.materials["ball"].kd * fitted.lights[0].intensity == pytest.approx([0.45, 0.4, 0.35], rel=1e-6)


def test_an_exponent_without_a_highlight_is_undetermined():
    scene = with_field(ball(), "materials.ball.ks", 0.0)
    fitted, report = fit(moved(scene, {"materials.ball.kd": 0.2}), target_of(scene),
                         ["materials.ball.kd", "materials.ball.n"])
    assert report.undetermined == [["materials.ball.n"]]
    assert report.errors["materials.ball.n"] is None and report.errors["materials.ball.kd"] is not None
    lines = str(report).splitlines()
    assert "materials.ball.n = 25  undetermined" in lines
    assert "not shown by the image (kept at its given value): materials.ball.n" in lines
    assert fitted.materials["ball"].kd == pytest.approx(0.5, rel=1e-6)


def test_decode_inverts_encode_on_every_pixel_value():
    values = np.arange(256, dtype=np.uint8)
    for gamma in ("linear", "srgb"):
        assert np.array_equal(encode(decode(values, gamma), gamma), values)
    assert decode(values, "linear") == pytest.approx(values / 255.0, abs=1e-15)


@pytest.mark.parametrize("gamma", ["linear", "srgb"])
def test_a_png_target_is_decoded_through_the_scene_gamma(tmp_path, gamma):
    scene = ball(gamma)
    path = tmp_path / "target.png"
    save_image(shadelab.render(scene, progress=False), path)
    fitted, report = fit(moved(scene, FOUR), path, list(FOUR))
    for field in ("materials.ball.ka", "materials.ball.kd"):
        assert field_value(fitted, field) == pytest.approx(field_value(scene, field), rel=0.01)
    assert report.rmse < 1.0       # 8-bit rounding, and sRGB's steps near black


def test_clipped_and_background_pixels_are_left_out_and_counted():
    scene = with_field(ball(), "lights[0].intensity", 3.0)
    target = target_of(scene)
    fitted, report = fit(moved(scene, {"materials.ball.kd": 0.9}), target, ["materials.ball.kd"])
    clipped = (target >= 1).any(axis=2).sum()
    assert clipped > 0 and report.clipped == clipped
    assert report.pixels + report.clipped + report.background == 96 * 72
    assert fitted.materials["ball"].kd == pytest.approx(0.5, rel=1e-6)


@pytest.mark.parametrize("seed", range(20))
def test_bounded_least_squares_is_the_best_of_every_active_set(seed):
    rng = np.random.default_rng(seed)
    size = int(rng.integers(1, 5))
    A = rng.standard_normal((size, 12))
    b = rng.standard_normal(12) * 3
    low, high = np.zeros(size), np.full(size, 0.7)
    x = bounded_least_squares(A @ A.T, A @ b, low, high)
    assert np.all(x >= low) and np.all(x <= high)

    def cost(v):
        return float(np.sum((A.T @ v - b) ** 2))

    best = np.inf
    for states in itertools.product((0, 1, 2), repeat=size):      # each variable at low, free or at high
        v = np.where(np.array(states) == 0, low, high).astype(float)
        free = np.array(states) == 1
        if free.any():
            v[free] = np.linalg.lstsq(A[free].T, b - A[~free].T @ v[~free], rcond=None)[0]
        if np.all(v >= low - 1e-12) and np.all(v <= high + 1e-12):
            best = min(best, cost(v))
    assert cost(x) == pytest.approx(best, rel=1e-9, abs=1e-12)


def test_the_command_writes_the_fitted_scene_the_report_and_the_figure(capsys, tmp_path):
    scene_file = tmp_path / "ball.toml"
    scene_file.write_text(BALL.format(gamma="linear", light=LIGHTS["point"]).replace("kd = 0.5", "kd = 0.9"))
    save_image(shadelab.render(ball(), progress=False), tmp_path / "target.exr")
    output = tmp_path / "fitted.toml"
    status, out, err = run(capsys, "fit", scene_file, tmp_path / "target.exr", "--fit", "materials.ball.kd",
                           "-o", output)
    assert status == 0, err
    assert out.splitlines()[0].startswith("materials.ball.kd = 0.5 ± ")
    assert out.splitlines()[-2:] == [str(output), str(tmp_path / "fitted.png")]
    assert load_scene(output).materials["ball"].kd == pytest.approx(0.5, rel=1e-6)
    figure = PILImage.open(tmp_path / "fitted.png")
    assert figure.width > 3 * 96


@pytest.fixture
def files(tmp_path):
    scene_file = tmp_path / "ball.toml"
    scene_file.write_text(BALL.format(gamma="linear", light=LIGHTS["point"]) + "\n[materials.unused]\nka = 0.1\n")
    image = shadelab.render(ball(), progress=False)
    save_image(image, tmp_path / "target.png")
    save_image(np.asarray(image)[:, :50], tmp_path / "small.png")
    save_image(np.ones((72, 96, 3)), tmp_path / "white.png")
    return tmp_path, scene_file


@pytest.mark.parametrize("target, fields, message", [
    ("small.png", "materials.ball.ka", "{dir}/small.png: expected an image of 96 x 72 pixels (the scene's size), "
     "got 50 x 72"),
    ("white.png", "materials.ball.ka", "{dir}/white.png: every pixel is clipped (1 in some channel): nothing is "
     "left to fit"),
    ("target.png", "materials.ball.shine", "{dir}/ball.toml: materials.ball.shine: unknown key (expected one of "
     "color, specular_color, ki, ka, kd, ks, n, specular, normalization, kr, kt, ior)"),
    ("target.png", "materials.other.ka", '{dir}/ball.toml: materials.other: no material named "other" (known: '
     '"ball", "unused")'),
    ("target.png", "camera.fov", "{dir}/ball.toml: camera.fov: cannot be fitted (the fields fitted are "
     "materials.NAME.ka, kd, ks, ki, color, specular_color, n; ambient.intensity; lights[J].intensity, "
     "attenuation; a spot's exponent and cutoff)"),
    ("target.png", "materials.ball.ior", "{dir}/ball.toml: materials.ball.ior: cannot be fitted (the fields "
     "fitted are materials.NAME.ka, kd, ks, ki, color, specular_color, n; ambient.intensity; "
     "lights[J].intensity, attenuation; a spot's exponent and cutoff)"),
    ("target.png", "lights[0].exponent", "{dir}/ball.toml: lights[0].exponent: unknown key (expected one of "
     "position, intensity, attenuation)"),
    ("target.png", "materials.unused.kd", "{dir}/target.png: no pixel left to fit: materials.unused show in none "
     "that is not clipped"),
    ("missing.png", "materials.ball.kd", "{dir}/missing.png: file not found"),
    ("target.png", " , ", "--fit: expected comma-separated field paths, as materials.NAME.ks"),
])
def test_bad_input_exits_2_with_one_line(capsys, files, target, fields, message):
    folder, scene_file = files
    status, out, err = run(capsys, "fit", scene_file, folder / target, "--fit", fields, "-o", folder / "out.toml")
    assert status == 2
    assert err == f"shadelab: {message.format(dir=folder)}\n"
    assert not (folder / "out.toml").exists()
