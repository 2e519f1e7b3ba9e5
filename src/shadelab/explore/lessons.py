"""The lecture's figures as lessons: each figure of ``shadelab figures`` (``figures.FIGURES``,
in the lecture's order) opens in the explorer as the scene of one of its panels, with the
figure's caption and the fields its panels vary (``Figure.varies``), which the page highlights.

A lesson is named as its figure (``slide14_specular``); ``{"op": "lesson", "name": ...,
"panel": k}`` opens the scene of panel k (in reading order, default 0; a panel of a difference
of two scenes is not one) with the panel's shading mode and the term it shows. Stepping
through the lessons, and through each lesson's panels, walks the lecture. The explorer opens on
the first panel of slide 14's (``default_scene``).
"""

import dataclasses
import functools

from ..figures import FIGURES
from ..scene.fields import SceneError
from .display import VIEWS
from .protocol import shown_value
from .state import named_materials, value_of

DEFAULT_SUBDIVISIONS = 2    # of the default scene's spheres: 320 triangles, facets a class can see


def default_scene():
    """The lecture's three spheres with the first row of slide 14's parameters (the specular
    figure): ka = 0.4, ks = 0.8 and n = 20, 5, 40 from left to right, Ia = 0.5, IL = 0.8; each
    sphere of DEFAULT_SUBDIVISIONS (320 triangles), so that flat shading shows its facets and
    Gouraud its Mach bands beside Phong (as in the section 9.5 figure)."""
    scene = FIGURES["slide14_specular"]().rows[0][0].scene
    return dataclasses.replace(scene, objects=[dataclasses.replace(obj, subdivisions=DEFAULT_SUBDIVISIONS)
                                               for obj in scene.objects])


def listing():
    """[{"name", "title", "caption", "fields", "values", "panels"}] of every lesson: ``title``
    the figure's (as "Slide 14"), ``caption`` the rest of its title line, ``fields`` the fields
    it varies, ``values[i]`` the values field i takes over the panels (in order, each once), and
    ``panels`` each panel's caption."""
    return [_lesson(name) for name in FIGURES]


def shown(base):
    """What the scene reply says of the lesson open (``ExplorerState.base``), or None."""
    if not base or base[0] != "lesson":
        return None
    _, name, panel = base
    lesson = _lesson(name)
    return {key: lesson[key] for key in ("name", "title", "caption", "fields")} | {
        "panel": panel, "panels": len(lesson["panels"])}


def open_lesson(state, name, panel=None):
    """Open panel ``panel`` (default 0) of the lesson ``name`` in ``state``; returns True (the
    controls change)."""
    if name is None:
        raise SceneError("missing", "name")
    if not isinstance(name, str) or name not in FIGURES:
        raise SceneError(f"no lesson named {shown_value(name)} (expected one of {', '.join(FIGURES)})", "name")
    panels = _panels(name)
    if panel is None:
        panel = 0
    if isinstance(panel, bool) or not isinstance(panel, int) or not 0 <= panel < len(panels):
        raise SceneError(f"no such panel {shown_value(panel)} (the lesson has {len(panels)}, from 0)", "panel")
    scene, display = _opened(panels[panel])
    state.open_scene(scene, base=("lesson", name, panel), display=display)
    return True


@functools.cache
def _panels(name):
    """The panels of figure ``name`` that show one scene, in reading order (built once); a
    panel of the difference of two scenes is left out."""
    return tuple(panel for row in FIGURES[name]().rows for panel in row if panel.minus is None)


def _opened(panel):
    """(scene, display) a panel opens as: its scene with its shading mode, showing its term."""
    scene = panel.scene
    if panel.shading is not None:
        scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, shading=panel.shading))
    display = {"view": panel.term} if panel.term in VIEWS else None
    return named_materials(scene), display


@functools.cache
def _lesson(name):
    figure = FIGURES[name]()
    title, _, caption = figure.title.partition(": ")
    opened = [_opened(panel) for panel in _panels(name)]
    values = []
    for field in figure.varies:
        seen = []
        for scene, display in opened:
            try:
                value = (display or {}).get("view", "image") if field == "view" else value_of(scene, field)
            except SceneError:          # a panel without the field (a point light has no radius)
                continue
            if value not in seen:
                seen.append(value)
        values.append(seen)
    return {"name": name, "title": title, "caption": caption, "fields": list(figure.varies), "values": values,
            "panels": [" / ".join(text for _, text in panel.labels if text) for panel in _panels(name)]}
