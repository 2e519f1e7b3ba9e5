"""Wavefront OBJ and MTL: the scene's triangles and its materials.

The MTL conventions are those of the format's definition (Wavefront's "MTL material format",
Alias|Wavefront Advanced Visualizer manual, appendix B1): illumination model 2 is

    color = Ka Ia + Kd sum of lights (N.L_j) I_j + Ks sum of lights ((H.Hj)^Ns) I_j

Blinn's highlight, so a material maps as Ka = ka Od, Kd = kd Od, Ks = ks Os, Ns = n (exact for
``specular = "blinn"``; the lecture's (R.V)^n becomes (N.H)^(4n), close to it near the
highlight), Ke = ki Od (the emission most readers take), Ni = ior. OBJ holds no lights, camera
or ambient intensity. Reading an MTL back is ``Material.from_mtl`` (scene/material.py).
"""

import dataclasses

import numpy as np

from .terms import APPROXIMATE, DROPPED, EXACT, Term, difference, light_name, used_materials

TARGET = "Wavefront OBJ/MTL"
PHONG_TO_BLINN = 4.0      # (N.H)^(4n) is close to (R.V)^n: the angle between N and H is half that of R and V


def convert(scene, file_name):
    """({file name: bytes}, terms): ``file_name`` (STEM.obj: the triangles with their vertex normals,
    one ``usemtl`` group per material) and STEM.mtl."""
    stem = file_name.rsplit(".", 1)[0]
    from ..packed import pack

    packed = pack(scene, "raster")
    materials = used_materials(packed)
    ids, first = np.unique(packed.vertex_ids.ravel(), return_index=True)
    index = np.searchsorted(ids, packed.vertex_ids) + 1
    points = packed.triangles.reshape(-1, 3)[first]
    normals = packed.vertex_normals.reshape(-1, 3)[first]
    rows = np.unique(np.concatenate([packed.material_ids, packed.sphere_material_ids, packed.plane_material_ids]))
    lines = [f"mtllib {stem}.mtl", _block("v", points, "%.9g %.9g %.9g"), _block("vn", normals, "%.9g %.9g %.9g")]
    for m in rows:
        faces = index[packed.material_ids == m]
        lines += [f"usemtl m{m}", _block("f", np.repeat(faces, 2, axis=1), "%d//%d %d//%d %d//%d")]
    mtl, terms = [], []
    for m, (name, material) in zip(rows, materials):
        mtl.append(_newmtl(f"m{m}", material))
        terms += _terms(scene, name, material)
    for j, light in enumerate(scene.lights):
        terms.append(Term(light_name(j, light), "light", "not written: OBJ holds no lights", DROPPED))
    terms.append(Term("scene", "Ia, camera", "not written: OBJ holds neither", DROPPED))
    return {file_name: ("\n".join(lines) + "\n").encode(), f"{stem}.mtl": ("\n".join(mtl) + "\n").encode()}, terms


def blinn_exponent(material):
    """Ns for a Material: n, or PHONG_TO_BLINN n for the lecture's (R.V)^n."""
    return material.n * (PHONG_TO_BLINN if material.specular == "phong" else 1.0)


def _newmtl(name, material):
    od, os_ = material.color, material.specular_color
    return "\n".join([f"newmtl {name}", f"Ka {_rgb(material.ka * od)}", f"Kd {_rgb(material.kd * od)}",
                      f"Ks {_rgb(material.ks * os_)}", f"Ns {blinn_exponent(material):.10g}",
                      f"Ke {_rgb(material.ki * od)}", f"Ni {material.ior:.10g}", "illum 2", ""])


def _terms(scene, name, material):
    terms = [Term(name, "ka", "Ka = ka Od", EXACT), Term(name, "kd", "Kd = kd Od", EXACT),
             Term(name, "ks, Os", "Ks = ks Os", EXACT), Term(name, "ki", "Ke = ki Od", EXACT)]
    if material.specular == "blinn" or material.ks == 0:
        terms.append(Term(name, "n", "Ns = n, illum 2: (N.H)^Ns" if material.specular == "blinn" else
                          f"Ns = {PHONG_TO_BLINN:g} n (no highlight: ks = 0)", EXACT))
    else:
        target = dataclasses.replace(material, specular="blinn", n=blinn_exponent(material))
        error = difference(scene.camera, (material, scene.lights, scene.ambient), (target, scene.lights, scene.ambient))
        terms.append(Term(name, "n", f"Ns = {PHONG_TO_BLINN:g} n, illum 2: (N.H)^(4n) for (R.V)^n", APPROXIMATE, error))
    for term, value in (("kr", material.kr), ("kt", material.kt)):
        if value > 0:
            terms.append(Term(name, term, "not written: illum 2 has no ray-traced term", DROPPED))
    return terms


def _block(keyword, rows, fmt):
    """Rows of a numeric array as OBJ lines ``keyword`` fmt (formatted by NumPy, a block at once)."""
    import io

    buffer = io.StringIO()
    np.savetxt(buffer, rows, fmt=f"{keyword} {fmt}")
    return buffer.getvalue().rstrip("\n")


def _rgb(c):
    return " ".join(f"{float(x):.10g}" for x in c)
