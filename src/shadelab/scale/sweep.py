"""Sweeps: one frame for every combination of the values of some fields of a scene, as the
lecture's tables vary ks or n across a row of spheres::

    result = shadelab.sweep("scene.toml", {"materials.shiny.n": [1, 5, 20, 40],
                                           "materials.shiny.ks": [0.2, 0.4, 0.6, 0.8]})
    result.images            # (16, H, W, 3) float32
    result.contact_sheet()   # n down the rows, ks across the columns

Every combination's scene is built, through the parts' own constructors, before any frame is
rendered, so a bad value stops the sweep at once with the line a scene file would get; none is
kept (a frame's scene is built again when it renders), so memory does not grow with the frames. The
frames render where ``cluster.connect`` says (in this process, on a LocalCluster, or on a
cluster's workers); with ``output`` they are written to a folder as they come
(``folder.FrameFolder``: frame_0000.png ..., sweep.csv, and resumable), with the contact sheets.
"""

import io
import itertools
import re
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..image import PNG, save_image, to_pil
from ..progress import progress_bar
from ..scene.edit import with_field
from ..scene.fields import SceneError
from ..scene.file import load_scene
from . import jobs
from .cluster import Lost, check, connect, on_dask, results
from .folder import FrameFolder
from .params import MAX_FRAMES, label, plain
from .sheet import columns_for, frame_width, labelled_grid, shrunk

SIZE_KEYS = ("render.width", "render.height")      # one value each: the frames share one size
_MESH_PATH = re.compile(r"objects\[\d+\]\.path")


class Layout(NamedTuple):
    """A contact sheet: the values ``fixed`` of the keys it does not vary (a dict), its
    ``frames`` (indices, left to right, top to bottom) on ``columns`` columns, the labels of
    its columns and rows, a caption per frame, and its title."""

    fixed: dict
    frames: list
    columns: int
    column_labels: list = ()
    row_labels: list = ()
    captions: list = ()
    title: str = ""


class Sweep:
    """Frames and the values they were rendered with.

    ``params`` : one dict per frame, each key's value in it. ``axes`` : (key, values) of each
    key with more than one value, in the order given; the frames are their combinations, the
    last key's values changing fastest. ``images`` : (N, H, W, 3) float32, the linear
    intensities as rendered (frames written to files: their 8-bit values / 255). ``rendered``:
    the frames rendered by this run (the others were on disk already). ``files``: the files
    written besides the frames (the table, the contact sheets, a video).
    """

    def __init__(self, params, axes, frames, rendered, files=(), thumbnails=None):
        self.params, self.axes, self.rendered, self.files = params, axes, rendered, list(files)
        self._frames = frames           # per frame: an Image, 8-bit pixels, or the path of its PNG file
        self._thumbnails = thumbnails or [None] * len(frames)     # per frame: its sheet's pixels, or None

    def __len__(self):
        return len(self.params)

    @property
    def images(self):
        return np.stack([_values(frame) for frame in self._frames])

    def sheet_layouts(self):
        """The contact sheets' Layouts (see ``layouts``)."""
        return layouts(self.axes)

    def contact_sheets(self):
        """[(fixed, sheet)]: each of ``sheet_layouts`` drawn (a PIL image), ``fixed`` the values
        of the keys it does not vary."""
        from PIL import Image as PILImage

        sheets, width = self.sheet_layouts(), sheet_width(self.axes)
        pictures = [PILImage.fromarray(small, "RGB") if small is not None else shrunk(_picture(frame), width)
                    for frame, small in zip(self._frames, self._thumbnails)]
        return [(layout.fixed, labelled_grid([pictures[i] for i in layout.frames], layout.columns,
                                             layout.column_labels, layout.row_labels, layout.captions, layout.title))
                for layout in sheets]

    def contact_sheet(self, index=0):
        """The ``index``-th of ``contact_sheets`` (a PIL image)."""
        return self.contact_sheets()[index][1]

    def _repr_png_(self):
        buffer = io.BytesIO()
        self.contact_sheet().save(buffer, format="PNG", **PNG)
        return buffer.getvalue()


def layouts(axes):
    """The Layouts of the contact sheets of frames that vary by ``axes``: one per combination of
    the values of the keys other than the last two, which name the rows and the columns; the
    frames of one key in a row (wrapping after 8), captioned."""
    if not axes:
        return [Layout({}, [0], 1)]
    if len(axes) == 1:
        key, values = axes[0]
        return [Layout({}, list(range(len(values))), columns_for(len(values)),
                       captions=[f"{_short(key)} = {label(v)}" for v in values], title=key)]
    (row_key, row_values), (column_key, column_values) = axes[-2:]
    block = len(row_values) * len(column_values)
    sheets = []
    for k, combination in enumerate(itertools.product(*(values for _, values in axes[:-2]))):
        fixed = dict(zip((key for key, _ in axes[:-2]), combination))
        title = "\n".join([f"rows: {row_key}    columns: {column_key}"] +
                          ([", ".join(f"{key} = {label(value)}" for key, value in fixed.items())] if fixed else []))
        sheets.append(Layout(fixed, list(range(k * block, (k + 1) * block)), len(column_values),
                             [f"{_short(column_key)} = {label(v)}" for v in column_values],
                             [f"{_short(row_key)} = {label(v)}" for v in row_values], title=title))
    return sheets


def sheet_width(axes):
    """How wide a frame is at most on the contact sheets of ``axes``."""
    return frame_width(max(layout.columns for layout in layouts(axes)))


def sweep(scene, values, *, client=None, workers=None, scheduler=None, output=None, force=False, progress=True):
    """Render ``scene`` (a Scene, or a scene file's path) once for every combination of
    ``values``: {field path: [values]} (a field given one value, as a list of one or as the
    value, has it in every frame). Returns a Sweep.

    ``client`` (a dask.distributed Client), ``workers`` and ``scheduler`` say where the
    frames render (``cluster.connect``: by default in this process; ``workers`` K >= 2 on a
    LocalCluster of K processes, ``scheduler`` on an existing cluster). ``output``, a folder:
    the frames are written there as they come, frame_0000.png ..., with sweep.csv (each
    frame's values) and the contact sheets, contact.png (contact_0.png, contact_1.png ...
    where there are several; none for a sweep of one frame, which would be the frame); run
    again, the frames already there for the same scene and values are kept, unless ``force``.
    ``progress`` False: no progress bar (nor the cluster's dashboard link).
    """
    scene, base, source = opened(scene)
    keys = list(values)
    lists = [[plain(v) for v in _listed(values[key])] for key in keys]
    for key, options in zip(keys, lists):
        if not options:
            raise in_file(SceneError("no values given", key), source)
        if key in SIZE_KEYS and len(options) > 1:
            raise in_file(SceneError("the frames of a sweep share one size: give it one value", key), source)
    count = 1
    for key, options in zip(keys, lists):
        count *= len(options)
        if count > MAX_FRAMES:
            raise in_file(SceneError(f"the values combined make at least {count:,} frames, more than the "
                                     f"{MAX_FRAMES:,} a sweep renders", key), source)
    frames = Frames(scene, base, source, Lazy(count, lambda i: list(zip(keys, _nth(lists, i)))),
                    Lazy(count, lambda i: dict(zip(keys, _nth(lists, i)))))
    frames.check()
    check(client, workers, scheduler)
    axes = [(key, options) for key, options in zip(keys, lists) if len(options) > 1]
    folder = FrameFolder(output, count, keys) if output is not None else None
    stored, thumbnails, rendered = frames.render("image" if folder is None else "png", client, workers, scheduler,
                                                 folder, force, progress, "sweep", sheet_width(axes) if axes else None)
    result = Sweep(frames.params, axes, stored, rendered, thumbnails=thumbnails)
    if folder is not None:
        sheets = result.contact_sheets() if axes else []      # one frame: its sheet would be the frame
        result.files = [folder.folder / folder.table] + [
            save_image(sheet, folder.folder / ("contact.png" if len(sheets) == 1 else f"contact_{k}.png"))
            for k, (_, sheet) in enumerate(sheets)]
    return result


class Lazy(Sequence):
    """``count`` items, item i made by ``make(i)`` each time it is asked for (so that a sweep's
    or an animation's frames take no memory before they render)."""

    def __init__(self, count, make):
        self.count, self.make = count, make

    def __len__(self):
        return self.count

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self.make(i) for i in range(*index.indices(self.count))]
        if not -self.count <= index < self.count:
            raise IndexError(index)
        return self.make(index % self.count)

    def __eq__(self, other):
        return isinstance(other, Sequence) and len(self) == len(other) and all(a == b for a, b in zip(self, other))

    def __repr__(self):
        return repr(list(self[:3]))[:-1] + (", ...]" if self.count > 3 else "]")


def _nth(lists, index):
    """The ``index``-th combination of one value of each of ``lists``, the last changing fastest
    (as ``itertools.product``)."""
    values = []
    for options in reversed(lists):
        index, k = divmod(index, len(options))
        values.append(options[k])
    return values[::-1]


class Frames:
    """The frames of a sweep or an animation: the scene they start from (read from ``source``,
    its mesh paths relative to ``base``), and per frame its ``edits`` ((field, value) made in
    order) and its ``params`` (a dict), sequences (a Lazy) of one item per frame. A frame's
    Scene is made when it renders (``scene_of``), after ``check`` has made each once."""

    def __init__(self, scene, base, source, edits, params):
        self.scene, self.base, self.source = scene, base, source
        self.edits, self.params, self.count = edits, params, len(params)

    def scene_of(self, index):
        """Frame ``index``'s Scene, through the parts' own constructors."""
        frame = self.scene
        for field, value in self.edits[index]:
            frame = with_field(frame, field, value, self.base)
        return frame

    def check(self):
        """Make every frame's Scene once, keeping none: a bad value stops the work before any
        frame renders, with the line a scene file would get."""
        try:
            for index in range(self.count):
                self.scene_of(index)
        except SceneError as error:
            raise in_file(error, self.source) from None

    def render(self, kind, client, workers, scheduler, folder, force, progress, description, thumbnail=None):
        """Render the frames (see ``jobs.finished`` for ``kind`` and ``thumbnail``), into ``folder``
        where there is one (only those it does not hold yet, unless ``force``). Returns (per
        frame what the Sweep keeps of it, per frame its thumbnail or None, the frames rendered)."""
        workers, scheduler = check(client, workers, scheduler)
        try:
            work = self._jobs() if on_dask(client, workers, scheduler) or folder is not None else None
        except SceneError as error:
            raise in_file(error, self.source) from None
        stored = Lazy(self.count, folder.path) if folder is not None else [None] * self.count
        thumbnails, seen = [None] * self.count, set()
        with connect(client, workers, scheduler, announce=progress) as cluster:
            todo = range(self.count)
            if folder is not None:
                todo = folder.start(Lazy(self.count, lambda i: work[i][0].digest), self.params, force)

            def kept(k, rendered):          # frame todo[k] rendered: written where there is a folder
                if folder is not None:
                    folder.write(todo[k], rendered.data, work[todo[k]][0].digest, self.params[todo[k]])
                return rendered

            def encoded(k, result):         # in this process: the frame's (Image, warnings)
                return kept(k, jobs.finished(*result, kind, thumbnail))

            if cluster is None:
                base = jobs.Base(self.scene)
                items, function, finish = ((base, self.scene_of(i)) for i in todo), jobs.rendered, encoded
            else:
                items, function, finish = [(*work[i], kind, thumbnail) for i in todo], jobs.render_frame, kept
            count = 0
            with progress_bar(len(todo), description, unit="frame", quiet=not progress) as bar:
                try:
                    for k, rendered in results(cluster, function, items, finish):
                        jobs.warn_once(rendered, seen)
                        thumbnails[todo[k]] = rendered.thumbnail
                        if folder is None:
                            stored[todo[k]] = rendered.data
                        count += 1
                        bar.update(1)
                except Lost as lost:
                    raise SceneError(_lost(lost, self.count - len(todo) + count, self.count, folder),
                                     "scheduler") from None
            if folder is not None:
                folder.flush()              # where no frame was rendered
        return stored, thumbnails, list(todo)

    def _jobs(self):
        """Per frame, (its Job, its edits besides mesh paths), a Lazy: the frames with the same
        mesh files share one Job, which carries those files (every Job made here, so that a mesh
        file that cannot be read stops the work before it starts)."""
        def paths_of(edits):
            return tuple((field, value) for field, value in edits if _MESH_PATH.fullmatch(field))

        made = {}
        varied = self.count and paths_of(self.edits[0])     # every frame edits the same fields
        for edits in self.edits if varied else self.edits[:1]:
            paths = paths_of(edits)
            if paths not in made:
                scene = self.scene
                for field, value in paths:
                    scene = with_field(scene, field, value, self.base)
                made[paths] = jobs.job_of(scene)

        def job(index):
            edits = self.edits[index]
            return made[paths_of(edits)], [(field, value) for field, value in edits if not _MESH_PATH.fullmatch(field)]

        return Lazy(self.count, job)


def _lost(lost, done, count, folder):
    """The line saying that the scheduler was lost, with ``done`` of ``count`` frames done."""
    if folder is None:
        return f"{lost}: {done} of {count} frames had come back"
    return (f"{lost}: {done} of {count} frames are in {folder.folder}; the same command again renders only the "
            f"other {count - done}")


def opened(scene):
    """(Scene, the folder its mesh paths are relative to, the file it was read from or None)
    of a Scene or a scene file's path."""
    if isinstance(scene, (str, Path)):
        return load_scene(scene), Path(scene).parent, str(scene)
    return scene, Path("."), None


def in_file(error, source):
    """A SceneError naming the scene file it came from (where there is one)."""
    return error.in_file(source) if source is not None and not error.source else error


def _listed(value):
    """A sweep's values of one key: a list, tuple, range or array as its items, else the one value."""
    if isinstance(value, (list, tuple, range, np.ndarray)):
        return list(value)
    return [value]


def _short(key):
    """The last part of a field's path, as a label names it: ``n`` of ``materials.left.n``."""
    return key.rsplit(".", 1)[-1]


def _values(frame):
    """A frame's (H, W, 3) float32 values."""
    if isinstance(frame, Path):
        from PIL import Image as PILImage

        with PILImage.open(frame) as picture:
            return np.asarray(picture.convert("RGB"), np.float32) / 255
    frame = np.asarray(frame)
    return frame / np.float32(255) if frame.dtype == np.uint8 else frame.astype(np.float32, copy=False)


def _picture(frame):
    """A frame as a PIL image, encoded as its render's gamma says."""
    from PIL import Image as PILImage

    if isinstance(frame, Path):
        with PILImage.open(frame) as picture:
            return picture.convert("RGB")
    if np.asarray(frame).dtype == np.uint8:
        return PILImage.fromarray(np.asarray(frame), "RGB")
    return to_pil(frame, frame.gamma)
