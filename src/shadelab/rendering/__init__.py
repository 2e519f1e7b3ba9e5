"""``render``: a Scene in, a float image (and, on request, each term of the model) out; what it
will hold in memory is estimated, and a render too large refused, before it starts (``budget``)."""

import warnings

import numpy as np

from ..image import Image
from ..model import FACTOR_NAMES, LIGHT_SLOTS, TERMS, term_slot
from ..packed import pack
from ..scene.fields import SceneError, boolean, choice, integer
from ..scene.scene import MAX_DEPTH, MAX_SAMPLES, MAX_SIZE, RENDERERS, SHADING_MODES, TRACERS
from .budget import check


def render(scene, *, aovs=False, shading=None, width=None, height=None, packed=None, renderer=None,
           samples=None, max_depth=None, shadows=None, progress=True, buffer=None, denoise=None, max_memory=None,
           rows=None, derivs=False):
    """Render ``scene``; returns an ``Image`` (H, W, 3) float32, linear and unclamped.

    With ``aovs=True`` returns ``(image, aovs)``, aovs a dict of (H, W, 3) or (H, W) float32
    arrays: ``intrinsic``, ``ambient``, ``diffuse``, ``specular`` (summed over lights) and
    ``diffuse_j``, ``specular_j`` for light j; per light the factors ``n_dot_l_j``,
    ``r_dot_v_j``, ``fatt_j``, ``spot_j``; ``normal`` (unit, world space), ``depth`` (eye-space
    distance along the view axis, inf where nothing is hit), ``coverage`` (1 where a surface
    is) and ``clipped`` (1 where some channel of the image exceeds 1). Their sum
    intrinsic + ambient + diffuse + specular is the image wherever a surface is. The ray
    tracer's terms are those of the surfaces the primary rays hit (shadows included), and
    two more complete its sum: ``reflected`` and ``transmitted``, what arrived along the
    mirror and the refracted rays; with several samples per pixel each AOV is their mean.
    The path tracer's ``intrinsic`` is the emission seen at the primary hits and its
    ``ambient`` the light that arrived there by the integral (what Ia ka Od stands for); it
    adds ``indirect`` (the share of the image that came by the integral at any vertex),
    ``variance`` (the sample variance of the paths of each pixel) and ``albedo`` (kd Od);
    with ``denoise`` its image is denoised (then ``noisy`` is the image before). Radiosity's
    dict is an ``AOVs``, whose ``stats`` give its patch count, patch size, hemicube, the
    seconds its form factors took (0 when kept from an earlier render), its shots and whether
    it converged.

    With ``aovs`` and ``derivs`` (the rasterizer's, in every shading mode, and the ray tracer's,
    of the model at its primary hits: not through the mirror and refracted rays, nor the
    shadows' edges) the dict also holds forward derivatives of the image, signed (H, W, 3)
    float32, computed with it by the model:
    all of them for True, else those named in the sequence ``derivs``: ``d_ka``, ``d_kd``,
    ``d_ks``, ``d_n`` of each pixel's material, ``d_Ia``, ``d_Od``, ``d_Os`` channel by channel
    (dI_c / dIa_c), and for light j ``d_IL_j`` (channel by channel), ``d_c1_j``, ``d_c2_j``,
    ``d_c3_j``, ``d_exponent_j`` (the spot's) and ``d_position_x_j``, ``_y_j``, ``_z_j``; each 0
    across a gate of the model (``model.DERIV_NAMES``).

    ``shading``, ``width``, ``height``, ``renderer``, ``samples``, ``max_depth``, ``shadows``
    and ``denoise`` override the scene's render settings, checked as the scene's keys are;
    ``packed`` reuses the arrays of an earlier ``pack(scene)`` (a packing for the ray tracer
    keeps spheres and planes exact; the rasterizer repacks such a one). ``buffer``: the
    rasterizer's VisibilityBuffer of this geometry, camera and size, from an earlier
    ``visibility(...)``, so that a change of materials or lights shades it again without
    rasterizing. ``progress`` False keeps a long render from drawing its progress bar on the
    terminal. A render whose memory, estimated before it starts (``budget``), exceeds
    ``max_memory`` bytes (default: what the machine has free) is refused with one line.

    ``rows`` (first, end): only those rows of the image, an (end - first, W, 3) image (and AOVs)
    exactly as the whole image has them, for a render split into bands (``scale.tiles``): the
    tracers trace only their pixels, the rasterizer shades only their pixels of the whole
    frame's visibility buffer, radiosity solves and shows the whole frame. A denoised image
    is filtered whole and has no rows.
    """
    settings = scene.render
    renderer = choice(settings.renderer if renderer is None else renderer, "renderer", RENDERERS)
    mode = choice(settings.shading if shading is None else shading, "shading", SHADING_MODES)
    width = integer(settings.width if width is None else width, "width", 1, MAX_SIZE)
    height = integer(settings.height if height is None else height, "height", 1, MAX_SIZE)
    samples = integer(settings.samples if samples is None else samples, "samples", 1, MAX_SAMPLES)
    max_depth = integer(settings.max_depth if max_depth is None else max_depth, "max_depth", 0, MAX_DEPTH)
    shadows = settings.casts_shadows(renderer) if shadows is None else boolean(shadows, "shadows")
    denoise = settings.denoise if denoise is None else boolean(denoise, "denoise")
    if denoise and renderer != "pathtrace":
        raise SceneError(f'only the path tracer\'s images are denoised (the renderer is "{renderer}")', "denoise")
    band = _rows(rows, height)
    if denoise and rows is not None:
        raise SceneError("the denoiser filters the whole image at once: it has no rows", "denoise")
    if derivs and not (aovs and renderer in DIFFERENTIATED):
        raise SceneError("derivative AOVs come with aovs=True, from the rasterizer and the ray tracer only"
                         f' (the renderer is "{renderer}")', "derivs")
    check(scene, renderer, width, height, aovs or denoise, max_memory)
    exact = renderer in TRACERS
    if packed is None or (packed.exact and not exact and (len(packed.spheres) or len(packed.planes))):
        packed = pack(scene, renderer)
    # a value past float32 is reported once, below, not as NumPy's warnings on the way
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        if renderer == "raytrace":
            result = _ray_traced(packed, aovs, width, height, shadows, progress, settings, samples, max_depth, band,
                                 derivs)
        elif renderer == "pathtrace":
            result = _path_traced(packed, aovs, width, height, shadows, progress, settings, samples, max_depth, denoise,
                                  band)
        elif renderer == "radiosity":
            result = _radiosity(packed, scene.radiosity, aovs, width, height, mode, shadows, progress, settings,
                                max_memory)
            if rows is not None:
                result = _rows_of(result, aovs, *band)
        else:
            result = _rasterized(packed, aovs, width, height, mode, shadows, progress, settings, buffer, band,
                                 derivs)
    _report_non_finite(result[0] if aovs else result, band[0])
    return result


DIFFERENTIATED = ("raster", "raytrace")      # the renderers that give derivative AOVs


def _rows(rows, height):
    """(first, end) of ``rows``, whole numbers with 0 <= first < end <= height (all rows for None)."""
    if rows is None:
        return 0, height
    if not (isinstance(rows, (tuple, list)) and len(rows) == 2):
        raise SceneError(f"expected (first, end), the rows of a band, got {rows!r}", "rows")
    first = integer(rows[0], "rows", 0, height - 1)
    return first, integer(rows[1], "rows", first + 1, height)


def _rows_of(result, aovs, first, end):
    """Rows first .. end - 1 of a render's image (and AOVs)."""
    if not aovs:
        return result[first:end]
    image, out = result
    return image[first:end], {name: value[first:end] for name, value in out.items()}


def _report_non_finite(image, first_row=0):
    """One warning naming the first pixel, where some pixel is not a finite number (the image's
    first row the whole image's ``first_row``)."""
    image = np.asarray(image)
    if image.size == 0 or (np.isfinite(image.min()) and np.isfinite(image.max())):   # min and max keep a NaN
        return
    bad = ~np.isfinite(image).all(axis=-1)
    if bad.any():
        y, x = np.unravel_index(np.argmax(bad), bad.shape)
        y += first_row
        warnings.warn(f"{int(bad.sum())} pixels are not finite numbers (the first at pixel x = {x}, y = {y})",
                      RuntimeWarning, stacklevel=3)


def visibility(packed, width, height):
    """The rasterizer's VisibilityBuffer of ``packed`` at width x height, for ``render(buffer=)``."""
    from ..raster import rasterize

    return rasterize(packed, width, height)


def _rasterized(packed, aovs, width, height, mode, shadows, progress, settings, buffer, rows, derivs=False):
    from ..model import deriv_names, surface_arrays
    from ..raster import SHADERS, VisibilityBuffer, rasterize, sample_points
    from ..raster.modes import planes

    if buffer is None:
        buffer = rasterize(packed, width, height)
    elif buffer.ids.shape != (height, width) or (buffer.ids.size and buffer.ids.max() >= len(packed.triangles)):
        raise ValueError(f"buffer: expected the visibility buffer of this packing at {width} x {height} "
                         f"(rendering.visibility(packed, {width}, {height})), got one of "
                         f"{buffer.ids.shape[1]} x {buffer.ids.shape[0]} with triangle ids up to {buffer.ids.max()}")
    first, end = rows
    pixels = None if (first, end) == (0, height) else np.arange(first * width, end * width)
    vis = None
    if shadows and len(packed.lights):
        from ..raster.shadows import visibility_at

        vis = visibility_at(packed, *sample_points(buffer, packed, mode, pixels=pixels), quiet=not progress)
    terms, factors, *d = SHADERS[mode](buffer, packed, settings.background, split=aovs, factors=aovs, vis=vis,
                                       pixels=pixels, derivs=derivs)
    shape = (end - first, width)
    if not aovs:
        return Image(terms.reshape(shape + (3,)), settings.gamma)
    band = VisibilityBuffer(*(part[first:end] for part in buffer))
    image = Image(_term_sum(terms).reshape(shape + (3,)), settings.gamma)
    image[band.ids < 0] = settings.background
    covered = band.ids.ravel() >= 0
    points, normals, _ = surface_arrays(band.ids.ravel(), band.b1.ravel(), band.b2.ravel(), packed,
                                        smooth=mode != "flat")
    depth = np.where(covered, packed.camera.depth(points), np.inf)
    out = _aovs(image, terms, factors, packed.n_lights, normals, depth, covered, shape)
    if derivs:
        names = deriv_names(packed.n_lights) if derivs is True else derivs
        out.update(zip(names, planes(d[0]).reshape((-1,) + shape + (3,))))
    return image, out


def _ray_traced(packed, aovs, width, height, shadows, progress, settings, samples, max_depth, rows, derivs=False):
    from ..trace import trace_image

    first, end = rows
    traced = trace_image(packed, width, height, samples=samples, max_depth=max_depth, shadows=shadows,
                         background=settings.background, aovs=aovs, quiet=not progress, bailout=settings.adc_bailout,
                         span=(first * width, end * width), derivs=derivs)
    result = ray_traced_image(traced, width, end - first, settings, aovs)
    if derivs:
        from ..model import deriv_names
        from ..raster.modes import planes

        names = deriv_names(packed.n_lights) if derivs is True else derivs
        result[1].update(zip(names, planes(traced.derivs).reshape((-1, end - first, width, 3))))
    return result


def ray_traced_image(traced, width, height, settings, aovs=False):
    """A Traced (trace.whitted) as ``render`` returns it: the Image, with ``aovs`` and the
    dict of AOVs."""
    image = Image(traced.color.reshape(height, width, 3), settings.gamma)
    if not aovs:
        return image
    shape = (height, width)
    out = _aovs(image, traced.terms, traced.factors, traced.factors.shape[1], traced.normal, traced.depth,
                traced.coverage, shape)
    out.update(_images(shape, reflected=traced.secondary[:, 0], transmitted=traced.secondary[:, 1]))
    return image, out


def _path_traced(packed, aovs, width, height, shadows, progress, settings, samples, max_depth, denoise, rows):
    from ..trace.pathtrace import PathTracer

    first, end = rows
    tracer = PathTracer(packed, width, height, max_depth=max_depth, shadows=shadows,
                        background=settings.background, aovs=aovs or denoise, span=(first * width, end * width))
    tracer.trace(samples, quiet=not progress)
    return path_traced_image(tracer.result(), packed, width, end - first, settings, aovs, denoise)


def path_traced_image(traced, packed, width, height, settings, aovs=False, denoise=False):
    """A PathTraced (trace.pathtrace) as ``render`` returns it: the Image, with ``aovs`` and
    the dict of AOVs, ``denoise``d (which needs the AOVs traced); warns of paths left out."""
    if traced.bad:
        y, x = divmod(traced.first_bad, width)
        warnings.warn(f"{traced.bad} paths gave no finite light and were left out of the image "
                      f"(the first at pixel x = {x}, y = {y})", RuntimeWarning, stacklevel=3)
    shape = (height, width)
    color = traced.color.reshape(shape + (3,))
    if denoise:
        from ..trace.denoise import denoise as denoised

        color = denoised(color, traced.albedo.reshape(shape + (3,)), traced.normal.reshape(shape + (3,)))
    image = Image(color, settings.gamma)
    if not aovs:
        return image
    out = _aovs(image, traced.terms, traced.factors, packed.n_lights, traced.normal, traced.depth, traced.coverage,
                shape)
    out.update(_images(shape, reflected=traced.secondary[:, 0], transmitted=traced.secondary[:, 1],
                       indirect=traced.indirect, variance=traced.variance, albedo=traced.albedo))
    if denoise:
        out["noisy"] = np.ascontiguousarray(traced.color, dtype=np.float32).reshape(shape + (3,))
    return image, out


def _radiosity(packed, options, aovs, width, height, mode, shadows, progress, settings, max_memory):
    from ..radiosity import radiosity_render

    solved = radiosity_render(packed, width, height, patch_size=options.patch_size, hemicube=options.hemicube,
                              tolerance=options.tolerance, shading=mode, shadows=shadows,
                              background=settings.background, max_shots=options.max_shots, quiet=not progress,
                              max_memory=max_memory)
    rendered = radiosity_image(solved.shown, solved.patches, packed, width, height, settings, aovs)
    if not aovs:
        return rendered
    image, out = rendered
    return image, AOVs(out, stats=solved.stats)


class AOVs(dict):
    """The AOVs by name, and ``stats``: what the renderer reports of the render (radiosity:
    patches, patch_size, hemicube, form_factor_seconds, shots, converged)."""

    def __init__(self, aovs, stats=None):
        super().__init__(aovs)
        self.stats = dict(stats or {})


def radiosity_image(shown, patches, packed, width, height, settings, aovs=False):
    """A radiosity Display ``shown`` of the Patches of ``packed`` as ``render``
    returns it: the Image, with ``aovs`` and the dict of AOVs (intrinsic, ambient, diffuse,
    specular, normal, depth, coverage, clipped)."""
    from ..model import surface_arrays

    shape = (height, width)
    image = Image(shown.color.reshape(shape + (3,)), settings.gamma)
    if not aovs:
        return image
    buffer = shown.buffer
    ids = buffer.ids.ravel()
    covered = ids >= 0
    points, normals, _ = surface_arrays(ids, buffer.b1.ravel(), buffer.b2.ravel(), patches.packed(packed),
                                        smooth=False)
    depth = np.where(covered, packed.camera.depth(points), np.inf)
    out = _images(shape, intrinsic=shown.intrinsic, ambient=shown.ambient, diffuse=shown.diffuse,
                  specular=shown.specular, normal=normals)
    out["depth"] = depth.reshape(shape).astype(np.float32)
    out["coverage"] = covered.reshape(shape).astype(np.float32)
    out["clipped"] = (np.asarray(image) > 1.0).any(axis=-1).astype(np.float32)
    return image, out


def _images(shape, **parts):
    """(H*W, 3) arrays as (H, W, 3) float32 AOVs."""
    return {name: np.ascontiguousarray(part, dtype=np.float32).reshape(shape + (3,)) for name, part in parts.items()}


def _aovs(image, terms, factors, n_lights, normals, depth, coverage, shape):
    """The AOV dict (see ``render``) from per-pixel (H*W, ...) terms, factors and geometry."""
    # one transposing copy each, so that every term and factor is a contiguous float32 image
    grid = np.ascontiguousarray(terms.transpose(1, 0, 2), dtype=np.float32).reshape((-1,) + shape + (3,))
    factor_grid = np.ascontiguousarray(factors.transpose(1, 2, 0), dtype=np.float32).reshape(
        (n_lights, len(FACTOR_NAMES)) + shape)
    slotted = [term for term in TERMS if term.slot is not None]
    out = {term.name: grid[term_slot(term, 0)::LIGHT_SLOTS].sum(axis=0) if term.per_light else grid[term.slot]
           for term in slotted}
    for j in range(n_lights):
        out.update({term.aov(j): grid[term_slot(term, j)] for term in slotted if term.per_light})
        for f, name in enumerate(FACTOR_NAMES):
            out[f"{name}_{j}"] = factor_grid[j, f]
    out["normal"] = normals.reshape(shape + (3,))
    out["depth"] = depth.reshape(shape)
    out["coverage"] = np.asarray(coverage, dtype=np.float32).reshape(shape)
    image = np.asarray(image)
    out["clipped"] = (image[..., 0] > 1.0) | (image[..., 1] > 1.0) | (image[..., 2] > 1.0)
    return {name: np.asarray(value, dtype=np.float32) for name, value in out.items()}


def _term_sum(terms):
    """(P, T, 3) -> (P, 3): the terms added up in slot order (a strided ``sum(axis=1)`` is
    several times slower)."""
    total = terms[:, 0].copy()
    for slot in range(1, terms.shape[1]):
        total += terms[:, slot]
    return total
