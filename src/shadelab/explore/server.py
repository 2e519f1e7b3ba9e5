"""The explorer's web server: a Starlette app served by uvicorn, one WebSocket per page.

Each WebSocket carries one page's ``Session`` (``session.py``: the messages, the replies, the
frames, the render thread all pages share): the page's JSON messages arrive as text messages,
the session's replies go out as text messages and its frames as binary ones. Only this
server's own page may drive it (``access.py``: the Host, the Origin and the session's token).
A message may be MAX_MESSAGE characters long, an upload's MAX_UPLOAD_MESSAGE (``protocol.py``).
"""

import contextlib
import ipaddress
import json
import socket
import sys
import threading
import time
import webbrowser
from pathlib import Path

from starlette.applications import Starlette
from starlette.responses import FileResponse, PlainTextResponse
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from ..scene.fields import SceneError
from .access import Access
from .session import PageGone, Session
from .lessons import default_scene
from .protocol import MAX_UPLOAD_MESSAGE
from .state import ExplorerState
from .turns import Turns

STATIC = Path(__file__).parent / "static"
HEADERS = {"Content-Security-Policy": "default-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
                                      "frame-ancestors 'none'",
           "Cache-Control": "no-store", "Referrer-Policy": "no-referrer"}


async def page(websocket, state, turns):
    """Serve one page over its (accepted) WebSocket: a Session whose replies go out as text
    messages and frames as binary ones, until the page closes it."""
    async def send(message):
        try:
            if isinstance(message, bytes):
                await websocket.send_bytes(message)
            else:
                await websocket.send_text(json.dumps(message))
        except (OSError, RuntimeError, WebSocketDisconnect):
            raise PageGone from None

    session = Session(state, turns, send)
    try:
        session.start()
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                break
            await session.receive(message.get("text"), message.get("bytes"))
    except WebSocketDisconnect:
        pass
    finally:
        session.close()


def create_app(state_factory, access, on_ready=None):
    """The Starlette app behind ``access`` (an access.Access); ``state_factory()`` makes each
    new page's ExplorerState."""
    turns = Turns()

    async def index(request):
        return FileResponse(STATIC / "index.html", headers=HEADERS)

    async def connect(websocket: WebSocket):
        await websocket.accept()
        await page(websocket, state_factory(), turns)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        if on_ready is not None:
            on_ready()
        yield

    app = Starlette(routes=[Route("/", index), WebSocketRoute("/ws", connect),
                            Mount("/static", StaticFiles(directory=STATIC), name="static")], lifespan=lifespan)
    return guarded(app, access)


def guarded(app, access):
    """The ASGI ``app`` behind ``access``: a refused HTTP request gets a 403 and its reason, a
    refused WebSocket the same as its handshake's answer."""

    async def guard(scope, receive, send):
        if scope["type"] not in ("http", "websocket"):
            return await app(scope, receive, send)
        reason = access.refusal(scope)
        if reason is None:
            return await app(scope, receive, send)
        response = PlainTextResponse(reason + "\n", status_code=403, headers={"Cache-Control": "no-store"})
        if scope["type"] == "http":
            return await response(scope, receive, send)
        websocket = WebSocket(scope, receive, send)
        await websocket.receive()                       # the connect message
        if "websocket.http.response" in scope.get("extensions", {}):
            await websocket.send_denial_response(response)
        else:
            await websocket.close(code=1008, reason=reason[:120])

    return guard


def serve(scene_path=None, host="127.0.0.1", port=0, open_browser=True, out=sys.stdout):
    """Serve the explorer for the scene file at ``scene_path`` (None: the lecture's slide-14
    spheres, with the current folder as the root) until interrupted (Ctrl-C); the address it
    prints (and opens) carries the session's token."""
    import uvicorn

    template = prepared(scene_path)
    if not is_loopback(host):
        print(f"shadelab: warning: serving on {host}, not on this machine only: anyone who can reach it "
              f"and has the address printed below can use the explorer and open the scene files in "
              f"{template.root}", file=sys.stderr)
    sock = bound_socket(host, port)
    access = Access(host, sock.getsockname()[1])
    url = access.url(host)

    def ready():
        print(f"shadelab explorer: {url}  (Ctrl-C stops it)", file=out, flush=True)
        if open_browser:
            threading.Thread(target=webbrowser.open, args=(url,), daemon=True).start()

    try:
        uvicorn.Server(_config(template, access, ready)).run(sockets=[sock])
    except KeyboardInterrupt:       # uvicorn has shut down and passes the Ctrl-C on
        pass
    print("shadelab: explorer stopped", file=out, flush=True)


def prepared(scene, root=None):
    """The template every page's state copies: of a scene file (its folder the root), or of a
    Scene (default: the lecture's slide-14 spheres) with ``root`` (default: the current folder)."""
    if isinstance(scene, (str, Path)):
        template = ExplorerState.from_file(scene)
    else:
        template = ExplorerState(default_scene() if scene is None else scene, root or Path.cwd())
    template.packed_arrays()            # packed once, for every page's state to start from
    return template


class Background:
    """The explorer served from a thread of this process (for tests, benchmarks, notebooks):
    ``Background(template)`` starts it, ``.stop()`` ends it. ``.url`` is the page's address and
    ``.websocket_url`` its WebSocket's, both with the token; ``.origin`` is the Origin its page
    sends; ``.access`` the rules (access.Access)."""

    def __init__(self, template, host="127.0.0.1", port=0):
        import uvicorn

        sock = bound_socket(host, port)
        self.access = Access(host, sock.getsockname()[1])
        self.url = self.access.url(host)
        self.websocket_url = "ws" + self.access.url(host, "/ws")[len("http"):]
        self.origin = self.url.split("/?")[0]
        self.server = uvicorn.Server(_config(template, self.access))
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [sock]}, daemon=True)
        self.thread.start()
        while not self.server.started and self.thread.is_alive():
            time.sleep(0.01)

    def stop(self):
        self.server.should_exit = True
        self.thread.join(10)


def _config(template, access, on_ready=None):
    import uvicorn

    app = create_app(lambda: ExplorerState(template.initial, template.root, template.packed), access, on_ready)
    return uvicorn.Config(app, log_level="warning", ws_max_size=MAX_UPLOAD_MESSAGE, lifespan="on",
                          ws_per_message_deflate=False)     # frames are PNG or JPEG: deflate gains nothing


def bound_socket(host, port):
    family = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0][0]
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as error:
        sock.close()
        raise SceneError(f"cannot listen on {host}:{port}: {error.strerror}", "--port") from None
    sock.listen(64)
    return sock


def is_loopback(host):
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
