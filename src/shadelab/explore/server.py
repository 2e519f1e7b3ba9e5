"""The explorer's web server: a Starlette app served by uvicorn, one WebSocket per page.

The page sends JSON messages (``state.py`` lists the edits; ``probe``, ``scene_toml`` and
``png`` ask for a reply). The server answers in JSON (``scene``: the controls; ``error``;
``probe``; ``toml``; ``status``: a line to show while a long step runs) and in binary frames: a
4-byte big-endian header length, the header (JSON: seq, slot, width, height, full, preview, ms,
and for a refining picture ``progress``: the renderer, its samples or shots so far, and whether
it is done) and the PNG.

Every page (tab) has its own ExplorerState. Rendering runs outside the event loop, in one worker
thread that all pages share (the compiled kernels already use every core). Each page has one
pending slot: a render request overwrites the one before it that has not started, so only the
latest state is rendered and a drag never builds a queue. While the hand moves, frames are
rendered at half resolution, on one core, if a full one takes longer than ``PREVIEW_ABOVE_S``;
the full frame follows as soon as the control is let go.

The path tracer's and radiosity's pictures refine while nothing changes (``progressive.py``):
the render loop goes on with slices of their refinement whenever no request is pending.
"""

import asyncio
import contextlib
import ipaddress
import json
import socket
import struct
import sys
import threading
import time
import traceback
import webbrowser
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from urllib.parse import urlsplit

from starlette.applications import Starlette
from starlette.responses import FileResponse
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.websockets import WebSocket, WebSocketDisconnect

from ..scene.fields import SceneError
from ..packed import pack
from ..scene.file import dump_scene
from ..threads import set_threads
from . import progressive, views
from .probe import probe
from .state import (MAX_MESSAGE, PER_LIGHT, SPLIT_BY_LIGHT, Display, ExplorerState, controls, jsonable,
                    parse_message)

STATIC = Path(__file__).parent / "static"
PREVIEW_ABOVE_S = 1 / 60    # a full frame slower than a hand's 60 events a second: drag at half resolution
HEADERS = {"Content-Security-Policy": "default-src 'self'; img-src 'self' blob: data:; connect-src 'self'",
           "Cache-Control": "no-store"}
RENDER_POOL = ThreadPoolExecutor(max_workers=1, thread_name_prefix="shadelab-render")


class PageGone(Exception):
    """The page closed its WebSocket: its loops end."""


class Page:
    """One WebSocket: its state, its pending render request and the loop that serves it."""

    def __init__(self, websocket, state):
        self.websocket, self.state = websocket, state
        self.pending = None            # preview flag of the latest render request, None if none
        self.wake = asyncio.Event()
        self.seq = 0                   # the seq of the latest message applied to the state
        self.shown = None              # (version, preview) of the last frames sent
        self.full_seconds = 0.0        # how long the last full-resolution frames took
        self.refinement = None         # the progressive.Refinement of the picture refining now
        self.packing = False
        self.sending = asyncio.Lock()
        self.tasks = set()

    async def run(self):
        renderer = asyncio.create_task(self.render_loop())
        try:
            await self.send_scene()
            self.request(preview=False)
            while True:
                message = await self.websocket.receive()
                if message["type"] == "websocket.disconnect":
                    break
                await self.on_message(message.get("text"), message.get("bytes"))
        except (WebSocketDisconnect, PageGone):
            pass
        finally:
            renderer.cancel()
            for task in self.tasks:
                task.cancel()

    async def on_message(self, text, data):
        seq = message = None
        try:
            message = parse_message(text if data is None else data)
            seq = message.get("seq")
            op = message["op"]
            if op in ("probe", "scene_toml", "png"):
                self.spawn(self.answer(message))
                return
            rebuild = self.state.handle(message)
            if isinstance(seq, int):
                self.seq = seq
            if self.state.packed is None:
                await self.pack()
            if rebuild:
                await self.send_scene()
            self.request(preview=message.get("preview") is True)
        except SceneError as error:
            await self.send_error(error, seq, message)
        except PageGone:
            raise
        except Exception as error:          # a bug must not end the page's connection
            traceback.print_exc()
            await self.send_error(SceneError(f"internal error: {error}"), seq, None)

    async def pack(self):
        """Pack the state's scene in the worker thread (the page's next messages wait)."""
        scene = self.state.scene
        self.packing = True
        try:
            packed = await in_pool(pack, scene)
        finally:
            self.packing = False
        if self.state.scene is scene:
            self.state.packed = packed

    async def answer(self, message):
        """The replies that need a render of their own: a probe, the scene file, the PNG."""
        with contextlib.suppress(PageGone):
            await self._answer(message)

    async def _answer(self, message):
        seq, op, snap = message.get("seq"), message["op"], self.state.snapshot()
        try:
            if op == "scene_toml":
                await self.send_json({"type": "toml", "seq": seq, "text": dump_scene(snap.scene)})
            elif op == "probe":
                refinement = self.refinement_of(snap)
                result = await in_pool(lambda: probe(snap.scene, packed_of(snap), message.get("x"), message.get("y"),
                                                     message.get("shading"), refinement))
                await self.send_json({"type": "probe", "seq": seq, **result})
            else:
                refinement = self.refinement_of(snap)
                if refinement is not None:
                    frames = await in_pool(lambda: refinement.download())
                else:
                    frames = await in_pool(lambda: views.frames(snap.scene, packed_of(snap), Display(),
                                                                buffers=snap.buffers))
                await self.send_frame(frames[0]._replace(slot="download"), seq, False, 0.0, snap.scene)
        except SceneError as error:
            await self.send_error(error, seq, message)
        except PageGone:
            raise
        except Exception as error:
            traceback.print_exc()
            await self.send_error(SceneError(f"internal error: {error}"), seq, message)

    def request(self, preview):
        """Ask for frames of the current state; a newer request replaces one not yet started."""
        self.pending = preview
        self.wake.set()

    async def render_loop(self):
        with contextlib.suppress(PageGone):
            await self._render_loop()

    async def _render_loop(self):
        while True:
            if self.pending is None and (self.refinement is None or self.refinement.done):
                await self.wake.wait()
            self.wake.clear()
            if self.pending is None:
                await self.refine()
                continue
            preview, self.pending = self.pending, None
            snap, seq = self.state.snapshot(), self.seq
            if snap.packed is None and self.packing:
                continue                    # the packing message asks again when it is done
            if snap.scene.render.renderer in progressive.PROGRESSIVE:
                await self.start_refinement(snap, seq, bool(preview))
                continue
            self.refinement = None
            preview = bool(preview) and self.full_seconds > PREVIEW_ABOVE_S
            if self.shown == (snap.version, preview):
                await self.send_json({"type": "current", "seq": seq})
                continue
            start = time.perf_counter()
            try:
                frames = await in_pool(lambda: render_frames(snap, preview))
            except SceneError as error:
                await self.send_error(error, seq, None)
                continue
            except PageGone:
                raise
            except Exception as error:
                traceback.print_exc()
                await self.send_error(SceneError(f"internal error while rendering: {error}"), seq, None)
                continue
            elapsed = time.perf_counter() - start
            if not preview:
                self.full_seconds = elapsed
            for frame in frames:
                await self.send_frame(frame, seq, preview, elapsed, snap.scene)
            self.shown = (snap.version, preview)

    async def start_refinement(self, snap, seq, held):
        """Begin refining the snapshot's picture (or go on with the one refining, when the edit
        left what it depends on as it was), and do its first slice."""
        packed = snap.packed if snap.packed is not None else await in_pool(pack, snap.scene)
        before = self.refinement
        if before is not None and before.continues(snap.scene, packed, snap.display):
            before.update(snap.scene, snap.display)
        else:
            self.refinement = progressive.refinement(snap.scene, packed, snap.display, before, held)
            note = self.refinement.note()
            if note is not None:
                await self.send_json({"type": "status", "seq": seq, "text": note})
        self.refinement.seq, self.refinement.version = seq, snap.version
        self.shown = None
        await self.refine()

    async def refine(self):
        """One slice of the refinement in progress, in the render thread, and the frames it gives."""
        refinement = self.refinement

        def work():
            set_threads(None)
            return refinement.step(lambda: self.pending is not None)

        try:
            frames = await in_pool(work)
        except SceneError as error:
            self.refinement = None
            await self.send_error(error, refinement.seq, None)
            return
        except PageGone:
            raise
        except Exception as error:
            self.refinement = None
            traceback.print_exc()
            await self.send_error(SceneError(f"internal error while rendering: {error}"), refinement.seq, None)
            return
        progress = refinement.info()
        for frame in frames:
            await self.send_frame(frame, refinement.seq, refinement.preview, refinement.elapsed, refinement.scene,
                                  progress)

    def refinement_of(self, snap):
        """The page's refinement when it shows the snapshot ``snap``, else None."""
        refinement = self.refinement
        return refinement if refinement is not None and refinement.version == snap.version else None

    def spawn(self, coroutine):
        task = asyncio.create_task(coroutine)
        self.tasks.add(task)
        task.add_done_callback(self.tasks.discard)

    async def send_scene(self):
        display = self.state.display
        await self.send_json({"type": "scene", "groups": controls(self.state), "files": self.state.scene_files(),
                              "renderer": self.state.scene.render.renderer,
                              "display": {"view": display.view, "light": display.light, "compare": display.compare,
                                          "pair": list(display.pair), "gain": display.gain},
                              "lights": len(self.state.scene.lights), "per_light": list(PER_LIGHT),
                              "split_by_light": list(SPLIT_BY_LIGHT)})

    async def send_error(self, error, seq, message):
        reply = {"type": "error", "seq": seq, "message": str(error), "field": error.field}
        if isinstance(message, dict) and message.get("op") == "set":
            reply["field"] = message.get("field")
            reply["value"] = current_value(self.state, message.get("field"))
        await self.send_json(reply)

    async def send_frame(self, frame, seq, preview, seconds, scene, progress=None):
        full = [scene.render.width, scene.render.height]
        header = {"seq": seq, "slot": frame.slot, "width": frame.width, "height": frame.height,
                  "full": full, "preview": preview, "ms": round(seconds * 1000, 1)}
        if progress is not None:
            header["progress"] = progress
        header = json.dumps(header).encode()
        await self.send({"type": "websocket.send", "bytes": struct.pack(">I", len(header)) + header + frame.png})

    async def send_json(self, value):
        await self.send({"type": "websocket.send", "text": json.dumps(jsonable(value))})

    async def send(self, message):
        """Send one message; a page that has gone away ends this page's loops quietly."""
        async with self.sending:
            try:
                await self.websocket.send(message)
            except (OSError, RuntimeError, WebSocketDisconnect):
                raise PageGone from None


def current_value(state, field):
    """The value the page's control for ``field`` should show again after a refused edit."""
    for group in controls(state):
        for control in group["controls"]:
            if control["field"] == field:
                return control["value"]
    return None


async def in_pool(function, *args):
    """``function(*args)`` in the render thread."""
    return await asyncio.get_running_loop().run_in_executor(RENDER_POOL, function, *args)


def render_frames(snap, preview):
    """The frames of a snapshot, in the render thread. A preview renders on one core and leaves
    the other to the browser, which decodes and paints a frame for every move of the hand."""
    set_threads(1 if preview else None)
    return views.frames(snap.scene, packed_of(snap), snap.display, preview, snap.buffers)


def packed_of(snap):
    """A snapshot's packed arrays, packing its scene (in the render thread) if they are stale."""
    return snap.packed if snap.packed is not None else pack(snap.scene)


def create_app(state_factory, on_ready=None):
    """The Starlette app; ``state_factory()`` makes each new page's ExplorerState."""

    async def index(request):
        return FileResponse(STATIC / "index.html", headers=HEADERS)

    async def page(websocket: WebSocket):
        if not same_origin(websocket.headers):
            await websocket.close(code=1008, reason="cross-origin connections are refused")
            return
        await websocket.accept()
        await Page(websocket, state_factory()).run()

    @contextlib.asynccontextmanager
    async def lifespan(app):
        if on_ready is not None:
            on_ready()
        yield

    return Starlette(routes=[Route("/", index), WebSocketRoute("/ws", page),
                             Mount("/static", StaticFiles(directory=STATIC), name="static")], lifespan=lifespan)


def same_origin(headers):
    """True unless a browser page from another site opened the connection (its Origin header
    names another host than the one the page asked for)."""
    origin = headers.get("origin")
    return origin is None or urlsplit(origin).netloc == headers.get("host")


def serve(scene_path=None, host="127.0.0.1", port=0, open_browser=True, out=sys.stdout):
    """Serve the explorer for the scene file at ``scene_path`` (None: the lecture's slide-14
    spheres, with the current folder as the root) until interrupted (Ctrl-C)."""
    import uvicorn

    template = prepared(scene_path)
    if not is_loopback(host):
        print(f"shadelab: warning: serving on {host}, not on this machine only: anyone who can reach it "
              f"can use the explorer and open the scene files in {template.root}", file=sys.stderr)
    sock = bound_socket(host, port)
    url = address(host, sock)

    def ready():
        print(f"shadelab explorer: {url}  (Ctrl-C stops it)", file=out, flush=True)
        if open_browser:
            threading.Thread(target=webbrowser.open, args=(url,), daemon=True).start()

    try:
        uvicorn.Server(_config(template, ready)).run(sockets=[sock])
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
    return template


class Background:
    """The explorer served from a thread of this process (for tests, benchmarks, notebooks):
    ``Background(template)`` starts it, ``.url`` is its address, ``.stop()`` ends it."""

    def __init__(self, template, host="127.0.0.1", port=0):
        import uvicorn

        sock = bound_socket(host, port)
        self.url = address(host, sock)
        self.server = uvicorn.Server(_config(template))
        self.thread = threading.Thread(target=self.server.run, kwargs={"sockets": [sock]}, daemon=True)
        self.thread.start()
        while not self.server.started and self.thread.is_alive():
            time.sleep(0.01)

    def stop(self):
        self.server.should_exit = True
        self.thread.join(10)


def _config(template, on_ready=None):
    import uvicorn

    app = create_app(lambda: ExplorerState(template.initial, template.root, template.packed), on_ready)
    return uvicorn.Config(app, log_level="warning", ws_max_size=MAX_MESSAGE, lifespan="on")


def address(host, sock):
    return f"http://{host if ':' not in host else f'[{host}]'}:{sock.getsockname()[1]}/"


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
