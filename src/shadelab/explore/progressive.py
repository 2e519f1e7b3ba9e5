"""Pictures that refine while nothing changes: the path tracer's image pass by pass, radiosity's
solution shot by shot, each shown on the page as it improves.

A page's render thread works on one Refinement at a time, in slices (``step``): sample passes
or shots for about SLICE_S, or one pass where a pass takes longer, so that the requests of
other pages get in between and an edit of this page is taken up at the end of the slice.
``step`` returns the Frames to show now: after 1, 2, 4, 8 ... passes (1, 4, 16 ... shots), at
least every SHOW_EVERY_S, and once the picture is done; none in between.

The path tracer first shows one pass at the largest of the sizes 1, 1/2, 1/4 and 1/8 of the
image whose pass it expects within FIRST_IMAGE_S (from the time per path of the passes
before), then refines at the full size: one PathTracer adds passes, so that its image after n
passes is ``render(scene, samples=n)`` bit for bit, up to the scene's samples (at most
MAX_SAMPLES). An edit that leaves the geometry as it was (a material other than its kt, a
light, the camera) keeps the ray tracer's Geometry, so that Embree's scene is not built again.

Radiosity keeps each geometry's patches and form factors (``radiosity.radiosity_geometry``),
so an edit of a material or a light solves again from the kept form factors, and shows the
shots as they converge to ``[radiosity] tolerance``.
"""

import dataclasses
import time

import numpy as np

from ..rendering import path_traced_image, radiosity_image
from ..scene.fields import SceneError
from ..scene.scene import SHADING_MODES
from .display import Display
from .views import IMAGE_VIEWS, framed, image_and_aovs, term_picture

PROGRESSIVE = ("pathtrace", "radiosity")       # the renderers whose pictures refine
MAX_SAMPLES = 4096          # passes the path tracer refines to at most
MAX_PATCHES = 16384         # radiosity patches the explorer solves at most (their form factors take a minute)
FIRST_IMAGE_S = 0.05        # the first pass after an edit, at most (it is shown smaller when it would be longer)
PREVIEW_SCALES = (1, 2, 4, 8)
SLICE_S = 0.03              # the render thread's slice of refinement, at least
TILE = 16384                # paths traced together: a pass can stop for a new request after any tile
SHOW_EVERY_S = 0.5          # frames are shown at least this often while refining
FIRST_SHOTS = 16            # radiosity's first slice of shots
FORM_FACTOR_BATCH = 16      # patches whose hemicubes one step renders (tens of ms), between other pages' work


def refinement(scene, packed, display, previous=None, held=False):
    """The Refinement of ``scene`` (its renderer one of PROGRESSIVE) and its packing as
    ``display`` shows it; ``previous``, the page's refinement before, passes on what it can
    keep; ``held``: the control is still moving, so stop after the first frames."""
    kind = PathRefinement if scene.render.renderer == "pathtrace" else RadiosityRefinement
    return kind(scene, packed, display, previous if isinstance(previous, kind) else None, held)


class Refinement:
    """What both refinements share: the scene and display shown, the schedule of frames, and
    the time since the edit (``elapsed``)."""

    def __init__(self, scene, packed, display, held):
        self.scene, self.packed, self.display, self.held = scene, packed, display, held
        self.width, self.height = scene.render.width, scene.render.height
        self.started = time.perf_counter()
        self.shown_at, self.next_shown, self.preview = None, 1, False
        self.done = False
        self.seq = self.version = None      # of the page's request it shows (set by the server)

    @property
    def elapsed(self):
        return time.perf_counter() - self.started

    def continues(self, scene, packed, display):
        """Whether this refinement can go on showing ``scene`` as ``display`` shows it (only
        what it does not depend on changed); then ``update`` takes them up."""
        return False

    def note(self):
        """A line for the page to show before a step that takes long, or None."""

    def update(self, scene, display):
        """Show ``scene`` and ``display`` from now on (``continues`` said they can be)."""
        self.scene, self.display, self.done = scene, display, False
        self.shown_at, self.held = None, False

    def due(self, count, finished):
        """Whether frames are to be shown at ``count`` passes or shots (``finished``: no more)."""
        now = time.perf_counter()
        if finished or self.shown_at is None or count >= self.next_shown or now - self.shown_at >= SHOW_EVERY_S:
            self.shown_at = now
            self.next_shown = count * self.growth
            return True
        return False


class PathRefinement(Refinement):
    """The path-traced image refining pass by pass (see the module); ``tracer`` is the
    full-size PathTracer, ``geometry`` its trace.Geometry."""

    growth = 2

    def __init__(self, scene, packed, display, previous=None, held=False):
        super().__init__(scene, packed, single(display), held)
        self.aovs = needs_aovs(scene, display)
        self.tracer = None
        self.geometry = None
        if previous is not None and previous.geometry is not None and same_shapes(previous.packed, packed):
            self.geometry = previous.geometry.with_materials(packed)
        self.seconds_per_path = previous.seconds_per_path if previous is not None else None
        self.target = min(scene.render.samples, MAX_SAMPLES)

    @property
    def samples(self):
        return self.tracer.samples if self.tracer is not None else 0

    def info(self):
        return {"renderer": "pathtrace", "samples": 1 if self.preview else self.samples, "of": self.target,
                "done": self.done}

    def continues(self, scene, packed, display):
        settings, mine = scene.render, self.scene.render
        return (packed is self.packed and (settings.width, settings.height, settings.max_depth) ==
                (mine.width, mine.height, mine.max_depth) and settings.casts_shadows() == mine.casts_shadows()
                and np.array_equal(settings.background, mine.background)
                and min(settings.samples, MAX_SAMPLES) >= self.samples
                and (self.aovs or not needs_aovs(scene, display)))

    def update(self, scene, display):
        super().update(scene, single(display))
        self.target = min(scene.render.samples, MAX_SAMPLES)

    def step(self, stop):
        """One slice of work (``stop()`` True: end the slice early); returns the Frames to
        show now."""
        if self.tracer is None:
            scale = self.preview_scale()
            self.tracer = self.path_tracer(self.width, self.height)
            if scale > 1:
                preview = self.path_tracer(max(1, self.width // scale), max(1, self.height // scale))
                self.trace(preview)
                self.preview = True
                if self.held:
                    self.done = True
                return self.frames(preview)
        self.preview = False
        start = time.perf_counter()
        while self.tracer.samples < self.target:
            self.trace(self.tracer, stop)
            if self.tracer.stopped:
                return []
            if stop() or time.perf_counter() - start >= SLICE_S or self.tracer.samples >= self.next_shown:
                break
        self.done = self.tracer.samples >= self.target or self.held
        return self.frames(self.tracer) if self.due(self.tracer.samples, self.done) else []

    def preview_scale(self):
        """The first pass's size divisor: the smallest of PREVIEW_SCALES whose pass is expected
        within FIRST_IMAGE_S (the largest before any pass is timed)."""
        if self.seconds_per_path is None:
            return PREVIEW_SCALES[-1]
        pixels = self.width * self.height
        return next((s for s in PREVIEW_SCALES if pixels / (s * s) * self.seconds_per_path <= FIRST_IMAGE_S),
                    PREVIEW_SCALES[-1])

    def path_tracer(self, width, height, aovs=None):
        from ..trace.geometry import Geometry
        from ..trace.pathtrace import PathTracer

        if self.geometry is None:
            self.geometry = Geometry(self.packed)
        settings = self.scene.render
        return PathTracer(self.packed, width, height, max_depth=settings.max_depth, shadows=settings.casts_shadows(),
                          background=settings.background, aovs=self.aovs if aovs is None else aovs,
                          geometry=self.geometry, tile=TILE)

    def trace(self, tracer, stop=None):
        """One more pass of ``tracer``, timed; one that ``stop()`` cuts short goes on from
        where it stopped the next time."""
        start, begun = time.perf_counter(), tracer.next
        tracer.trace(1, stop=stop)
        if not tracer.stopped and not begun:
            self.seconds_per_path = (time.perf_counter() - start) / (tracer.width * tracer.height)

    def frames(self, tracer, display=None):
        settings, display = self.scene.render, display or self.display
        wanted = display.view not in IMAGE_VIEWS
        image, aovs = image_and_aovs(path_traced_image(tracer.result(), self.packed, tracer.width, tracer.height,
                                                        settings, wanted, settings.denoise), wanted)
        picture = term_picture(display, image, aovs, settings.gamma)
        return framed({"main": picture}, display, tracer.width, tracer.height)

    def download(self, scene):
        """The Frames of the image (whatever the view) as refined so far, of ``scene`` (this
        one at its own size): at the size refined, or traced again at ``scene``'s size with
        as many passes; a generator yielding None after each pass, returning the Frames."""
        settings, denoise = scene.render, self.scene.render.denoise
        if (settings.width, settings.height) == (self.width, self.height):
            return self.frames(self.traced(aovs=denoise), Display())
        tracer = self.path_tracer(settings.width, settings.height, aovs=denoise)
        for _ in range(max(self.samples, 1)):
            tracer.trace(1)
            yield
        return self.frames(tracer, Display())

    def rendered(self):
        """(image, aovs, {"samples": n}) of the full-size picture so far, as ``render`` gives
        them (its AOVs from one pass of their own where this refinement keeps none)."""
        tracer = self.traced(aovs=True)
        image, aovs = path_traced_image(tracer.result(), self.packed, self.width, self.height, self.scene.render, True,
                                        self.scene.render.denoise)
        return image, aovs, {"samples": tracer.samples}

    def traced(self, aovs):
        """The full-size tracer, or where it has no pass yet (or lacks the ``aovs`` asked
        for), a tracer of one pass of its own."""
        if self.tracer is not None and self.tracer.samples and (self.aovs or not aovs):
            return self.tracer
        tracer = self.path_tracer(self.width, self.height, aovs=aovs)
        tracer.trace(1)
        return tracer


class RadiosityRefinement(Refinement):
    """The radiosity solution shot by shot (see the module): ``geometry`` the kept
    RadiosityGeometry, ``solution`` the radiosity Solution, shown by ``radiosity.display``."""

    growth = 4

    def __init__(self, scene, packed, display, previous=None, held=False):
        super().__init__(scene, packed, display, held)
        self.geometry = self.solution = self.pending = None
        self.shots_per_second = previous.shots_per_second if previous is not None else None
        # the rasterized patches of each camera and size, kept while the patches are
        self.buffers = previous.buffers if previous is not None else {}

    def note(self):
        """What the page reads while the form factors are computed (None once they are)."""
        if self.solution is not None:
            return None
        job = getattr(self.pending, "job", None)
        try:                            # the split's own count once it is made (the cuts along contacts add patches)
            count = job.n if job is not None else patch_count(self.packed, self.scene.radiosity.patch_size)
        except SceneError:              # the step says so
            return None
        done = f", {job.first:,} done" if job is not None else ""
        return (f"radiosity: splitting into {count:,} patches and computing their form factors "
                f"(hemicube {self.scene.radiosity.hemicube}{done}), kept for edits of the materials and lights\u2026")

    def info(self):
        solution = self.solution
        return {"renderer": "radiosity", "shots": solution.shots if solution is not None else 0,
                "patches": len(self.geometry.patches.areas) if self.geometry is not None else 0,
                "converged": bool(solution is not None and solution.converged), "done": self.done}

    def continues(self, scene, packed, display):
        settings, mine = scene.render, self.scene.render
        return (packed is self.packed and scene.radiosity == self.scene.radiosity
                and (settings.width, settings.height, settings.shading) == (mine.width, mine.height, mine.shading)
                and settings.casts_shadows() == mine.casts_shadows()
                and np.array_equal(settings.background, mine.background))

    def step(self, stop):
        """One slice of shots (``stop()`` True: end it early); returns the Frames to show now."""
        from ..radiosity.solve import MAX_SWEEPS

        if not self.prepare(stop):
            return []                   # the form factors go on in the next slice
        solution, limit = self.solution, MAX_SWEEPS * max(len(self.geometry.patches.areas), 1)
        if self.scene.radiosity.max_shots is not None:
            limit = min(limit, self.scene.radiosity.max_shots)
        start = time.perf_counter()
        batch = FIRST_SHOTS if self.shots_per_second is None else max(1, int(self.shots_per_second * SLICE_S))
        while not solution.converged and solution.shots < limit:
            shots, began = solution.shots, time.perf_counter()
            solution.advance(min(batch, limit - solution.shots))
            if solution.shots > shots:
                self.shots_per_second = (solution.shots - shots) / max(time.perf_counter() - began, 1e-6)
            if stop() or time.perf_counter() - start >= SLICE_S:
                break
        self.done = solution.converged or solution.shots >= limit or self.held
        return self.frames() if self.due(max(solution.shots, 1), self.done) else []

    def prepare(self, stop=None):
        """The patches and form factors (kept, or computed FORM_FACTOR_BATCH patches at a time
        until ``stop()`` or the slice's time: the long step), and the solution before its first
        shot; whether they are ready."""
        from ..radiosity import RadiosityGeometry, pending_geometry, solve

        if self.solution is not None:
            return True
        radiosity, shadows = self.scene.radiosity, self.scene.render.casts_shadows()
        if self.pending is None:
            count = patch_count(self.packed, radiosity.patch_size)
            if count > MAX_PATCHES:
                raise SceneError(f"{count} patches: the explorer solves at most {MAX_PATCHES} (their form factors "
                                 "would take minutes); make the patches larger or the tessellation coarser",
                                 "radiosity.patch_size")
            self.pending = pending_geometry(self.packed, radiosity.patch_size, radiosity.hemicube)
        if isinstance(self.pending, RadiosityGeometry):
            self.geometry = self.pending
        else:
            start = time.perf_counter()
            while not self.pending.done:
                self.pending.step(FORM_FACTOR_BATCH)
                if stop is not None and not self.pending.done and (stop() or time.perf_counter() - start >= SLICE_S):
                    return False
            self.geometry = self.pending.geometry()
        shadow = self.geometry.shadows(self.packed) if shadows and len(self.packed.lights) else None
        self.solution = solve(self.packed, self.geometry.patches, self.geometry.form_factors, radiosity.tolerance,
                              shadows, shadow, max_shots=0)
        return True

    def download(self, scene):
        """The Frames of the image (whatever the view) as solved so far, of ``scene`` (this one
        at its own size); a generator (of no steps) returning them."""
        self.prepare()
        yield from ()
        return self.frames(Display(), scene.render.width, scene.render.height)

    def rendered(self):
        """(image, aovs, {"shots": n}) of the solution so far (solved to the end when no shot
        was taken yet), as ``render`` gives them."""
        if self.solution is None:
            self.prepare()
            self.solution.advance(self.scene.radiosity.max_shots)
        settings = self.scene.render
        image, aovs = radiosity_image(self.display_of(settings.shading), self.geometry.patches, self.packed,
                                      self.width, self.height, settings, True)
        return image, aovs, {"shots": self.solution.shots}

    def frames(self, display=None, width=None, height=None):
        """The Frames of the solution so far as ``display`` shows it (default the refinement's),
        at width x height (default the refinement's size)."""
        settings, display = self.scene.render, display or self.display
        width, height = width or self.width, height or self.height
        modes = SHADING_MODES if display.compare else (settings.shading,)
        pictures, made = {}, {}
        for mode in modes:
            smooth = mode != "flat"                     # radiosity shows phong as gouraud: made once
            if smooth not in made:
                wanted = display.view not in IMAGE_VIEWS
                made[smooth] = image_and_aovs(radiosity_image(self.display_of(mode, width, height),
                                                               self.geometry.patches, self.packed, width, height,
                                                               settings, wanted), wanted)
            pictures[mode if display.compare else "main"] = term_picture(display, *made[smooth], settings.gamma)
        return framed(pictures, display, width, height)

    def display_of(self, shading, width=None, height=None):
        """The radiosity Display of the solution so far with ``shading`` at width x height
        (default the refinement's size), on the kept rasterization of the patches."""
        from ..radiosity import display as shown

        width, height = width or self.width, height or self.height
        patches, camera = self.geometry.patches, self.packed.camera
        key = (id(patches), id(camera), width, height)
        settings = self.scene.render
        _, _, buffer, lit, direct = self.buffers.get(key, (None, None, None, (None, None), None))
        if lit[0] is not self.packed or lit[1] != settings.casts_shadows():
            direct = None               # the direct light is of this packing's lights and materials, shadowed or not
        result = shown(self.packed, patches, self.solution, width, height, shading, settings.casts_shadows(),
                       settings.background, buffer=buffer, direct=direct, geometry=self.geometry.shadows(self.packed))
        if buffer is None:
            self.buffers.clear()
        # holding the keyed objects keeps their ids
        self.buffers[key] = (patches, camera, result.buffer, (self.packed, settings.casts_shadows()), result.direct)
        return result


def needs_aovs(scene, display):
    """Whether the path tracer keeps its AOVs to show ``scene`` as ``display`` shows it: for
    a term, or to guide the denoiser."""
    return display.view not in IMAGE_VIEWS or scene.render.denoise


def single(display):
    """``display`` without the comparison of shading modes, which the path tracer has not."""
    return dataclasses.replace(display, compare=False)


def same_shapes(before, after):
    """Whether packing ``after`` has the shapes of ``before`` (edits keep the arrays they do
    not change), so that a trace.Geometry of one serves the other ``with_materials``."""
    shapes = ("triangles", "material_ids", "spheres", "sphere_material_ids", "planes", "plane_material_ids")
    return all(getattr(before, name) is getattr(after, name) for name in shapes)


def patch_count(packed, patch_size):
    """How many patches radiosity splits ``packed`` into with ``patch_size``."""
    from ..radiosity.patches import divisions

    k, _, _ = divisions(packed, patch_size)
    return int((k * k).sum())
