"""Shared scene builders for the tests."""

import numpy as np
import pytest

import shadelab


def sphere_scene(material=None, lights=(), ambient=0.0, width=64, height=64, shading="phong",
                 subdivisions=3, camera=None, radius=1.0):
    """One sphere at the origin, filling most of the frame."""
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=width, height=height, shading=shading),
        camera=camera or shadelab.Camera(position=[0, 0, 5], fov=30),
        ambient=ambient, lights=list(lights),
        objects=[shadelab.Sphere(radius=radius, subdivisions=subdivisions, material=material or shadelab.Material())],
    )


def ortho_camera(height=2.4):
    return shadelab.Camera(position=[0, 0, 5], projection="orthographic", ortho_height=height)


def mesh_scene(vertices, faces, normals=None, closed=False, camera=None, width=32, height=32, lights=(),
               material=None, ambient=0.0):
    return shadelab.Scene(
        render=shadelab.RenderSettings(width=width, height=height),
        camera=camera or ortho_camera(),
        ambient=ambient, lights=list(lights),
        objects=[shadelab.MeshObject.from_arrays(vertices, faces, normals, closed=closed,
                                                 material=material or shadelab.Material())],
    )


def run(capsys, *args):
    """``shadelab ARGS`` in this process: (exit status, stdout, stderr)."""
    from shadelab.cli import main

    status = main(list(map(str, args)))
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.fixture
def client():
    """A Dask client of a 2-worker LocalCluster (one thread each) of its own, for one test (a test
    may kill its workers, and a restarted worker takes a while to be one again)."""
    import logging

    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=logging.CRITICAL)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


@pytest.fixture
def spheres(examples_dir):
    """The lecture's slide-14 spheres, as a scene file."""
    return examples_dir / "slide14_specular_n.toml"


@pytest.fixture
def examples_dir():
    from pathlib import Path

    return Path(__file__).resolve().parent.parent / "examples"


def pixel_centres_world(camera, width, height):
    """World-space (x, y) of each pixel centre for an orthographic camera looking down -z."""
    half_h = camera.ortho_height / 2
    half_w = half_h * width / height
    xs = (np.arange(width) + 0.5) / width * 2 * half_w - half_w
    ys = half_h - (np.arange(height) + 0.5) / height * 2 * half_h
    return np.meshgrid(xs, ys)
