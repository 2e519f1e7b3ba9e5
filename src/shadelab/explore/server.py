"""The explorer's web server: a Starlette app served by uvicorn, one WebSocket per page.

The page sends JSON messages (``state.py`` lists them; ``probe``, ``scene_toml`` and ``png`` ask
for a reply). The server answers in JSON (``scene``: the controls; ``error``; ``probe``;
``toml``; ``status``: a line to show while a long step runs; ``current``: what is shown is
already of the latest state) and in binary frames: a 4-byte big-endian header length, the
header (JSON: seq, slot, width, height, full, preview, partial, ms, and for a refining picture
``progress``: the renderer, its samples or shots so far, and whether it is done) and the PNG.

Only this server's own page may drive it (``access.py``: the Host, the Origin and the session's
token). Every page (tab) has its own ExplorerState, and its work goes to the one render thread
all pages share (``turns.py``), which keeps only each page's latest request of each kind (its
frames, a probe, a PNG), drops a superseded render between tiles, and serves the pages in turn,
slice by slice. While the hand moves, frames are rendered at half resolution, on one core, if a
full one takes longer than ``PREVIEW_ABOVE_S``; the full frame follows as soon as the control
is let go. A frame has a time budget, ``FRAME_BUDGET_S``: where the full frame is expected to
take longer (or its time is not known yet), a smaller one (1/2, 1/4 or 1/8 of each side, the
largest expected within the budget) comes first, marked ``partial``, then the full one. The
path tracer's and radiosity's pictures refine while nothing changes (``progressive.py``), each
frame ``partial`` until the picture is done.

What the thread gives a page waits in the page's outbox, where a newer frame of a slot (or a
newer reply of a kind) replaces one not yet sent, so a page that reads slowly never builds a
queue; while its outbox is full, its messages wait.
"""

import asyncio
import collections
import contextlib
import ipaddress
import itertools
import json
import socket
import struct
import sys
import threading
import time
import traceback
import webbrowser
from pathlib import Path

from starlette.applications import Starlette
from starlette.responses import FileResponse
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from ..scene.fields import SceneError
from ..packed import pack
from ..scene.file import dump_scene
from . import progressive, views
from .access import Access, guarded
from .probe import probe
from .state import (MAX_MESSAGE, PER_LIGHT, SPLIT_BY_LIGHT, Display, ExplorerState, controls, jsonable,
                    parse_message)
from .turns import Turns

STATIC = Path(__file__).parent / "static"
PREVIEW_ABOVE_S = 1 / 60    # a full frame slower than a hand's 60 events a second: drag at half resolution
FRAME_BUDGET_S = 0.25       # a page waits this long for a frame, at most, before a smaller one comes first
FIRST_SCALES = (2, 4, 8)    # the divisors of the size of that smaller frame
OUTBOX = 64                 # messages a page's outbox holds before the page's messages wait
HEADERS = {"Content-Security-Policy": "default-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
                                      "frame-ancestors 'none'",
           "Cache-Control": "no-store", "Referrer-Policy": "no-referrer"}


class PageGone(Exception):
    """The page closed its WebSocket: its sender ends."""


class Page:
    """One WebSocket: its state, its outbox, and the work it gives the render thread
    (``turns``). The attributes that say what the page shows (``shown``, ``refinement``,
    ``seconds_per_pixel``) are read and written in the render thread only."""

    def __init__(self, websocket, state, turns):
        self.websocket, self.state, self.turns = websocket, state, turns
        self.seq = 0                   # the seq of the latest message applied to the state
        self.shown = None              # (version, preview) of the last frames made
        self.full_seconds = 0.0        # how long the last full-resolution frames took
        self.seconds_per_pixel = {}    # of the last full-resolution frames, by renderer
        self.refinement = None         # the progressive.Refinement of the picture refining now
        self.outbox = collections.OrderedDict()
        self.mail, self.drained = asyncio.Event(), asyncio.Event()
        self.keys = itertools.count()

    async def run(self):
        sender = asyncio.create_task(self.send_loop())
        try:
            self.post_scene()
            self.request(preview=False)
            while True:
                message = await self.websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                await self.on_message(message.get("text"), message.get("bytes"))
                while len(self.outbox) >= OUTBOX and not sender.done():
                    self.drained.clear()
                    await self.drained.wait()
        except WebSocketDisconnect:
            pass
        finally:
            self.turns.forget(self)
            sender.cancel()

    async def on_message(self, text, data):
        seq = message = None
        try:
            message = parse_message(text if data is None else data)
            seq, op = message.get("seq"), message["op"]
            if op == "scene_toml":
                self.post_json({"type": "toml", "seq": seq, "text": dump_scene(self.state.scene)}, "toml")
                return
            if op in ("probe", "png"):
                self.ask(message)
                return
            rebuild = self.state.handle(message)
            if seq is not None:
                self.seq = seq
            if self.state.packed is None:
                await self.pack()
            if rebuild:
                self.post_scene()
            self.request(preview=message.get("preview") is True)
        except SceneError as error:
            self.post_error(error, seq, message)
        except Exception as error:          # a bug must not end the page's connection
            traceback.print_exc()
            self.post_error(SceneError(f"internal error: {error}"), seq, None)

    async def pack(self):
        """Pack the state's scene in the render thread (the page's next messages wait)."""
        scene = self.state.scene
        packed = await self.turns.submit(self, "pack", lambda work: pack(scene)).future
        if self.state.scene is scene:
            self.state.packed = packed

    def request(self, preview):
        """Ask for frames of the current state; they replace the page's render in progress."""
        snap, seq = self.state.snapshot(), self.seq
        refining = snap.scene.render.renderer in progressive.PROGRESSIVE
        moving = preview and not refining and self.full_seconds > PREVIEW_ABOVE_S
        work = self.turns.submit(self, "frames", lambda work: self.render_steps(snap, seq, preview, moving, work),
                                 shown=self.post_all, threads=1 if moving else None)
        work.future.add_done_callback(lambda future: self.settle(future, seq))

    def ask(self, message):
        """A probe or the PNG, of the current state, in the render thread; it replaces the
        page's request of that kind not yet answered."""
        snap, op, seq = self.state.snapshot(), message["op"], message.get("seq")
        answer = self.probed if op == "probe" else self.download
        work = self.turns.submit(self, op, lambda work: answer(snap, message))
        work.future.add_done_callback(lambda future: self.settle(future, seq, message))

    # --- in the render thread -----------------------------------------------------------------

    def render_steps(self, snap, seq, held, moving, work):
        """The frames of ``snap`` for the page's message ``seq``, slice by slice: lists of
        messages for the outbox. ``held``: the control is still moving; ``moving``: show it
        at half resolution."""
        scene = snap.scene
        if scene.render.renderer in progressive.PROGRESSIVE:
            yield from self.refine_steps(snap, seq, held, work)
            return
        self.refinement = None
        if self.shown == (snap.version, moving):
            yield [(None, json_message({"type": "current", "seq": seq}))]
            return
        packed = packed_of(snap)
        scales = (2,) if moving else (*self.first_scale(scene), 1)
        for scale in scales:
            start = time.perf_counter()
            frames = yield from views.frame_steps(scene, packed, snap.display, scale, snap.buffers)
            elapsed = time.perf_counter() - start
            if scale == 1:
                self.full_seconds = elapsed
                self.seconds_per_pixel[scene.render.renderer] = elapsed / (scene.render.width * scene.render.height)
            yield [(("frame", frame.slot), frame_message(frame, seq, scale > 1, elapsed, scene, partial=scale != 1 and
                                                          not moving)) for frame in frames]
        self.shown = (snap.version, moving)

    def first_scale(self, scene):
        """() if the full frame of ``scene`` is expected within FRAME_BUDGET_S, else (s,): the
        smallest of FIRST_SCALES whose frame is expected within it (the largest when none is,
        or when no frame of this renderer was timed yet)."""
        per_pixel = self.seconds_per_pixel.get(scene.render.renderer)
        pixels = scene.render.width * scene.render.height
        if per_pixel is not None and per_pixel * pixels <= FRAME_BUDGET_S:
            return ()
        fits = [s for s in FIRST_SCALES if per_pixel is not None and per_pixel * pixels / (s * s) <= FRAME_BUDGET_S]
        return (fits[0] if fits else FIRST_SCALES[-1],)

    def refine_steps(self, snap, seq, held, work):
        """Refine the snapshot's picture (or go on with the one refining, when the edit left
        what it depends on as it was), slice by slice until it is done or superseded."""
        packed = packed_of(snap)
        before = self.refinement
        try:
            if before is not None and before.continues(snap.scene, packed, snap.display):
                before.update(snap.scene, snap.display)
            else:
                self.refinement = progressive.refinement(snap.scene, packed, snap.display, before, held)
                note = self.refinement.note()
                if note is not None:
                    yield [("status", json_message({"type": "status", "seq": seq, "text": note}))]
            refinement = self.refinement
            refinement.seq, refinement.version = seq, snap.version
            self.shown = None
            while not refinement.done:
                frames = refinement.step(lambda: work.superseded)
                progress = refinement.info()
                yield [(("frame", frame.slot), frame_message(frame, seq, refinement.preview, refinement.elapsed,
                                                            refinement.scene, progress, not refinement.done))
                       for frame in frames] or None
        except Exception:
            self.refinement = None
            raise

    def probed(self, snap, message):
        """The reply to a probe of ``snap``."""
        result = probe(snap.scene, packed_of(snap), message.get("x"), message.get("y"), message.get("shading"),
                       self.refinement_of(snap))
        return [("probe", json_message({"type": "probe", "seq": message.get("seq"), **result}))]

    def download(self, snap, message):
        """The frame of the PNG to download: the image of ``snap`` whatever the view."""
        refinement = self.refinement_of(snap)
        if refinement is not None:
            frames = refinement.download()
        else:
            frames = views.frames(snap.scene, packed_of(snap), Display(), buffers=snap.buffers)
        frame = frames[0]._replace(slot="download")
        return [(("frame", "download"), frame_message(frame, message.get("seq"), False, 0.0, snap.scene))]

    def refinement_of(self, snap):
        """The page's refinement when it shows the snapshot ``snap``, else None."""
        refinement = self.refinement
        return refinement if refinement is not None and refinement.version == snap.version else None

    # --- in the event loop: the outbox ---------------------------------------------------------

    def settle(self, future, seq, message=None):
        """Post what the work of ``future`` returned, or its error (a bug's with its traceback
        on the log)."""
        if future.cancelled():
            return
        error = future.exception()
        if error is None:
            self.post_all(future.result())
        elif isinstance(error, SceneError):
            self.post_error(error, seq, message)
        else:
            traceback.print_exception(error)
            self.post_error(SceneError(f"internal error: {error}"), seq, None)

    def post_all(self, messages):
        for key, message in messages or ():
            self.post(key, message)

    def post(self, key, message):
        """Put ``message`` in the outbox; it replaces the one of the same ``key`` not yet sent
        (None: a key of its own)."""
        key = ("once", next(self.keys)) if key is None else key
        self.outbox[key] = message
        self.outbox.move_to_end(key)
        self.mail.set()

    def post_json(self, value, key=None):
        self.post(key, json_message(value))

    def post_scene(self):
        display = self.state.display
        self.post_json({"type": "scene", "groups": controls(self.state), "files": self.state.scene_files(),
                        "renderer": self.state.scene.render.renderer,
                        "display": {"view": display.view, "light": display.light, "compare": display.compare,
                                    "pair": list(display.pair), "gain": display.gain},
                        "lights": len(self.state.scene.lights), "per_light": list(PER_LIGHT),
                        "split_by_light": list(SPLIT_BY_LIGHT)}, "scene")

    def post_error(self, error, seq, message):
        reply = {"type": "error", "seq": seq, "message": str(error), "field": error.field}
        if isinstance(message, dict) and message.get("op") == "set":       # the page puts its control back
            value = current_value(self.state, message.get("field"))
            if value is not None:
                reply["field"], reply["value"] = message["field"], value
        self.post_json(reply)

    async def send_loop(self):
        """Send what the outbox holds, oldest first; a page that has gone away ends it quietly."""
        try:
            while True:
                await self.mail.wait()
                self.mail.clear()
                while self.outbox:
                    _, message = self.outbox.popitem(last=False)
                    await self.send(message)
                self.drained.set()
        except PageGone:
            self.drained.set()          # the page's messages wait no longer

    async def send(self, message):
        try:
            await self.websocket.send(message)
        except (OSError, RuntimeError, WebSocketDisconnect):
            raise PageGone from None


def frame_message(frame, seq, preview, seconds, scene, progress=None, partial=False):
    """The binary WebSocket message of a Frame: the header's length, the header, the PNG."""
    full = [scene.render.width, scene.render.height]
    header = {"seq": seq, "slot": frame.slot, "width": frame.width, "height": frame.height, "full": full,
              "preview": preview, "partial": partial, "ms": round(seconds * 1000, 1)}
    if progress is not None:
        header["progress"] = progress
    header = json.dumps(header).encode()
    return {"type": "websocket.send", "bytes": struct.pack(">I", len(header)) + header + frame.png}


def json_message(value):
    return {"type": "websocket.send", "text": json.dumps(jsonable(value))}


def current_value(state, field):
    """The value the page's control for ``field`` should show again after a refused edit."""
    for group in controls(state):
        for control in group["controls"]:
            if control["field"] == field:
                return control["value"]
    return None


def packed_of(snap):
    """A snapshot's packed arrays, packing its scene (in the render thread) if they are stale."""
    return snap.packed if snap.packed is not None else pack(snap.scene)


def create_app(state_factory, access, on_ready=None):
    """The Starlette app behind ``access`` (an access.Access); ``state_factory()`` makes each
    new page's ExplorerState."""
    turns = Turns()

    async def index(request):
        return FileResponse(STATIC / "index.html", headers=HEADERS)

    async def page(websocket: WebSocket):
        await websocket.accept()
        await Page(websocket, state_factory(), turns).run()

    @contextlib.asynccontextmanager
    async def lifespan(app):
        if on_ready is not None:
            on_ready()
        yield

    app = Starlette(routes=[Route("/", index), WebSocketRoute("/ws", page),
                            Mount("/static", StaticFiles(directory=STATIC), name="static")], lifespan=lifespan)
    return guarded(app, access)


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
    from .state import default_scene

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
    return uvicorn.Config(app, log_level="warning", ws_max_size=MAX_MESSAGE, lifespan="on")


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
