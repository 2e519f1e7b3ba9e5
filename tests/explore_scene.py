"""What the explorer's tests share without a browser: the default scene at a small size, a state
of it and a server of it (the ``state`` and ``server`` fixtures: importing one is enough), a
frame's picture decoded, and two PackedScenes compared."""

import dataclasses
import io

import numpy as np
import pytest
from PIL import Image as PILImage

from shadelab.explore.lessons import default_scene
from shadelab.explore.state import ExplorerState


def small_default(width=160, height=75, **render):
    """The explorer's default scene at ``width`` x ``height``, with the render settings ``render``."""
    scene = default_scene()
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height, **render))


@pytest.fixture
def state(tmp_path):
    """An ExplorerState of ``small_default()``, its root folder the test's own."""
    return ExplorerState(small_default(), tmp_path)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """The explorer's server of ``small_default()`` in a thread of this process (``Background``)."""
    pytest.importorskip("uvicorn", reason="the explorer's server needs the explore extra (pip install .[explore])")
    pytest.importorskip("websockets")
    from shadelab.explore.server import Background, prepared

    running = Background(prepared(small_default(), root=tmp_path_factory.mktemp("root")))
    yield running
    running.stop()


def decoded(data):
    """The RGB pixels of a PNG or JPEG."""
    return np.asarray(PILImage.open(io.BytesIO(data)).convert("RGB"))


def same_arrays(a, b):
    """Two PackedScenes hold the same arrays."""
    return all(np.array_equal(x, y) for x, y in zip(a, b) if isinstance(x, np.ndarray))
