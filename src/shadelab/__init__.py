"""shadelab: the classical lighting and shading models of computer graphics, rendered exactly.

    import shadelab
    scene = shadelab.load_scene("scene.toml")
    image = shadelab.render(scene)
    shadelab.save_image(image, "out.png")

The names below load on first use, so ``import shadelab`` costs little more than NumPy.
"""

import importlib
import os
import sys

__version__ = "0.1.0"

# The kernels' OpenMP workers sleep between parallel loops instead of spinning (unless the
# environment says otherwise): spinning takes a core from Embree's threads and the Python code
# between the loops, and on a busy machine a spinning worker waits for a core at every loop.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

_HOMES = {
    "Box": "scene.objects", "Cylinder": "scene.objects", "MeshObject": "scene.objects", "Plane": "scene.objects",
    "Sphere": "scene.objects", "Torus": "scene.objects",
    "Camera": "scene.camera", "SceneError": "scene.fields", "Material": "scene.material",
    "DirectionalLight": "scene.lights", "LineLight": "scene.lights", "PointLight": "scene.lights",
    "SphereLight": "scene.lights", "SpotLight": "scene.lights",
    "Mesh": "scene.mesh", "load_mesh": "scene.mesh",
    "RenderSettings": "scene.scene", "RadiositySettings": "scene.scene", "Scene": "scene.scene",
    "dump_scene": "scene.file", "load_scene": "scene.file", "parse_scene": "scene.file",
    "PackedScene": "packed", "pack": "packed",
    "Image": "image", "save_image": "image",
    "render": "rendering",
    "export": "convention", "import_scene": "convention",
    "fit": "fitting",
    "sweep": "scale.sweep", "Sweep": "scale.sweep", "animate": "scale.animate",
}
_SUBPACKAGES = ("explore", "reflectance")

__all__ = sorted([*_HOMES, *_SUBPACKAGES])


def __getattr__(name):
    if name in _SUBPACKAGES:
        value = importlib.import_module(f".{name}", __name__)
    elif name in _HOMES:
        value = getattr(importlib.import_module(f".{_HOMES[name]}", __name__), name)
    else:
        raise AttributeError(f"module 'shadelab' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return __all__


def _scene_png(scene):
    """A Scene shown in a notebook: its rendering, as PNG bytes."""
    from .image import png_bytes
    from .rendering import render

    return png_bytes(render(scene, progress=False), scene.render.gamma)


def _show_scenes_in_notebooks():
    """In IPython or Jupyter, display a Scene as its rendered image (registered by name, so
    nothing is imported until a Scene is shown)."""
    shell = getattr(sys.modules.get("IPython"), "get_ipython", lambda: None)()
    if shell is not None:
        shell.display_formatter.formatters["image/png"].for_type_by_name("shadelab.scene.scene", "Scene",
                                                                          _scene_png)


_show_scenes_in_notebooks()
