"""``fit``: named fields of a Scene fitted so that its rendering reproduces a target image.

Geometry, camera and lights are known. The fields named are fitted in linear intensities (a
picture's pixels decoded through the scene's ``gamma``, an EXR's values as they are) over the
pixels where the scene shows a fitted surface; the background and the pixels clipped in the
target (1 in some channel) are left out and counted.

Each of the model's terms (``model``: intrinsic, ambient, diffuse_j, specular_j) is a product of
the fields that scale it, and of the rest:

    field                       scales, on its material's pixels (a light's: on all)
    ka, kd, ks, ki              ambient, diffuse_j, specular_j, intrinsic
    color (Od)                  intrinsic, ambient, diffuse_j, channel by channel
    specular_color (Os)         specular_j, channel by channel
    ambient.intensity (Ia)      ambient, channel by channel
    lights[j].intensity (IL)    diffuse_j and specular_j, channel by channel

With the terms shaded once with each of these fields at 1, the image is a polynomial in them,
linear in each: they are solved by bounded least squares (non-negative, within the fields'
upper bounds), in turns where two of them scale one term. The other fields (n, a light's
attenuation c1 c2 c3, a spot's exponent and cutoff) change the terms themselves: each is
searched within its bounds on an evenly spaced share of the pixels (the rasterizer shading those
again for each value tried), then all fields are finished together by Levenberg-Marquardt steps
on every pixel.

Fields that only a combination of shows in the image (ka and Ia on one material; kd and IL with
one light) are found from the Jacobian's null space: all but one of each such group keep their
given values, and the report says so. Standard errors are those of least squares,
sigma^2 (J^T J)^-1 with sigma^2 the residual variance.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np

from .model import term_at, term_count
from .packed import pack
from .scene.edit import field_value, locate, with_field
from .scene.fields import EXPONENT, LENGTH, RADIANCE, SceneError
from .scene.lights import SpotLight
from .scene.material import BOUNDS

# A material's fields that scale terms: the term kinds each scales, and whether per channel.
MATERIAL_TERMS = {"ka": (("ambient",), False), "kd": (("diffuse",), False), "ks": (("specular",), False),
                  "ki": (("intrinsic",), False), "color": (("intrinsic", "ambient", "diffuse"), True),
                  "specular_color": (("specular",), True)}
# The searched fields and their bounds (low, high).
MATERIAL_SEARCHED = {"n": BOUNDS["n"]}
LIGHT_SEARCHED = {"exponent": (0.0, EXPONENT), "cutoff": (0.0, 90.0), "attenuation": (0.0, LENGTH)}
FITTED = ("materials.NAME.ka, kd, ks, ki, color, specular_color, n; ambient.intensity; "
          "lights[J].intensity, attenuation; a spot's exponent and cutoff")
GRID = 10             # values of a searched field tried before its minimum is refined
STEP = 1e-7           # a Levenberg-Marquardt step this small (relative) ends the fit untaken
COARSE = 8192         # pixels of each material that the search uses (the final steps use all)
RANK = 1e-6           # a singular value below RANK times the largest: a combination the image does not show
DIFFERENCE_GAIN = 10  # the figure's difference panel: |target - fit| times this


@dataclasses.dataclass
class _Param:
    """One fitted field: ``size`` numbers (3 for a colour or intensity), ``linear`` (scales
    terms) or searched; ``material`` its material's name, ``light`` its light's index."""

    field: str
    key: str
    size: int
    low: float
    high: float
    linear: bool
    material: str | None = None
    light: int | None = None

    def scales(self, group, slot):
        """Whether this field scales term ``slot`` of the pixels of ``group`` (a material
        name, or None for the pixels of any other)."""
        kind = _kind(slot)
        if self.field == "ambient.intensity":
            return kind[0] == "ambient"
        if self.light is not None:
            return kind[0] in ("diffuse", "specular") and kind[1] == self.light
        return group == self.material and kind[0] in MATERIAL_TERMS[self.key][0]


@dataclasses.dataclass
class FitReport:
    """What ``fit`` found.

    values : field -> fitted value (float, or (3,) array for a colour or intensity).
    errors : field -> standard error (same shape), None where the field is held or undetermined.
    held : field -> the fields it cannot be told apart from (it keeps its given value, or 1
    where that is 0).
    undetermined : groups of fields that only a combination of shows in the image; a group of
    one, a field the image does not show at all (it keeps its given value).
    rmse : 255 times the root mean square difference of the linear intensities (8-bit units).
    pixels, clipped, background, other : pixels fitted; left out as clipped in the target, as
    background, as showing no fitted material.
    """

    values: dict
    errors: dict
    held: dict
    undetermined: list
    rmse: float
    pixels: int
    clipped: int
    background: int
    other: int

    def __str__(self):
        lines = []
        for field, value in self.values.items():
            error = self.errors.get(field)
            if field in self.held:
                lines.append(f"{field} = {_text(value)}  held: cannot be told apart from "
                             f"{', '.join(self.held[field])}")
            elif error is None:
                lines.append(f"{field} = {_text(value)}  undetermined")
            else:
                lines.append(f"{field} = {_text(value)} ± {_text(error)}")
        for group in self.undetermined:
            if len(group) == 1:
                lines.append(f"not shown by the image (kept at its given value): {group[0]}")
            else:
                lines.append(f"cannot be told apart (only a combination shows in the image): {', '.join(group)}")
        lines.append(f"RMSE {self.rmse:.4g} (8-bit units) over {self.pixels} pixels; left out: {self.clipped} "
                     f"clipped, {self.background} background, {self.other} of materials not fitted")
        return "\n".join(lines)


def _text(value):
    value = np.atleast_1d(np.asarray(value, dtype=float))
    parts = [f"{v:.6g}" for v in value]
    return parts[0] if len(parts) == 1 else "[" + ", ".join(parts) + "]"


def _kind(slot):
    """Term slot -> (kind, light index): intrinsic, ambient, diffuse j, specular j."""
    term, j = term_at(slot)
    return term.name, j


def read_target(path, gamma):
    """The target image at ``path`` as (H, W, 3) float64 linear intensities: an .exr's or
    .npy's values as they are, any other picture's pixels ``decode``d through ``gamma``."""
    from .image import decode

    path = Path(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".exr":
            import OpenEXR

            channels = OpenEXR.File(str(path)).channels()
            image = channels["RGB"].pixels if "RGB" in channels else np.dstack(
                [channels[c].pixels for c in "RGB"])
        elif suffix == ".npy":
            image = np.load(path, allow_pickle=False)
        else:
            from PIL import Image as PILImage

            with PILImage.open(path) as picture:
                image = decode(np.asarray(picture.convert("RGB")), gamma)
    except FileNotFoundError:
        raise SceneError("file not found", source=path) from None
    except Exception as error:      # OpenEXR, NumPy and Pillow each refuse a bad file their own way
        raise SceneError(f"cannot read the image: {error}", source=path) from None
    image = np.asarray(image, dtype=np.float64)
    if image.ndim != 3 or image.shape[2] != 3:
        raise SceneError(f"expected an RGB image, got an array of shape {image.shape}", source=path)
    return image


def _params(scene, fields):
    """The _Param of each field path; SceneError for a path that is unknown or not fitted."""
    params = []
    for field in fields:
        field_value(scene, field)           # an unknown path or key: its SceneError
        if field == "ambient.intensity":
            params.append(_Param(field, "intensity", 3, 0.0, RADIANCE, True))
            continue
        at = locate(scene, field)
        if at.holder == "materials" and at.key in MATERIAL_TERMS:
            high = 1.0 if MATERIAL_TERMS[at.key][1] else BOUNDS[at.key][1]
            params.append(_Param(field, at.key, 3 if MATERIAL_TERMS[at.key][1] else 1, 0.0, high, True,
                                 material=at.entry))
        elif at.holder == "materials" and at.key in MATERIAL_SEARCHED:
            params.append(_Param(field, at.key, 1, *MATERIAL_SEARCHED[at.key], False, material=at.entry))
        elif at.holder == "lights" and at.key == "intensity":
            params.append(_Param(field, at.key, 3, 0.0, RADIANCE, True, light=at.entry))
        elif at.holder == "lights" and at.key in LIGHT_SEARCHED and (
                at.key == "attenuation" or isinstance(at.part, SpotLight)):
            params.append(_Param(field, at.key, 3 if at.key == "attenuation" else 1, *LIGHT_SEARCHED[at.key],
                                 False, light=at.entry))
        else:
            raise SceneError(f"cannot be fitted (the fields fitted are {FITTED})", field)
    if len({p.field for p in params}) < len(params):
        seen = [p.field for p in params]
        raise SceneError("named twice", next(f for f in seen if seen.count(f) > 1))
    if not params:
        raise SceneError("no field to fit")
    return params


def _as_value(param, numbers):
    """A field's value as the scene takes it from its numbers."""
    numbers = [float(v) for v in np.atleast_1d(numbers)]
    return numbers if param.size == 3 else numbers[0]


class _Problem:
    """The target's fitted pixels and the terms of the scene there, as functions of the fields."""

    def __init__(self, scene, target, params, source):
        from .raster import SHADERS
        from .rendering import visibility

        settings = scene.render
        self.params, self.source = params, source
        self.linear = [p for p in params if p.linear]
        self.searched = [p for p in params if not p.linear]
        unit = scene
        for p in self.linear:
            unit = with_field(unit, p.field, [1.0] * 3 if p.size == 3 else 1.0)
        self.unit = unit
        self.packed = pack(unit, "raster")
        width, height = settings.width, settings.height
        if target.shape[:2] != (height, width):
            raise SceneError(f"expected an image of {width} x {height} pixels (the scene's size), got "
                             f"{target.shape[1]} x {target.shape[0]}", source=source)
        clipped = (target >= 1.0).any(axis=2).ravel()
        if clipped.all():
            raise SceneError("every pixel is clipped (1 in some channel): nothing is left to fit", source=source)
        self.buffer = visibility(self.packed, width, height)
        ids = self.buffer.ids.ravel()
        rows = np.where(ids >= 0, self.packed.material_ids[np.maximum(ids, 0)], -1)
        fitted_materials = sorted({p.material for p in params if p.material is not None})
        everywhere = any(p.material is None for p in params)
        groups = [(name, rows == self.packed.material_rows[name]) for name in fitted_materials]
        shown = np.zeros(len(ids), bool)
        for _, where in groups:
            shown |= where
        if everywhere:
            groups.append((None, (ids >= 0) & ~shown))
            shown = ids >= 0
        self.background = int((ids < 0).sum())
        self.clipped = int((shown & clipped).sum())
        self.other = int(((ids >= 0) & ~shown).sum())
        self.groups = [(name, np.flatnonzero(where & ~clipped)) for name, where in groups]
        if not sum(len(pixels) for _, pixels in self.groups):
            named = ", ".join(f"materials.{m}" for m in fitted_materials) or "the scene's surfaces"
            raise SceneError(f"no pixel left to fit: {named} show in none that is not clipped", source=source)
        self.whole_target, self.mode = target.reshape(-1, 3), settings.shading
        self.shader, self.background_color = SHADERS[self.mode], settings.background
        self.shadows = settings.casts_shadows() and len(self.packed.lights)
        self._choose(None)

    def share(self, most):
        """This problem on an evenly spaced share of its pixels: at most ``most`` of each group."""
        import copy

        shared = copy.copy(self)
        shared._choose(most)
        return shared

    def _choose(self, most):
        """Fit the pixels of each group, every stride-th of them where there are more than ``most``."""
        from .raster import sample_points

        chosen, self.slices, start = [], [], 0
        for name, pixels in self.groups:
            if most is not None and len(pixels) > most:
                pixels = pixels[::-(-len(pixels) // most)]
            chosen.append(pixels)
            self.slices.append((name, start, start + len(pixels)))
            start += len(pixels)
        self.pixels = np.concatenate(chosen)
        self.target = self.whole_target[self.pixels]
        self.vis = None
        if self.shadows:
            from .raster.shadows import visibility_at

            self.vis = visibility_at(self.packed, *sample_points(self.buffer, self.packed, self.mode,
                                                                 pixels=self.pixels), quiet=True)
        self.pieces = []        # (start, end, slot, indices of the linear params that scale it)
        for name, start, end in self.slices:
            for slot in range(term_count(self.packed.n_lights)):
                scaling = [k for k, p in enumerate(self.linear) if p.scales(name, slot)]
                self.pieces.append((start, end, slot, scaling))

    def terms(self, searched):
        """(T, P, 3) the terms at the fitted pixels with the searched fields at ``searched``
        (a list of arrays) and the linear ones at 1; None where those values are refused."""
        scene = self.unit
        try:
            for p, value in zip(self.searched, searched):
                scene = with_field(scene, p.field, _as_value(p, value))
        except SceneError:
            return None
        packed = self.packed.with_lights(scene.lights, scene.ambient)
        for name in {p.material for p in self.searched if p.material is not None}:
            packed = packed.with_material(name, scene.materials[name])
        terms, _ = self.shader(self.buffer, packed, self.background_color, split=True, vis=self.vis,
                               pixels=self.pixels)
        return np.ascontiguousarray(terms.reshape(len(self.pixels), -1, 3).transpose(1, 0, 2))

    def derivatives(self, terms, values, which):
        """(A, C): A (K, P * 3) the derivative of the model by each number of the linear params
        ``which`` at ``values`` (a list of arrays), C (P * 3,) the terms that none of them scales."""
        offsets = np.cumsum([0] + [self.linear[k].size for k in which])
        A = np.zeros((offsets[-1], len(self.pixels), 3))
        C = np.zeros((len(self.pixels), 3))
        for start, end, slot, scaling in self.pieces:
            term = terms[slot, start:end]
            for position, k in enumerate([None] + list(which)):
                if k is not None and k not in scaling:
                    continue
                scale = np.ones(3)
                for q in scaling:
                    if q != k:
                        scale = scale * values[q]
                if k is None:
                    if not any(q in which for q in scaling):
                        C[start:end] += term * scale
                elif self.linear[k].size == 1:
                    A[offsets[position - 1], start:end] += term * scale
                else:
                    for c in range(3):
                        A[offsets[position - 1] + c, start:end, c] += term[:, c] * scale[c]
        return A.reshape(len(A), len(self.pixels) * 3), C.ravel()

    def model(self, terms, values):
        """(P * 3,) the model's intensities at the fitted pixels."""
        return self.derivatives(terms, values, [])[1]

    def solve(self, terms, values, free):
        """The linear params ``free`` (indices) solved by bounded least squares, the others at
        ``values``; returns (values, residual sum of squares)."""
        values = list(values)
        blocks = []
        for k in free:          # turns: no two params of one block scale the same term
            for block in blocks:
                if not any(k in s and q in s for _, _, _, s in self.pieces for q in block):
                    block.append(k)
                    break
            else:
                blocks.append([k])
        b = self.target.ravel()
        if len(blocks) == 1:        # one solve, and the residual from its parts
            A, C = self.derivatives(terms, values, blocks[0])
            x = bounded_least_squares(A @ A.T, A @ (b - C), *self.bounds(blocks[0]))
            self.place(values, blocks[0], x)
            residual = b - C - x @ A
            return values, float(residual @ residual)
        for _ in range(500):
            before = np.concatenate([values[k] for k in free]) if free else np.zeros(0)
            for block in blocks:
                A, C = self.derivatives(terms, values, block)
                self.place(values, block, bounded_least_squares(A @ A.T, A @ (b - C), *self.bounds(block)))
            after = np.concatenate([values[k] for k in free]) if free else np.zeros(0)
            if np.all(np.abs(after - before) <= 1e-14 * np.maximum(np.abs(after), 1.0)):
                break
        residual = b - self.model(terms, values)
        return values, float(residual @ residual)

    def bounds(self, block):
        """(low, high): the bounds of the numbers of the linear params ``block``."""
        return tuple(np.concatenate([np.full(self.linear[k].size, getattr(self.linear[k], side)) for k in block])
                     for side in ("low", "high"))

    def place(self, values, block, x):
        """Put the numbers x of the linear params ``block`` into ``values``."""
        offset = 0
        for k in block:
            values[k] = x[offset:offset + self.linear[k].size]
            offset += self.linear[k].size


def bounded_least_squares(G, h, low, high):
    """argmin over low <= x <= high of x.G.x / 2 - h.x (G = A A^T positive semi-definite, a few
    unknowns): an active-set method (Lawson and Hanson's NNLS with an upper bound as well)."""
    size = len(h)
    x = low.astype(float).copy()
    free = np.zeros(size, bool)
    scale = max(float(np.abs(np.diag(G)).max(initial=0.0)), 1e-300)
    for _ in range(10 * size + 10):
        gradient = G @ x - h
        # a bound variable whose gradient points into the box may leave its bound
        leaving = ~free & (((x <= low) & (gradient < -1e-13 * scale)) | ((x >= high) & (gradient > 1e-13 * scale)))
        if not leaving.any():
            return x
        free[np.argmax(np.where(leaving, np.abs(gradient), -1.0))] = True
        while True:
            bound = ~free
            z = x.copy()
            z[free] = np.linalg.lstsq(G[np.ix_(free, free)], h[free] - G[np.ix_(free, bound)] @ x[bound],
                                      rcond=None)[0]
            outside = free & ((z < low) | (z > high))
            if not outside.any():
                x = z
                break
            # go from x towards z as far as the box allows, and fix the variables that reach a bound
            steps = np.where(z < low, (low - x) / np.where(z - x == 0, 1, z - x),
                             (high - x) / np.where(z - x == 0, 1, z - x))
            alpha = float(np.clip(steps[outside], 0.0, 1.0).min())
            x = np.clip(x + alpha * (z - x), low, high)
            reached = free & ((x <= low + 1e-15 * np.abs(low)) | (x >= high - 1e-15 * np.abs(high)) | outside &
                              (np.isclose(steps, alpha)))
            free &= ~reached
            x[reached & (z < low)] = low[reached & (z < low)]
            x[reached & (z > high)] = high[reached & (z > high)]
    return x


def _null_groups(J, sizes, names):
    """Groups of param names whose columns of J (N, sum(sizes)) only a combination of shows:
    the supports of J's null space (the eigenvectors of the column-scaled J^T J whose
    eigenvalue is below RANK^2 of the largest); a param whose columns are zero is a group alone."""
    norms = np.linalg.norm(J, axis=0)
    groups = [[names[k]] for k in range(len(sizes)) if not norms[sum(sizes[:k]):sum(sizes[:k + 1])].any()]
    live = norms > 0
    if live.sum() == 0:
        return groups
    scaled = J[:, live] / norms[live]
    eigenvalues, vectors = np.linalg.eigh(scaled.T @ scaled)
    owner = np.repeat(np.arange(len(sizes)), sizes)[live]
    for row in vectors.T[eigenvalues < RANK ** 2 * eigenvalues[-1]]:
        support = sorted({int(owner[i]) for i in np.flatnonzero(np.abs(row) > 1e-4)})
        group = [names[k] for k in support]
        if group and group not in groups:
            groups.append(group)
    return groups


def fit(scene, target, fields, source=None):
    """``scene`` with ``fields`` (paths, as ``edit`` writes them: ``materials.X.ks``,
    ``lights[0].intensity``, ``ambient.intensity``; a list, or one string of them separated by
    commas) fitted to ``target`` (a path, or an (H, W, 3) array of linear intensities); returns
    (fitted Scene, FitReport).

    The terms are the rasterizer's, with the scene's shading and shadows. ``source`` names the
    target in errors (default: its path). Raises SceneError naming the field or the target.
    """
    if isinstance(target, (str, Path)):
        source = source or str(target)
        target = read_target(target, scene.render.gamma)
    target = np.asarray(target, dtype=np.float64)
    if target.ndim != 3 or target.shape[2] != 3:
        raise SceneError(f"expected an (H, W, 3) image, got an array of shape {target.shape}", source=source)
    if isinstance(fields, str):
        fields = [field.strip() for field in fields.split(",")]
    params = _params(scene, list(fields))
    problem = _Problem(scene, target, params, source or "target")
    coarse = problem.share(COARSE) if len(problem.pixels) > COARSE else problem
    linear, searched = problem.linear, problem.searched
    given = [np.broadcast_to(np.asarray(field_value(scene, p.field), dtype=float), (p.size,)).copy()
             for p in linear]
    theta = [np.broadcast_to(np.asarray(field_value(scene, p.field), dtype=float), (p.size,)).copy()
             for p in searched]
    numbers = np.concatenate(theta) if theta else np.zeros(0)
    theta_given = list(theta)

    held, values, free = _held(coarse, coarse.terms(theta), given)

    def objective(on, numbers):
        """(residual sum of squares, linear values, terms) of problem ``on`` at searched ``numbers``."""
        shaded = on.terms(_split(numbers, searched))
        if shaded is None:
            return math.inf, None, None
        solved, rss = on.solve(shaded, values, free)
        return rss, solved, shaded

    # the searched numbers: in turns, each over its bounds on the coarse pixels; then all together
    for _ in range(4 if len(numbers) > 1 else 1):
        before = numbers.copy()
        for i in range(len(numbers)):
            p = searched[_owner(searched, i)]
            numbers[i] = _search(lambda v: objective(coarse, _with(numbers, i, v))[0], _low(p), p.high, numbers[i],
                                 logarithmic=p.key != "cutoff")
        if np.allclose(numbers, before, rtol=1e-9, atol=0):
            break
    numbers, values, terms, J = _polish(problem, lambda x: objective(problem, x), numbers, free)
    theta = _split(numbers, searched)
    sizes = [linear[k].size for k in free] + [p.size for p in searched]
    names = [linear[k].field for k in free] + [p.field for p in searched]

    residual = problem.target.ravel() - problem.model(terms, values)
    undetermined = _null_groups(J, sizes, names) if len(names) else []
    lost = {name for group in undetermined for name in group}
    for group in undetermined:      # a field the image does not show at all keeps its given value
        if len(group) == 1:
            for k, p in enumerate(linear):
                if p.field == group[0]:
                    values[k] = given[k]
            for k, p in enumerate(searched):
                if p.field == group[0]:
                    theta[k] = theta_given[k]
    errors = _standard_errors(J, residual, sizes, names, lost)
    fitted = scene
    report_values = {}
    for k, p in enumerate(linear):
        fitted = with_field(fitted, p.field, _as_value(p, values[k]))
    for p, value in zip(searched, theta):
        fitted = with_field(fitted, p.field, _as_value(p, value))
    for p in params:
        value = field_value(fitted, p.field)
        report_values[p.field] = float(value) if np.ndim(value) == 0 else np.asarray(value, dtype=float)
        errors.setdefault(p.field, None)
        if errors[p.field] is not None and p.size == 1:
            errors[p.field] = float(errors[p.field][0])
    rmse = 255.0 * math.sqrt(float(residual @ residual) / len(residual))
    report = FitReport(report_values, {p.field: errors[p.field] for p in params}, held, undetermined, rmse,
                       len(problem.pixels), problem.clipped, problem.background, problem.other)
    return fitted, report


def _held(problem, terms, given):
    """Of each group of linear fields that only a combination of shows, all but one keep their
    given values (1 where that is 0): the one fitted is a material's field before a light's or
    the ambient intensity, and one given as 0 before others. Returns (held: field -> the
    fields it cannot be told apart from, values of all, indices of the free ones)."""
    linear = problem.linear
    held, values, free = {}, [np.ones(p.size) for p in linear], list(range(len(linear)))
    while free:
        A, _ = problem.derivatives(terms, values, free)
        groups = _null_groups(A.T, [linear[k].size for k in free], [linear[k].field for k in free])
        if not groups:
            break
        order = sorted((k for k in free if linear[k].field in groups[0]),
                       key=lambda k: (bool(given[k].any()), linear[k].material is None, linear[k].size, k))
        k = order[-1]
        held[linear[k].field] = [f for f in groups[0] if f != linear[k].field]
        values[k] = given[k] if given[k].any() else np.ones(linear[k].size)
        free.remove(k)
    return held, values, free


def _standard_errors(J, residual, sizes, names, lost):
    """field -> the standard errors of its numbers, sqrt(diag(sigma^2 (J^T J)^-1)) with sigma^2
    the residual variance, over the fields not in ``lost`` (those get None)."""
    errors = {}
    if len(names):
        keep = np.repeat([name not in lost for name in names], sizes)
        sigma2 = float(residual @ residual) / max(len(residual) - int(keep.sum()), 1)
        covariance = np.linalg.pinv(J[:, keep].T @ J[:, keep]) * sigma2
        deviations = iter(np.sqrt(np.maximum(np.diag(covariance), 0.0)))
        for name, size in zip(names, sizes):
            errors[name] = None if name in lost else np.array([next(deviations) for _ in range(size)])
    return errors


def _polish(problem, objective, numbers, free, iterations=30):
    """Levenberg-Marquardt steps on the searched numbers and the free linear ones together (the
    linear ones solved again after each step), from ``numbers``, until a step is below STEP;
    returns the searched numbers, the linear values, the terms there and the Jacobian there."""
    low = np.array([_low(problem.searched[_owner(problem.searched, i)]) for i in range(len(numbers))])
    high = np.array([problem.searched[_owner(problem.searched, i)].high for i in range(len(numbers))])
    rss, values, terms = objective(numbers)
    damping = 1e-3
    for _ in range(iterations):
        J = _jacobian(problem, terms, values, numbers, free)
        if not len(numbers):
            return numbers, values, terms, J
        residual = problem.target.ravel() - problem.model(terms, values)
        G, g = J.T @ J, J.T @ residual
        diagonal = np.diag(G).copy()
        diagonal[diagonal == 0] = 1.0
        small = STEP * np.maximum(np.abs(numbers), 1.0)
        while damping < 1e12:
            step = np.linalg.lstsq(G + damping * np.diag(diagonal), g, rcond=None)[0][-len(numbers):]
            trial = np.clip(numbers + step, low, high)
            if np.all(np.abs(trial - numbers) <= small):
                return numbers, values, terms, J      # converged: a step this small is not worth taking
            cost, trial_values, trial_terms = objective(trial)
            if cost < rss:
                break
            damping *= 10
        else:
            break
        numbers, rss, values, terms = trial, cost, trial_values, trial_terms
        damping = max(damping / 10, 1e-12)
    return numbers, values, terms, _jacobian(problem, terms, values, numbers, free)


def _low(param):
    """The lowest value searched: the field's bound (a cutoff's just above 0, its bound being open)."""
    return param.low + (1e-9 if param.key == "cutoff" else 0.0)


def _owner(params, i):
    """The index of the param that number i of their concatenation belongs to."""
    return int(np.searchsorted(np.cumsum([p.size for p in params]), i, side="right"))


def _split(numbers, params):
    offsets = np.cumsum([0] + [p.size for p in params])
    return [np.asarray(numbers[offsets[k]:offsets[k + 1]], dtype=float) for k in range(len(params))]


def _with(numbers, i, value):
    numbers = numbers.copy()
    numbers[i] = value
    return numbers


def _jacobian(problem, terms, values, numbers, free):
    """J (P * 3, K): the model's derivatives by the free linear numbers (exact) and by the
    searched ones (differences of a step 1e-6 of the number's size, away from its bounds)."""
    columns = [problem.derivatives(terms, values, free)[0].T]
    searched = problem.searched
    base = problem.model(terms, values) if len(numbers) else None
    for i in range(len(numbers)):
        p = searched[_owner(searched, i)]
        step = 1e-6 * max(abs(numbers[i]), 1.0)
        if numbers[i] + step > p.high:
            step = -step
        moved = problem.terms(_split(_with(numbers, i, numbers[i] + step), searched))
        column = np.zeros(len(problem.pixels) * 3) if moved is None else (
            problem.model(moved, values) - base) / step
        columns.append(column[:, None])
    return np.concatenate(columns, axis=1)


def _search(f, low, high, start, logarithmic=True):
    """The minimum of f over [low, high]: the best of GRID values (evenly spaced in log(1 + x)
    where ``logarithmic``) and ``start``, refined by Brent's method between its neighbours."""
    forward = (lambda x: math.log1p(x - low)) if logarithmic else (lambda x: x)
    unclamped = (lambda u: low + math.expm1(u)) if logarithmic else (lambda u: u)

    def back(u):
        return min(max(unclamped(u), low), high)

    grid = np.linspace(forward(low), forward(high), GRID)
    points = sorted(set(grid.tolist()) | {forward(min(max(start, low), high))})
    costs = [f(back(u)) for u in points]
    best = int(np.argmin(costs))
    a, b = points[max(best - 1, 0)], points[min(best + 1, len(points) - 1)]
    return back(_brent(lambda u: f(back(u)), a, b, points[best], costs[best]))


def _brent(f, a, b, x, fx, tolerance=1e-9, iterations=100):
    """Brent's minimization of f on [a, b] from x (f(x) = fx), to ``tolerance`` relative."""
    golden = 0.3819660112501051
    w = v = x
    fw = fv = fx
    d = e = 0.0
    for _ in range(iterations):
        middle = (a + b) / 2
        tol = tolerance * abs(x) + 1e-14
        if abs(x - middle) <= 2 * tol - (b - a) / 2:
            break
        parabolic = False
        if abs(e) > tol:
            r = (x - w) * (fx - fv)
            q = (x - v) * (fx - fw)
            p = (x - v) * q - (x - w) * r
            q = 2 * (q - r)
            if q > 0:
                p = -p
            q = abs(q)
            if abs(p) < abs(q * e / 2) and q * (a - x) < p < q * (b - x):
                e, d = d, p / q
                parabolic = True
                if (x + d) - a < 2 * tol or b - (x + d) < 2 * tol:
                    d = tol if middle >= x else -tol
        if not parabolic:
            e = (a if x >= middle else b) - x
            d = golden * e
        u = x + (d if abs(d) >= tol else (tol if d > 0 else -tol))
        fu = f(u)
        if fu <= fx:
            if u >= x:
                a = x
            else:
                b = x
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            if u < x:
                a = u
            else:
                b = u
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v == x or v == w:
                v, fv = u, fu
    return x


def fit_figure(target, fitted, gamma):
    """target | fit | |target - fit| x DIFFERENCE_GAIN (both clamped to [0, 1], as pictures show
    them), as a PIL contact sheet: the first two encoded with ``gamma``, the difference linear."""
    from .image import contact_sheet, to_pil

    target, fitted = np.asarray(target, dtype=np.float64), np.asarray(fitted, dtype=np.float64)
    difference = np.abs(np.clip(target, 0, 1) - np.clip(fitted, 0, 1)) * DIFFERENCE_GAIN
    panels = [to_pil(target, gamma), to_pil(fitted, gamma), to_pil(difference)]
    middle = target.shape[1] // 2
    captions = [[(middle, "target")], [(middle, "fit")], [(middle, f"|difference| x {DIFFERENCE_GAIN}")]]
    return contact_sheet(panels, 3, captions)
