"""The explorer in Jupyter: ``shadelab.explore`` is one anywidget whose front end is the page's
own modules bundled (``frontend.py``) and whose Python side is the page's own Session. Driven
here through the widget's message handler, as the notebook's front end drives it, and in
Chromium with a stand-in for the notebook's model that relays to a real session."""

import base64
import dataclasses
import json
import queue
import shutil
import struct
import subprocess
import sys

import numpy as np
import pytest

import shadelab
from shadelab.explore import frontend, views
from shadelab.image import encode

from explore_scene import decoded, small_default

pytest.importorskip("anywidget", reason="the notebook's explorer needs the explore extra (pip install .[explore])")

NODE = shutil.which("node")


# --- the bundle ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def bundle():
    return frontend.bundle()


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_the_bundle_is_one_module_that_node_parses_and_loads(bundle, tmp_path):
    path = tmp_path / "explorer.mjs"
    path.write_text(bundle)
    checked = subprocess.run([NODE, "--check", str(path)], capture_output=True, text=True)
    assert checked.returncode == 0, checked.stderr
    loaded = subprocess.run([NODE, "--input-type=module", "-e",
                             f"const m = await import({json.dumps(path.as_uri())}); "
                             "console.log(Object.keys(m).join(), typeof m.default.render)"],
                            capture_output=True, text=True)
    assert loaded.stdout.strip() == "default function", loaded.stderr


def test_the_bundle_holds_every_module_but_the_page_s_own_entry(bundle):
    modules = sorted(p.name for p in frontend.STATIC.glob("*.js") if p.name != "page.js")
    assert [line[len("// --- "):] for line in bundle.splitlines() if line.startswith("// --- ") and
            line.endswith(".js")] == sorted(modules, key=lambda name: bundle.index(f"// --- {name}\n"))
    assert set(modules) == {line[len("// --- "):] for line in bundle.splitlines()
                            if line.startswith("// --- ") and line.endswith(".js")}
    assert "function mount(root, transport)" in bundle
    assert 'from "./' not in bundle and "\nimport " not in bundle, "no relative import is left"
    assert bundle.count("\nexport ") == 1 and "\nexport default {" in bundle
    assert "new WebSocket(" not in bundle, "page.js, the browser page's WebSocket, is not in it"
    assert bundle.index("// --- dom.js") < bundle.index("// --- app.js"), "a module after those it imports"


def test_the_markup_is_the_page_s_explorer_without_its_scripts():
    markup = frontend.markup()
    assert markup.startswith('<div class="shadelab-explorer">') and markup.endswith("</div>")
    assert "<script" not in markup and "<body" not in markup and 'id="image-main"' in markup


@pytest.mark.parametrize("files, text", [
    ({"a.js": 'import {b,\n  c} from "./b.js";\nexport function a() {}\n', "b.js": "export const b = 1;\n"},
     "a.js: cannot be bundled: 'import {b,' (imports must be single lines as import {a, b} from "
     '"./file.js"; no default exports)'),
    ({"a.js": "export default function a() {}\n"}, "a.js: cannot be bundled: 'export default function a() {}' "
     '(imports must be single lines as import {a, b} from "./file.js"; no default exports)'),
    ({"a.js": 'import {b} from "./b.js";\n', "b.js": 'import {a} from "./a.js";\n'}, "a.js: imported in a cycle"),
    ({"a.js": 'import {b} from "./gone.js";\n'}, "a.js: imports gone.js, which is not a module of the page")])
def test_bundling_refuses_what_one_module_cannot_hold(tmp_path, files, text):
    (tmp_path / "index.html").write_text('<body><div class="shadelab-explorer"></div></body>')
    (tmp_path / "style.css").write_text("")
    for name, source in files.items():
        (tmp_path / name).write_text(source)
    with pytest.raises(ValueError) as error:
        frontend.bundle(tmp_path)
    assert str(error.value) == text


# --- the widget's messages --------------------------------------------------------------------------

class WidgetPage:
    """The notebook's front end of ``widget``, as its message handler sees it: messages in, the
    replies and frames the widget sends captured (a frame as (header, pixels))."""

    def __init__(self, widget):
        self.widget, self.seq, self.received = widget, 0, queue.Queue()
        widget.send = self.capture

    def capture(self, content, buffers=None):
        if content.get("frame") is True:
            (frame,) = buffers
            length = struct.unpack(">I", frame[:4])[0]
            content = (json.loads(frame[4:4 + length]), decoded(frame[4 + length:]))
        self.received.put(content)

    def send(self, **message):
        self.seq += 1
        self.widget._handle_custom_msg({**message, "seq": self.seq}, [])
        return self.seq

    def receive(self, until):
        while True:
            message = self.received.get(timeout=60)
            if until(message):
                return message

    def reply(self, kind):
        return self.receive(lambda m: isinstance(m, dict) and m["type"] == kind)

    def frame(self, seq, slot="main"):
        return self.receive(lambda m: isinstance(m, tuple) and m[0]["slot"] == slot and m[0]["seq"] == seq
                            and not m[0]["preview"] and not m[0]["partial"])


@pytest.fixture
def widget(tmp_path, monkeypatch):
    monkeypatch.setattr(views, "antialiases", lambda scene: False, raising=False)
    widget = shadelab.explore(small_default(), tmp_path)
    yield WidgetPage(widget)
    widget.close()


def test_the_widget_answers_the_page_s_messages(widget):
    widget.send(op="hello")
    scene = widget.reply("scene")
    assert scene["seq"] == 1 and scene["lights"] == 1 and scene["link"] == ""
    _, pixels = widget.frame(0)
    assert np.array_equal(pixels, encode(shadelab.render(small_default())))
    seq = widget.send(op="set", field="materials.left.ks", value=0.3, preview=True)
    seq = widget.send(op="set", field="materials.left.ks", value=0.25)
    link = widget.receive(lambda m: isinstance(m, dict) and m["type"] == "link" and m["seq"] == seq)
    assert link["link"] == "materials.left.ks=0.25"
    _, pixels = widget.frame(seq)
    assert np.array_equal(pixels, encode(shadelab.render(widget.widget.state.scene)))
    assert widget.widget.state.scene.materials["left"].ks == 0.25

    widget.send(op="probe", x=40, y=37)
    probe = widget.reply("probe")
    image = np.asarray(shadelab.render(widget.widget.state.scene))
    assert probe["hit"] and np.allclose(np.sum([t["value"] for t in probe["terms"]], axis=0), image[37, 40])
    assert {"N", "V", "point"} <= set(probe["samples"][0]) and {"L", "R", "d"} <= set(probe["samples"][0]["lights"][0])

    widget.send(op="set", field="lights[0].attenuation", value=[0, 0, 0])
    error = widget.reply("error")
    assert error["message"].startswith("lights[0].attenuation: ") and error["value"] == [1, 0, 0]

    widget.send(op="add_light")
    assert widget.reply("scene")["lights"] == 2
    widget.send(op="remove_light", index=1)
    assert widget.reply("scene")["lights"] == 1

    seq = widget.send(op="display", compare=True, pair=["flat", "phong"])
    assert {widget.frame(seq, slot)[0]["slot"] for slot in ("flat", "gouraud", "phong", "difference")} == \
        {"flat", "gouraud", "phong", "difference"}

    widget.send(op="scene_toml")
    assert "ks = 0.25" in widget.reply("toml")["text"]
    seq = widget.send(op="png")
    header, pixels = widget.frame(seq, "download")
    assert np.array_equal(pixels, encode(shadelab.render(widget.widget.state.scene)))

    seq = widget.send(op="camera", orbit=[15, 5], preview=True)
    seq = widget.send(op="camera", orbit=[15, 5])
    _, pixels = widget.frame(seq, "flat")
    assert widget.widget.state.scene.camera.position[0] > 0

    widget.send(op="lessons")
    assert len(widget.reply("lessons")["lessons"]) == len(shadelab.figures.FIGURES)


def test_redrawing_reuses_the_one_widget(widget):
    from ipywidgets.widgets.widget import _instances

    widget.send(op="hello")
    widget.frame(0)
    before = len(_instances)
    for k in range(21):
        seq = widget.send(op="set", field="materials.center.kd", value=0.2 + 0.02 * k)
        widget.frame(seq)
    assert len(_instances) == before


def test_the_widget_s_messages_meet_the_page_s_checks(widget):
    widget.widget._handle_custom_msg({"op": "set", "field": "render.width", "value": 10 ** 30, "seq": 1}, [])
    assert widget.reply("error")["message"] == ("render.width: a whole number of 31 digits is too large to compute "
                                                "with (at most 2^53 = 9007199254740992)")
    widget.widget._handle_custom_msg({"op": "set", "field": "render.width", "value": float("nan")}, [])
    assert widget.reply("error")["message"] == "render.width: expected a finite number, got NaN"
    widget.widget._handle_custom_msg(["not", "an", "object"], [])
    assert widget.reply("error")["message"].startswith('message: expected a JSON object with an "op"')


def test_the_widget_refines_the_path_traced_picture(examples_dir, tmp_path, monkeypatch):
    scene = shadelab.load_scene(examples_dir / "cornell_box.toml")
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=40, height=40, gamma="linear",
                                                                  max_depth=3, samples=8, renderer="pathtrace"))
    page = WidgetPage(shadelab.explore(scene, tmp_path))
    try:
        page.send(op="hello")
        header, pixels = page.receive(lambda m: isinstance(m, tuple) and m[0].get("progress", {}).get("done"))
        assert header["progress"]["samples"] == 8
        assert np.array_equal(pixels, encode(shadelab.render(page.widget.state.scene)))
    finally:
        page.widget.close()


def test_closing_the_widget_deletes_its_uploads(widget):
    toml = base64.b64encode(b"[render]\nwidth = 24\nheight = 16\n").decode()
    widget.send(op="upload", files=[{"name": "scene.toml", "data": toml}])
    assert widget.reply("scene")["link"] is None
    folder = widget.widget.session.uploads.folder
    assert folder.exists()
    widget.widget.close()
    widget.widget.loop.call(lambda: None)          # the loop has run what the close left it
    assert not folder.exists()


def test_without_anywidget_explore_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "anywidget", None)
    monkeypatch.delitem(sys.modules, "shadelab.explore.notebook", raising=False)
    with pytest.raises(ImportError) as error:
        shadelab.explore()
    assert str(error.value) == 'shadelab.explore needs anywidget (anywidget is missing): pip install "shadelab[explore]"'


def test_help_documents_explore():
    import pydoc

    text = pydoc.render_doc(shadelab.explore, renderer=pydoc.plaintext)
    assert "shadelab.explore(scene=None, root=\".\")" in text
    assert "explore(scene=None, root='.')" in text and "Jupyter notebook" in text
