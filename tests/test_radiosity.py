"""Radiosity against its closed forms: form factors of an enclosure, of two squares and their
reciprocity, the furnace, a convex object under Ia or one light, the flat display, the kept
form factors, the refusals, and the compiled kernels against their uncompiled source."""

import math
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

import shadelab
from shadelab import radiosity
from shadelab.radiosity import direct as direct_module
from shadelab.radiosity import hemicube as hemicube_module
from shadelab.radiosity import patches as patches_module
from shadelab.radiosity import render as radiosity_cache
from shadelab.scene.fields import SceneError

from pure import load_pure

PARALLEL = 0.19982       # unit squares facing each other at distance 1
PERPENDICULAR = 0.20004  # unit squares at right angles sharing an edge


def enclosure(material=None):
    """A unit cube of six planes of ``material``, normals inwards."""
    faces = [([0, -0.5, 0], [0, 1, 0]), ([0, 0.5, 0], [0, -1, 0]), ([-0.5, 0, 0], [1, 0, 0]),
             ([0.5, 0, 0], [-1, 0, 0]), ([0, 0, -0.5], [0, 0, 1]), ([0, 0, 0.5], [0, 0, -1])]
    return shadelab.Scene(camera=shadelab.Camera(position=[0, 0, 0.4], look_at=[0, 0, 0]),
                          objects=[shadelab.Plane(point=p, normal=n, size=1, material=material) for p, n in faces])


def two_squares(perpendicular):
    if perpendicular:
        squares = [shadelab.Plane(point=[0.5, 0, 0.5], normal=[0, 1, 0], size=1),
                   shadelab.Plane(point=[0.5, 0.5, 0], normal=[0, 0, 1], size=1)]
    else:
        squares = [shadelab.Plane(point=[0, 0, 0], normal=[0, 0, 1], size=1),
                   shadelab.Plane(point=[0, 0, 1], normal=[0, 0, -1], size=1)]
    return shadelab.pack(shadelab.Scene(objects=squares), "radiosity")


def geometry(packed, patch_size, hemicube):
    patches = radiosity.split(packed, patch_size)
    return patches, radiosity.form_factors(patches, hemicube)


def test_rows_of_a_closed_enclosure_sum_to_one():
    patches, ff = geometry(shadelab.pack(enclosure(), "radiosity"), 0.5, 48)
    F = ff.F.astype(np.float64)
    assert F.shape == (len(patches.areas),) * 2 == (6 * 2 * 9,) * 2
    assert_allclose(F.sum(axis=1), 1.0, atol=1e-6)
    assert_allclose(ff.sky, 0.0, atol=1e-12)
    # no patch sees itself or the patches of its own face
    face = patches.source // 2
    assert np.all(F[face[:, None] == face[None, :]] == 0.0)


@pytest.mark.parametrize("perpendicular, exact", [(False, PARALLEL), (True, PERPENDICULAR)],
                         ids=["parallel", "perpendicular"])
def test_two_squares_against_the_analytic_form_factor(perpendicular, exact):
    """F from one square to the other: the area-weighted mean over its patches of their
    patch-to-patch form factors to the other's, in both directions (reciprocity: equal areas)."""
    patches, ff = geometry(two_squares(perpendicular), 0.2, 64)
    F, A = ff.F.astype(np.float64), patches.areas
    a = patches.source < 2
    b = ~a
    forward = (A[a, None] * F[np.ix_(a, b)]).sum() / A[a].sum()
    backward = (A[b, None] * F[np.ix_(b, a)]).sum() / A[b].sum()
    assert forward == pytest.approx(exact, rel=0.01)
    assert backward == pytest.approx(exact, rel=0.01)
    assert_allclose(F.sum(axis=1) + ff.sky, 1.0, atol=1e-6)


def test_reciprocity_within_the_hemicube_error():
    """A_i F_ij = A_j F_ji: patch by patch within the hemicube's aliasing (a patch covers some
    tens of pixels), square by square to 1%."""
    patches, ff = geometry(two_squares(False), 0.25, 64)
    AF = patches.areas[:, None] * ff.F.astype(np.float64)
    assert np.abs(AF - AF.T).sum() / AF.sum() < 0.15
    a = patches.source < 2
    assert AF[np.ix_(a, ~a)].sum() == pytest.approx(AF[np.ix_(~a, a)].sum(), rel=0.01)


def test_the_furnace_converges_to_e_over_one_minus_rho():
    """Inside a closed box whose every surface has kd Od = rho and ki Od = E, B = E / (1 - rho)."""
    Od, E, kd = np.array([0.9, 0.6, 0.3]), 0.5, 0.8
    scene = enclosure(shadelab.Material(color=Od, ki=E / Od.max(), kd=kd, ka=0, ks=0))
    packed = shadelab.pack(scene, "radiosity")
    patches, ff = geometry(packed, 0.25, 32)
    tolerance = 1e-6
    solution = radiosity.solve(packed, patches, ff, tolerance)
    assert solution.converged
    emitted, rho = E / Od.max() * Od, kd * Od
    assert_allclose(solution.B, np.broadcast_to(emitted / (1 - rho), solution.B.shape), rtol=20 * tolerance)


@pytest.mark.parametrize("obj", [shadelab.Box(size=[1, 2, 1.5], rotate=[10, 20, 30]),
                                 shadelab.Sphere(radius=1, subdivisions=1)], ids=["box", "sphere"])
def test_a_convex_object_under_ia_alone_is_kd_od_ia(obj):
    Ia, Od, kd = np.array([0.2, 0.5, 0.8]), np.array([1.0, 0.7, 0.4]), 0.6
    obj.material = shadelab.Material(color=Od, kd=kd, ka=0.3, ks=0.5)
    scene = shadelab.Scene(ambient=Ia, objects=[obj])
    packed = shadelab.pack(scene, "radiosity")
    patches, ff = geometry(packed, 0.3, 32)
    assert np.all(ff.F == 0.0)
    assert_allclose(ff.sky, 1.0, atol=1e-12)
    solution = radiosity.solve(packed, patches, ff)
    assert_allclose(solution.B, np.broadcast_to(kd * Od * Ia, solution.B.shape), rtol=0, atol=1e-6)


@pytest.mark.parametrize("shadows", [True, False])
def test_a_convex_object_under_one_light_is_the_lectures_diffuse_term(shadows):
    """No patch sees another: B = IL kd Od max(N.L, 0) fatt at every patch centre (Ia = 0)."""
    IL, Od, kd, position = np.array([0.9, 0.8, 0.6]), np.array([0.3, 0.6, 1.0]), 0.7, np.array([2.0, 3.0, 1.5])
    attenuation = np.array([0.2, 0.1, 0.05])
    scene = shadelab.Scene(lights=[shadelab.PointLight(position=position, intensity=IL, attenuation=attenuation)],
                           objects=[shadelab.Box(size=[1, 0.8, 1.2], rotate=[0, 30, 10],
                                                 material=shadelab.Material(color=Od, kd=kd, ks=0.5, ka=0.4))])
    packed = shadelab.pack(scene, "radiosity")
    patches, ff = geometry(packed, 0.3, 32)
    solution = radiosity.solve(packed, patches, ff, shadows=shadows)
    towards = position - patches.centers
    d = np.linalg.norm(towards, axis=1)
    n_dot_l = np.maximum((patches.normals * towards).sum(axis=1) / d, 0.0)
    fatt = np.minimum(1.0, 1.0 / (attenuation[0] + attenuation[1] * d + attenuation[2] * d * d))
    expected = (fatt * n_dot_l)[:, None] * IL * kd * Od
    assert np.count_nonzero(n_dot_l) > len(n_dot_l) // 4
    assert_allclose(solution.B, expected, rtol=0, atol=1e-9)
    assert_allclose(solution.direct, expected, rtol=0, atol=1e-9)


def test_shadows_keep_the_direct_light_off_what_lies_behind_a_blocker():
    scene = shadelab.Scene(lights=[shadelab.PointLight(position=[0, 3, 0], intensity=1)],
                           objects=[shadelab.Plane(point=[0, 0, 0], normal=[0, 1, 0], size=4),
                                    shadelab.Box(center=[0, 1.5, 0], size=[1, 0.2, 1])])
    packed = shadelab.pack(scene, "radiosity")
    patches, ff = geometry(packed, 0.5, 16)
    floor = (patches.source < 2) & (np.abs(patches.centers[:, 0]) < 0.3) & (np.abs(patches.centers[:, 2]) < 0.3)
    assert floor.any()
    lit = radiosity.solve(packed, patches, ff, shadows=False)
    shadowed = radiosity.solve(packed, patches, ff, shadows=True)
    assert np.all(lit.direct[floor] > 0.01)
    assert np.all(shadowed.direct[floor] == 0.0)


def test_shots_can_be_taken_in_batches():
    packed = shadelab.pack(enclosure(shadelab.Material(ki=1, kd=0.5, ks=0)), "radiosity")
    patches, ff = geometry(packed, 0.5, 16)
    solution = radiosity.solve(packed, patches, ff, 1e-4, max_shots=1)
    assert solution.shots == 1 and not solution.converged
    assert solution.advance(9).shots == 10
    before = solution.unshot_power
    solution.advance()
    assert solution.converged and solution.unshot_power < before
    assert solution.unshot_power <= 1e-4 * solution.source_power
    taken = solution.shots
    assert solution.advance(5).shots == taken          # nothing left to shoot
    assert_allclose(solution.B, solution.E / (1 - 0.5), rtol=1e-3)


def cornell_like():
    """A floor, a red wall and a white block under an emissive square: some inter-reflection."""
    return shadelab.Scene(
        camera=shadelab.Camera(position=[0, 1.2, 3], look_at=[0, 0.3, 0], fov=50),
        lights=[shadelab.PointLight(position=[0, 1, -1.5], intensity=0.5)],
        materials={"white": shadelab.Material(kd=0.8, ks=0.4, n=10), "red": shadelab.Material(color=[1, 0.1, 0.1]),
                   "lamp": shadelab.Material(ki=4, kd=0, ks=0)},
        objects=[shadelab.Plane(point=[0, 0, 0], normal=[0, 1, 0], size=2, material="white"),
                 shadelab.Plane(point=[-1, 0.5, 0], normal=[1, 0, 0], size=[1, 2], material="red"),
                 shadelab.Plane(point=[0, 1.5, 0], normal=[0, -1, 0], size=0.5, material="lamp"),
                 shadelab.Box(center=[0.3, 0.25, 0.2], size=[0.5, 0.5, 0.5], material="white")])


@pytest.mark.parametrize("shading", ["flat", "gouraud"])
def test_the_display_shows_the_radiosities_and_its_parts_add_up(shading):
    packed = shadelab.pack(cornell_like(), "radiosity")
    solved = radiosity.radiosity_render(packed, 48, 40, patch_size=0.3, hemicube=32, shading=shading,
                                        background=(0.1, 0.2, 0.3))
    shown = solved.shown
    ids = shown.buffer.ids.reshape(-1)
    covered = ids >= 0
    assert 200 < covered.sum() < ids.size
    parts = shown.intrinsic + shown.diffuse + shown.ambient + shown.specular
    assert_allclose(parts[covered], shown.color[covered], rtol=1e-6, atol=1e-6)
    assert_allclose(shown.color[~covered], np.broadcast_to([0.1, 0.2, 0.3], (np.count_nonzero(~covered), 3)))
    assert np.all(shown.specular[covered] >= 0) and shown.specular.max() > 0.01
    solution = solved.solution
    if shading == "flat":
        # the patch's own values, but the direct light of the point light and of the lamp, per pixel
        lamp = shown.direct[:, 6:9]
        emitting = np.flatnonzero(solution.intrinsic.max(axis=1) > 0)
        first_bounce = direct_module.patch_share(solution.form_factors, solution, emitting)
        assert_allclose(shown.intrinsic[covered], solution.intrinsic[ids[covered]], rtol=1e-6, atol=1e-7)
        assert_allclose((shown.ambient - lamp)[covered], (solution.B - solution.E - first_bounce)[ids[covered]],
                        rtol=1e-5, atol=1e-6)
        assert np.all(lamp >= 0) and lamp.max() > 0.01


def test_a_solution_part_of_the_way_shows_the_patches_light_until_every_emitter_has_shot():
    packed = shadelab.pack(cornell_like(), "radiosity")
    patches, ff = geometry(packed, 0.3, 16)
    lamp = np.flatnonzero(packed.material_ids[patches.source] == packed.material_rows["lamp"])
    seen = set()
    for shots in (1, 10 * len(lamp)):
        solution = radiosity.solve(packed, patches, ff, max_shots=shots)
        shown = radiosity.display(packed, patches, solution, 48, 40, "flat")
        ids = shown.buffer.ids.reshape(-1)
        covered = ids >= 0
        first_bounce = direct_module.patch_share(ff, solution, lamp)
        per_pixel = bool(np.all(solution.shot[lamp].sum(axis=1) >= solution.source[lamp].sum(axis=1)))
        seen.add(per_pixel)
        expected = solution.B - solution.direct - (first_bounce if per_pixel else 0)
        assert_allclose((shown.intrinsic + shown.ambient - (shown.direct[:, 6:9] if per_pixel else 0))[covered],
                        expected[ids[covered]], rtol=1e-5, atol=1e-6)
        assert np.all(shown.ambient >= -1e-6)
        assert np.isnan(shown.direct[:, 6]).all() != per_pixel
    assert seen == {False, True}


def test_gouraud_spreads_a_uniform_radiosity_unchanged():
    scene = shadelab.Scene(ambient=0.5, camera=shadelab.Camera(position=[0.5, 2, 3]),
                           objects=[shadelab.Box(size=[1, 1, 1], material=shadelab.Material(color=[1, 0.5, 0.2], ks=0))])
    shown = radiosity.radiosity_render(shadelab.pack(scene, "radiosity"), 32, 32, patch_size=0.2, hemicube=16).shown
    covered = shown.buffer.ids.reshape(-1) >= 0
    assert_allclose(shown.color[covered], np.broadcast_to(0.6 * 0.5 * np.array([1, 0.5, 0.2]),
                                                          (covered.sum(), 3)), rtol=0, atol=1e-6)


def test_a_material_or_light_change_keeps_the_form_factors(monkeypatch):
    packed = shadelab.pack(cornell_like(), "radiosity")
    radiosity.clear_cache()
    first = radiosity.radiosity_render(packed, 24, 20, patch_size=0.3, hemicube=16)
    computed = []
    monkeypatch.setattr(radiosity_cache, "FormFactorJob", lambda *args: computed.append(args))
    kept = radiosity.radiosity_geometry(packed, 0.3, 16)
    redder = packed.with_material("white", shadelab.Material(color=[1, 0.3, 0.3], kd=0.8))
    second = radiosity.radiosity_render(redder, 24, 20, patch_size=0.3, hemicube=16)
    dimmer = packed.with_lights([], 0.2)
    third = radiosity.radiosity_render(dimmer, 24, 20, patch_size=0.3, hemicube=16)
    assert computed == []
    assert radiosity.radiosity_geometry(redder, 0.3, 16) is kept is radiosity.radiosity_geometry(dimmer, 0.3, 16)
    assert second.solution.form_factors is first.solution.form_factors is third.solution.form_factors
    white = packed.material_ids[first.patches.source] == packed.material_rows["white"]
    assert np.all(second.solution.B[white, 1] < first.solution.B[white, 1])
    assert not np.allclose(third.solution.B, first.solution.B)
    # another geometry is computed anew
    assert isinstance(radiosity_cache.pending_geometry(packed, 0.4, 16), radiosity_cache.PendingGeometry)
    assert len(computed) == 1
    radiosity.clear_cache()


def test_huge_patch_counts_and_hemicubes_are_refused_before_any_work():
    packed = shadelab.pack(cornell_like(), "radiosity")
    with pytest.raises(SceneError, match="patches") as refused:
        radiosity.radiosity_geometry(packed, 0.001, 16)
    assert refused.value.field == "radiosity.patch_size"
    with pytest.raises(SceneError) as refused:
        radiosity.radiosity_geometry(packed, 0.3, 4096)
    assert refused.value.field == "radiosity.hemicube"
    assert radiosity.form_factor_bytes(10_000) > 4 * 10_000 ** 2


def test_the_suggested_patch_size_fits_and_a_smaller_one_does_not():
    packed = shadelab.pack(cornell_like(), "radiosity")
    with pytest.raises(SceneError) as refused:
        radiosity.split(packed, 1e-9)
    message = str(refused.value)
    found = re.fullmatch(r"radiosity\.patch_size: 1e-09 makes \d+ patches, more than the 32768 allowed "
                         r"\(try ([0-9.e+-]+) or more\)", message)
    assert found, message
    suggested = float(found.group(1))
    k, size, _ = patches_module.divisions(packed, suggested)
    assert size == suggested and 0.9 * radiosity.MAX_PATCHES < int((k * k).sum()) <= radiosity.MAX_PATCHES
    smaller = suggested - 10.0 ** (math.floor(math.log10(suggested)) - 2)    # one less in the third figure
    with pytest.raises(SceneError, match=r"patches, more than the 32768 allowed \(try "):
        patches_module.divisions(packed, smaller)


def test_a_scene_of_more_triangles_than_patches_is_told_no_size_will_do():
    packed = shadelab.pack(shadelab.Scene(
        camera=shadelab.Camera(position=[0, 0, 3]), materials={"m": shadelab.Material()},
        objects=[shadelab.Plane(size=1, subdivisions=130, material="m")]), "radiosity")
    assert len(packed.triangles) > radiosity.MAX_PATCHES
    with pytest.raises(SceneError, match=r"^radiosity\.patch_size: 1 makes 33800 patches, more than the 32768 "
                                         r"allowed; the scene has 33800 triangles, one patch each at the least$"):
        patches_module.divisions(packed, 1.0)


def test_patches_split_every_triangle_uniformly():
    packed = shadelab.pack(shadelab.Scene(objects=[shadelab.Box(size=[1, 2, 3])]), "radiosity")
    patches = radiosity.split(packed, 0.5)
    corners = patches.corners
    sides = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2)
    assert sides.max() <= 0.5 + 1e-12
    assert patches.areas.sum() == pytest.approx(2 * (2 + 3 + 6))
    for t in range(len(packed.triangles)):     # the patches of each triangle tile it: same normal, its area
        own = patches.source == t
        assert np.all(patches.normals[own] @ packed.face_normals[t] > 1 - 1e-12)
    # a box's corners are shared within a face, never across faces
    face_of_vertex = {}
    for face, ids in zip(patches.source // 2, patches.vertex_ids):
        for vertex in ids:
            assert face_of_vertex.setdefault(vertex, face) == face
    # each face a (k + 1) x (k + 1) grid, k = ceil(diagonal / 0.5): 5, 7 and 8 for the 1 x 2, 1 x 3, 2 x 3 faces
    assert patches.n_vertices == 2 * (6 * 6 + 8 * 8 + 9 * 9)
    # the default patch size: 1/32 of the diagonal where that makes at most DEFAULT_PATCHES patches
    small = shadelab.pack(shadelab.Scene(objects=[shadelab.Plane(size=1)]), "radiosity")
    assert radiosity.split(small).size == pytest.approx(np.sqrt(2) / 32)
    # else the smallest size that makes no more
    size = radiosity.split(packed).size
    assert size > np.sqrt(1 + 4 + 9) / 32
    count = lambda size: int((patches_module.divisions(packed, size)[0] ** 2).sum())
    assert count(size) <= patches_module.DEFAULT_PATCHES < count(size * (1 - 1e-6))


def test_the_compiled_kernels_match_their_source():
    """The hemicube and the shooting loop give the same numbers uncompiled (tests/pure.py)."""
    pure = load_pure()
    packed = shadelab.pack(cornell_like(), "radiosity")
    patches = radiosity.split(packed, 0.6)
    compiled = radiosity.form_factors(patches, 10)
    uncompiled = pure.radiosity.form_factors(patches, 10)
    assert np.array_equal(compiled.FT, uncompiled.FT) and np.array_equal(compiled.blocks, uncompiled.blocks)
    assert_allclose(compiled.sky, uncompiled.sky, rtol=1e-12, atol=1e-12)
    one = radiosity.solve(packed, patches, compiled, 1e-5)
    other = pure.radiosity.solve(packed, patches, compiled, 1e-5)
    assert one.shots == other.shots > len(patches.areas)
    assert_allclose(one.B, other.B, rtol=1e-12, atol=1e-12)


def test_form_factors_that_would_not_fit_in_memory_are_refused_before_they_start(monkeypatch):
    from shadelab.rendering import budget

    packed = shadelab.pack(cornell_like(), "radiosity")
    radiosity.clear_cache()
    monkeypatch.setattr(budget, "available_memory", lambda: 1 << 20)
    n = len(radiosity.split(packed, 0.1).areas)
    with pytest.raises(shadelab.SceneError, match=r"^radiosity\.patch_size: the render needs about \d+ MiB \(the form "
                                                  rf"factors of {n:,} patches: \d+ MiB\), more than the 1 MiB free "
                                                  r"\(--max-memory to allow more\)$"):
        radiosity.radiosity_render(packed, 8, 8, patch_size=0.1, hemicube=64)
    radiosity.radiosity_render(packed, 8, 8, patch_size=0.1, hemicube=16, max_memory=1 << 30)


def test_form_factors_computed_in_batches_are_those_computed_at_once():
    packed = shadelab.pack(cornell_like(), "radiosity")
    radiosity.clear_cache()
    pending = radiosity_cache.pending_geometry(packed, 0.4, 16)
    steps = 0
    while not pending.done:
        pending.step(16)
        steps += 1
    batched = pending.geometry()
    assert steps > 1 and radiosity_cache.pending_geometry(packed, 0.4, 16) is batched, "kept once done"
    whole = radiosity.form_factors(radiosity.split(packed, 0.4), 16)
    assert np.array_equal(batched.form_factors.FT, whole.FT) and np.array_equal(batched.form_factors.sky, whole.sky)


@pytest.mark.parametrize("line, message", [
    ("patch_size = 0", "radiosity.patch_size: must be greater than 0, got 0"),
    ("hemicube = 4", "radiosity.hemicube: must be between 8 and 1024, got 4"),
    ("tolerance = 2", "radiosity.tolerance: must be greater than 0 and at most 1, got 2"),
    ("max_shots = -1", "radiosity.max_shots: must be between 0 and 2147483647, got -1"),
    ("color = 1", "radiosity.color: unknown key (expected one of patch_size, hemicube, tolerance, max_shots)"),
])
def test_a_bad_radiosity_key_is_one_line_naming_it(line, message):
    with pytest.raises(shadelab.SceneError) as error:
        shadelab.parse_scene(f"[radiosity]\n{line}\n", source="s.toml")
    assert str(error.value) == f"s.toml: {message}"


def room(lamp_gap=None, blocks=(), size=2.0):
    """A closed white room (kd 0.75) of side ``size`` lit by a 0.5 x 0.5 lamp (ki 10) at the
    ceiling's centre: set into an opening of the ceiling (None), or hung ``lamp_gap`` below a
    whole ceiling. ``blocks``: (center, size) of white boxes."""
    h = size / 2
    white = shadelab.Material(kd=0.75, ka=0, ks=0)
    lamp = shadelab.Material(ki=10, kd=0, ka=0, ks=0)
    walls = [([0, 0, 0], [0, 1, 0], size), ([0, h, -h], [0, 0, 1], size), ([0, h, h], [0, 0, -1], size),
             ([-h, h, 0], [1, 0, 0], size), ([h, h, 0], [-1, 0, 0], size)]
    objects = [shadelab.Plane(point=p, normal=n, size=s, material=white) for p, n, s in walls]
    down = [0, -1, 0]
    if lamp_gap is None:
        strip = (size - 0.5) / 2
        middle = 0.25 + strip / 2
        for point, extent in [([0, size, -middle], [size, strip]), ([0, size, middle], [size, strip]),
                              ([-middle, size, 0], [strip, 0.5]), ([middle, size, 0], [strip, 0.5])]:
            objects.append(shadelab.Plane(point=point, normal=down, size=extent, material=white))
        objects.append(shadelab.Plane(point=[0, size, 0], normal=down, size=0.5, material=lamp))
    else:
        objects.append(shadelab.Plane(point=[0, size, 0], normal=down, size=size, material=white))
        objects.append(shadelab.Plane(point=[0, size - lamp_gap, 0], normal=down, size=0.5, material=lamp))
    objects += [shadelab.Box(center=c, size=s, material=white) for c, s in blocks]
    return shadelab.Scene(camera=shadelab.Camera(position=[0, h, 0.99 * h], look_at=[0, h, -h], fov=90),
                          objects=objects)


def floor_mean(packed, patches, solution):
    floor = (np.abs(patches.centers[:, 1]) < 1e-9) & (patches.normals[:, 1] > 0.5)
    return (solution.B[floor, 0] * patches.areas[floor]).sum() / patches.areas[floor].sum()


def test_a_lamp_hung_just_below_the_ceiling_sends_the_room_what_a_lamp_set_into_it_does():
    """The lamp's upper side lights the ceiling behind it, a gap of a hundredth of a patch away:
    that light is trapped there (what leaves through the gap is a few thousandths of it). No ceiling patch may lie
    half behind the lamp and half in the room, carrying the trapped light out."""
    means = []
    for gap in (None, 0.002):
        packed = shadelab.pack(room(gap), "radiosity")
        patches, ff = geometry(packed, 0.25, 64)
        means.append(floor_mean(packed, patches, radiosity.solve(packed, patches, ff, 1e-4)))
    assert means[1] == pytest.approx(means[0], rel=0.005)


def corner_form_factor(a, b, c):
    """From a point to the rectangle [0, a] x [0, b] in the parallel plane at distance c above
    it, the point under a corner (odd in a and in b, so signed extents superpose)."""
    A, B = a / c, b / c
    return (A / np.sqrt(1 + A * A) * np.arctan(B / np.sqrt(1 + A * A))
            + B / np.sqrt(1 + B * B) * np.arctan(A / np.sqrt(1 + B * B))) / (2 * np.pi)


def rectangle_form_factor(x, z, x0, x1, z0, z1, c):
    """From the points (x, z) (n,) of a plane to the parallel rectangle [x0, x1] x [z0, z1] at distance c."""
    return (corner_form_factor(x1 - x, z1 - z, c) - corner_form_factor(x0 - x, z1 - z, c)
            - corner_form_factor(x1 - x, z0 - z, c) + corner_form_factor(x0 - x, z0 - z, c))


def test_lamberts_point_to_polygon_form_factor_against_the_closed_forms():
    rng = np.random.default_rng(1)
    x, z, c = rng.uniform(-1, 1, 200), rng.uniform(-1, 1, 200), rng.uniform(0.01, 1, 200)
    square = np.array([[-0.3, -0.2], [0.4, -0.2], [0.4, 0.5], [-0.3, 0.5]])
    halves = [square[[0, 1, 2]], square[[0, 2, 3]]]
    points, up = np.c_[x, np.zeros(200), z], np.broadcast_to([0.0, 1.0, 0.0], (200, 3))
    F = sum(direct_module.point_polygon(points, up, np.broadcast_to(
        np.stack([half[:, 0], np.zeros(3), half[:, 1]], axis=1), (200, 3, 3)) + np.c_[np.zeros(200), c,
                                                                                      np.zeros(200)][:, None])
            for half in halves)
    assert_allclose(F, rectangle_form_factor(x, z, -0.3, 0.4, -0.2, 0.5, c), rtol=1e-9, atol=1e-12)
    # a square across the point's horizon counts only above it: a side of the unit hemicube
    wall = np.array([[1.0, -1, -1], [1, 1, -1], [1, 1, 1], [1, -1, 1]])
    origin, normal = np.zeros((2, 3)), np.broadcast_to([0.0, 0, 1], (2, 3))
    side = direct_module.point_polygon(origin, normal, np.stack([wall[[0, 1, 2]], wall[[0, 2, 3]]])).sum()
    top = 4 * corner_form_factor(1.0, 1.0, 1.0)
    assert side == pytest.approx((1 - top) / 4, rel=1e-12)


@pytest.mark.parametrize("h", [4, 17, 64])
def test_the_delta_form_factors_are_those_of_the_pixels_and_sum_to_one_unscaled(h):
    dff = hemicube_module.delta_form_factors(h)
    assert dff.sum() == pytest.approx(1.0, abs=1e-12)
    edges = np.arange(2 * h + 1) / h - 1
    x0, z0 = np.meshgrid(edges[:-1], edges[:-1], indexing="xy")
    exact = rectangle_form_factor(0.0, 0.0, x0.ravel(), x0.ravel() + 1 / h, z0.ravel(), z0.ravel() + 1 / h, 1.0)
    assert_allclose(dff[:4 * h * h], exact, rtol=1e-9)
    # the hemicube's own error is the pixels' aliasing, not the weights: midpoint weights differ at O(1/h^2)
    centre = (edges[:-1] + edges[1:]) / 2
    x, y = np.meshgrid(centre, centre, indexing="xy")
    midpoint = 1 / (np.pi * (x * x + y * y + 1) ** 2) / (h * h)
    assert np.abs(midpoint.ravel() / dff[:4 * h * h] - 1).max() < 1.0 / h ** 2


def test_two_perpendicular_squares_at_the_default_settings():
    patches = radiosity.split(two_squares(True))
    ff = radiosity.form_factors(patches)
    F, A = ff.F.astype(np.float64), patches.areas
    a = patches.source < 2
    assert (A[a, None] * F[np.ix_(a, ~a)]).sum() / A[a].sum() == pytest.approx(PERPENDICULAR, rel=0.01)


def test_patches_are_cut_along_contacts_and_meet_corner_to_corner():
    """A block standing on the floor: no floor patch straddles its footprint, every floor
    patch edge inside the floor is shared by exactly two patches (no T-junction), and the
    display shares no vertex across the footprint."""
    scene = shadelab.Scene(objects=[shadelab.Plane(size=2), shadelab.Box(center=[0.1, 0.3, 0.05], size=[0.6, 0.6, 0.6],
                                                                         rotate=[0, 23, 0])])
    packed = shadelab.pack(scene, "radiosity")
    patches = radiosity.split(packed, 0.3)
    floor = patches.source < 2
    assert patches.areas[floor].sum() == pytest.approx(4.0)
    corners = patches.corners[floor]
    footprint = packed.triangles[2:][np.abs(packed.triangles[2:, :, 1]).max(axis=1) < 1e-12]     # the block's bottom
    assert len(footprint) == 2
    outline = np.unique(np.round(footprint.reshape(-1, 3), 9), axis=0)
    angle = np.arctan2(outline[:, 2] - 0.05, outline[:, 0] - 0.1)
    outline = outline[np.argsort(angle)]
    centres = patches.centers[floor]
    inside = np.ones(len(centres), bool)
    for a, b in zip(outline, np.roll(outline, -1, axis=0)):
        side = np.cross(b - a, [0, 1, 0])
        s = (corners - a) @ side
        assert np.all((s.max(axis=1) <= 1e-7) | (s.min(axis=1) >= -1e-7)), "a patch straddles the footprint"
        inside &= (centres - a) @ side > 0
    keys = np.round(corners * 1e7).astype(np.int64)
    edges = np.concatenate([np.stack([keys[:, k], keys[:, (k + 1) % 3]], axis=1) for k in range(3)])
    edges = np.sort(edges.view(np.dtype((np.void, 24))).reshape(-1, 2), axis=1)
    unique, count = np.unique(edges, axis=0, return_counts=True)
    ends = unique.view(np.int64).reshape(-1, 2, 3) / 1e7
    on_border = np.all(np.isclose(np.abs(ends[:, :, 0]), 1), axis=1) | np.all(np.isclose(np.abs(ends[:, :, 2]), 1),
                                                                                  axis=1)
    assert np.all(count[~on_border] == 2) and np.all(count[on_border] == 1)
    ids = patches.vertex_ids[floor]
    assert patches.areas[floor][inside].sum() == pytest.approx(0.36)
    assert not set(ids[inside].ravel()) & set(ids[~inside].ravel())


def test_the_ceiling_beside_a_lamp_is_no_brighter_than_further_out_but_for_the_lamps_own_light():
    """Looking up at a ceiling with a lamp hung a hundredth of a patch below it: the ring of the
    ceiling within one patch of the lamp is brighter than the ring one patch further out by no
    more than the lamp's direct light there (the closed form) accounts for."""
    gap, size = 0.0025, 0.25
    scene = room(gap)
    scene.camera = shadelab.Camera(position=[0, 1, 0], look_at=[0, 2, 0], up=[0, 0, -1], fov=100)
    packed = shadelab.pack(scene, "radiosity")
    shown = radiosity.radiosity_render(packed, 96, 96, patch_size=size, hemicube=64).shown
    from shadelab.model import surface_arrays

    ids = shown.buffer.ids.reshape(-1)
    covered = ids >= 0
    patches = radiosity.split(packed, size)
    points, _, _ = surface_arrays(ids[covered], shown.buffer.b1.reshape(-1)[covered],
                                  shown.buffer.b2.reshape(-1)[covered], patches.packed(packed), smooth=False)
    ceiling = np.abs(points[:, 1] - 2) < 1e-9
    x, z = points[ceiling, 0], points[ceiling, 2]
    color = shown.color[covered][ceiling].mean(axis=1)
    beyond = np.maximum(np.abs(x), np.abs(z)) - 0.25
    lamp = 0.75 * 10 * rectangle_form_factor(x, z, -0.25, 0.25, -0.25, 0.25, gap)
    near, far = (beyond > 0) & (beyond < size), (beyond > size) & (beyond < 2 * size)
    assert near.sum() > 100 and far.sum() > 100
    assert color[near].mean() - color[far].mean() <= lamp[near].mean() - lamp[far].mean() + 0.05 * color[far].mean()


def test_the_display_shows_the_lights_direct_term_per_pixel():
    """A plane under a point light: the radiosity display's diffuse part is the lecture's
    diffuse term at every pixel, as the rasterizer's Phong shading computes it."""
    scene = shadelab.Scene(camera=shadelab.Camera(position=[0, 2, 2], look_at=[0, 0, 0]),
                           lights=[shadelab.PointLight(position=[0.3, 0.7, 0.2], intensity=0.8)],
                           objects=[shadelab.Plane(size=2, material=shadelab.Material(kd=0.7, ks=0.3, n=20))])
    scene.radiosity = shadelab.RadiositySettings(patch_size=0.5, hemicube=16)
    _, raster = shadelab.render(scene, renderer="raster", shading="phong", width=40, height=32, aovs=True,
                                progress=False)
    _, shown = shadelab.render(scene, renderer="radiosity", width=40, height=32, aovs=True, progress=False)
    both = (raster["coverage"] > 0) & (shown["coverage"] > 0)
    assert both.sum() > 600
    assert_allclose(shown["diffuse"][both], raster["diffuse"][both], rtol=1e-5, atol=1e-6)
    assert_allclose(shown["specular"][both], raster["specular"][both], rtol=1e-5, atol=1e-6)


SAMPLES = 512


def test_radiosity_and_the_path_tracer_agree_surface_by_surface():
    """A closed room with a block, lit by a lamp hung just below the ceiling: the mean of each
    surface's pixels (away from its edges and the lamp; the two side walls together) agrees
    within 2 %, the path tracer's noise there below 0.5 % (its paths long enough that what
    they leave out, 0.75^49 of the light, is nothing)."""
    scene = room(0.01, blocks=[([0.3, 0.3, -0.2], [0.6, 0.6, 0.6])])
    scene.camera = shadelab.Camera(position=[0, 1, 0.99], look_at=[0, 1, -1], fov=90)
    scene.render = shadelab.RenderSettings(width=44, height=44, samples=SAMPLES, max_depth=48, seed=0)
    scene.radiosity = shadelab.RadiositySettings(patch_size=0.25, hemicube=64)
    image, aovs = shadelab.render(scene, renderer="radiosity", aovs=True, progress=False)
    traced, traced_aovs = shadelab.render(scene, renderer="pathtrace", aovs=True, progress=False)
    normal = np.round(aovs["normal"]).astype(int)
    normal = np.abs(normal[..., 0]) * 9 + normal[..., 1] * 3 + normal[..., 2]          # the side walls are one region
    inner = np.ones(normal.shape, bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            inner &= np.roll(np.roll(normal, dy, 0), dx, 1) == normal
    inner[[0, -1]] = inner[:, [0, -1]] = False
    lamp = aovs["intrinsic"].max(axis=2) > 0
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            inner &= ~np.roll(np.roll(lamp, dy, 0), dx, 1)
    image, traced = np.asarray(image).mean(axis=2), np.asarray(traced).mean(axis=2)
    variance = traced_aovs["variance"].mean(axis=2)
    regions = [inner & (normal == k) for k in np.unique(normal[inner])]
    regions = [region for region in regions if region.sum() >= 40]
    assert len(regions) == 4
    for region in regions:
        mean = traced[region].mean()
        assert np.sqrt(variance[region].sum() / SAMPLES) / region.sum() < 0.005 * mean
        assert image[region].mean() == pytest.approx(mean, rel=0.02)


def test_a_radiosity_render_reports_its_patches_and_hemicube():
    scene = cornell_like()
    scene.radiosity = shadelab.RadiositySettings(patch_size=0.3, hemicube=24)
    radiosity.clear_cache()
    _, aovs = shadelab.render(scene, renderer="radiosity", width=16, height=12, aovs=True, progress=False)
    patches = radiosity.split(shadelab.pack(scene, "radiosity"), 0.3)
    assert aovs.stats["patches"] == len(patches.areas) and aovs.stats["hemicube"] == 24
    assert aovs.stats["patch_size"] == 0.3 and aovs.stats["converged"] and aovs.stats["shots"] > 0
    assert aovs.stats["form_factor_seconds"] > 0
    job = hemicube_module.FormFactorJob(patches, 24)
    assert job.description == f"form factors ({len(patches.areas):,} patches, hemicube 24)"
    radiosity.clear_cache()
