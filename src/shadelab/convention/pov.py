"""POV-Ray 3.7 scene description language: a shadelab scene as the ray tracer sees it.

The formulas are POV-Ray's own (the POV-Ray 3.7 reference, wiki.povray.org, "Reference:Finish"
and "Reference:Light Source", and its source, source/core/lighting/lightsource.cpp
``Attenuate_Light`` and source/core/render/trace.cpp ``ComputePhong``, ``ComputeSpecular``):

    finish { emission e ambient a diffuse k phong p phong_size s specular q roughness r reflection { f } }
    I = e C + a C ambient_light + sum of lights Cl fade spot (k C max(N.L, 0)
          + p max(R.V, 0)^s + q max(N.H, 0)^(1/r)) + f I(reflected ray)

with C the pigment colour and Cl the light's colour; ``phong`` is the lecture's (R.V)^n and
``specular`` Blinn's (N.H)^n, both in the light's colour;

    fade = 2 / (1 + (d / fade_distance)^fade_power)         (1 without fade_distance)
    spot = (-L.D)^tightness  inside ``radius`` (= ``falloff``), 0 outside

So ki Od, Ia ka Od, kd Od, the highlights, kr, Warn's spot and a c1-only attenuation
(fatt = min(1, 1/c1), folded into the light's colour) are exact. A c2 or c3 attenuation
becomes a fade: s 2 / (1 + (d/fd)^p) = 1 / (c0 + c d^p) for s = 1 / (2 c0) and
fd = (c0 / c)^(1/p), exact where c1 = c0 >= 1 and one of c2, c3 is 0 (the lecture's min(1, ...)
never binds), else approximate. POV-Ray is left-handed: every z is negated, which shows the
same picture. Render with ``povray_command`` (no anti-aliasing, File_Gamma = 1).
"""

import math
import os

import numpy as np

from .. import packed as pk
from ..scene.lights import DirectionalLight, LineLight, PointLight, SphereLight, SpotLight
from .terms import APPROXIMATE, DROPPED, EXACT, Term, light_name, sample_points_term, used_materials, worst

TARGET = "POV-Ray 3.7"


def convert(scene, file_name):
    """({``file_name``: bytes}, terms): the POV-Ray source of ``scene`` and its [Term]."""
    from ..packed import pack

    settings = scene.render
    packed = pack(scene, renderer="raytrace")
    camera = scene.camera
    materials = used_materials(packed)
    terms = []
    aspect = settings.width / settings.height
    lines = [
        f"// render with: povray -A +FN File_Gamma=1.0 +W{settings.width} +H{settings.height} +I<this file>",
        "#version 3.7;",
        (f"global_settings {{ assumed_gamma 1.0 ambient_light {_rgb(packed.ambient)} "
         f"max_trace_level {settings.max_depth + 1} adc_bailout {_f(settings.adc_bailout)} }}"),
        f"background {{ color {_rgb(settings.background)} }}",
    ]
    terms.append(Term("scene", "Ia", "global_settings { ambient_light Ia }", EXACT))
    terms.append(Term("scene", "max_depth", "max_trace_level = max_depth + 1, adc_bailout = adc_bailout", EXACT))
    if camera.orthographic:
        height = camera.ortho_height
        lines.append(f"camera {{ orthographic location {_vec(camera.position)} sky {_vec(camera.up)} "
                     f"up y*{_f(height)} right x*{_f(height * aspect)} look_at {_vec(camera.look_at)} }}")
        terms.append(Term("camera", "projection", "orthographic, up = ortho_height, right = ortho_height W / H", EXACT))
    else:
        horizontal = 2 * math.degrees(math.atan(math.tan(math.radians(camera.fov) / 2) * aspect))
        lines.append(f"camera {{ perspective location {_vec(camera.position)} sky {_vec(camera.up)} up y "
                     f"right x*{_f(aspect)} angle {_f(horizontal)} look_at {_vec(camera.look_at)} }}")
        terms.append(Term("camera", "projection", "perspective, angle = 2 atan(tan(fov / 2) W / H) (horizontal)",
                          EXACT))
    # no_shadow on every object, not shadowless lights: a shadowless light makes no highlight
    shadowless = "" if settings.casts_shadows("raytrace") else " no_shadow"
    terms.append(Term("scene", "shadows", "no_shadow on every object" if shadowless else "shadows on", EXACT))
    for j, light in enumerate(scene.lights):
        rows = packed.lights[packed.lights[:, pk.OWNER] == j]
        light_lines, light_terms = _light(scene, j, light, rows, materials)
        lines += light_lines
        terms += light_terms
    for m, row in enumerate(packed.materials):
        lines.append(_texture(m, row))
    for name, material in materials:
        terms += _material_terms(scene, name, material)
    for sphere, m in zip(packed.spheres, packed.sphere_material_ids):
        lines.append(f"sphere {{ {_vec(sphere[pk.CENTER:pk.CENTER + 3])}, {_f(sphere[pk.RADIUS])} "
                     f"texture {{ M{m} }}{shadowless} }}")
    for plane, m in zip(packed.planes, packed.plane_material_ids):
        corner, normal = plane[pk.CORNER:pk.CORNER + 3], plane[pk.NORMAL:pk.NORMAL + 3]
        # the dual axes: [f1; f2; N] e1 = (1, 0, 0) and [f1; f2; N] e2 = (0, 1, 0)
        edges = np.linalg.inv(np.array([plane[pk.AXIS_A:pk.AXIS_A + 3], plane[pk.AXIS_B:pk.AXIS_B + 3], normal]))
        e1, e2 = edges[:, 0], edges[:, 1]
        corners = [corner, corner + e1, corner + e1 + e2, corner + e2, corner]
        lines.append(f"polygon {{ 5, {', '.join(_vec(c) for c in corners)} texture {{ M{m} }}{shadowless} }}")
    if len(packed.triangles):
        lines.append(_mesh2(packed, shadowless))
    return {file_name: ("\n".join(lines) + "\n").encode()}, terms


def povray_command(pov_file, out_png, width, height, threads=None):
    """The argument list that renders ``pov_file`` to ``out_png`` as one POV-Ray process: no
    display, no anti-aliasing (one ray per pixel, as shadelab's one sample), ``threads`` render
    threads (default: the cores), linear PNG output. Run it in the folder of ``pov_file``
    (POV-Ray's default I/O restrictions allow only that folder and the ones below)."""
    threads = threads or os.cpu_count()
    return ["povray", "-D", "-A", "-GA", f"+WT{threads}", f"+W{width}", f"+H{height}", "+FN", "File_Gamma=1.0",
            f"+I{pov_file}", f"+O{out_png}"]


def fade(attenuation):
    """[(s, fd, p)]: POV-Ray lights of colour s IL with fade_distance fd and fade_power p (fd
    None: no fade) that stand for fatt = min(1, 1 / (c1 + c2 d + c3 d^2)), and whether the
    first is exact. Each writes 1 / (c0 + c d^p) as s 2 / (1 + (d/fd)^p); c0 is c1, or 1 where
    c1 < 1 (there the cap min(1, ...) binds near the light, which a fade cannot)."""
    c1, c2, c3 = (float(c) for c in attenuation)
    if c2 == 0 and c3 == 0:
        return [(min(1.0, 1.0 / c1), None, None)], True
    candidates = []
    for p, c in ((1, c2), (2, c3)):
        if c > 0:
            for c0 in sorted({c1, 1.0} if c1 > 0 else {1.0}, reverse=True):
                candidates.append((1 / (2 * c0), (c0 / c) ** (1 / p), p))
    return candidates, c1 >= 1 and (c2 == 0) != (c3 == 0)


def _faded(light, s, fd, p):
    """``light`` with the fade written in the lecture's terms: IL 2 s / (1 + (d/fd)^p) is the
    light of intensity 2 s IL and attenuation [1, 1/fd, 0] or [1, 0, 1/fd^2] (the cap never binds)."""
    import dataclasses

    attenuation = [1.0, 1 / fd if p == 1 else 0.0, 1 / fd ** 2 if p == 2 else 0.0]
    return dataclasses.replace(light, intensity=2 * s * light.intensity, attenuation=attenuation)


def _light(scene, j, light, rows, materials):
    """(lines, terms) of scene light j, whose packed rows are ``rows``."""
    name = light_name(j, light)
    if isinstance(light, DirectionalLight):
        row = rows[0]
        # the light's plane beyond everything: a parallel light casts no shadow of what is behind it
        far = 1e4 * (1 + _extent(scene))
        return ([f"light_source {{ {_vec(-far * row[pk.DIR:pk.DIR + 3])} color {_rgb(row[pk.IL:pk.IL + 3])} "
                 f"parallel point_at <0, 0, 0> }}"],
                [Term(name, "L", "parallel light_source, point_at - location = direction", EXACT),
                 Term(name, "IL", "color IL", EXACT)])
    candidates, exact = fade(light.attenuation)
    if exact:
        s, fd, p = candidates[0]
        error = None
    else:
        errors = [worst(scene.camera, [m for _, m in materials], [light], [_faded(light, *c)], scene.ambient)
                  for c in candidates]
        best = int(np.argmin(errors))
        (s, fd, p), error = candidates[best], errors[best]
    c1, c2, c3 = light.attenuation
    if fd is None:
        fatt = Term(name, "fatt", f"min(1, 1/c1) = {_f(s)} folded into the colour", EXACT)
        fading = ""
    else:
        fatt = Term(name, "fatt", f"fade_distance {_f(fd)} fade_power {p}, colour x {_f(s)}: 2 s / (1 + (d/fd)^{p}) "
                    f"= 1 / ({_f(1 / (2 * s))} + {_f(1 / (2 * s * fd ** p))} d^{p}) for min(1, 1 / ({_f(c1)} + "
                    f"{_f(c2)} d + {_f(c3)} d^2))", EXACT if exact else APPROXIMATE, error)
        fading = f" fade_distance {_f(fd)} fade_power {p}"
    terms = [Term(name, "IL", "color IL", EXACT), fatt]
    lines = []
    spot = ""
    if isinstance(light, SpotLight):
        spot = (f" spotlight point_at {_vec(light.position + light.direction)} radius {_f(light.cutoff)} "
                f"falloff {_f(light.cutoff)} tightness {_f(light.exponent)}")
        terms.append(Term(name, "spot", "spotlight radius = falloff = cutoff, tightness = exponent: (-L.D)^p inside, "
                          "0 outside", EXACT))
    if isinstance(light, (SphereLight, LineLight)):
        terms.append(sample_points_term(scene, j, light, materials, TARGET))
    for row in rows:
        lines.append(f"light_source {{ {_vec(row[pk.POS:pk.POS + 3])} color {_rgb(s * row[pk.IL:pk.IL + 3])}"
                     f"{spot}{fading} }}")
    if not isinstance(light, (PointLight, SpotLight, SphereLight, LineLight)):
        terms.append(Term(name, "kind", "no mapping", DROPPED))
    return lines, terms


def _extent(scene):
    """The largest coordinate, in size, of the camera and of every object's tessellation."""
    sizes = [np.max(np.abs(scene.camera.position))]
    sizes += [np.max(np.abs(obj.world_mesh().vertices), initial=0.0) for obj in scene.objects]
    return float(max(sizes))


def _texture(m, row):
    """Material row m as a POV-Ray texture M{m}. POV-Ray's highlight is the light's colour, so
    Os enters as its mean channel, ks mean(Os)."""
    ks = row[pk.KS] * float(np.mean(row[pk.OS:pk.OS + 3]))
    n = row[pk.N_EXP]
    specular = (f"phong {_f(ks)} phong_size {_f(n)}" if row[pk.MODEL] == 0
                else f"specular {_f(ks)} roughness {_f(1 / max(n, 1e-6))}")
    return (f"#declare M{m} = texture {{ pigment {{ color {_rgb(row[pk.OD:pk.OD + 3])} }} "
            f"finish {{ emission {_f(row[pk.KI])} ambient {_f(row[pk.KA])} diffuse {_f(row[pk.KD])} "
            f"{specular} reflection {{ {_f(row[pk.KR])} }} }} }}")


def _material_terms(scene, name, material):
    import dataclasses

    from .terms import difference

    terms = [Term(name, "Od", "pigment { color Od }", EXACT),
             Term(name, "ki", "emission ki (times the pigment)", EXACT),
             Term(name, "ka", "ambient ka (times the pigment and ambient_light)", EXACT),
             Term(name, "kd", "diffuse kd, brilliance 1: kd C max(N.L, 0)", EXACT)]
    if material.specular == "phong":
        terms.append(Term(name, "ks, n", "phong ks phong_size n: (R.V)^n", EXACT))
    else:
        exact = material.n >= 1e-6
        target = dataclasses.replace(material, n=max(material.n, 1e-6))
        error = None if exact else difference(scene.camera, (material, scene.lights, scene.ambient),
                                              (target, scene.lights, scene.ambient))
        terms.append(Term(name, "ks, n", "specular ks roughness 1/n: (N.H)^n", EXACT if exact else APPROXIMATE,
                          error))
    grey = np.all(material.specular_color == material.specular_color[0])
    if grey or material.ks == 0:
        terms.append(Term(name, "Os", "a grey Os folded into phong / specular", EXACT))
    else:
        mean = float(np.mean(material.specular_color))
        error = difference(scene.camera, (material, scene.lights, scene.ambient),
                           (dataclasses.replace(material, specular_color=np.full(3, mean)), scene.lights,
                            scene.ambient))
        terms.append(Term(name, "Os", "the highlight takes the light's colour: Os -> its mean channel", APPROXIMATE,
                          error))
    terms.append(Term(name, "kr", "reflection { kr }: adds kr I(reflected ray)", EXACT))
    if material.kt > 0:
        terms.append(Term(name, "kt, ior", "not written: POV-Ray's transmit also dims the pigment's terms",
                          DROPPED))
    return terms


def _f(x):
    return f"{float(x):.10g}"


def _vec(v):
    """A world point or direction as a POV-Ray vector (z negated: POV-Ray is left-handed)."""
    return f"<{_f(v[0])}, {_f(v[1])}, {_f(-v[2])}>"


def _rgb(c):
    c = np.broadcast_to(np.asarray(c, dtype=np.float64), 3)
    return f"rgb <{_f(c[0])}, {_f(c[1])}, {_f(c[2])}>"


def _mesh2(packed, modifiers=""):
    """packed's triangles as one mesh2 (shared vertices by packed.vertex_ids), one texture per
    material, z negated."""
    ids, first = np.unique(packed.vertex_ids.ravel(), return_index=True)
    index = np.searchsorted(ids, packed.vertex_ids)
    flip = np.array([1.0, 1.0, -1.0])
    points = packed.triangles.reshape(-1, 3)[first] * flip
    normals = packed.vertex_normals.reshape(-1, 3)[first] * flip
    used = np.unique(packed.material_ids)
    texture_of = np.searchsorted(used, packed.material_ids)

    def rows(array, fmt):
        return ",\n".join(fmt % tuple(r) for r in array)

    faces = np.c_[index, texture_of]
    return (f"mesh2 {{\n vertex_vectors {{ {len(points)},\n{rows(points, '<%.9g, %.9g, %.9g>')} }}\n"
            f" normal_vectors {{ {len(normals)},\n{rows(normals, '<%.9g, %.9g, %.9g>')} }}\n"
            f" texture_list {{ {len(used)}, {', '.join(f'texture {{ M{m} }}' for m in used)} }}\n"
            f" face_indices {{ {len(faces)},\n{rows(faces, '<%d, %d, %d>, %d')} }}\n{modifiers}}}")
