"""The explorer's messages beyond the edits: the camera's moves, the lessons, the link, uploads,
each with the exact one-line error of bad input; and the session that answers them, driven
without a browser (a carrier that keeps what it is sent)."""

import asyncio
import base64
import dataclasses
import json
import struct

import numpy as np
import pytest

import shadelab
from shadelab.explore import link, lessons, upload, views
from shadelab.explore.session import Session, apply
from shadelab.explore.controls import controls
from shadelab.explore.protocol import MAX_MESSAGE, MAX_UPLOAD, MAX_UPLOAD_MESSAGE, parse_message
from shadelab.explore.state import ExplorerState
from shadelab.explore.turns import Turns
from shadelab.figures import FIGURES
from shadelab.image import encode
from shadelab.scene.file import dump_scene

from explore_scene import decoded, small_default, state  # noqa: F401


def sent(state, **message):
    """Apply ``message`` to ``state`` as the session does: parsed from its JSON text."""
    return apply(state, parse_message(json.dumps(message)))


def refused(state, message, text):
    """``message`` is refused with the one-line ``text`` and leaves ``state`` as it was."""
    before, shown = state.scene, state.display
    with pytest.raises(shadelab.SceneError) as error:
        sent(state, **message)
    assert str(error.value) == text
    assert state.scene is before and state.display == shown


# --- the camera ------------------------------------------------------------------------------------

def test_orbit_pan_and_zoom_move_the_camera_as_camera_py_does(state):
    camera = state.scene.camera
    state.packed_arrays()
    sent(state, op="camera", orbit=[90, 0])
    assert np.allclose(state.scene.camera.position, [6, 0, 0])
    assert np.array_equal(state.scene.camera.position, camera.orbit(90, 0).position)
    sent(state, op="camera", orbit=[-90, 0], pan=[0.5, -0.25], zoom=2, preview=True)
    height = camera.orbit(90, 0).orbit(-90, 0).view_height()
    expected = camera.orbit(90, 0).orbit(-90, 0).pan(-0.5 * height, 0.25 * height).zoom(2)
    for key in ("position", "look_at", "up"):
        assert np.array_equal(getattr(state.scene.camera, key), getattr(expected, key)), key
    assert state.scene.camera.look_at[0] < 0, "dragged right, the scene moves right: the camera left"
    assert state.packed is not None, "a camera move patches the packed arrays"
    sent(state, op="camera", reset=True)
    assert np.array_equal(state.scene.camera.position, camera.position)


@pytest.mark.parametrize("message, text", [
    ({"orbit": [1]}, "orbit: expected [yaw, pitch] in degrees, got [1]"),
    ({"orbit": [10, True]}, "orbit: expected [yaw, pitch] in degrees, got [10, true]"),
    ({"orbit": [400, 0]}, "orbit: each must be between -360 and 360, got [400, 0]"),
    ({"pan": "left"}, 'pan: expected [dx, dy] in picture heights, got "left"'),
    ({"pan": [0, 11]}, "pan: each must be between -10 and 10, got [0, 11]"),
    ({"zoom": 0}, "zoom: expected a factor between 0.01 and 100, got 0"),
    ({"zoom": True}, "zoom: expected a factor between 0.01 and 100, got true"),
    ({"reset": False}, "reset: expected true, alone (the camera of the scene as opened)"),
    ({"reset": True, "zoom": 2}, "reset: expected true, alone (the camera of the scene as opened)"),
    ({"zoom": 2, "preview": "yes"}, 'preview: expected true or false, got "yes"'),
    ({"bogus": 1}, "bogus: unknown key (expected one of op, seq, orbit, pan, zoom, reset, preview)")])
def test_bad_camera_messages_are_refused(state, message, text):
    refused(state, {"op": "camera", **message}, text)


def test_a_zoom_into_look_at_is_refused_naming_the_camera_s_field(state):
    for _ in range(4):
        sent(state, op="camera", zoom=100)
    refused(state, {"op": "camera", "zoom": 100}, "camera.look_at: must differ from camera.position by at least "
            "1e-09 in some coordinate (the view direction cannot be computed)")


# --- lessons ---------------------------------------------------------------------------------------

def test_every_figure_is_a_lesson_in_the_lecture_s_order():
    listing = lessons.listing()
    assert [lesson["name"] for lesson in listing] == list(FIGURES)
    slide14 = listing[list(FIGURES).index("slide14_specular")]
    assert slide14["title"] == "Slide 14" and slide14["caption"].startswith("Phong specular, I = Ia ka")
    assert slide14["fields"] == ["materials.left.n", "materials.center.n", "materials.right.n",
                                 "materials.left.ks", "materials.center.ks", "materials.right.ks"]
    assert slide14["values"] == [[20, 5], [5], [40, 5], [0.8, 0.4], [0.8], [0.8, 0.6]]
    assert slide14["panels"][0] == "ka = 0.4, ks = 0.8, n = 20 / ka = 0.4, ks = 0.8, n = 5 / ka = 0.4, ks = 0.8, n = 40"
    shading = listing[list(FIGURES).index("section95_shading")]
    assert shading["fields"] == ["render.shading", "objects[0].subdivisions"]
    assert shading["values"] == [["flat", "gouraud", "phong"], [1]]
    terms = listing[list(FIGURES).index("terms")]
    assert terms["values"] == [["ambient", "diffuse", "specular", "image", "clipped"]]
    cornell = listing[list(FIGURES).index("cornell_box")]
    assert len(cornell["panels"]) == 3, "the difference panel is not a scene"
    assert {"mirror", "glass", "cornell_box", "ambient_term", "radiosity_shots", "path_samples"} <= set(FIGURES)


@pytest.mark.parametrize("name", list(FIGURES))
def test_each_panel_of_each_lesson_opens_with_the_fields_it_varies_under_controls(tmp_path, name):
    state = ExplorerState(small_default(), tmp_path)
    lesson = lessons.listing()[list(FIGURES).index(name)]
    fields = set()
    for panel in range(len(lesson["panels"])):
        assert sent(state, op="lesson", name=name, panel=panel) is True
        assert state.base == ("lesson", name, panel)
        fields |= {c["field"] for group in controls(state) for c in group["controls"]}
    assert set(lesson["fields"]) - fields <= {"view"}, "each field the figure varies has a control"


def test_a_lesson_opens_its_panel_s_scene_and_term(state):
    sent(state, op="lesson", name="slide14_specular", panel=1)
    panel = FIGURES["slide14_specular"]().rows[1][0]
    assert [(m.ks, m.n) for m in state.scene.materials.values()] == [(0.4, 5), (0.8, 5), (0.6, 5)]
    assert np.array_equal(encode(shadelab.render(state.scene)), encode(shadelab.render(panel.scene)))
    assert lessons.shown(state.base) == {"name": "slide14_specular", "title": "Slide 14",
                                         "caption": lessons.listing()[2]["caption"], "fields":
                                         lessons.listing()[2]["fields"], "panel": 1, "panels": 2}
    sent(state, op="lesson", name="terms", panel=2)
    assert state.display.view == "specular"
    sent(state, op="set", field="materials.left.ks", value=0.1)
    sent(state, op="display", view="image")
    sent(state, op="reset")
    assert state.display.view == "specular" and state.scene.materials["left"].ks == 0.8, "reset: the lesson as opened"
    sent(state, op="lesson", name="section95_shading", panel=0)
    assert state.scene.render.shading == "flat"


@pytest.mark.parametrize("message, text", [
    ({}, "name: missing"),
    ({"name": "nothing"}, f'name: no lesson named "nothing" (expected one of {", ".join(FIGURES)})'),
    ({"name": 14}, f'name: no lesson named 14 (expected one of {", ".join(FIGURES)})'),
    ({"name": "slide14_specular", "panel": 2}, "panel: no such panel 2 (the lesson has 2, from 0)"),
    ({"name": "slide14_specular", "panel": True}, "panel: no such panel true (the lesson has 2, from 0)"),
    ({"name": "terms", "panel": -1}, "panel: no such panel -1 (the lesson has 5, from 0)")])
def test_bad_lesson_messages_are_refused(state, message, text):
    refused(state, {"op": "lesson", **message}, text)


# --- the link --------------------------------------------------------------------------------------

def test_the_link_reads_as_the_lesson_and_its_edits(state):
    assert link.query(state) == ""
    sent(state, op="lesson", name="slide14_specular")
    assert link.query(state) == "lesson=slide14_specular"
    sent(state, op="set", field="materials.right.n", value=200)
    sent(state, op="display", view="specular", viewport=[900, 500])
    assert link.query(state) == "lesson=slide14_specular&materials.right.n=200&view=specular"
    sent(state, op="lesson", name="terms", panel=1)
    assert link.query(state) == "lesson=terms&panel=1", "the panel's own view is the base's"


def test_a_link_restores_the_state_it_was_made_of(state, tmp_path):
    sent(state, op="add_light")
    sent(state, op="set", field="lights[1].type", value="spot")
    sent(state, op="set", field="lights[1].cutoff", value=25)
    sent(state, op="set", field="lights[0].attenuation", value=[1, 0.1, 0])
    sent(state, op="set", field="render.renderer", value="raytrace")
    sent(state, op="set", field="materials.center.color", value=[1, 0.5, 0.25])
    sent(state, op="set", field="objects[*].subdivisions", value=3)
    sent(state, op="set", field="ambient.intensity", value=0.25)
    sent(state, op="display", compare=True, pair=["flat", "gouraud"], gain=8, light=1, view="diffuse")
    query = link.query(state)
    assert query == ("lights=2&render.renderer=raytrace&ambient.intensity=0.25&lights[0].attenuation=[1,0.1,0]"
                     "&lights[1].type=spot&lights[1].cutoff=25&materials.center.color=[1,0.5,0.25]"
                     "&objects[0].subdivisions=3&objects[1].subdivisions=3&objects[2].subdivisions=3"
                     "&view=diffuse&light=1&compare=true&pair=[%22flat%22,%22gouraud%22]&gain=8")
    other = ExplorerState(small_default(), tmp_path)
    assert sent(other, op="link", query="?" + query + "&token=abc") is True
    assert dump_scene(other.scene) == dump_scene(state.scene)
    assert other.display == state.display
    assert link.query(other) == query


def test_a_link_restores_the_camera_exactly_and_opens_scene_files_by_name(state, tmp_path):
    (tmp_path / "two.toml").write_text(dump_scene(small_default()))
    sent(state, op="open", path="two.toml")
    sent(state, op="camera", orbit=[30, 10])
    sent(state, op="camera", orbit=[0.37, -0.21], pan=[0.013, 0.007], zoom=1.0123)     # what a drag leaves
    query = link.query(state)
    camera = state.scene.camera
    position, look_at = (",".join(repr(float(v)) for v in vector) for vector in (camera.position, camera.look_at))
    assert query.startswith(f"scene=two.toml&camera.position=[{position}]&camera.look_at=[{look_at}]")
    other = ExplorerState(small_default(), tmp_path)
    sent(other, op="link", query=query)
    assert other.base == ("scene", "two.toml")
    assert dump_scene(other.scene) == dump_scene(state.scene), "every number read back as the same float"
    assert np.array_equal(shadelab.render(other.scene), shadelab.render(state.scene)), "the same picture, exactly"
    assert link.query(other) == query
    sent(state, op="remove_light", index=0)
    assert link.query(state).startswith("scene=two.toml&lights=0&")


@pytest.mark.parametrize("query, text", [
    ("materials.left.ks=7", "materials.left.ks: must be between 0 and 1, got 7"),
    ("lesson=slide14_specular&materials.left.ks=7", "materials.left.ks: must be between 0 and 1, got 7"),
    ("lesson=nothing", f'lesson: no lesson named "nothing" (expected one of {", ".join(FIGURES)})'),
    ("lesson=terms&panel=7", "panel: no such panel 7 (the lesson has 5, from 0)"),
    ("panel=1", "panel: only with lesson="),
    ("lesson=terms&scene=a.toml", "scene: a link has one base: lesson= or scene="),
    ("scene=missing.toml", "missing.toml: scene: cannot read the file: no such file or directory"),
    ("scene=[1]", "scene: expected the path of a scene file, got [1]"),
    ("lights=99", "lights: expected a number of lights from 0 to 16, got 99"),
    ("lights=2&lights[3].type=spot", "lights[3]: no such light (the scene has 2)"),
    ("view=glossy", 'view: expected one of image | ambient | diffuse | specular | normal | n_dot_l | r_dot_v | fatt '
                    '| spot | clipped | depth, got "glossy"'),
    ("gain=3", "gain: expected one of 1, 2, 4, 8, 16, 32, got 3"),
    ("camera.fov=1e999", 'camera.fov: "1e999" is too large a number (at most 1.79769e+308)'),
    ("camera.fov=" + "9" * 30, "camera.fov: a whole number of 30 digits is too large to compute with "
                                "(at most 2^53 = 9007199254740992)"),
    ("ambient.intensity=NaN", "ambient.intensity: expected a finite number, got NaN"),
    ("render.width=[[[[1]]]]", "render.width: nested too deeply (at most 3 levels)"),
    ("a=1&a=2", "a: given twice"),
    ("bogus=1", "bogus: unknown field (expected one of ambient.intensity, render.*, radiosity.*, camera.*, "
                "materials.NAME.*, lights[J].*, objects[K].*, objects[*].subdivisions, objects[K].materials[I].*)"),
    ("materials.left.ks%0A=1", '"materials.left.ks\\n": unknown field (expected one of ambient.intensity, render.*, '
                               'radiosity.*, camera.*, materials.NAME.*, lights[J].*, objects[K].*, objects[*].subdivisions, objects[K].materials[I].*)'),
    ("&".join(["view=image"] * 300), "query: more than 256 fields"),
    ("view=" + "i" * 9000, "query: too long (9005 characters, at most 8192)")])
def test_a_hostile_link_is_refused_naming_its_key_and_changes_nothing(state, tmp_path, query, text):
    sent(state, op="set", field="materials.right.n", value=60)
    before = link.query(state), state.scene, state.display, state.base
    with pytest.raises(shadelab.SceneError) as error:
        sent(state, op="link", query=query)
    assert str(error.value) == text
    assert (link.query(state), state.scene, state.display, state.base) == before


def test_a_link_that_is_not_text_is_refused(state):
    refused(state, {"op": "link", "query": 5}, "query: expected the query string of a link, got 5")


# --- uploads ---------------------------------------------------------------------------------------

TETRAHEDRON = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
MESH_SCENE = b"""[render]
width = 48
height = 32
[camera]
position = [2, 2, 3]
[[lights]]
type = "point"
position = [2, 3, 2]
[[objects]]
type = "mesh"
path = "meshes/tetra.obj"
"""


def files(**named):
    return [{"name": name.replace("_", "."), "data": base64.b64encode(data).decode()} for name, data in named.items()]


def uploaded(uploads, files):
    return uploads.scene(uploads.check(files))


def test_an_upload_opens_the_scene_with_the_meshes_it_names(tmp_path):
    uploads = upload.Uploads()
    scene = uploaded(uploads, files(scene_toml=MESH_SCENE, tetra_obj=TETRAHEDRON))
    (mesh,) = scene.objects
    assert len(mesh.mesh.faces) == 4
    folder = uploads.folder
    assert {p.name for p in folder.rglob("*") if p.is_file()} == {"scene.toml", "tetra.obj"}
    assert str(mesh.path).startswith(str(folder)), "read from the session's own folder"
    assert uploads.shown(dump_scene(scene)).count('path = "tetra.obj"') == 1, "the file as the user knows it"
    second = uploaded(uploads, files(scene_toml=MESH_SCENE, tetra_obj=TETRAHEDRON))
    assert len([p for p in folder.iterdir()]) == 1, "the upload before is deleted"
    assert second.objects[0].mesh.faces.shape == (4, 3)
    uploads.close()
    assert not folder.exists()


@pytest.mark.parametrize("given, text", [
    ("scene.toml", 'files: expected a list of files, as [{"name": "scene.toml", "data": "<base64>"}]'),
    ([], 'files: expected a list of files, as [{"name": "scene.toml", "data": "<base64>"}]'),
    ([{"name": f"m{i}.obj", "data": ""} for i in range(17)], "files: 17 files, at most 16"),
    ([{"name": "scene.toml"}], 'files[0]: expected {"name": ..., "data": "<base64>"}'),
    ([{"name": "scene.toml", "data": "", "path": "/etc"}], 'files[0]: expected {"name": ..., "data": "<base64>"}'),
    ([{"name": 3, "data": ""}], "files[0].name: expected a file name, got 3"),
    ([{"name": "../../etc/passwd", "data": ""}], 'files[0].name: refused: "passwd" is neither a scene file nor a '
     "mesh file (expected *.toml, *.obj, *.mtl, *.ply, *.stl, *.off, *.glb, *.gltf, *.bin)"),
    ([{"name": ".bashrc.toml", "data": ""}], 'files[0].name: refused: ".bashrc.toml" is not a file name (printable, '
     "at most 128 characters, not starting with a dot)"),
    ([{"name": "a\nb.toml", "data": ""}], 'files[0].name: refused: "a\\nb.toml" is not a file name (printable, '
     "at most 128 characters, not starting with a dot)"),
    ([{"name": "x" * 130 + ".toml", "data": ""}], 'files[0].name: refused: "' + "x" * 60 + '..." is not a file '
     "name (printable, at most 128 characters, not starting with a dot)"),
    ([{"name": "Scene.toml", "data": ""}, {"name": "C:\\up\\scene.TOML", "data": ""}],
     'files[1].name: "scene.TOML" is given twice'),
    ([{"name": "scene.toml", "data": "%%%"}], 'files[0].data: "scene.toml": not base64'),
    ([{"name": "scene.toml", "data": 7}], "files[0].data: expected the file's bytes in base64, got 7"),
    ([{"name": "a.obj", "data": ""}], "files: expected one scene file (*.toml) and the mesh files it names, got 0 "
     "scene files"),
    ([{"name": "a.toml", "data": ""}, {"name": "b.toml", "data": ""}], "files: expected one scene file (*.toml) and "
     "the mesh files it names, got 2 scene files")])
def test_a_malformed_upload_is_refused_naming_the_file_s_key(given, text):
    uploads = upload.Uploads()
    with pytest.raises(shadelab.SceneError) as error:
        uploads.check(given)
    assert str(error.value) == text
    assert uploads.folder is None, "nothing was written"


def test_the_upload_caps(monkeypatch):
    monkeypatch.setattr(upload, "MAX_UPLOAD", 100)
    uploads = upload.Uploads()
    for given, text in ((files(scene_toml=b"#" * 101), 'files[0].data: "scene.toml" is larger than 100 bytes'),
                        (files(scene_toml=b"#" * 60, tetra_obj=b"#" * 60),
                         "files: the files are larger than 100 bytes together")):
        with pytest.raises(shadelab.SceneError) as error:
            uploads.check(given)
        assert str(error.value) == text
    assert MAX_UPLOAD_MESSAGE > 4 * MAX_UPLOAD // 3


@pytest.mark.parametrize("named, text", [
    (dict(scene_toml=b"[render]\nwidth = -3\n"), "scene.toml: render.width: must be between 1 and 16384, got -3"),
    (dict(scene_toml=b"[render\n"), "scene.toml: invalid TOML: "),
    (dict(scene_toml=b"\xff\xfe"), "scene.toml: cannot read the file: it is not UTF-8 text"),
    (dict(scene_toml=b"[render]\nwidth = 4096\n"), "scene.toml: render.width: the explorer allows at most 2048, got "
     "4096 (more would take too long to render)"),
    (dict(scene_toml=MESH_SCENE), 'scene.toml: objects[0].path: names the mesh file "meshes/tetra.obj", which was '
     "not uploaded (choose it with the scene file)"),
    (dict(scene_toml=MESH_SCENE, tetra_obj=b"this is no mesh\n"), 'scene.toml: objects[0].path: mesh file '
     '"tetra.obj" holds no triangles'),
    (dict(scene_toml=MESH_SCENE.replace(b'"meshes/tetra.obj"', b"5")), "scene.toml: objects[0].path: expected the "
     "path of a mesh file")])
def test_a_bad_uploaded_file_is_refused_naming_the_file_and_field(named, text):
    uploads = upload.Uploads()
    with pytest.raises(shadelab.SceneError) as error:
        uploaded(uploads, files(**named))
    assert str(error.value).startswith(text), str(error.value)
    assert "shadelab-upload" not in str(error.value), "the server's own folder is not shown"
    assert list(uploads.folder.iterdir()) == [], "the refused upload's files are deleted"
    uploads.close()


def test_only_an_upload_may_be_longer_than_a_message(state):
    data = base64.b64encode(b"#" * MAX_MESSAGE).decode()
    message = parse_message(json.dumps({"op": "upload", "files": [{"name": "scene.toml", "data": data}]}))
    assert message["files"][0]["data"] == data
    long = json.dumps({"op": "set", "field": "render.width", "value": data})
    with pytest.raises(shadelab.SceneError) as error:
        parse_message(long)
    assert str(error.value) == f"message: too long ({len(long)} characters, at most {MAX_MESSAGE})"
    with pytest.raises(shadelab.SceneError) as error:
        parse_message(" " * (MAX_UPLOAD_MESSAGE + 1))
    assert str(error.value) == (f"message: too long ({MAX_UPLOAD_MESSAGE + 1} characters, at most {MAX_MESSAGE}, "
                                f"an upload at most {MAX_UPLOAD_MESSAGE})")


# --- other refusals --------------------------------------------------------------------------------

def test_a_page_opens_only_scene_files_and_adds_at_most_16_lights(state, tmp_path):
    (tmp_path / "notes.txt").write_text("[render]\n")
    refused(state, {"op": "open", "path": "notes.txt"}, 'path: refused: "notes.txt" is not a scene file (*.toml)')
    (tmp_path / "wide.toml").write_text("[render]\nwidth = 4096\n")
    refused(state, {"op": "open", "path": "wide.toml"}, "wide.toml: render.width: the explorer allows at most 2048, "
            "got 4096 (more would take too long to render)")
    for _ in range(15):
        sent(state, op="add_light")
    refused(state, {"op": "add_light"}, "lights: the explorer allows at most 16 lights")


# --- the session, without a browser ------------------------------------------------------------------

class Carrier:
    """What a session sends: replies and frames (header, pixels), in order."""

    def __init__(self):
        self.queue = asyncio.Queue()

    async def send(self, message):
        if isinstance(message, bytes):
            length = struct.unpack(">I", message[:4])[0]
            message = ("frame", json.loads(message[4:4 + length]), decoded(message[4 + length:]))
        await self.queue.put(message)

    async def until(self, test):
        """Messages until ``test(message)`` is true for one; returns that one."""
        while True:
            message = await asyncio.wait_for(self.queue.get(), 30)
            if test(message):
                return message


def reply(kind):
    return lambda m: isinstance(m, dict) and m["type"] == kind


def full_frame(seq):
    return lambda m: isinstance(m, tuple) and m[1]["seq"] == seq and not m[1]["preview"] and not m[1]["partial"]


def session_run(scenario, tmp_path, monkeypatch, scene=None):
    """``scenario(session, carrier)`` (a coroutine function) over a Session of its own, its full
    frames those of ``render`` (no idle antialiasing)."""
    monkeypatch.setattr(views, "antialiases", lambda scene: False, raising=False)

    async def main():
        carrier = Carrier()
        session = Session(ExplorerState(scene or small_default(), tmp_path), Turns(), carrier.send)
        try:
            return await scenario(session, carrier)
        finally:
            session.close()

    return asyncio.run(main())


def text(**message):
    return json.dumps(message)


def test_the_session_answers_hello_camera_lesson_and_link(tmp_path, monkeypatch):
    async def scenario(session, carrier):
        await session.receive(text(op="hello", seq=1))
        scene = await carrier.until(reply("scene"))
        assert scene["seq"] == 1 and scene["link"] == "" and scene["lesson"] is None
        await carrier.until(full_frame(0))
        await session.receive(text(op="camera", orbit=[20, 0], seq=2))
        moved = await carrier.until(reply("scene"))          # the camera's controls show where it went
        assert moved["seq"] == 2 and moved["link"].startswith("camera.position=[")
        camera = next(group for group in moved["groups"] if group["title"] == "Camera")["controls"]
        np.testing.assert_allclose(camera[0]["value"], small_default().camera.orbit(20, 0).position)
        frame = await carrier.until(full_frame(2))
        expected = dataclasses.replace(small_default(), camera=small_default().camera.orbit(20, 0))
        assert np.array_equal(frame[2], encode(shadelab.render(expected)))
        await session.receive(text(op="lessons", seq=3))
        listing = await carrier.until(reply("lessons"))
        assert listing["seq"] == 3 and [lesson["name"] for lesson in listing["lessons"]] == list(FIGURES)
        await session.receive(text(op="lesson", name="slide14_specular", seq=4))
        opened = await carrier.until(reply("scene"))
        assert opened["seq"] == 4 and opened["link"] == "lesson=slide14_specular"
        assert opened["lesson"]["name"] == "slide14_specular" and opened["lesson"]["panels"] == 2
        await session.receive(text(op="link", query="lesson=slide14_specular&materials.right.n=200", seq=5))
        restored = await carrier.until(reply("scene"))
        assert restored["link"] == "lesson=slide14_specular&materials.right.n=200"
        await session.receive(text(op="link", query="materials.right.n=-1", seq=6))
        error = await carrier.until(reply("error"))
        assert error == {"type": "error", "seq": 6, "message": "materials.right.n: must be between 0 and 1000000, got -1",
                         "field": "materials.right.n"}
        assert session.state.scene.materials["right"].n == 200

    session_run(scenario, tmp_path, monkeypatch)


def test_the_session_opens_an_upload_and_deletes_it_when_the_page_goes(tmp_path, monkeypatch):
    async def scenario(session, carrier):
        await session.receive(text(op="upload", files=files(scene_toml=MESH_SCENE, tetra_obj=TETRAHEDRON), seq=1))
        scene = await carrier.until(reply("scene"))
        assert scene["seq"] == 1 and scene["link"] is None
        frame = await carrier.until(full_frame(1))
        assert frame[2].shape == (32, 48, 3)
        assert np.array_equal(frame[2], encode(shadelab.render(session.state.scene)))
        await session.receive(text(op="scene_toml", seq=2))
        toml = await carrier.until(reply("toml"))
        assert 'path = "tetra.obj"' in toml["text"] and "shadelab-upload" not in toml["text"]
        before = session.state.scene
        await session.receive(text(op="upload", files=files(scene_toml=b"[render]\nwidth = 0\n"), seq=3))
        error = await carrier.until(reply("error"))
        assert error["message"].startswith("scene.toml: render.width: ") and error["field"] == "render.width"
        assert session.state.scene is before
        return session.uploads.folder

    folder = session_run(scenario, tmp_path, monkeypatch)
    assert folder is not None and not folder.exists()


# --- over the server's WebSocket -------------------------------------------------------------------

def test_an_upload_larger_than_a_message_goes_over_the_websocket(tmp_path):
    pytest.importorskip("uvicorn", reason="the explorer's server needs the explore extra (pip install .[explore])")
    from websockets.sync.client import connect

    from shadelab.explore.server import Background, prepared
    from shadelab.scene.mesh import icosphere

    normals, faces = icosphere(4)
    obj = "".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in normals)
    obj += "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)
    message = json.dumps({"op": "upload", "seq": 1, "files": files(scene_toml=MESH_SCENE.replace(b"meshes/tetra",
                                                                                                  b"ball"),
                                                                   ball_obj=obj.encode())})
    assert len(message) > 3 * MAX_MESSAGE
    running = Background(prepared(small_default(), root=tmp_path))
    try:
        with connect(running.websocket_url, origin=running.origin, max_size=None) as socket:
            long = json.dumps({"op": "set", "field": "render.width", "value": "w" * MAX_MESSAGE})
            socket.send(long)
            socket.send(message)
            replies = []
            while not (replies and replies[-1].get("type") == "scene" and replies[-1]["seq"] == 1):
                reply = socket.recv(timeout=30)
                if isinstance(reply, str):
                    replies.append(json.loads(reply))
            assert [r["message"] for r in replies if r["type"] == "error"] == [
                f"message: too long ({len(long)} characters, at most {MAX_MESSAGE})"]
            while True:
                frame = socket.recv(timeout=30)
                if isinstance(frame, bytes):
                    header = json.loads(frame[4:4 + struct.unpack(">I", frame[:4])[0]])
                    if header["seq"] == 1 and not header["partial"]:
                        break
            assert (header["width"], header["height"]) == (48, 32)
    finally:
        running.stop()
