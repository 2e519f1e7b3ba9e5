"""PackedScene: the flat arrays every renderer reads, and ``pack``, the one step that makes them.

Data flows one way: a ``Scene`` (names, degrees, objects) goes through ``pack`` into a
PackedScene (tables of floats with the column layouts below), and renderers read only that.
Users write degrees and look-at points; packing turns them into cosines and unit vectors,
flattens every object into triangles (or, for the ray tracer, keeps spheres and planes exact)
and gives each material one row of the material table.

An area light (sphere, line) is packed as ``samples`` point-light rows, each carrying
IL / samples, and an AreaLight saying where they are drawn; ``PackedScene.light_pass(s)`` draws
the sample points of pass s (each ray-traced sample per pixel takes its own pass), so the
renderers see only point, directional and spot rows. The camera is packed as a PackedCamera:
its eye, frame and matrices. ``repack`` turns the packing of a scene into that of an edit of it.
"""

import math
from typing import NamedTuple

import numpy as np

from .scene.lights import DirectionalLight, Light, LineLight, PointLight, SphereLight, SpotLight, line_points, \
    sphere_points
from .scene.material import NORMALIZATIONS, SPECULAR_MODELS, Material
from .scene.objects import Plane, Sphere
from .scene.scene import TRACERS
from .vec import face_normals, unit

# Columns of a light row.
KIND = 0
POS = 1            # position (3)
DIR = 4            # unit direction the light travels (3)
IL = 7             # intensity, RGB (3)
ATT = 10           # c1, c2, c3
COS_CUTOFF = 13    # cosine of the spot's half-angle
SPOT_EXP = 14      # spot exponent p
OWNER = 15         # index of the scene light this row belongs to
WEIGHT = 16        # 1 / (rows of that light)
LIGHT_COLUMNS = 17
POINT, DIRECTIONAL, SPOT = 0, 1, 2      # values of KIND

# Columns of a material row.
OD, OS = 0, 3                      # Od (3), Os (3): diffuse and specular colour
KI, KA, KD, KS, N_EXP = 6, 7, 8, 9, 10
MODEL = 11                         # index into SPECULAR_MODELS: 0 (R.V)^n, 1 (N.H)^n
KR, KT, IOR = 12, 13, 14           # mirror reflection, transmission, index of refraction
NORMALIZATION = 15                 # index into NORMALIZATIONS: 0 the lecture's, 1 energy-normalized
MATERIAL_COLUMNS = 16

# Columns of the exact shapes' tables (ray tracer).
CENTER, RADIUS, SPHERE_COLUMNS = 0, 3, 4
CORNER, NORMAL, AXIS_A, AXIS_B, PLANE_COLUMNS = 0, 3, 6, 9, 12


class PackedCamera(NamedTuple):
    """The camera as renderers read it (OpenGL conventions, ``scene.camera``).

    eye : (3,) world space; frame : (3, 3) rows right, up, forward, unit, world space.
    orthographic : bool; half : the image's half-height at unit distance, tan(fov / 2), or in
    scene units, ortho_height / 2. view : (4, 4) world -> eye space; projection : (4, 4) eye ->
    clip space for a square image (only its [0, 0] depends on the aspect).
    """

    eye: np.ndarray
    frame: np.ndarray
    orthographic: bool
    half: float
    view: np.ndarray
    projection: np.ndarray

    @property
    def forward(self):
        return self.frame[2]

    def world_to_clip(self, width, height):
        """(4, 4): world space -> clip space for a width x height image."""
        projection = self.projection.copy()
        projection[0, 0] /= width / height
        return projection @ self.view

    def depth(self, points):
        """(P,): the eye-space distance of points (P, 3) along the view axis, (p - eye).forward
        (einsum, not a BLAS product: BLAS's worker threads would spin on the cores beside a render)."""
        return np.einsum("ij,j->i", np.asarray(points, dtype=np.float64) - self.eye, self.forward)


def pack_camera(camera):
    """The PackedCamera of a ``scene.Camera``."""
    half = camera.ortho_height / 2 if camera.orthographic else math.tan(math.radians(camera.fov) / 2)
    return PackedCamera(eye=np.array(camera.position, dtype=np.float64), frame=np.array(camera.basis()),
                        orthographic=camera.orthographic, half=half, view=camera.view_matrix(),
                        projection=camera.projection_matrix(1.0))


class AreaLight(NamedTuple):
    """An area light as packed: scene light ``owner``'s ``samples`` rows, lights[first:first +
    samples], drawn on the sphere of ``radius`` about ``a`` (``sphere``) or on the segment from
    ``a`` to ``b``."""

    owner: int
    first: int
    samples: int
    sphere: bool
    a: np.ndarray
    b: np.ndarray
    radius: float

    def points(self, seed):
        """(samples, 3): the sample points drawn with ``seed``."""
        if self.sphere:
            return sphere_points(self.a, self.radius, self.samples, seed)
        return line_points(self.a, self.b, self.samples, seed)


class PackedScene(NamedTuple):
    """The flat arrays every renderer reads (T triangles, M materials, K light rows, J lights).

    triangles : (T, 3, 3) float64, world space corners, counter-clockwise seen from outside.
    vertex_normals : (T, 3, 3) float64 unit normals at the corners; face_normals : (T, 3).
    material_ids : (T,) int64 rows of ``materials`` (M, MATERIAL_COLUMNS).
    two_sided : (T,) bool, open surfaces (N turned towards the viewer, never culled).
    vertex_ids : (T, 3) int64, each corner's vertex numbered across the scene, so corners that
    share a vertex (and its normal) share a number.
    lights : (K, LIGHT_COLUMNS) the light rows of pass 0; ``n_lights`` = J scene lights.
    ambient : (3,) Ia.
    spheres : (S, SPHERE_COLUMNS) centre and radius, world space; planes : (Q, PLANE_COLUMNS)
    rectangles (a corner, the unit normal, and the two dual axes that give a point's (a, b) in
    [0, 1]^2 over the rectangle); sphere_material_ids (S,), plane_material_ids (Q,). Only an
    ``exact`` packing fills these; otherwise spheres and planes are triangles like any mesh.
    camera : the PackedCamera. material_rows : material name -> its row of ``materials``.
    areas : the AreaLights; seed : the seed their samples are drawn with.
    """

    triangles: np.ndarray
    vertex_normals: np.ndarray
    face_normals: np.ndarray
    material_ids: np.ndarray
    two_sided: np.ndarray
    vertex_ids: np.ndarray
    materials: np.ndarray
    lights: np.ndarray
    n_lights: int
    ambient: np.ndarray
    spheres: np.ndarray
    planes: np.ndarray
    sphere_material_ids: np.ndarray
    plane_material_ids: np.ndarray
    camera: PackedCamera
    material_rows: dict
    areas: tuple
    seed: int
    exact: bool

    def light_pass(self, s):
        """(K, LIGHT_COLUMNS): the light rows of sample pass s (pass 0 is ``lights``); each pass
        draws the area lights' sample points anew, seeded by (seed, s, light)."""
        if s == 0:
            return self.lights
        table = self.lights.copy()
        for area in self.areas:
            table[area.first:area.first + area.samples, POS:POS + 3] = area.points((self.seed, s, area.owner))
        return table

    def with_material(self, name, material):
        """This packing with material ``name`` changed to ``material`` (no geometry repacked)."""
        table = self.materials.copy()
        table[self.material_rows[name]] = material_row(material)
        return self._replace(materials=table)

    def with_lights(self, lights, ambient):
        """This packing with other scene lights and ambient intensity Ia (RGB, or one number)."""
        lights = tuple(lights)
        ambient = np.array(np.broadcast_to(np.asarray(ambient, dtype=np.float64), (3,)))
        return self._replace(lights=light_table(lights, self.seed), n_lights=len(lights), areas=area_lights(lights),
                             ambient=ambient)

    def with_camera(self, camera):
        """This packing seen from ``camera`` (a ``scene.Camera``)."""
        return self._replace(camera=pack_camera(camera))


def repackable(old, new, same_objects=False):
    """Whether ``repack`` makes the packing of scene ``new`` from that of ``old``: not where
    ``new``'s objects are others (unless the caller knows they pack the same,
    ``same_objects``), its materials have other names, or ``packing`` decides otherwise (the
    renderer's kind, the seed)."""
    return ((new.objects is old.objects or same_objects) and list(new.materials) == list(old.materials)
            and packing(new) == packing(old))


def repack(packed, old, new, same_objects=False):
    """``packed``, the packing of scene ``old``, as the packing of ``new``, an edit of it: its
    changed materials, lights, ambient light and camera patched in, no geometry packed again;
    None where it is not ``repackable`` (``new`` must be packed afresh)."""
    if not repackable(old, new, same_objects):
        return None
    for name, material in new.materials.items():
        if old.materials[name] is not material:
            packed = packed.with_material(name, material)
    if new.lights is not old.lights or not np.array_equal(new.ambient, old.ambient):
        packed = packed.with_lights(new.lights, new.ambient)
    return packed if new.camera is old.camera else packed.with_camera(new.camera)


def packing(scene, renderer=None, seed=None):
    """What ``pack`` decides besides the objects, lights and materials: (exact, seed). The
    renderers that follow rays (``renderer``, default the scene's) get their spheres and
    planes exact; area lights are sampled with ``seed`` (default: the scene's render seed)."""
    return (renderer or scene.render.renderer) in TRACERS, scene.render.seed if seed is None else seed


def pack(scene, renderer=None, seed=None):
    """Flatten ``scene`` into the PackedScene that ``renderer`` (default: the scene's) reads,
    as ``packing`` decides: spheres (of uniform scale) and planes exact for the ray tracer,
    tessellated for the rasterizer, area lights sampled with the seed.
    """
    exact, seed = packing(scene, renderer, seed)
    table, material_rows, index_of = [material_row(Material())], {}, {}
    for name, material in scene.materials.items():
        material_rows[name] = _row_of(table, index_of, name, material)
    triangles, normals, ids, two_sided, vertex_ids, vertex_count = [], [], [], [], [], 0
    shapes = {Sphere: ([], []), Plane: ([], [])}
    for obj in scene.objects:
        if isinstance(obj.material, str):
            obj_material = material_rows[obj.material]
        elif isinstance(obj.material, Material):
            obj_material = _row_of(table, index_of, id(obj.material), obj.material)
        else:
            obj_material = 0
        row = exact_row(obj) if exact else None
        if row is not None:
            shapes[type(obj)][0].append(row)
            shapes[type(obj)][1].append(obj_material)
            continue
        mesh = obj.world_mesh()
        face_ids = np.full(len(mesh.faces), obj_material)
        if obj.material is None and mesh.face_groups is not None:
            rows = np.array([_row_of(table, index_of, id(m), m) for m in mesh.materials] + [0])
            face_ids = rows[mesh.face_groups]
        triangles.append(np.take(mesh.vertices, mesh.faces, axis=0))     # (T, 3, 3); np.take: 7x fancy indexing
        normals.append(np.take(mesh.normals, mesh.faces, axis=0))
        ids.append(face_ids)
        two_sided.append(np.full(len(mesh.faces), not mesh.closed))
        vertex_ids.append(mesh.faces + vertex_count)
        vertex_count += len(mesh.vertices)
    triangles = np.concatenate(triangles) if triangles else np.zeros((0, 3, 3))
    (spheres, sphere_ids), (planes, plane_ids) = shapes[Sphere], shapes[Plane]
    return PackedScene(
        triangles=np.ascontiguousarray(triangles, dtype=np.float64),
        vertex_normals=np.ascontiguousarray(np.concatenate(normals) if normals else np.zeros((0, 3, 3))),
        face_normals=face_normals(triangles),
        material_ids=np.concatenate(ids).astype(np.int64) if ids else np.zeros(0, np.int64),
        two_sided=np.concatenate(two_sided) if two_sided else np.zeros(0, bool),
        vertex_ids=np.concatenate(vertex_ids).astype(np.int64) if vertex_ids else np.zeros((0, 3), np.int64),
        materials=np.array(table),
        lights=light_table(scene.lights, seed),
        n_lights=len(scene.lights),
        ambient=np.asarray(scene.ambient, dtype=np.float64),
        spheres=np.array(spheres, dtype=np.float64).reshape(-1, SPHERE_COLUMNS),
        planes=np.array(planes, dtype=np.float64).reshape(-1, PLANE_COLUMNS),
        sphere_material_ids=np.array(sphere_ids, dtype=np.int64),
        plane_material_ids=np.array(plane_ids, dtype=np.int64),
        camera=pack_camera(scene.camera),
        material_rows=material_rows,
        areas=area_lights(scene.lights),
        seed=seed,
        exact=exact,
    )


def material_row(material):
    """(MATERIAL_COLUMNS,) float64: ``material`` as one row of the material table."""
    row = np.zeros(MATERIAL_COLUMNS)
    row[OD:OD + 3], row[OS:OS + 3] = material.color, material.specular_color
    row[[KI, KA, KD, KS, N_EXP]] = material.ki, material.ka, material.kd, material.ks, material.n
    row[MODEL] = SPECULAR_MODELS.index(material.specular)
    row[[KR, KT, IOR]] = material.kr, material.kt, material.ior
    row[NORMALIZATION] = NORMALIZATIONS.index(material.normalization)
    return row


def light_rows(light, seed=0):
    """(S, LIGHT_COLUMNS) float64: one light as S rows (OWNER left 0); S is 1 but for area
    lights, whose ``samples`` point rows each carry IL / samples, drawn with ``seed`` (a
    number or a sequence of numbers, as NumPy's generators take)."""
    if isinstance(light, DirectionalLight):
        return _row(DIRECTIONAL, light.intensity, direction=unit(light.direction))[None]
    if isinstance(light, SpotLight):
        return _row(SPOT, light.intensity, light.position, unit(light.direction), light.attenuation,
                    math.cos(math.radians(light.cutoff)), light.exponent)[None]
    if isinstance(light, PointLight):
        return _row(POINT, light.intensity, light.position, attenuation=light.attenuation)[None]
    if isinstance(light, (SphereLight, LineLight)):
        rows = np.array([_row(POINT, light.intensity / light.samples, p, attenuation=light.attenuation)
                         for p in light.sample_points(seed)])
        rows[:, WEIGHT] = 1.0 / light.samples
        return rows
    raise TypeError(f"not a light: {light!r}")


def light_table(lights, seed=0, s=0):
    """(K, LIGHT_COLUMNS): the rows of every light in order, OWNER set to j; light j's area
    samples of pass s are drawn with the seed sequence (seed, s, j), so that no two seeds,
    passes or lights share a draw."""
    table = [np.zeros((0, LIGHT_COLUMNS))]
    for owner, light in enumerate(lights):
        if not isinstance(light, Light):
            raise TypeError(f"not a light: {light!r}")
        rows = light_rows(light, (seed, s, owner))
        rows[:, OWNER] = owner
        table.append(rows)
    return np.concatenate(table)


def area_lights(lights):
    """The AreaLights of ``lights``, their rows where ``light_table(lights)`` puts them."""
    areas, first = [], 0
    for owner, light in enumerate(lights):
        if isinstance(light, SphereLight):
            centre = np.array(light.position, dtype=np.float64)
            areas.append(AreaLight(owner, first, light.samples, True, centre, centre, float(light.radius)))
        elif isinstance(light, LineLight):
            areas.append(AreaLight(owner, first, light.samples, False, np.array(light.start, dtype=np.float64),
                                   np.array(light.end, dtype=np.float64), 0.0))
        first += light.samples if isinstance(light, (SphereLight, LineLight)) else 1
    return tuple(areas)


def camera_frame(camera, width, height):
    """(5, 3): the PackedCamera ``camera`` as the primary-ray kernel reads it: the eye position,
    the right, up and forward unit vectors, and (sx, sy, 0), the half-width and half-height of
    the image at unit distance (perspective) or in scene units (orthographic)."""
    half = camera.half
    return np.array([camera.eye, *camera.frame, [half * width / height, half, 0.0]], dtype=np.float64)


def _row(kind, intensity, position=(0, 0, 0), direction=(0, 0, -1), attenuation=(1, 0, 0),
         cos_cutoff=-1.0, exponent=0.0):
    row = np.zeros(LIGHT_COLUMNS)
    row[KIND] = kind
    row[POS:POS + 3], row[DIR:DIR + 3] = position, direction
    row[IL:IL + 3], row[ATT:ATT + 3] = intensity, attenuation
    row[COS_CUTOFF], row[SPOT_EXP], row[WEIGHT] = cos_cutoff, exponent, 1.0
    return row


def _row_of(table, index_of, key, material):
    if key not in index_of:
        index_of[key] = len(table)
        table.append(material_row(material))
    return index_of[key]


def exact_row(obj):
    """A Sphere or Plane as one row of its exact table, world space; None for any other object
    and for a sphere scaled unevenly (an ellipsoid, left to the tessellation)."""
    matrix = obj.transform()
    linear = matrix[:3, :3]
    if isinstance(obj, Sphere):
        gram = linear.T @ linear
        if not np.allclose(gram, gram[0, 0] * np.eye(3), rtol=1e-12, atol=0):
            return None
        return np.r_[linear @ obj.center + matrix[:3, 3], obj.radius * np.sqrt(gram[0, 0])]
    if isinstance(obj, Plane):
        u, v = obj.axes()[:2]
        corner = obj.point - 0.5 * obj.size[0] * u - 0.5 * obj.size[1] * v
        e1, e2 = linear @ (obj.size[0] * u), linear @ (obj.size[1] * v)
        normal = np.cross(e1, e2)
        area = np.linalg.norm(normal)
        normal = normal / area
        # p = corner + a e1 + b e2 has a = (p - corner).f1 and b = (p - corner).f2
        f1, f2 = np.cross(e2, normal) / area, np.cross(normal, e1) / area
        return np.r_[linear @ corner + matrix[:3, 3], normal, f1, f2]
    return None
