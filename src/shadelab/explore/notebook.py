"""The explorer in a Jupyter notebook: the page's controls as ipywidgets, over the same state.

    import shadelab
    shadelab.explore()                       # the lecture's slide-14 spheres
    shadelab.explore(shadelab.load_scene("scene.toml"))

Each control sends its field's new value to ``ExplorerState.set`` when it is let go, and the
image below is drawn again by ``views.frames``, exactly as the browser page draws it. The path
tracer's and radiosity's pictures refine in a thread of their own (``progressive.py``) while
the notebook goes on; an edit starts them again.
"""

from concurrent.futures import ThreadPoolExecutor

import ipywidgets as widgets
import numpy as np

from ..scene.fields import SceneError
from ..scene.file import dump_scene
from . import progressive, views
from .probe import probe
from .state import VIEWS, ExplorerState, controls, default_scene

REFINING = ThreadPoolExecutor(max_workers=1, thread_name_prefix="shadelab-refine")   # one refinement at a time


class Explorer(widgets.HBox):
    """The widget ``shadelab.explore`` returns; ``state`` is its ExplorerState and ``fields``
    maps each field (``materials.left.ks``) to its widget."""

    def __init__(self, scene=None, root="."):
        self.state = ExplorerState(scene if scene is not None else default_scene(), root)
        self.images = widgets.HBox()
        self.message = widgets.HTML()
        self.view = widgets.Dropdown(options=VIEWS, value="image", description="view")
        self.compare = widgets.Checkbox(value=False, description="compare flat, Gouraud, Phong")
        self.view.observe(self._display, "value")
        self.compare.observe(self._display, "value")
        self.controls = widgets.VBox(layout=widgets.Layout(width="420px"))
        self.progress = widgets.Label()
        self.refinement, self.refining = None, None      # the Refinement shown, and its task
        picture = widgets.VBox([widgets.HBox([self.view, self.compare, self.progress]), self.images, self.message])
        super().__init__([picture, self.controls])
        self._build()
        self.redraw()

    def redraw(self):
        snap = self.state.snapshot()
        packed = self.state.packed_arrays()
        if snap.scene.render.renderer in progressive.PROGRESSIVE:
            self.refinement = progressive.refinement(snap.scene, packed, snap.display, self.refinement)
            self.refining = REFINING.submit(self._step, self.refinement)
            return
        self.refinement = None
        self.progress.value = ""
        self._show(views.frames(snap.scene, packed, snap.display, buffers=snap.buffers))

    def wait(self, timeout=None):
        """Wait until the refining picture is done (or replaced by an edit's)."""
        while self.refining is not None:
            task = self.refining
            task.result(timeout)
            if task is self.refining:
                return

    def _step(self, refinement):
        """One slice of ``refinement`` in the REFINING thread (so a probe gets in between),
        its frames shown, and the next slice queued, until it is done or replaced."""
        def replaced():
            return refinement is not self.refinement

        if replaced():
            return
        try:
            frames = refinement.step(replaced)
        except SceneError as error:
            self.message.value = f"<span style='color:#b00'>{error}</span>"
            return
        if frames and not replaced():
            self._show(frames)
            info = refinement.info()
            self.progress.value = (f"{info['samples']} samples" if "samples" in info
                                   else f"{info['shots']:,} shots" + (", converged" if info["converged"] else ""))
        if not refinement.done:
            self.refining = REFINING.submit(self._step, refinement)

    def _show(self, frames):
        width = str(self.state.scene.render.width)      # a first pass at a smaller size is shown as large
        self.images.children = [widgets.VBox([widgets.Label(frame.slot if len(frames) > 1 else ""),
                                              widgets.Image(value=frame.png, format="png", width=width)])
                                for frame in frames]

    def probe(self, x, y):
        """What made pixel (x, y): the probe's dict (see ``probe.probe``)."""
        scene, packed, refinement = self.state.scene, self.state.packed_arrays(), self.refinement
        return REFINING.submit(probe, scene, packed, x, y, refined=refinement).result()

    def scene_toml(self):
        """The current scene as a scene file's text (``shadelab render`` reproduces the image)."""
        return dump_scene(self.state.scene)

    def _display(self, change):
        self.state.set_display(view=self.view.value, compare=self.compare.value)
        self.redraw()

    def _build(self):
        rows, self.fields = [], {}
        for group in controls(self.state):
            rows.append(widgets.HTML(f"<b>{group['title']}</b>"))
            for control in group["controls"]:
                self.fields[control["field"]] = self._widget(control)
                rows.append(self.fields[control["field"]])
        self.controls.children = rows

    def _widget(self, control):
        widget = _widget_for(control)
        parts = widget.children if isinstance(widget, widgets.HBox) else (widget,)
        for part in parts:
            if not isinstance(part, widgets.Label):
                part.observe(lambda change: self._set(control["field"], _value_of(control, widget)), "value")
        return widget

    def _set(self, field, value):
        try:
            rebuild = self.state.set(field, value)
        except SceneError as error:
            self.message.value = f"<span style='color:#b00'>{error}</span>"
            return
        self.message.value = ""
        if rebuild:
            self._build()
        self.redraw()


def _widget_for(control):
    kind, value, label = control["widget"], control["value"], control["label"]
    common = dict(description=label, tooltip=control.get("hint", ""), style={"description_width": "110px"})
    if kind == "number":
        return widgets.FloatSlider(value=value, min=control["min"], max=max(control["max"], value),
                                   step=control["step"], continuous_update=False, **common)
    if kind == "int":
        return widgets.IntSlider(value=value, min=control["min"], max=max(control["max"], value),
                                 continuous_update=False, **common)
    if kind == "choice":
        return widgets.Dropdown(options=control["options"], value=value, **common)
    if kind == "optional":
        return widgets.Text(value="" if value is None else str(value), placeholder="auto", continuous_update=False,
                            **common)
    if kind == "bool":
        return widgets.Checkbox(value=value, **common)
    if kind == "colour":
        return widgets.ColorPicker(value=_hex(value), concise=False, **common)
    if kind == "intensity":
        level = max(value)
        return widgets.HBox([widgets.FloatSlider(value=level, min=0, max=max(control["max"], level),
                                                 step=control["step"], continuous_update=False, **common),
                             widgets.ColorPicker(value=_hex(np.divide(value, level) if level else [1, 1, 1]),
                                                 concise=True)])
    if kind in ("vector", "triple"):
        names = control.get("names") or "xyz"[:len(value)] or [str(i) for i in range(len(value))]
        return widgets.HBox([widgets.Label(label, layout=widgets.Layout(width="110px"))]
                            + [widgets.FloatText(value=v, description=n, step=control.get("step", 0.1),
                                                 layout=widgets.Layout(width="100px"), style={"description_width": "14px"})
                               for v, n in zip(value, names)])
    return widgets.Text(value=str(value), continuous_update=False, **common)


def _value_of(control, widget):
    kind = control["widget"]
    if kind == "optional":
        text = widget.value.strip()
        if not text:
            return None
        try:
            return int(text) if control["integer"] else float(text)
        except ValueError:
            return text                 # refused by the field's own check, with its message
    if kind == "colour":
        return _rgb(widget.value)
    if kind == "intensity":
        level, colour = widget.children
        return [level.value * c for c in _rgb(colour.value)]
    if kind in ("vector", "triple"):
        return [part.value for part in widget.children[1:]]
    return widget.value


def _hex(rgb):
    return "#" + "".join(f"{int(round(min(max(c, 0), 1) * 255)):02x}" for c in rgb)


def _rgb(text):
    text = text.lstrip("#")
    return [int(text[i:i + 2], 16) / 255 for i in (0, 2, 4)]

