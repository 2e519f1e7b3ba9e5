"""three.js: one page, two canvases, the scene as ``MeshPhongMaterial`` and as the lecture's model.

The left canvas is the lecture's equation itself, ``model.shade_point`` transcribed to GLSL in a
``ShaderMaterial`` (``LECTURE_GLSL``), evaluated where the scene's shading mode evaluates it
(phong: per fragment; gouraud: per vertex; flat: at each triangle's centroid), so a student
sees the model as a shader. The right canvas is three.js's own ``MeshPhongMaterial``, whose
formulas are three's (src/renderers/shaders/ShaderChunk/lights_phong_pars_fragment.glsl.js,
bsdfs.glsl.js, common.glsl.js and lights_pars_begin.glsl.js of three r188):

    I = emissive + sum of lights  c (N.L) (color / pi + F(specular, V.H) (s/2 + 1) / (4 pi) (N.H)^s)
    F(f0, x) = f0 (1 - f) + f,  f = 2^((-5.55473 x - 6.98316) x)      (Schlick's, Epic's fit)
    c = colour x intensity x 1 / max(d^decay, 0.01) (point, spot) x smoothstep(cos angle,
        cos(angle (1 - penumbra)), -L.D) (spot)

written as color = pi kd Od, emissive = ki Od + Ia ka Od, shininess s = n (Blinn) or 4 n
(Phong, as MTL's), specular = 4 pi / (s/2 + 1) ks Os: the diffuse, ki and Ia terms are exact; the
highlight takes the extra N.L and the Fresnel factor (approximate, its error measured); decay 0
for a c1-only attenuation (exact), 1 or 2 for c2 or c3 alone (exact where c d^p >= 1), else the
inverse square matched at the light's distance to look_at; a spot is a uniform cone.

The page loads three as an ES module. Where the npm package ``three`` is installed (found as
Node finds it: ``NODE_PATH``, then node_modules in the current folder and each folder above),
its build/three.module.js and three.core.js are inlined into the page as data: URLs of an
import map, so that the page works offline; otherwise the import map names
``https://cdn.jsdelivr.net/npm/three@THREE_VERSION/build/three.module.js``. The page renders
once, with ColorManagement off and linear output (the canvases hold 255 clamp(I)), and then
sets ``document.body.dataset.rendered`` to "yes" (or "failed").
"""

import base64
import json
from html import escape
import math
import os
from pathlib import Path

import numpy as np

from .. import packed as pk
from ..model import diffuse_slot, incident_arrays, shade
from ..scene.lights import DirectionalLight, LineLight, PointLight, SphereLight, SpotLight
from .obj import PHONG_TO_BLINN, blinn_exponent
from .terms import (APPROXIMATE, CONE_EDGE, DROPPED, EXACT, Term, column_major, explanation, inverse_square, light_name,
                    material_groups, materials_by_row, reference_radius, reference_sphere, sample_points_term,
                    uniform_cone, used_materials)

TARGET = "three.js"
THREE_VERSION = "0.188.0"       # the CDN's version where no npm package is found
SHADING = {"flat": 0, "gouraud": 1, "phong": 2}
SHADING_TERMS = {      # the ShaderMaterial evaluates the model where each mode does, MeshPhongMaterial per fragment
    "phong": Term("scene", "shading", "phong: per fragment, the normal interpolated", EXACT),
    "gouraud": Term("scene", "shading", "gouraud: not written for MeshPhongMaterial, which shades per fragment (the "
                    "ShaderMaterial canvas shades per vertex)", DROPPED),
    "flat": Term("scene", "shading", "flat: flatShading takes the face normal but evaluates each fragment, not the "
                 "centroid (the ShaderMaterial canvas evaluates the centroid)", DROPPED)}

# model.shade_point in GLSL: I = ki Od + Ia ka Od + sum of lights fatt spot IL (kd Od N.L + ks Os cos^n)
LECTURE_GLSL = """
uniform vec3 Od, Os, Ia, eye, forward;
uniform float ki, ka, kd, ks, n, blinn, orthographic;
#if LIGHTS > 0
uniform float lightKind[LIGHTS], lightCosCutoff[LIGHTS], lightExponent[LIGHTS];
uniform vec3 lightPosition[LIGHTS], lightDirection[LIGHTS], lightIL[LIGHTS], lightAttenuation[LIGHTS];
#endif

vec3 towardsEye(vec3 p) {
    return orthographic > 0.5 ? -forward : normalize(eye - p);
}

vec3 lecture(vec3 p, vec3 N, vec3 V) {
    vec3 I = (ki + Ia * ka) * Od;                            // lecture 9.2: ki and Ia ka, times Od (9.3)
#if LIGHTS > 0
    for (int i = 0; i < LIGHTS; i++) {
        vec3 L = -lightDirection[i];
        float fatt = 1.0, spot = 1.0;
        if (lightKind[i] != DIRECTIONAL) {
            vec3 toLight = lightPosition[i] - p;
            float d = length(toLight);
            if (d == 0.0) continue;
            L = toLight / d;
            vec3 c = lightAttenuation[i];
            float denominator = c.x + c.y * d + c.z * d * d;   // fatt = min(1, 1 / (c1 + c2 d + c3 d^2))
            fatt = denominator <= 1.0 ? 1.0 : 1.0 / denominator;
            if (lightKind[i] == SPOT) {                        // Warn's spot: (-L.D)^p inside the cone
                float cosine = -dot(L, lightDirection[i]);
                spot = cosine >= lightCosCutoff[i] && cosine > 0.0 ? pow(cosine, lightExponent[i]) : 0.0;
            }
        }
        float n_dot_l = dot(N, L);
        if (n_dot_l <= 0.0 || fatt * spot == 0.0) continue;
        float cosine;
        if (blinn > 0.5) {                                     // (N.H)^n, H = (L + V) / |L + V|
            vec3 H = L + V;
            cosine = length(H) > 0.0 ? dot(N, H) / length(H) : 0.0;
        } else {                                               // (R.V)^n, R = 2 (N.L) N - L
            cosine = dot(2.0 * n_dot_l * N - L, V);
        }
        float specular = cosine > 0.0 ? ks * pow(cosine, n) : (n == 0.0 ? ks : 0.0);
        I += fatt * spot * lightIL[i] * (kd * n_dot_l * Od + specular * Os);
    }
#endif
    return I;
}
"""

_VERTEX = """
in vec3 faceNormal, faceCentre;
in float twoSided;
out vec3 vPosition, vNormal, vColour;
flat out vec3 vFaceNormal, vFlat;
flat out float vTwoSided;

vec3 facing(vec3 N, vec3 face, vec3 V, float two) {         // a two-sided surface seen from behind
    return two > 0.5 && dot(face, V) < 0.0 ? -N : N;
}

void main() {
    vPosition = position;
    vNormal = normal;
    vFaceNormal = faceNormal;
    vTwoSided = twoSided;
#if SHADING == 1
    vColour = lecture(position, facing(normalize(normal), faceNormal, towardsEye(position), twoSided),
                      towardsEye(position));
#elif SHADING == 0
    vFlat = lecture(faceCentre, facing(faceNormal, faceNormal, towardsEye(faceCentre), twoSided),
                   towardsEye(faceCentre));
#endif
    gl_Position = projectionMatrix * viewMatrix * vec4(position, 1.0);
}
"""

_FRAGMENT = """
in vec3 vPosition, vNormal, vColour;
flat in vec3 vFaceNormal, vFlat;
flat in float vTwoSided;
out vec4 colour;

void main() {
#if SHADING == 2
    vec3 V = towardsEye(vPosition);
    vec3 N = length(vNormal) > 0.0 ? normalize(vNormal) : vNormal;
    N = vTwoSided > 0.5 && dot(vFaceNormal, V) < 0.0 ? -N : N;
    vec3 I = lecture(vPosition, N, V);
#elif SHADING == 1
    vec3 I = vColour;
#else
    vec3 I = vFlat;
#endif
    colour = vec4(clamp(I, 0.0, 1.0), 1.0);
}
"""

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ font-family: sans-serif; margin: 1em; }}
figure {{ display: inline-block; margin: 0 1em 1em 0; vertical-align: top; }}
canvas {{ image-rendering: pixelated; border: 1px solid #ccc; }}
pre {{ font-size: 12px; max-height: 20em; overflow: auto; background: #f6f6f6; padding: 0.5em; }}
</style>
<script type="importmap">{import_map}</script>
</head>
<body>
<h1>{title}</h1>
<figure><canvas id="lecture" width="{width}" height="{height}"></canvas>
<figcaption>The lecture's equation, a ShaderMaterial ({shading} shading)</figcaption></figure>
<figure><canvas id="phong" width="{width}" height="{height}"></canvas>
<figcaption>three.js's MeshPhongMaterial</figcaption></figure>
<h2>The equation as a shader</h2>
<pre>{glsl}</pre>
<h2>Each term, and how MeshPhongMaterial writes it</h2>
<pre>{explain}</pre>
<script type="application/json" id="shadelab-scene">{data}</script>
<script type="module">
import * as THREE from "three";

try {{
  const data = JSON.parse(document.getElementById("shadelab-scene").textContent);
  const floats = (text) => new Float32Array(Uint8Array.from(atob(text), (c) => c.charCodeAt(0)).buffer);
  THREE.ColorManagement.enabled = false;

  function camera() {{
    const view = data.camera.orthographic ? new THREE.OrthographicCamera() : new THREE.PerspectiveCamera();
    view.matrixAutoUpdate = false;
    view.matrix.fromArray(data.camera.world);
    view.matrixWorld.fromArray(data.camera.world);
    view.projectionMatrix.fromArray(data.camera.projection);
    view.projectionMatrixInverse.copy(view.projectionMatrix).invert();
    return view;
  }}

  function geometry(mesh) {{
    const shape = new THREE.BufferGeometry();
    for (const name of ["position", "normal", "faceNormal", "faceCentre"]) {{
      shape.setAttribute(name, new THREE.BufferAttribute(floats(mesh[name]), 3));
    }}
    shape.setAttribute("twoSided", new THREE.BufferAttribute(new Float32Array(floats(mesh.position).length / 3)
      .fill(mesh.twoSided ? 1 : 0), 1));
    return shape;
  }}

  function draw(id, material, lights) {{
    const renderer = new THREE.WebGLRenderer({{ canvas: document.getElementById(id), antialias: false,
      preserveDrawingBuffer: true }});
    renderer.setPixelRatio(1);
    renderer.setSize(data.width, data.height, false);
    renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
    renderer.setClearColor(new THREE.Color(...data.background), 1);
    const scene = new THREE.Scene();
    for (const mesh of data.meshes) {{
      const object = new THREE.Mesh(geometry(mesh), material(mesh));
      object.frustumCulled = false;
      scene.add(object);
    }}
    lights(scene);
    renderer.render(scene, camera());
  }}

  const lecture = data.lecture;
  draw("lecture", (mesh) => {{
    const uniforms = {{ Ia: {{ value: new THREE.Vector3(...lecture.Ia) }},
      eye: {{ value: new THREE.Vector3(...lecture.eye) }}, forward: {{ value: new THREE.Vector3(...lecture.forward) }},
      orthographic: {{ value: lecture.orthographic }} }};
    for (const [key, value] of Object.entries(mesh.lecture)) {{
      uniforms[key] = {{ value: Array.isArray(value) ? new THREE.Vector3(...value) : value }};
    }}
    for (const [key, value] of Object.entries(lecture.lights)) {{
      uniforms[key] = {{ value: new Float32Array(value) }};
    }}
    return new THREE.ShaderMaterial({{ glslVersion: THREE.GLSL3, uniforms, defines: lecture.defines,
      vertexShader: lecture.glsl + lecture.vertex, fragmentShader: lecture.glsl + lecture.fragment,
      side: mesh.twoSided ? THREE.DoubleSide : THREE.FrontSide }});
  }}, () => {{}});

  draw("phong", (mesh) => new THREE.MeshPhongMaterial({{ color: new THREE.Color(...mesh.phong.color),
    emissive: new THREE.Color(...mesh.phong.emissive), specular: new THREE.Color(...mesh.phong.specular),
    shininess: mesh.phong.shininess, flatShading: data.shading === "flat",
    side: mesh.twoSided ? THREE.DoubleSide : THREE.FrontSide }}), (scene) => {{
    for (const light of data.phong) {{
      const colour = new THREE.Color(...light.color);
      let made;
      if (light.type === "directional") {{
        made = new THREE.DirectionalLight(colour, light.intensity);
      }} else if (light.type === "spot") {{
        made = new THREE.SpotLight(colour, light.intensity, 0, light.angle, light.penumbra, light.decay);
      }} else {{
        made = new THREE.PointLight(colour, light.intensity, 0, light.decay);
      }}
      made.position.set(...light.position);
      if (made.target) {{
        made.target.position.set(...light.target);
        scene.add(made.target);
      }}
      scene.add(made);
    }}
  }});
  document.body.dataset.rendered = "yes";
}} catch (error) {{
  document.body.dataset.rendered = "failed";
  throw error;
}}
</script>
</body>
</html>
"""


def find_three():
    """The folder of the npm package ``three`` (with build/three.module.js and three.core.js),
    found as Node finds it, or None."""
    folders = [Path(p) for p in os.environ.get("NODE_PATH", "").split(os.pathsep) if p]
    here = Path.cwd()
    folders += [folder / "node_modules" for folder in (here, *here.parents)]
    for folder in folders:
        package = folder / "three"
        if all((package / "build" / name).is_file() for name in ("three.module.js", "three.core.js")):
            return package
    return None


def import_map(package=None):
    """The page's import map: three inlined from ``package`` (a folder, see ``find_three``) as
    data: URLs, or the CDN's module where ``package`` is None."""
    if package is None:
        return {"imports": {"three": f"https://cdn.jsdelivr.net/npm/three@{THREE_VERSION}/build/three.module.js"}}

    def url(text):
        return "data:text/javascript;base64," + base64.b64encode(text.encode()).decode()

    build = Path(package) / "build"
    module = (build / "three.module.js").read_text(encoding="utf-8").replace("'./three.core.js'", "'three/core'")
    return {"imports": {"three": url(module), "three/core": url((build / "three.core.js").read_text(encoding="utf-8"))}}


def convert(scene, file_name):
    """({``file_name``: bytes}, terms): the page of ``scene`` and its [Term]."""
    from ..packed import pack

    packed = pack(scene, "raster")
    materials = used_materials(packed)
    terms = [SHADING_TERMS[scene.render.shading]]
    if scene.render.casts_shadows("raster"):
        terms.append(Term("scene", "shadows", "not drawn: neither page casts shadows", DROPPED))
    by_row = materials_by_row(packed)
    meshes = [_mesh(packed, faces, by_row[m][1], sided) for m, sided, faces in material_groups(packed)]
    for name, material in materials:
        terms += _material_terms(scene, name, material)
    phong_lights = []
    for j, light in enumerate(scene.lights):
        rows = packed.lights[packed.lights[:, pk.OWNER] == j]
        entries, light_terms = _light(scene, j, light, rows, materials)
        phong_lights += entries
        terms += light_terms
    camera = scene.camera
    rows = packed.lights
    data = {
        "width": scene.render.width, "height": scene.render.height, "shading": scene.render.shading,
        "background": [float(c) for c in np.broadcast_to(scene.render.background, 3)],
        "camera": {"orthographic": camera.orthographic,
                   "world": column_major(np.linalg.inv(camera.view_matrix())),
                   "projection": column_major(camera.projection_matrix(scene.render.width / scene.render.height))},
        "meshes": meshes, "phong": phong_lights,
        "lecture": {"Ia": packed.ambient.tolist(), "eye": camera.position.tolist(),
                    "forward": camera.basis()[2].tolist(), "orthographic": float(camera.orthographic),
                    "defines": {"LIGHTS": len(rows), "SHADING": SHADING[scene.render.shading],
                                "DIRECTIONAL": f"{pk.DIRECTIONAL:.1f}", "SPOT": f"{pk.SPOT:.1f}"},
                    "lights": {"lightKind": rows[:, pk.KIND].tolist(),
                               "lightCosCutoff": rows[:, pk.COS_CUTOFF].tolist(),
                               "lightExponent": rows[:, pk.SPOT_EXP].tolist(),
                               "lightPosition": rows[:, pk.POS:pk.POS + 3].ravel().tolist(),
                               "lightDirection": rows[:, pk.DIR:pk.DIR + 3].ravel().tolist(),
                               "lightIL": rows[:, pk.IL:pk.IL + 3].ravel().tolist(),
                               "lightAttenuation": rows[:, pk.ATT:pk.ATT + 3].ravel().tolist()},
                    "glsl": LECTURE_GLSL, "vertex": _VERTEX, "fragment": _FRAGMENT},
    }
    page = _PAGE.format(title=f"{escape(file_name)}: the lecture's model and three.js's MeshPhongMaterial",
                        width=scene.render.width, height=scene.render.height, shading=scene.render.shading,
                        import_map=json.dumps(import_map(find_three())).replace("</", "<\\/"),
                        glsl=escape(LECTURE_GLSL.strip()), explain=escape(explanation(terms, TARGET)),
                        data=json.dumps(data).replace("</", "<\\/"))
    return {file_name: page.encode()}, terms


def _mesh(packed, faces, material, two_sided):
    """The page's entry of ``faces`` (one material, one sidedness): base64 float32 attributes,
    the ShaderMaterial's uniforms and MeshPhongMaterial's parameters."""
    corners = packed.triangles[faces]

    def floats(array):
        return base64.b64encode(np.ascontiguousarray(array, dtype=np.float32).tobytes()).decode()

    return {"position": floats(corners.reshape(-1, 3)), "normal": floats(packed.vertex_normals[faces].reshape(-1, 3)),
            "faceNormal": floats(np.repeat(packed.face_normals[faces], 3, axis=0)),
            "faceCentre": floats(np.repeat(corners.mean(axis=1), 3, axis=0)), "twoSided": bool(two_sided),
            "lecture": {"Od": material.color.tolist(), "Os": material.specular_color.tolist(), "ki": material.ki,
                        "ka": material.ka, "kd": material.kd, "ks": material.ks, "n": material.n,
                        "blinn": float(material.specular == "blinn")},
            "phong": phong_parameters(material, packed.ambient)}


def phong_parameters(material, ambient):
    """MeshPhongMaterial's color pi kd Od, emissive ki Od + Ia ka Od (``ambient`` Ia, (3,)),
    specular 4 pi / (s/2 + 1) ks Os and shininess s."""
    s = blinn_exponent(material)
    emissive = (material.ki + np.asarray(ambient) * material.ka) * material.color
    return {"color": (math.pi * material.kd * material.color).tolist(), "emissive": emissive.tolist(),
            "specular": (4 * math.pi / (s / 2 + 1) * material.ks * material.specular_color).tolist(),
            "shininess": float(s)}


def mesh_phong_highlight(points, normals, views, material, lights):
    """(P, 3): MeshPhongMaterial's highlight at points, normals, views (P, 3) for ``material``
    under the lecture's ``lights``: sum of rows IL fatt spot (N.L) F(specular, V.H) (s/2 + 1)/(4 pi) (N.H)^s."""
    rows = pk.light_table(lights)
    L, _, fatt, spot = incident_arrays(rows, points)
    parameters = phong_parameters(material, np.zeros(3))
    s, f0 = parameters["shininess"], np.asarray(parameters["specular"])
    H = L + views
    H /= np.maximum(np.linalg.norm(H, axis=-1, keepdims=True), 1e-300)
    n_dot_l = np.clip(np.einsum("spi,pi->sp", L, normals), 0, 1)
    n_dot_h = np.clip(np.einsum("spi,pi->sp", H, normals), 0, 1)
    v_dot_h = np.clip(np.einsum("spi,pi->sp", H, views), 0, 1)
    fresnel = np.exp2((-5.55473 * v_dot_h - 6.98316) * v_dot_h)[..., None]
    F = f0 * (1 - fresnel) + fresnel
    brdf = F * (0.25 / math.pi * (s / 2 + 1) * n_dot_h ** s)[..., None]
    return np.sum((fatt * spot * n_dot_l)[..., None] * rows[:, None, pk.IL:pk.IL + 3] * brdf, axis=0)


def _material_terms(scene, name, material):
    terms = [Term(name, "kd, Od", "color = pi kd Od: (color / pi) N.L", EXACT),
             Term(name, "ki", "emissive ki Od (+ Ia ka Od)", EXACT),
             Term(name, "ka", "emissive Ia ka Od (+ ki Od): an AmbientLight would be divided by pi and take color",
                  EXACT)]
    if material.ks == 0:
        terms.append(Term(name, "ks, n", "specular 0 (no highlight: ks = 0)", EXACT))
    else:
        s = blinn_exponent(material)
        points, normals, views = reference_sphere(scene.camera, reference_radius(scene.camera, scene.lights))
        table = pk.light_table(scene.lights)
        row = pk.material_row(material)[None]
        ids = np.zeros(len(points), np.int64)
        ambient = np.array(np.broadcast_to(np.asarray(scene.ambient, dtype=np.float64), 3))
        terms_split, _ = shade(points, normals, views, ids, row, ambient, table, len(scene.lights), split=True)
        lecture = terms_split.sum(axis=1)
        highlights = [diffuse_slot(j) + 1 for j in range(len(scene.lights))]
        theirs = (lecture - terms_split[:, highlights].sum(axis=1)
                  + mesh_phong_highlight(points, normals, views, material, scene.lights))
        error = 255 * float(np.max(np.abs(np.clip(lecture, 0, 1) - np.clip(theirs, 0, 1)), initial=0.0))
        blinn = "" if material.specular == "blinn" else f" for (R.V)^n, s = {PHONG_TO_BLINN:g} n"
        terms.append(Term(name, "ks, n", f"specular = 4 pi / (s/2 + 1) ks Os, shininess s = {s:.6g}: (N.L) "
                          f"F(V.H) ks Os (N.H)^s{blinn}", APPROXIMATE, error))
    for term, value, what in (("kr", material.kr, "no mirror rays"), ("kt, ior", material.kt, "no refraction")):
        if value > 0:
            terms.append(Term(name, term, f"not written: {what}", DROPPED))
    return terms


def decay(attenuation):
    """(decay, scale): three's 1 / max(d^decay, 0.01) times ``scale`` for the lecture's
    fatt = min(1, 1 / (c1 + c2 d + c3 d^2)) where only one of c1, c2, c3 is nonzero (exact,
    for c2 or c3 where c d^p >= 1); else None."""
    c = np.asarray(attenuation, dtype=np.float64)
    alone = np.flatnonzero(c)
    if len(alone) != 1:
        return None
    p = int(alone[0])
    return p, (min(1.0, 1.0 / c[0]) if p == 0 else 1.0 / c[p])


def _light(scene, j, light, rows, materials):
    """([three light], terms) of scene light j (rows: its packed rows)."""
    name = light_name(j, light)
    if isinstance(light, DirectionalLight):
        row = rows[0]
        return ([{"type": "directional", **_colour(row[pk.IL:pk.IL + 3]),
                  "position": (-row[pk.DIR:pk.DIR + 3]).tolist(), "target": [0.0, 0.0, 0.0]}],
                [Term(name, "IL", "DirectionalLight, colour x intensity = IL, position - target = -direction",
                      EXACT)])
    mapped = decay(light.attenuation)
    if mapped is not None:
        p, scale = mapped
        where = "" if p == 0 else f" (exact where c{p + 1} d^{p} >= 1)"
        fatt = Term(name, "fatt", f"decay {p}, intensity x {scale:.6g}: 1 / max(d^{p}, 0.01){where}", EXACT)
    else:
        p = 2
        scale, fatt = inverse_square(scene, j, light, materials, "three.js light of decay 2")
    terms = [Term(name, "IL", "colour x intensity = IL", EXACT), fatt]
    entries = []
    if isinstance(light, SpotLight):
        terms.append(uniform_cone(scene, j, light, materials, f"SpotLight angle = cutoff, penumbra {CONE_EDGE:g} "
                                  "rad / angle: uniform inside the cone (its edge smoothed over those radians)"))
        angle = math.radians(light.cutoff)
        entries.append({"type": "spot", **_colour(scale * rows[0, pk.IL:pk.IL + 3]), "decay": p,
                        "position": light.position.tolist(), "target": (light.position + light.direction).tolist(),
                        "angle": angle, "penumbra": min(1.0, CONE_EDGE / angle)})
        return entries, terms
    if isinstance(light, (SphereLight, LineLight)):
        terms.append(sample_points_term(scene, j, light, materials, TARGET))
    elif not isinstance(light, PointLight):
        return [], [Term(name, "kind", "no mapping", DROPPED)]
    for row in rows:
        entries.append({"type": "point", **_colour(scale * row[pk.IL:pk.IL + 3]), "decay": p,
                        "position": row[pk.POS:pk.POS + 3].tolist()})
    return entries, terms


def _colour(intensity):
    peak = float(np.max(intensity))
    return {"color": (intensity / peak if peak > 0 else np.ones(3)).tolist(), "intensity": peak}
