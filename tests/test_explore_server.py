"""The explorer's WebSocket server, driven by a client that speaks the page's protocol: malformed
messages, one state per page, only the latest request rendered, pages served in turn, frames
within their budget; and the command that serves it."""

import dataclasses
import json
import struct
import time

import numpy as np
import pytest

import shadelab
from shadelab.cli import main
from shadelab.image import encode

from explore_scene import decoded, server, small_default  # noqa: F401


class Page:
    """A WebSocket client speaking the page's protocol, to the Background ``server``, as the
    server's own page (its Origin, the token)."""

    def __init__(self, server, **options):
        from websockets.sync.client import connect

        self.connection = connect(server.websocket_url, max_size=None, **{"origin": server.origin, **options})
        self.seq = 0
        self.frames, self.replies = [], []

    def __enter__(self):
        self.socket = self.connection.__enter__()
        return self

    def __exit__(self, *exc):
        return self.connection.__exit__(*exc)

    def send(self, **message):
        self.seq += 1
        self.socket.send(json.dumps({**message, "seq": self.seq}))
        return self.seq

    def receive(self, until):
        """Messages until ``until(kind, value)`` is true for one; returns that one."""
        while True:
            message = self.socket.recv(timeout=30)
            if isinstance(message, bytes):
                length = struct.unpack(">I", message[:4])[0]
                header = json.loads(message[4:4 + length])
                value = (header, decoded(message[4 + length:]))
                self.frames.append(value)
                kind = "frame"
            else:
                value = json.loads(message)
                self.replies.append(value)
                kind = value["type"]
            if until(kind, value):
                return value

    def frame(self, seq, slot="main"):
        return self.receive(lambda kind, v: kind == "frame" and v[0]["slot"] == slot and v[0]["seq"] >= seq
                            and not v[0]["preview"])

    def reply(self, kind):
        return self.receive(lambda k, v: k == kind)


def with_ks(ks):
    scene = small_default()
    scene.materials["left"] = dataclasses.replace(scene.materials["left"], ks=ks)
    return scene


def test_the_server_survives_malformed_messages(server):
    with Page(server) as page:
        page.reply("scene")
        page.frame(0)
        page.socket.send("this is not JSON")
        assert "message: malformed JSON" in page.reply("error")["message"]
        page.socket.send(b"\x00\x01")
        assert "expected a text message" in page.reply("error")["message"]
        page.send(op="set", field="materials.left.ks", value=7)
        error = page.reply("error")
        assert error["message"] == "materials.left.ks: must be between 0 and 1, got 7"
        assert error["field"] == "materials.left.ks" and error["value"] == 0.8, "the page puts the control back"
        header, pixels = page.frame(page.send(op="set", field="materials.left.ks", value=0.25))
        assert np.array_equal(pixels, encode(shadelab.render(with_ks(0.25))))


def test_only_the_latest_request_is_rendered(server):
    with Page(server) as page:
        page.frame(0)
        values = np.linspace(0.0, 1.0, 40)
        for ks in values:
            page.send(op="set", field="materials.left.ks", value=float(ks), preview=True)
        header, pixels = page.frame(page.send(op="set", field="materials.left.ks", value=0.5))
        rendered = [h for h, _ in page.frames if h["seq"] is not None and h["seq"] > 0]
        assert len(rendered) < len(values) / 2, "superseded requests must be dropped, not queued"
        assert np.array_equal(pixels, encode(shadelab.render(with_ks(0.5))))


def test_pages_have_their_own_state(server):
    with Page(server) as first, Page(server) as second:
        first.frame(first.send(op="set", field="materials.left.ks", value=0.05))
        second.send(op="scene_toml")
        assert "ks = 0.05" not in second.reply("toml")["text"]
        first.send(op="scene_toml")
        assert "ks = 0.05" in first.reply("toml")["text"]


def test_the_server_refuses_paths_outside_the_folder_and_goes_on(server):
    with Page(server) as page:
        page.send(op="open", path="../../etc/passwd")
        assert "refused" in page.reply("error")["message"]
        page.send(op="probe", x=40, y=30)
        assert page.reply("probe")["hit"]


def test_a_geometry_edit_is_packed_again_outside_the_event_loop(server):
    with Page(server) as page:
        page.frame(0)
        header, pixels = page.frame(page.send(op="set", field="objects[0].subdivisions", value=1))
        scene = small_default()
        scene.objects[0] = dataclasses.replace(scene.objects[0], subdivisions=1)
        assert np.array_equal(pixels, encode(shadelab.render(scene)))


def test_a_page_that_leaves_mid_render_leaves_the_server_serving(server, capfd):
    with Page(server) as page:
        page.send(op="set", field="render.width", value=1200)
        page.send(op="probe", x=3, y=3)
    with Page(server) as page:
        header, pixels = page.frame(0)
        assert pixels.shape == (75, 160, 3)
    assert "Traceback" not in capfd.readouterr().err


def test_the_server_refines_the_path_traced_picture_and_an_edit_restarts_it(server):
    with Page(server) as page:
        page.frame(0)
        switched = page.send(op="set", field="render.renderer", value="pathtrace")

        def counts(after, at_least):
            """The sample counts of the frames for request ``after`` until one has ``at_least``."""
            seen = []
            page.receive(lambda kind, v: kind == "frame" and v[0]["seq"] >= after and not v[0]["preview"]
                         and seen.append(v[0]["progress"]["samples"]) is None and seen[-1] >= at_least)
            return seen

        grown = counts(switched, 8)
        assert grown[0] == 1 and grown == sorted(set(grown)), grown
        assert page.frames[-1][0]["progress"] == {"renderer": "pathtrace", "samples": 8, "of": 256, "done": False}
        edited = page.send(op="set", field="materials.left.kd", value=0.3)
        assert counts(edited, 2)[0] == 1, "an edit starts the count again"
        page.send(op="probe", x=40, y=30)
        assert page.reply("probe")["renderer"] == "pathtrace"
        page.send(op="set", field="render.renderer", value="raster")
        header, _ = page.frame(page.seq)
        assert "progress" not in header


def test_the_server_refuses_other_sites(server):
    from websockets.exceptions import InvalidStatus

    with pytest.raises(InvalidStatus), Page(server, origin="http://elsewhere.example"):
        pass


# --- responsive whatever a page asks ----------------------------------------------------------------

def frame_after(page, seq, limit):
    """Seconds until ``page`` shows a full frame of its request ``seq``; fails past ``limit``."""
    start = time.perf_counter()
    page.frame(seq)
    seconds = time.perf_counter() - start
    assert seconds < limit, f"{seconds:.2f} s for a frame"
    return seconds


def test_a_light_page_gets_its_frames_while_a_heavy_one_renders(server):
    with Page(server) as heavy, Page(server) as light:
        heavy.frame(0)
        light.frame(0)
        for field, value in (("render.width", 2048), ("render.height", 2048), ("render.shadows", True)):
            heavy.send(op="set", field=field, value=value)
        heavy.send(op="display", compare=True)                       # three renders of 4 million pixels
        for k in range(4):
            frame_after(light, light.send(op="set", field="materials.left.ks", value=0.2 + 0.1 * k), 3.0)
        heavy.send(op="set", field="render.renderer", value="pathtrace")
        heavy.send(op="set", field="render.width", value=1024)
        heavy.send(op="set", field="render.height", value=1024)
        heavy.receive(lambda kind, v: kind == "frame" and v[0]["seq"] == heavy.seq)      # the path tracer has begun
        for k in range(4):
            frame_after(light, light.send(op="set", field="materials.left.kd", value=0.2 + 0.1 * k), 5.0)
        header, _ = heavy.receive(lambda kind, v: kind == "frame" and v[0]["seq"] == heavy.seq and not v[0]["preview"])
        assert header["partial"] and not header["progress"]["done"], "the heavy page refines on"


def test_hundreds_of_png_and_probe_requests_do_not_delay_another_page(server):
    with Page(server) as flood:
        flood.frame(flood.send(op="set", field="render.width", value=640))
        for _ in range(300):
            flood.send(op="png")
            flood.send(op="probe", x=100, y=30)
        with Page(server) as other:
            frame_after(other, 0, 2.0)
        flood.receive(lambda kind, v: kind == "probe" and v["seq"] == flood.seq)
        answered = [reply for reply in flood.replies if reply["type"] == "probe"]
        # a probe may be answered while later ones are still on their way; the rest are dropped, not queued
        assert answered[-1]["seq"] == flood.seq and len(answered) < 300, len(answered)


def test_past_its_budget_a_frame_comes_smaller_first_marked_partial(server, monkeypatch):
    """The frames the session makes for an edit, in order (as it posts them: a slow page may
    be sent only the newest of a slot, the smaller one replaced before it went out)."""
    from shadelab.explore import session

    monkeypatch.setattr(session, "FRAME_BUDGET_S", 0.0)
    posted = []
    post = session.Session.post

    def recording(self, key, message):
        if isinstance(message, bytes):
            length = struct.unpack(">I", message[:4])[0]
            posted.append(json.loads(message[4:4 + length]))
        post(self, key, message)

    monkeypatch.setattr(session.Session, "post", recording)
    with Page(server) as page:
        seq = page.send(op="set", field="materials.left.ks", value=0.45)
        full = page.frame(seq)[0]
        made = [header for header in posted if header.get("seq") == seq and header.get("slot") == "main"]
        assert made[0]["partial"] and made[0]["preview"] and made[0]["width"] == 160 // 8
        assert not full["partial"] and full["width"] == 160


def test_the_command_line_warns_off_loopback_and_stops_on_ctrl_c(tmp_path):
    pytest.importorskip("uvicorn", reason="the explorer's server needs the explore extra (pip install .[explore])")
    import signal
    import subprocess
    import sys
    import urllib.error
    import urllib.request

    scene = tmp_path / "tiny.toml"
    scene.write_text(shadelab.dump_scene(small_default()))
    process = subprocess.Popen([sys.executable, "-m", "shadelab.cli", "explore", str(scene), "--host", "0.0.0.0",
                                "--no-browser"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = ""
        while "explorer:" not in line:
            line = process.stdout.readline()
            assert line, process.stderr.read()
        assert line.startswith("shadelab explorer: http://0.0.0.0:") and "/?token=" in line
        url = line.split()[2]
        with urllib.request.urlopen(url, timeout=10) as answer:
            assert answer.status == 200, "the printed address opens the page"
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(url.split("?")[0], timeout=10)
        assert refused.value.code == 403, "without the token it does not"
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == 0, err
    assert "warning: serving on 0.0.0.0" in err and "Traceback" not in err
    assert "explorer stopped" in out


def test_without_the_explore_extra_the_command_says_what_to_install(monkeypatch, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "starlette", None)
    for name in [n for n in sys.modules if n.startswith("starlette.") or n == "shadelab.explore.server"]:
        monkeypatch.delitem(sys.modules, name)
    assert main(["explore", "--no-browser"]) == 2
    assert 'explore: needs the web server packages (starlette is missing): pip install "shadelab[explore]"' \
        in capsys.readouterr().err
