"""The explorer: every parameter of the lecture's lighting model under a control, and the image
rendered again while a control moves.

    shadelab.explore(scene=None, root=".")

shows the explorer inline in a Jupyter notebook: ``scene`` (a Scene; default: the lecture's
slide-14 spheres) with a control for each of its parameters, its image redrawn as they move,
lights to add and remove, the probe (click a pixel: the vectors N, L, R, V there and each term
of the equation), a line's profile (I along it, its terms stacked), flat, Gouraud and Phong
compared, A/B snapshots, undo and redo, the lecture's figures as lessons, the camera dragged
(orbit, pan, zoom), and downloads of the scene file and the image. ``root`` is the only
folder the explorer opens scene files in. It returns the widget (``notebook.Explorer``); its
``.state.scene`` is the scene as the controls left it. Needs the explore extra
(``pip install "shadelab[explore]"``: anywidget).

``shadelab explore [scene.toml]`` serves the same explorer to a web browser (``server.py``, who
may drive it in ``access.py``). The page (``static/``, bundled for the notebook by
``frontend.py``) talks to one ``Session`` per page (``session.py``) in the messages of
``protocol.py``; the session's ``ExplorerState`` (``state.py``) holds the scene, edited within
the caps of ``caps.py``, and what the page shows (``display.py``), under the controls of
``controls.py``, with lessons (``lessons.py``), links (``link.py``) and uploads (``upload.py``);
all sessions share one render thread (``turns.py``) that draws the pictures (``views.py``,
``progressive.py``); ``probe.py`` explains one pixel, ``profile.py`` a line of them.

This package is itself callable, so that ``shadelab.explore(scene)`` is ``explore(scene)`` while
``shadelab.explore.state`` stays importable as a module.
"""

import sys
import types


def explore(scene=None, root="."):
    """The explorer of ``scene`` (default: the lecture's slide-14 spheres) inline in a Jupyter
    notebook, the browser page's controls, probe, lessons and camera in one widget; ``root`` is
    the only folder it opens scene files in. Returns the widget (``notebook.Explorer``); its
    ``.state.scene`` is the scene as the controls left it."""
    try:
        from .notebook import Explorer
    except ImportError as error:
        missing = (error.name or "a package").split(".")[0]
        raise ImportError(f'shadelab.explore needs anywidget ({missing} is missing): pip install "shadelab[explore]"') \
            from error
    return Explorer(scene, root)


class _Callable(types.ModuleType):
    def __call__(self, scene=None, root="."):
        return explore(scene, root)

    __call__.__doc__ = explore.__doc__


sys.modules[__name__].__class__ = _Callable
