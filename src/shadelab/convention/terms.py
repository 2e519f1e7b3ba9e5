"""The term-by-term record of an export: how each term of the lecture's model is written in the
target's convention, and whether that is exact, approximate or dropped.

An approximate term carries the largest difference it makes on the reference sphere, in 8-bit
levels: the sphere about the camera's look_at of radius 1 (or half the distance from look_at to
the nearest light with a position, where that is less, so that every light is outside it), seen
from the camera (its points with N.V > 0, a Fibonacci lattice of ``REFERENCE_POINTS``), lit by
the scene's lights and Ia, its
intensity I evaluated by ``model.shade`` twice, once as the lecture writes the scene and once
with the target's formula written in the lecture's terms, each clamped to [0, 1]:

    error = 255 max over the points and channels of |clamp(I_lecture) - clamp(I_target)|
"""

from typing import NamedTuple

import numpy as np

from .. import packed as pk
from ..model import shade

EXACT, APPROXIMATE, DROPPED = "exact", "approximate", "dropped"
REFERENCE_POINTS = 16384
CONE_EDGE = 1e-3      # radians over which a target's smoothed spot cone falls from 1 to 0: its edge is that sharp


class Term(NamedTuple):
    """One term of one part of the scene: ``part`` ('material "red"', 'lights[0] (point)',
    'scene'), ``term`` (ka, fatt, ...), ``mapping`` (the target's form, as a formula),
    ``status`` (EXACT, APPROXIMATE or DROPPED) and ``error`` (8-bit levels on the reference
    sphere; approximate terms only, else None)."""

    part: str
    term: str
    mapping: str
    status: str
    error: float | None = None

    def line(self):
        """The term as one line of ``--explain``."""
        error = f" (largest difference {self.error:.2f}/255 on the reference sphere)" if self.error is not None else ""
        return f"{self.part}: {self.term}: {self.mapping} [{self.status}{error}]"


def explanation(terms, target):
    """The lines ``--explain`` prints for ``terms`` of an export to ``target``, then a count."""
    lines = [f"{target}: each term of the lecture's model and how it is written"]
    lines += ["  " + t.line() for t in terms]
    counts = {status: sum(t.status == status for t in terms) for status in (EXACT, APPROXIMATE, DROPPED)}
    lines.append("  " + ", ".join(f"{n} {status}" for status, n in counts.items()))
    return "\n".join(lines)


def reference_radius(camera, lights):
    """The reference sphere's radius: 1, or half the distance from look_at to the nearest light
    position (area lights: their sample points) where that is less."""
    rows = pk.light_table(lights)
    positional = rows[rows[:, pk.KIND] != pk.DIRECTIONAL, pk.POS:pk.POS + 3]
    distances = np.linalg.norm(positional - camera.look_at, axis=1)
    nearest = float(np.min(distances[distances > 0], initial=np.inf))
    return min(1.0, nearest / 2)


def reference_sphere(camera, radius=1.0, count=REFERENCE_POINTS):
    """(points, normals, views), (P, 3) each: the reference sphere's points that face the camera."""
    k = np.arange(count) + 0.5
    z = 1 - 2 * k / count
    phi = k * np.pi * (3 - np.sqrt(5))
    ring = np.sqrt(1 - z * z)
    normals = np.c_[ring * np.cos(phi), ring * np.sin(phi), z]
    points = camera.look_at + radius * normals
    if camera.orthographic:
        views = np.tile(-camera.basis()[2], (len(points), 1))
    else:
        views = camera.position - points
        views = views / np.linalg.norm(views, axis=1, keepdims=True)
    facing = np.einsum("ij,ij->i", normals, views) > 0
    return points[facing], normals[facing], np.ascontiguousarray(views[facing])


def intensity(camera, material, lights, ambient):
    """(P, 3): I on the reference sphere for one Material under ``lights`` (scene lights) and Ia."""
    points, normals, views = reference_sphere(camera, reference_radius(camera, lights))
    table = pk.light_table(lights)
    image, _ = shade(points, normals, views, np.zeros(len(points), np.int64), pk.material_row(material)[None],
                     np.array(np.broadcast_to(np.asarray(ambient, dtype=np.float64), 3)), table, len(lights))
    return image[:, 0]


def difference(camera, lecture, target):
    """The largest difference, 8-bit levels, between two (material, lights, ambient) on the
    reference sphere (see the module docstring)."""
    a = np.clip(intensity(camera, *lecture), 0, 1)
    b = np.clip(intensity(camera, *target), 0, 1)
    return float(255 * np.max(np.abs(a - b), initial=0.0))


def worst(camera, materials, lecture_lights, target_lights, ambient):
    """The largest ``difference`` over ``materials`` when the lights change from
    ``lecture_lights`` to ``target_lights``."""
    return max((difference(camera, (m, lecture_lights, ambient), (m, target_lights, ambient)) for m in materials),
               default=0.0)


def used_materials(packed):
    """[(name, Material)] of the materials some object of ``packed`` uses, in table order."""
    from ..scene.material import Material

    names = {row: f'material "{name}"' for name, row in packed.material_rows.items()}
    used = np.unique(np.concatenate([packed.material_ids, packed.sphere_material_ids, packed.plane_material_ids]))
    result = []
    for m in used:
        row = packed.materials[m]
        material = Material(color=row[pk.OD:pk.OD + 3], specular_color=row[pk.OS:pk.OS + 3], ki=row[pk.KI],
                            ka=row[pk.KA], kd=row[pk.KD], ks=row[pk.KS], n=row[pk.N_EXP],
                            specular=("phong", "blinn")[int(row[pk.MODEL])], kr=row[pk.KR], kt=row[pk.KT],
                            ior=row[pk.IOR])
        result.append((names.get(int(m), f"material row {int(m)}"), material))
    return result


def materials_by_row(packed):
    """{material row: (name, Material)} of the rows ``used_materials`` gives."""
    used = np.unique(np.concatenate([packed.material_ids, packed.sphere_material_ids, packed.plane_material_ids]))
    return dict(zip(used.tolist(), used_materials(packed)))


def material_groups(packed):
    """[(material row, two_sided, face indices)]: packed's triangles by material and by side
    (closed surfaces first), the groups that hold any."""
    groups = []
    for m in np.unique(packed.material_ids):
        for sided in (False, True):
            faces = np.flatnonzero((packed.material_ids == m) & (packed.two_sided == sided))
            if len(faces):
                groups.append((int(m), sided, faces))
    return groups


def light_name(j, light):
    kinds = {"PointLight": "point", "DirectionalLight": "directional", "SpotLight": "spot", "SphereLight": "sphere",
             "LineLight": "line"}
    return f"lights[{j}] ({kinds.get(type(light).__name__, type(light).__name__)})"


def sample_points_term(scene, j, light, materials, target):
    """The Term of an area light written as its pass-0 sample points, ``samples`` point lights of
    IL / samples each: exact for one sample per pixel; with more, shadelab draws new points for
    each sample, so the error is that of pass 0's points against the mean over the passes."""
    from .. import packed as packed_module

    mapping = f"{light.samples} {target} point lights at the sample points, each IL / {light.samples}"
    passes = scene.render.samples
    if passes == 1:
        return Term(light_name(j, light), "area samples", mapping + " (render.samples = 1)", EXACT)
    points, normals, views = reference_sphere(scene.camera, reference_radius(scene.camera, [light]))
    errors = []
    for _, material in materials:
        row = packed_module.material_row(material)[None]
        ids = np.zeros(len(points), np.int64)

        def lit(table):
            return np.clip(shade(points, normals, views, ids, row, np.zeros(3), table, j + 1)[0][:, 0], 0, 1)

        first = lit(_rows_of(light, scene.render.seed, 0, j))
        mean = np.mean([lit(_rows_of(light, scene.render.seed, s, j)) for s in range(passes)], axis=0)
        errors.append(255 * float(np.max(np.abs(first - mean), initial=0.0)))
    return Term(light_name(j, light), "area samples", mapping + f" (shadelab redraws them for each of its "
                f"{passes} samples per pixel)", APPROXIMATE, max(errors, default=0.0))


INVERSE_SQUARE = (0.0, 0.0, 1.0)


def inverse_square(scene, j, light, materials, emitter):
    """(scale, Term): a light with a position as a physical ``emitter`` of intensity scale IL
    and fatt = 1/d^2: exact (scale 1) for attenuation [0, 0, 1], where d >= 1 (below, the
    lecture's min(1, ...) binds); else matched to fatt at d0, the light's distance to look_at,
    scale = fatt(d0) d0^2."""
    import dataclasses

    name = light_name(j, light)
    if np.array_equal(light.attenuation, INVERSE_SQUARE):
        return 1.0, Term(name, "fatt", f"1/d^2 of a {emitter} (exact where d >= 1)", EXACT)
    position = light.position if hasattr(light, "position") else (light.start + light.end) / 2
    distance = float(np.linalg.norm(scene.camera.look_at - position)) or 1.0
    c1, c2, c3 = light.attenuation
    scale = min(1.0, 1.0 / (c1 + c2 * distance + c3 * distance ** 2)) * distance ** 2
    target = dataclasses.replace(light, intensity=scale * light.intensity, attenuation=INVERSE_SQUARE)
    return scale, Term(name, "fatt", f"1/d^2 of a {emitter}, intensity x fatt(d0) d0^2 = {scale:.6g} "
                       f"(d0 = {distance:.6g}, the light's distance to look_at)", APPROXIMATE,
                       worst(scene.camera, [m for _, m in materials], [light], [target], scene.ambient))


def uniform_cone(scene, j, light, materials, mapping):
    """The Term of a spot written as a cone of uniform intensity: exact for exponent 0, else
    the difference of (-L.D)^0 from (-L.D)^p."""
    import dataclasses

    if light.exponent == 0:
        return Term(light_name(j, light), "spot", mapping, EXACT)
    target = dataclasses.replace(light, exponent=0.0)
    return Term(light_name(j, light), "spot", mapping + ", (-L.D)^0 for (-L.D)^p", APPROXIMATE,
                worst(scene.camera, [m for _, m in materials], [light], [target], scene.ambient))


def column_major(matrix):
    """A (4, 4) matrix as the 16 numbers OpenGL, glTF and three.js take, column by column."""
    return [float(x) for x in np.asarray(matrix).T.ravel()]


def _rows_of(light, seed, s, owner):
    rows = pk.light_rows(light, (seed, s, owner))
    rows[:, pk.OWNER] = owner
    return rows
