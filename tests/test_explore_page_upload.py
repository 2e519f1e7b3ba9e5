"""Scenes from the reader's computer, in headless Chromium: a .toml and the mesh file it names,
chosen with the file input or dropped on the explorer, open as the page's scene; a bad file gets
the one-line error the command line prints, and nothing else changes."""

import numpy as np
import pytest

import shadelab
from shadelab.image import encode
from shadelab.scene.fields import SceneError
from shadelab.scene.file import parse_scene

from explore_page import (browser, server, click_pixel, close_page, messages_sent, needs_chromium, open_page,  # noqa: F401
                          probe_of, record_messages, serving, settled, shown, shown_size, sized)

pytestmark = needs_chromium

# a unit cube, its faces wound outwards
CUBE_OBJ = "\n".join(["# a cube", *(f"v {x} {y} {z}" for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)),
                      "f 1 3 4 2", "f 5 6 8 7", "f 1 2 6 5", "f 3 7 8 4", "f 1 5 7 3", "f 2 4 8 6"]) + "\n"
SCENE = """
[render]
width = 200
height = 150

[camera]
position = [2.5, 2, 3]
look_at = [0, 0, 0]
fov = 40

[ambient]
intensity = 0.3

[[lights]]
type = "point"
position = [3, 4, 2]
intensity = 0.9

[materials.clay]
color = [0.8, 0.5, 0.3]
kd = 0.7
ks = 0.3
n = 30

[[objects]]
type = "mesh"
path = "shapes/cube.obj"
material = "clay"
"""


@pytest.fixture
def page(browser, server):
    page = open_page(browser, server)
    settled(page)
    record_messages(page)
    yield page
    close_page(page)


@pytest.fixture
def files(tmp_path):
    (tmp_path / "shapes").mkdir()
    (tmp_path / "shapes" / "cube.obj").write_text(CUBE_OBJ)
    (tmp_path / "cube.toml").write_text(SCENE)
    (tmp_path / "bad.toml").write_text(SCENE.replace("kd = 0.7", "kd = 7"))
    return tmp_path


def shows_the_cube(page, files):
    settled(page)
    expected = shadelab.load_scene(files / "cube.toml")
    return np.array_equal(shown(page), encode(shadelab.render(sized(expected, *shown_size(page)))))


def test_an_uploaded_scene_and_its_mesh_open(page, files):
    page.set_input_files("#upload", [files / "cube.toml", files / "shapes" / "cube.obj"])
    page.wait_for_selector('[data-field="materials.clay.kd"]')
    sent = messages_sent(page, "upload")
    assert [f["name"] for f in sent[0]["files"]] == ["cube.toml", "cube.obj"]
    assert shows_the_cube(page, files)
    assert page.evaluate("window.explorer.link") is None, "an uploaded scene is on no one else's disk"


def test_a_bad_file_says_why_in_one_line_and_changes_nothing(page, files):
    width, height = shown_size(page)
    click_pixel(page, width // 6, height // 2)
    probe = probe_of(page)
    before = shown(page)
    page.set_input_files("#upload", [files / "bad.toml", files / "shapes" / "cube.obj"])
    page.wait_for_selector("#error:not([hidden])")
    with pytest.raises(SceneError) as refused:
        parse_scene((files / "bad.toml").read_text(), source="bad.toml")
    assert page.inner_text("#error") == str(refused.value) == "bad.toml: materials.clay.kd: must be between 0 and 1, got 7"
    assert "\n" not in page.inner_text("#error")
    assert page.locator('[data-field="materials.clay.kd"]').count() == 0
    assert page.input_value('[data-field="materials.left.ks"] input[type=number]') == "0.8"
    assert page.evaluate("window.explorer.probe")["seq"] == probe["seq"] and page.is_visible("#probe")
    settled(page)
    assert np.array_equal(shown(page), before)


def test_files_dropped_on_the_explorer_upload(page, files):
    page.evaluate("""([scene, mesh]) => {
        const transfer = new DataTransfer();
        transfer.items.add(new File([scene], "cube.toml"));
        transfer.items.add(new File([mesh], "cube.obj"));
        const target = document.querySelector(".shadelab-explorer");
        target.dispatchEvent(new DragEvent("dragover", {dataTransfer: transfer, bubbles: true, cancelable: true}));
        target.dispatchEvent(new DragEvent("drop", {dataTransfer: transfer, bubbles: true, cancelable: true}));
    }""", [SCENE, CUBE_OBJ])
    page.wait_for_selector('[data-field="materials.clay.kd"]')
    assert shows_the_cube(page, files)
