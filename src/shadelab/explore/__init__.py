"""The explorer: every parameter of the lecture's lighting model under a control, and the image
rendered again while a control moves.

``shadelab explore [scene.toml]`` serves it to a web browser (``server.py``, its page in
``static/``, who may drive it in ``access.py``, its render thread in ``turns.py``);
``shadelab.explore(scene)`` shows the same controls in a Jupyter notebook (``notebook.py``). Both drive one ``ExplorerState`` per page (``state.py``) and draw the same
pictures (``views.py``); ``probe.py`` explains one pixel.

This package is itself callable, so that ``shadelab.explore(scene)`` is ``explore(scene)`` while
``shadelab.explore.state`` stays importable as a module.
"""

import sys
import types


def explore(scene=None, root="."):
    """Controls for every parameter of ``scene`` (default: the lecture's slide-14 spheres) and
    its image, inline in a Jupyter notebook (needs ipywidgets); ``root`` is the only folder the
    controls may open files in. Returns the widget; its ``.state.scene`` is the scene as the
    controls left it."""
    try:
        from .notebook import Explorer
    except ImportError as error:
        missing = (error.name or "a package").split(".")[0]
        raise ImportError(f'shadelab.explore needs ipywidgets ({missing} is missing): pip install "shadelab[explore]"') \
            from error
    return Explorer(scene, root)


class _Callable(types.ModuleType):
    def __call__(self, scene=None, root="."):
        return explore(scene, root)

    __call__.__doc__ = explore.__doc__


sys.modules[__name__].__class__ = _Callable
