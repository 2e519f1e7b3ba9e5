"""The explorer as a hostile site or client would try it: another site's page (DNS rebinding:
its name in Host and Origin), requests without the session's token, and messages built to
break the parser (huge numbers, deep nesting, NUL bytes, unknown keys; camera moves, lessons,
links and uploads among them), each refused with one line naming what is wrong, and nothing
reaching the log but what is asked."""

import asyncio
import base64
import json
import socket
import struct
from urllib.parse import urlsplit

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import shadelab
from shadelab.explore.profile import profile
from shadelab.explore.protocol import MESSAGES, parse_message
from shadelab.explore.state import ExplorerState
from shadelab.scene.file import dump_scene, parse_scene

from explore_scene import small_default

pytest.importorskip("starlette", reason="the explorer's server needs the explore extra (pip install .[explore])")

from shadelab.explore.access import Access  # noqa: E402
from shadelab.explore.server import create_app, prepared  # noqa: E402
from shadelab.explore.session import apply  # noqa: E402

PORT = 8765
ROOT = "127.0.0.1"


@pytest.fixture(scope="module")
def access():
    return Access(ROOT, PORT)


class Client:
    """Requests straight into the ASGI app, headers as given (Host from the URL unless given)."""

    def __init__(self, app):
        self.app = app

    def request(self, method, url, headers=None, websocket=False):
        """(status, text) of the answer; for a WebSocket that is let through, (101, "")."""
        parts = urlsplit(url)
        headers = {"host": parts.netloc, **(headers or {})}
        scope = {"type": "websocket" if websocket else "http", "asgi": {"version": "3.0"}, "http_version": "1.1",
                 "method": method, "scheme": parts.scheme, "path": parts.path, "raw_path": parts.path.encode(),
                 "root_path": "", "query_string": parts.query.encode(), "client": ("127.0.0.1", 50000),
                 "server": (ROOT, PORT), "headers": [(k.encode(), v.encode()) for k, v in headers.items()],
                 "extensions": {"websocket.http.response": {}} if websocket else {}}
        first = {"type": "websocket.connect"} if websocket else {"type": "http.request", "body": b""}
        answer = {"status": None, "body": b""}

        async def run():
            incoming = asyncio.Queue()
            incoming.put_nowait(first)

            async def send(message):
                kind = message["type"].removeprefix("websocket.")
                if kind == "accept":
                    answer["status"] = 101
                    raise ConnectionAbortedError      # let through: nothing more is needed here
                if kind == "http.response.start":
                    answer["status"] = message["status"]
                elif kind == "http.response.body":
                    answer["body"] += message.get("body", b"")
                elif kind == "close":
                    answer["status"] = 403

            try:
                await self.app(scope, incoming.get, send)
            except ConnectionAbortedError:
                pass

        asyncio.run(run())
        return answer["status"], answer["body"].decode()

    def get(self, url, headers=None):
        return self.request("GET", url, headers)

    def post(self, url, headers=None):
        return self.request("POST", url, headers)


@pytest.fixture(scope="module")
def client(access, tmp_path_factory):
    template = prepared(small_default(40, 20), root=tmp_path_factory.mktemp("root"))
    return Client(create_app(lambda: ExplorerState(template.initial, template.root, template.packed), access))


def page_url(access, host=f"{ROOT}:{PORT}", path="/", token=None):
    return f"http://{host}{path}?token={access.token if token is None else token}"


def socket_url(access, host=f"{ROOT}:{PORT}", token=None):
    return page_url(access, host, "/ws", token).replace("http://", "ws://")


def refused(client, url, headers):
    """The status and text of the answer to a WebSocket handshake that is refused."""
    return client.request("GET", url, headers, websocket=True)


# --- Host, Origin and the token ----------------------------------------------------------------

@pytest.mark.parametrize("host", [f"127.0.0.1:{PORT}", f"localhost:{PORT}", f"[::1]:{PORT}", f"LOCALHOST:{PORT}"])
def test_the_page_opens_at_each_name_of_this_machine_with_the_token(client, access, host):
    status, text = client.get(page_url(access, path="/"), headers={"host": host})
    assert status == 200 and "shadelab explorer" in text


@pytest.mark.parametrize("host", [f"evil.example:{PORT}", "evil.example", f"127.0.0.1:{PORT + 1}", "127.0.0.1",
                                  f"127.0.0.1.evil.example:{PORT}", f"localhost.:{PORT}", f"user@127.0.0.1:{PORT}",
                                  f"10.0.0.1:{PORT}", ""])
@pytest.mark.parametrize("path", ["/", "/static/app.js", "/ws", "/nowhere"])
def test_a_foreign_host_is_refused_whatever_the_request(client, access, host, path):
    status, text = client.request("GET", page_url(access, path=path), {"host": host}, websocket=path == "/ws")
    assert status == 403
    assert text.startswith("refused: the Host header names") and text.count("\n") == 1


@pytest.mark.parametrize("token, words", [("", "no token"), ("guess", "a wrong token"),
                                          ("x" * 32, "a wrong token")])
def test_without_the_token_the_page_is_refused(client, access, token, words):
    status, text = client.get(page_url(access, token=token))
    assert status == 403 and f"refused: {words}" in text
    assert access.token not in text
    assert client.get(f"http://{ROOT}:{PORT}/")[0] == 403, "no query at all"


def test_the_page_s_code_and_styles_need_no_token(client):
    for name in ("app.js", "style.css"):
        assert client.get(f"http://{ROOT}:{PORT}/static/{name}")[0] == 200


@pytest.mark.parametrize("origin", [None, "http://evil.example:8765", f"http://{ROOT}:{PORT + 1}", "null",
                                    f"https://{ROOT}:{PORT}"])
def test_a_state_changing_request_needs_this_server_s_origin(client, access, origin):
    headers = {} if origin is None else {"origin": origin}
    status, text = client.post(page_url(access), headers=headers)
    assert status == 403 and "refused:" in text and "POST request" in text
    status, _ = client.post(page_url(access), headers={"origin": f"http://{ROOT}:{PORT}"})
    assert status == 405, "let through, and then not allowed: the explorer takes no POST"


def test_the_server_s_own_page_gets_its_websocket(client, access):
    assert refused(client, socket_url(access), {"origin": f"http://{ROOT}:{PORT}"}) == (101, "")


def test_dns_rebinding_is_refused(client, access):
    """Another site's page under its own name, resolved to 127.0.0.1: Host and Origin agree,
    and name that site."""
    host = f"evil.example:{PORT}"
    status, text = refused(client, socket_url(access, host), {"host": host, "origin": f"http://{host}"})
    assert status == 403 and "names 'evil.example:8765', not this server" in text and "DNS rebinding" in text


@pytest.mark.parametrize("origin, words", [
    (None, "a WebSocket needs an Origin header"),
    ("http://evil.example:8765", "from the page of 'http://evil.example:8765'"),
    (f"http://localhost:{PORT}", "from the page of"),            # another name than the Host's
    (f"http://{ROOT}:{PORT + 1}", "from the page of"),
    ("null", "from the page of 'null'"),
    (f"file://{ROOT}:{PORT}", "from the page of"),
])
def test_a_websocket_needs_the_origin_of_this_server(client, access, origin, words):
    headers = {} if origin is None else {"origin": origin}
    status, text = refused(client, socket_url(access), headers)
    assert status == 403 and words in text


@pytest.mark.parametrize("token", ["", "guess"])
def test_a_websocket_needs_the_token(client, access, token):
    status, text = refused(client, socket_url(access, token=token), {"origin": f"http://{ROOT}:{PORT}"})
    assert status == 403 and "token" in text


def test_listening_on_every_address_accepts_an_ip_address_and_no_other_name():
    access = Access("0.0.0.0", PORT)
    assert access.named(f"192.168.1.20:{PORT}") == ("192.168.1.20", PORT)
    assert access.named(f"[fe80::1]:{PORT}") == ("fe80::1", PORT)
    assert access.named(f"0.0.0.0:{PORT}") is not None and access.named(f"localhost:{PORT}") is not None
    assert access.named(f"evil.example:{PORT}") is None and access.named("192.168.1.20:80") is None
    named = Access("studio.lan", PORT)
    assert named.named(f"studio.lan:{PORT}") and not named.named(f"192.168.1.20:{PORT}")
    assert access.url("0.0.0.0").startswith(f"http://0.0.0.0:{PORT}/?token=")


def test_over_the_wire_a_rebinding_page_and_a_request_without_the_token_get_403(tmp_path):
    """The same as uvicorn serves it, over raw sockets."""
    pytest.importorskip("uvicorn")
    from shadelab.explore.server import Background

    running = Background(prepared(small_default(40, 20), root=tmp_path))
    port = running.access.port

    def answer(request):
        with socket.create_connection((ROOT, port), timeout=10) as sock:
            sock.sendall(request.encode())
            data = b""
            while b"\r\n\r\n" not in data or len(data) < 200:
                chunk = sock.recv(65536)
                if not chunk:
                    break
                data += chunk
        return data.decode("latin-1")

    try:
        token = running.access.token
        upgrade = ("Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                   "Sec-WebSocket-Version: 13\r\n")
        rebinding = answer(f"GET /ws?token={token} HTTP/1.1\r\nHost: evil.example:{port}\r\n"
                           f"Origin: http://evil.example:{port}\r\n{upgrade}\r\n")
        assert rebinding.startswith("HTTP/1.1 403") and "not this server" in rebinding
        listing = answer(f"GET /?token={token} HTTP/1.1\r\nHost: evil.example:{port}\r\nConnection: close\r\n\r\n")
        assert listing.startswith("HTTP/1.1 403")
        tokenless = answer(f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}\r\n"
                           f"{upgrade}\r\n")
        assert tokenless.startswith("HTTP/1.1 403") and "no token" in tokenless
        opened = answer(f"GET /?token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n")
        assert opened.startswith("HTTP/1.1 200")
    finally:
        running.stop()


# --- hostile messages ----------------------------------------------------------------------------

HOSTILE = [
    ('{"op": "set", "field": "materials.left.ks", "value": 1' + "0" * 400 + "}", "materials.left.ks",
     "a whole number of 401 digits is too large"),
    ('{"op": "set", "field": "render.width", "value": 1' + "0" * 5000 + "}", "render.width", "5001 digits"),
    ('{"op": "set", "field": "lights[0].position", "value": [1e400, 0, 0]}', "lights[0].position",
     "too large a number"),
    ('{"op": "set", "field": "materials.left.ks", "value": NaN}', "materials.left.ks", "expected a finite number"),
    ('{"op": "set", "field": "materials.left.ks", "value": -Infinity}', "materials.left.ks", "finite"),
    ('{"op": "display", "light": ' + "9" * 400 + "}", "light", "too large"),
    ('{"op": "probe", "x": 3, "y": 4, "shading": "raytrace"}', "shading", 'expected one of flat | gouraud | phong'),
    ('{"op": "probe", "x": 3, "y": 4, "shading": 5}', "shading", "got 5"),
    ('{"op": "set", "field": "materials.left.ks", "value": ' + "[" * 5000 + "]" * 5000 + "}", "message",
     "nested too deeply"),
    ('{"op": "set", "field": "materials.left.ks", "value": ' + "[" * 50 + "]" * 50 + "}", "materials.left.ks",
     "nested too deeply"),
    ('{"op": "open", "path": "scene\\u0000.toml"}', "path", 'refused: "scene\\u0000.toml" holds a character'),
    ('{"op": "open", "path": "../x\\n.toml"}', "path", "not printable"),
    ('{"op": "set", "field": "materials.left.ks\\n", "value": 0.5}', '"materials.left.ks\\n"', "unknown field"),
    ('{"op": "set", "field": "render.width\\n", "value": 64}', '"render.width\\n"', "unknown field"),
    ('{"op": "set", "field": "materials.left.ks", "value": 0.5, "evil": 1}', "evil", "unknown key"),
    ('{"op": "display", "view": "diffuse", "colour": 1}', "colour", "unknown key"),
    ('{"op": "reset", "path": "x"}', "path", "unknown key (expected one of op, seq)"),
    ('{"op": "set", "field": "materials.left.ks", "value": 0.5, "seq": 1e400}', "seq", "too large"),
    ('{"op": "set", "field": "materials.left.ks", "value": 0.5, "seq": "1"}', "seq", "expected a whole number"),
    ('{"op": "set", "field": "materials.left.ks", "value": 0.5, "preview": 1}', "preview", "true or false"),
    ('{"op": "explode\\u001b[31m"}', "op", 'unknown operation "explode\\u001B[31m"'),
    ('{"op": "remove_light", "index": 1' + "0" * 30 + "}", "index", "too large"),
]


@pytest.mark.parametrize("text, field, words", HOSTILE)
def test_a_hostile_message_is_refused_on_one_line_naming_its_field(tmp_path, text, field, words):
    state = ExplorerState(small_default(40, 20), tmp_path)
    before = state.scene
    with pytest.raises(shadelab.SceneError) as error:
        message = parse_message(text)
        if message["op"] not in ("probe", "scene_toml", "png"):
            state.handle(message)
    assert error.value.field == field and words in str(error.value), str(error.value)
    assert "\n" not in str(error.value) and "\x1b" not in str(error.value)
    assert state.scene is before


def test_the_server_answers_hostile_messages_with_their_field_and_logs_nothing(tmp_path, capfd):
    pytest.importorskip("uvicorn")
    from websockets.sync.client import connect

    from shadelab.explore.server import Background

    running = Background(prepared(small_default(40, 20), root=tmp_path))
    try:
        with connect(running.websocket_url, origin=running.origin, max_size=None) as websocket:
            for text, field, words in HOSTILE:
                websocket.send(text)
                while True:
                    reply = websocket.recv(timeout=30)
                    if isinstance(reply, str) and json.loads(reply)["type"] == "error":
                        break
                reply = json.loads(reply)
                assert reply["field"] == field and words in reply["message"] and "internal" not in reply["message"]
            websocket.send(json.dumps({"op": "set", "field": "materials.left.ks", "value": 0.25, "seq": 7}))
            while True:
                reply = websocket.recv(timeout=30)
                if isinstance(reply, bytes):
                    header = json.loads(reply[4:4 + struct.unpack(">I", reply[:4])[0]])
                    if header["seq"] == 7 and not header["preview"]:
                        break
    finally:
        running.stop()
    logged = capfd.readouterr()
    assert "Traceback" not in logged.err and "Traceback" not in logged.out


# --- a fuzz of the message parser -----------------------------------------------------------------

FIELDS = ["materials.left.ks", "materials.center.color", "lights[0].position", "lights[0].type",
          "lights[0].intensity", "lights[0].attenuation", "lights[1].intensity", "ambient.intensity",
          "render.shading", "render.width", "render.renderer", "render.samples", "render.gamma",
          "radiosity.patch_size", "camera.fov", "camera.position", "objects[0].subdivisions", "objects[2].center",
          "objects[0].material", "materials.left.ks\n", "materials..ks", "lights[-1].position", "render"]
KEYS = sorted({key for keys in MESSAGES.values() for key in keys} | {"op", "seq", "bogus", "field\n", ""})
control_text = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12)
leaves = st.one_of(st.none(), st.booleans(), st.integers(-2 ** 70, 2 ** 70),
                   st.floats(allow_nan=False, allow_infinity=False), st.sampled_from([0, 0.5, 1, 2, 64, 2048, -1]),
                   control_text, st.sampled_from(["phong", "flat", "spot", "raytrace", "pathtrace", "image", "all",
                                                  "left", "../x.toml", "a\x00b", "scene.toml"]))
values = st.recursive(leaves, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(control_text, inner,
                                                                                           max_size=3), max_leaves=8)
SPECIAL = ["1" + "0" * 400, "1e400", "-1e400", "NaN", "Infinity", "[" * 40 + "]" * 40, "1" + "0" * 5000]


GOOD = {"field": st.sampled_from(FIELDS), "value": st.sampled_from([0.3, 1, [0.2, 0.4, 0.6], [1, 0.1, 0], "gouraud",
                                                                     "spot", "raytrace", "srgb", 32, None, "left"]),
        "preview": st.booleans(), "view": st.sampled_from(["image", "diffuse", "n_dot_l", "glossy"]),
        "light": st.sampled_from([0, 1, "all"]), "compare": st.booleans(), "gain": st.sampled_from([1, 4, 3]),
        "pair": st.sampled_from([["flat", "phong"], ["phong"]]), "index": st.sampled_from([0, 1, -1]),
        "path": st.sampled_from(["scene.toml", "../scene.toml", "/etc/hostname", "missing.toml", "."]),
        "x": st.integers(-2, 50), "y": st.integers(-2, 50), "shading": st.sampled_from([None, "flat", "smooth"]),
        "from": st.sampled_from([[0, 0], [39, 19], [40, 0], [-1, 2], [1.5, 2]]),
        "to": st.sampled_from([[10, 5], [39, 0], [0, 20], [3]]),
        "viewport": st.sampled_from([[640, 480], [0, 10], [4096, 10], "640x480"]),
        "orbit": st.sampled_from([[10, 5], [-720, 0], [0, 89.5], [1]]), "pan": st.sampled_from([[0.1, -0.2], [1e6, 0]]),
        "zoom": st.sampled_from([2, 0.5, 0, 1e9, -1]), "reset": st.sampled_from([True, False]),
        "name": st.sampled_from(["slide14_specular", "section95_shading", "terms", "nothing"]),
        "panel": st.sampled_from([0, 2, 99, -1]),
        "query": st.sampled_from(["lesson=slide14_specular&materials.right.n=200&view=specular", "scene=scene.toml",
                                  "scene=../x.toml", "lights=3&lights[2].type=spot", "materials.left.ks=7",
                                  "camera.position=[0,0,1e999]", "a=1&a=2", "&" * 300, "view=image&" * 40]),
        "files": st.sampled_from([[], [{"name": "scene.toml", "data": "W3JlbmRlcl0K"}], [{"name": "../x", "data": ""}]])}


OPS = ["set"] * 6 + ["display"] * 2 + list(MESSAGES)       # the edits most often


@st.composite
def messages(draw):
    """Message text: mostly a known operation with its keys, each a likely value or any JSON,
    and now and then a key dropped or added, or one of the parser's extremes spliced in as
    raw JSON."""
    op = draw(control_text) if draw(st.integers(0, 9)) == 0 else draw(st.sampled_from(OPS))
    message = {"op": op}
    for key in MESSAGES.get(op, ()):
        choice = draw(st.integers(0, 5))
        if choice:
            message[key] = draw(values) if choice == 1 else draw(GOOD[key])
    if draw(st.integers(0, 4)) == 0:
        message[draw(st.sampled_from(KEYS))] = draw(values)
    if draw(st.integers(0, 4)) == 0:
        message["seq"] = draw(st.integers(-5, 2 ** 60))
    text = json.dumps(message)
    spliced = [k for k in message if k != "op" and message[k] is not None]
    if spliced and draw(st.integers(0, 3)) == 0:
        key = draw(st.sampled_from(spliced))
        text = text.replace(json.dumps(message[key]), draw(st.sampled_from(SPECIAL)), 1)
    return text


@settings(derandomize=True, max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                                     HealthCheck.data_too_large])
@given(text=messages())
def test_fuzz_a_message_is_refused_naming_its_field_or_leaves_a_valid_state(tmp_path_factory, text):
    root = tmp_path_factory.getbasetemp()
    (root / "scene.toml").write_text("[render]\nwidth = 24\nheight = 12\n")
    state = ExplorerState(small_default(40, 20), root)
    try:
        message = parse_message(text)
        if message["op"] not in ("probe", "profile", "scene_toml", "png", "upload", "lessons", "hello"):
            apply(state, message)
        if message["op"] == "profile":          # what the render thread does with it
            profile(state.scene, state.packed_arrays(), message.get("from"), message.get("to"))
    except shadelab.SceneError as error:
        assert error.field and "\n" not in str(error) and str(error).isprintable(), str(error)
        return
    parse_scene(dump_scene(state.scene))            # what the page holds is a valid scene
    json.dumps(state.snapshot().display.__dict__)


names = st.one_of(st.sampled_from(["scene.toml", "../scene.toml", "m.mtl", "a/b/m.obj", "C:\\x\\m.OBJ", "m.obj",
                                   "/etc/passwd", ".x.toml", "x" * 200 + ".toml", "con.ply", ""]), control_text)
datas = st.one_of(st.sampled_from(["", "W3JlbmRlcl0K", "%%", "W3JlbmRlcl0Kd2lkdGggPSA0MDk2Cg==", "AAAA",
                                   base64.b64encode(b"[render").decode(), base64.b64encode(b"\xff\xfe").decode(),
                                   base64.b64encode(b'[[objects]]\ntype = "mesh"\npath = "m.obj"\n').decode(),
                                   base64.b64encode(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").decode()]),
                  st.binary(max_size=64).map(lambda b: base64.b64encode(b).decode()))
item = st.fixed_dictionaries({"name": names, "data": datas})
items = st.one_of(item, values)


@settings(derandomize=True, max_examples=300, deadline=None)
@given(files=st.one_of(values, st.lists(items, max_size=5), st.lists(item, min_size=1, max_size=4)))
def test_fuzz_an_upload_is_refused_naming_its_file_or_opens_within_its_folder(files):
    from shadelab.explore.upload import Uploads

    uploads = Uploads()
    try:
        scene = uploads.scene(uploads.check(files))
    except shadelab.SceneError as error:
        assert (error.field or error.source) and "\n" not in str(error) and str(error).isprintable(), str(error)
        assert "shadelab-upload" not in str(error), "the server's own folder is not shown"
    else:
        parse_scene(dump_scene(scene))
        written = [p for p in uploads.folder.rglob("*") if p.is_file()]
        assert all(p.parent.parent == uploads.folder for p in written), "only in the upload's own folder"
    finally:
        uploads.close()
