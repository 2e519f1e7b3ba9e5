"""shadelab: the classical lighting and shading models of computer graphics, rendered exactly.

    import shadelab
    scene = shadelab.load_scene("scene.toml")
    image = shadelab.render(scene)
    shadelab.save_image(image, "out.png")
"""

from .camera import Camera
from .errors import SceneError
from . import explore
from .image import Image, save_image
from .lights import DirectionalLight, LineLight, PointLight, SphereLight, SpotLight
from .material import Material
from .mesh import Mesh, load_mesh
from .objects import Box, Cylinder, MeshObject, Plane, Sphere, Torus
from .render import render
from .scene import RenderSettings, Scene
from .scenefile import dump_scene, load_scene, parse_scene

__all__ = [
    "Box", "Camera", "Cylinder", "DirectionalLight", "Image", "LineLight", "Material", "Mesh",
    "MeshObject", "Plane", "PointLight", "RenderSettings", "Scene", "SceneError", "Sphere",
    "SphereLight", "SpotLight", "Torus", "dump_scene", "explore", "load_mesh", "load_scene", "parse_scene",
    "render", "save_image",
]
