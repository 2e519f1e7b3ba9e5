"""The OpenGL fixed-function export: the written glLight/glMaterial values, rendered through
Mesa's llvmpipe (EGL, moderngl) by a shader that is OpenGL 2.1's lighting equation per vertex
(section 2.14.1), equal shadelab's Gouraud raster within one 8-bit level where --explain calls
every term exact, and differ by what it predicts where a term is approximate."""

import dataclasses
import json

import numpy as np
import pytest

import shadelab
from shadelab.convention import gl
from shadelab.convention.terms import APPROXIMATE, EXACT

from export_images import assert_within_a_level, interior, reference_scene, shadelab_image

# OpenGL 2.1's fixed-function lighting, per vertex, the colour clamped, front and back (two-sided)
FIXED_FUNCTION = """
#version 330
in vec3 position, normal;
uniform mat4 modelview, projection;
uniform vec4 lightPosition[LIGHTS];                       // eye space, as glLightfv stores it
uniform vec3 lightAmbient[LIGHTS], lightDiffuse[LIGHTS], lightSpecular[LIGHTS], lightAttenuation[LIGHTS];
uniform vec3 spotDirection[LIGHTS];
uniform float spotCutoff[LIGHTS], spotExponent[LIGHTS];
uniform vec3 emission, ambient, diffuse, specular, sceneAmbient;
uniform float shininess;
out vec3 front, back;

vec3 lit(vec3 P, vec3 n) {
    vec3 c = emission + ambient * sceneAmbient;
    vec3 VPe = normalize(-P);                             // GL_LIGHT_MODEL_LOCAL_VIEWER
    for (int i = 0; i < LIGHTS; i++) {
        vec3 VP = lightPosition[i].w == 0.0 ? normalize(lightPosition[i].xyz) : normalize(lightPosition[i].xyz - P);
        float d = length(lightPosition[i].xyz - P);
        vec3 k = lightAttenuation[i];
        float att = lightPosition[i].w == 0.0 ? 1.0 : 1.0 / (k.x + k.y * d + k.z * d * d);
        float spot = 1.0;
        if (spotCutoff[i] != 180.0) {
            float cosine = dot(-VP, normalize(spotDirection[i]));
            spot = cosine >= cos(radians(spotCutoff[i])) ? pow(max(cosine, 0.0), spotExponent[i]) : 0.0;
        }
        float nVP = max(dot(n, VP), 0.0);
        float nh = max(dot(n, normalize(VP + VPe)), 0.0);
        float f = nVP > 0.0 ? 1.0 : 0.0;
        c += att * spot * (ambient * lightAmbient[i] + nVP * diffuse * lightDiffuse[i]
                           + f * pow(nh, shininess) * specular * lightSpecular[i]);
    }
    return clamp(c, 0.0, 1.0);
}

void main() {
    vec4 P = modelview * vec4(position, 1.0);
    vec3 n = normalize(transpose(inverse(mat3(modelview))) * normal);
    front = lit(P.xyz, n);
    back = lit(P.xyz, -n);
    gl_Position = projection * P;
}
"""

FRAGMENT = """
#version 330
in vec3 front, back;
out vec4 colour;
uniform bool twoSide;
void main() { colour = vec4(gl_FrontFacing || !twoSide ? front : back, 1.0); }
"""

moderngl = pytest.importorskip("moderngl", reason="moderngl is not installed (pip install moderngl)")


@pytest.fixture(scope="module")
def context():
    try:
        made = moderngl.create_standalone_context(backend="egl")
    except Exception as error:          # no EGL display: no Mesa, or no libEGL
        pytest.skip(f"no OpenGL context through EGL: {error}")
    yield made
    made.release()


def opengl_image(context, document):
    """(H, W, 3) float 8-bit levels: the document rendered as fixed-function OpenGL would."""
    width, height = document["glViewport"][2:]
    lights = document["lights"]
    modelview = np.array(document["camera"]["GL_MODELVIEW"]).reshape(4, 4).T
    program = context.program(vertex_shader=FIXED_FUNCTION.replace("LIGHTS", str(max(len(lights), 1))),
                              fragment_shader=FRAGMENT)
    if lights:
        # glLightfv transforms GL_POSITION and GL_SPOT_DIRECTION by the modelview matrix of the call
        positions = [modelview @ np.array(light["GL_POSITION"]) for light in lights]
        directions = [modelview[:3, :3] @ np.array(light.get("GL_SPOT_DIRECTION", [0, 0, -1])) for light in lights]
        values = {"lightPosition": positions, "spotDirection": directions,
                  "lightAmbient": [light["GL_AMBIENT"][:3] for light in lights],
                  "lightDiffuse": [light["GL_DIFFUSE"][:3] for light in lights],
                  "lightSpecular": [light["GL_SPECULAR"][:3] for light in lights],
                  "lightAttenuation": [[light[f"GL_{k}_ATTENUATION"] for k in ("CONSTANT", "LINEAR", "QUADRATIC")]
                                       for light in lights],
                  "spotCutoff": [light["GL_SPOT_CUTOFF"] for light in lights],
                  "spotExponent": [light.get("GL_SPOT_EXPONENT", 0.0) for light in lights]}
        for name, value in values.items():
            if name in program:
                program[name].write(np.asarray(value, dtype="f4").tobytes())
    program["modelview"].write(np.asarray(document["camera"]["GL_MODELVIEW"], dtype="f4").tobytes())
    program["projection"].write(np.asarray(document["camera"]["GL_PROJECTION"], dtype="f4").tobytes())
    program["sceneAmbient"].value = tuple(document["glLightModel"]["GL_LIGHT_MODEL_AMBIENT"][:3])
    program["twoSide"].value = bool(document["glLightModel"]["GL_LIGHT_MODEL_TWO_SIDE"])
    frame = context.simple_framebuffer((width, height))
    frame.use()
    frame.clear(*document["glClearColor"][:3], 1.0, depth=1.0)
    context.enable(moderngl.DEPTH_TEST)
    for mesh in document["meshes"]:
        material = document["materials"][mesh["material"]]
        for key, name in (("GL_EMISSION", "emission"), ("GL_AMBIENT", "ambient"), ("GL_DIFFUSE", "diffuse"),
                          ("GL_SPECULAR", "specular")):
            if name in program:
                program[name].value = tuple(material[key][:3])
        if "shininess" in program:
            program["shininess"].value = material["GL_SHININESS"]
        if mesh["GL_CULL_FACE"]:
            context.enable(moderngl.CULL_FACE)
        else:
            context.disable(moderngl.CULL_FACE)
        data = np.c_[np.reshape(mesh["positions"], (-1, 3)), np.reshape(mesh["normals"], (-1, 3))].astype("f4")
        buffer = context.buffer(data.tobytes())
        array = context.vertex_array(program, [(buffer, "3f 3f", "position", "normal")])
        array.render(moderngl.TRIANGLES)
        array.release()
        buffer.release()
    pixels = np.frombuffer(frame.read(components=3), dtype=np.uint8).reshape(height, width, 3)
    frame.release()
    program.release()
    return pixels[::-1].astype(np.float64)       # OpenGL's rows grow upwards


def lecture_scene():
    """Two spheres with Blinn highlights (one glowing) on a floor under a point light of c1 >= 1,
    a directional and a spot light and Ia, Gouraud-shaded: every term exact."""
    red = shadelab.Material(color=[0.9, 0.3, 0.2], specular_color=[1.0, 0.9, 0.8], ka=0.3, kd=0.5, ks=0.4, n=25,
                            specular="blinn")
    blue = shadelab.Material(color=[0.2, 0.4, 0.9], ki=0.1, ka=0.2, kd=0.6, ks=0.3, n=60, specular="blinn")
    floor = shadelab.Material(color=[0.7, 0.8, 0.6], ka=0.3, kd=0.6, ks=0.0)
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=120, height=80, shading="gouraud", background=[0.1, 0.1, 0.2]),
        camera=shadelab.Camera(position=[0, 1.5, 5], look_at=[0, 0, 0], fov=35), ambient=[0.3, 0.25, 0.2],
        lights=[shadelab.PointLight(position=[2, 3, 2], intensity=0.6, attenuation=[1, 0.05, 0.02]),
                shadelab.DirectionalLight(direction=[-1, -2, -1], intensity=[0.3, 0.3, 0.35]),
                shadelab.SpotLight(position=[-1, 3, 1], direction=[1, -3, -1], cutoff=25, exponent=4, intensity=0.5,
                                   attenuation=[2, 0, 0])],
        materials={"red": red, "blue": blue, "floor": floor},
        objects=[shadelab.Sphere(center=[-0.7, 0, 0], radius=0.7, subdivisions=3, material="red"),
                 shadelab.Sphere(center=[0.9, -0.2, 0.3], radius=0.5, subdivisions=3, material="blue"),
                 shadelab.Plane(point=[0, -0.7, 0], size=6, material="floor")])


def test_opengl_renders_the_export_as_the_gouraud_raster(tmp_path, context):
    scene = lecture_scene()
    written = shadelab.export(scene, tmp_path / "scene.gl.json")
    assert written.files == [tmp_path / "scene.gl.json"]
    assert {t.status for t in written.terms} == {EXACT}, [t.line() for t in written.terms if t.status != EXACT]
    theirs = opengl_image(context, json.loads((tmp_path / "scene.gl.json").read_text()))
    assert_within_a_level(theirs, scene, context.info["GL_SUBPIXEL_BITS"])


def gouraud(material, light):
    return reference_scene(material, light, "gouraud", subdivisions=6)


APPROXIMATE_SCENES = {
    "(R.V)^n as (N.H)^(4n)": ("n", gouraud(
        shadelab.Material(color=[0.3, 0.5, 0.8], ka=0.3, kd=0.5, ks=0.6, n=15), shadelab.PointLight(
            position=[3, 3, 4], intensity=0.9))),
    "GL_SHININESS capped at 128": ("n", gouraud(
        shadelab.Material(color=[0.3, 0.5, 0.8], ka=0.3, kd=0.5, ks=0.8, n=400, specular="blinn"),
        shadelab.DirectionalLight(direction=[-0.3, -0.3, -1], intensity=0.9))),
    "no min(1, ...) in the attenuation": ("fatt", gouraud(
        shadelab.Material(color=[0.8, 0.6, 0.4], ka=0.0, kd=0.8, ks=0.0), shadelab.PointLight(
            position=[1.2, 1.2, 1.2], intensity=0.5, attenuation=[0.5, 0, 0.3]))),
    "GL_SPOT_EXPONENT capped at 128": ("spot", gouraud(
        shadelab.Material(color=[0.8, 0.8, 0.8], ka=0.1, kd=0.8, ks=0.0), shadelab.SpotLight(
            position=[0, 0, 4], direction=[0, 0, -1], cutoff=40, exponent=300, intensity=1.0, attenuation=[1, 0, 0]))),
}


@pytest.mark.parametrize("name", APPROXIMATE_SCENES)
def test_the_predicted_error_is_what_opengl_shows(tmp_path, context, name):
    term_name, scene = APPROXIMATE_SCENES[name]
    written = shadelab.export(scene, tmp_path / "ball.gl.json")
    (term,) = [t for t in written.terms if t.status != EXACT]
    assert (term.term, term.status) == (term_name, APPROXIMATE) and term.error > 5
    theirs = opengl_image(context, json.loads((tmp_path / "ball.gl.json").read_text()))
    difference = np.abs(theirs - shadelab_image(scene)).max(axis=-1)[interior(scene)]
    # the vertices sample the sphere at other points than the prediction's lattice
    assert term.error - 2 <= difference.max() <= term.error + 1, (difference.max(), term.error)


def test_the_values_are_the_lectures_terms():
    material = shadelab.Material(color=[0.5, 0.4, 0.2], specular_color=[1.0, 0.5, 0.5], ki=0.1, ka=0.2, kd=0.7, ks=0.3,
                                 n=200, specular="blinn")
    values = gl.material_values(material)
    assert values["GL_EMISSION"] == pytest.approx([0.05, 0.04, 0.02, 1])
    assert values["GL_AMBIENT"] == pytest.approx([0.1, 0.08, 0.04, 1])
    assert values["GL_DIFFUSE"] == pytest.approx([0.35, 0.28, 0.14, 1])
    assert values["GL_SPECULAR"] == pytest.approx([0.3, 0.15, 0.15, 1])
    assert values["GL_SHININESS"] == gl.GL_MAX == 128
    assert gl.shininess(dataclasses.replace(material, n=20, specular="phong")) == 80


def test_the_uncapped_attenuation_is_openGLs_formula_in_the_lectures_terms():
    # K IL min(1, 1 / (K (c1 + c2 d + c3 d^2))) = IL / (c1 + c2 d + c3 d^2) wherever K (...) >= 1
    from shadelab.model import light_incident

    light = shadelab.PointLight(position=[0, 0, 0], intensity=1.0, attenuation=[0.2, 0.1, 0.3])
    points = np.c_[np.linspace(0.5, 10.0, 96), np.zeros(96), np.zeros(96)]
    _, E, d = light_incident(gl.uncapped(light, points), points)
    np.testing.assert_allclose(E[0, :, 0], 1 / (0.2 + 0.1 * d[0] + 0.3 * d[0] ** 2), rtol=1e-12)


def test_phong_and_flat_shading_are_dropped_and_shadows_said():
    scene = dataclasses.replace(lecture_scene(), render=dataclasses.replace(lecture_scene().render, shading="phong",
                                                                           shadows=True))
    _, terms = gl.parameters(scene)
    status = {t.term: t.status for t in terms if t.part == "scene"}
    assert status["shading"] == status["shadows"] == "dropped"
    flat = dataclasses.replace(scene, render=dataclasses.replace(scene.render, shading="flat"))
    document, terms = gl.parameters(flat)
    assert document["glShadeModel"] == "GL_FLAT" and {t.status for t in terms if t.term == "shading"} == {"dropped"}
