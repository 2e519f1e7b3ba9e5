"""One page of the explorer, whatever carries its messages: its state, its outbox, and the work
it gives the render thread.

The browser page's WebSocket (``server.py``) and the notebook's widget (``notebook.py``) each
make a ``Session`` with a ``send`` coroutine of their own, hand it every message the page sends
(``receive``), and close it when the page goes. The session answers in JSON replies (dicts:
``scene``: the controls; ``error``; ``probe``; ``profile``; ``toml``; ``lessons``; ``status``: a
line to show while a long step runs; ``current``: what is shown is already of the latest state) and in
frames (bytes: a 4-byte big-endian header length, the header (JSON: seq, slot, width, height,
full, preview, partial, ms, format: "png" or "jpeg", ``antialias``: the samples per pixel of
an antialiased frame, and for a refining picture ``progress``: the renderer, its samples or
shots so far, and whether it is done), then the image), the same for both carriers. Frames are
of the scene at the size the page shows it (``views.shown_scene``: its ``viewport``); the PNG
to download has the scene's own size.

Every session has its own ExplorerState, and its work goes to the one render thread all
sessions of a process share (``turns.py``), which keeps only each session's latest request of
each kind (its frames, a probe, a PNG), drops a superseded render between tiles, and serves the
sessions in turn, slice by slice. While the hand moves, frames are rendered one after the other
(each request of the moving hand waits for the frame in progress: ``steady``), as JPEGs, at
half resolution on one core if a full one takes longer than ``PREVIEW_ABOVE_S``; the full
frame, a PNG, follows as soon as the control is let go, and when nothing has changed for IDLE_S
after it, its antialiased frames (``views.antialiased_steps``). A frame has a time budget,
``FRAME_BUDGET_S``: where the full frame is expected to take longer (or its time is not known
yet), a smaller one (1/2, 1/4 or 1/8 of each side, the largest expected within the budget)
comes first, marked ``partial``, then the full one. The path tracer's and radiosity's pictures
refine while nothing changes (``progressive.py``), each frame ``partial`` until the picture is
done.

What the thread gives a session waits in its outbox, where a newer frame of a slot (or a newer
reply of a kind) replaces one not yet sent, so a page that reads slowly never builds a queue;
while its outbox is full, ``receive`` waits before it returns (the carrier reads no further
message meanwhile).
"""

import asyncio
import collections
import itertools
import json
import struct
import time
import traceback

from ..model import TERMS
from ..packed import pack
from ..scene.fields import SceneError
from ..scene.file import dump_scene
from . import lessons, link, progressive, views
from .probe import probe
from .profile import profile
from .controls import controls
from .display import PER_LIGHT, SPLIT_BY_LIGHT, Display
from .protocol import jsonable, parse_message
from .state import UPLOADED
from .upload import Uploads

PREVIEW_ABOVE_S = 1 / 60    # a full frame slower than a hand's 60 events a second: drag at half resolution
FRAME_BUDGET_S = 0.25       # a page waits this long for a frame, at most, before a smaller one comes first
FIRST_SCALES = (2, 4, 8)    # the divisors of the size of that smaller frame
IDLE_S = 0.2                # nothing changed this long after a full frame: its antialiased frames follow
OUTBOX = 64                 # messages a session's outbox holds before its page's messages wait


class PageGone(Exception):
    """The page has gone (its carrier cannot send): the session's sender ends."""


class Session:
    """One page: ``state`` (an ExplorerState), the render thread ``turns`` (a turns.Turns) and
    ``send``, the carrier's coroutine that sends one reply (a dict) or frame (bytes) and raises
    PageGone when the page has gone. Made, used and closed in the event loop of ``turns``.

    The attributes that say what the page shows (``shown``, ``refinement``,
    ``seconds_per_pixel``) are read and written in the render thread only."""

    def __init__(self, state, turns, send):
        self.state, self.turns, self.send = state, turns, send
        self.seq = 0                   # the seq of the latest message applied to the state
        self.shown = None              # (version, preview) of the last frames made
        self.full_seconds = 0.0        # how long the last full-resolution frames took
        self.seconds_per_pixel = {}    # of the last full-resolution frames, by renderer
        self.refinement = None         # the progressive.Refinement of the picture refining now
        self.antialiased = None        # the state version whose antialiased frames were made
        self.idle_timer = None         # the call of ``antialias`` that waits IDLE_S, if any
        self.uploads = Uploads()       # the folder of the files the page uploaded
        self.outbox = collections.OrderedDict()
        self.mail, self.drained = asyncio.Event(), asyncio.Event()
        self.keys = itertools.count()
        self.sender = asyncio.get_running_loop().create_task(self.send_loop())

    def start(self, seq=None):
        """Send the page its controls and the frames of the state (what a ``hello`` message
        ``seq`` asks for)."""
        self.post_scene(seq)
        self.request(preview=False)

    async def receive(self, text, data=None):
        """Handle one message of the page (``text``, or ``data`` for a binary one); returns once
        the outbox has room again."""
        await self.on_message(text, data)
        while len(self.outbox) >= OUTBOX and not self.sender.done():
            self.drained.clear()
            await self.drained.wait()

    def close(self):
        """The page has gone: drop its work and the antialiasing that waits, stop its sender,
        delete its uploaded files."""
        self.turns.forget(self)
        if self.idle_timer is not None:
            self.idle_timer.cancel()
        self.sender.cancel()
        self.uploads.close()

    async def on_message(self, text, data):
        seq = message = None
        try:
            message = parse_message(text if data is None else data)
            seq, op = message.get("seq"), message["op"]
            if op == "hello":
                self.start(seq)
                return
            if op == "scene_toml":
                self.post_json({"type": "toml", "seq": seq, "text": self.uploads.shown(dump_scene(self.state.scene))},
                               "toml")
                return
            if op == "lessons":
                self.post_json({"type": "lessons", "seq": seq, "lessons": lessons.listing()}, "lessons")
                return
            if op in ("probe", "png", "profile"):
                self.ask(message)
                return
            rebuild = await self.upload(message) if op == "upload" else apply(self.state, message)
            if seq is not None:
                self.seq = seq
            if self.state.packed is None:
                await self.pack()
            if rebuild:
                self.post_scene(seq)
            else:
                self.post_link(seq)
            self.request(preview=message.get("preview") is True)
        except SceneError as error:
            self.post_error(error, seq, message)
        except Exception as error:          # a bug must not end the page's connection
            traceback.print_exc()
            self.post_error(SceneError(f"internal error: {error}"), seq, None)

    async def upload(self, message):
        """Open the uploaded scene file (and the mesh files it names), decoded and read in the
        render thread (the page's next messages wait); the state is unchanged if any file is
        refused."""
        files = message.get("files")
        work = self.turns.submit(self, "upload", lambda work: self.uploads.scene(self.uploads.check(files)))
        scene = await work.future
        self.state.open_scene(scene, base=UPLOADED)
        return True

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
                                 shown=self.post_all, threads=1 if moving else None, steady=preview)
        work.future.add_done_callback(lambda future: self.settle(future, seq))
        if not preview:
            work.future.add_done_callback(lambda future: self.idle(future, snap, seq))

    def idle(self, future, snap, seq):
        """Once the full frames of ``snap`` are out, ask for its antialiased frames IDLE_S later,
        unless the state has changed by then (``antialias``)."""
        if not future.cancelled() and future.exception() is None:
            if self.idle_timer is not None:
                self.idle_timer.cancel()
            self.idle_timer = asyncio.get_running_loop().call_later(IDLE_S, self.antialias, snap, seq)

    def antialias(self, snap, seq):
        """Ask for the antialiased frames of ``snap`` if it is still the state shown (they take
        the frames' slot, so any new request replaces them)."""
        scene = views.shown_scene(snap.scene, snap.display)
        if (self.state.version != snap.version or self.antialiased == snap.version or self.sender.done()
                or not views.antialiases(scene)):
            return
        work = self.turns.submit(self, "frames", lambda work: self.antialias_steps(snap, scene, seq),
                                 shown=self.post_all, idle=True)
        work.future.add_done_callback(lambda future: self.settle(future, seq))

    def ask(self, message):
        """A probe, a profile or the PNG, of the current state, in the render thread; it replaces
        the page's request of that kind not yet answered."""
        snap, op, seq = self.state.snapshot(), message["op"], message.get("seq")
        answer = {"probe": self.probed, "profile": self.profiled, "png": self.download}[op]
        work = self.turns.submit(self, op, lambda work: answer(snap, message))
        work.future.add_done_callback(lambda future: self.settle(future, seq, message))

    # --- in the render thread -----------------------------------------------------------------

    def render_steps(self, snap, seq, held, moving, work):
        """The frames of ``snap`` for the page's message ``seq``, slice by slice: lists of
        messages for the outbox. ``held``: the control is still moving; ``moving``: show it
        at half resolution. The frames are of the scene at the size shown (``views.shown_scene``)."""
        scene = views.shown_scene(snap.scene, snap.display)
        if scene.render.renderer in progressive.PROGRESSIVE:
            yield from self.refine_steps(snap, scene, seq, held, work)
            return
        self.refinement = None
        if self.shown == (snap.version, moving):
            yield [(None, {"type": "current", "seq": seq})]
            return
        packed = packed_of(snap)
        scales = (2,) if moving else (*self.first_scale(scene), 1)
        for scale in scales:
            start = time.perf_counter()
            frames = yield from views.frame_steps(scene, packed, snap.display, scale, snap.buffers)
            elapsed = time.perf_counter() - start
            if moving:          # the full frame's time, as the preview's time says (no more than that)
                self.full_seconds = min(self.full_seconds, elapsed * scale * scale)
            if scale == 1:
                self.full_seconds = elapsed
                self.seconds_per_pixel[scene.render.renderer] = elapsed / (scene.render.width * scene.render.height)
            yield [(("frame", frame.slot), frame_message(frame, seq, scale > 1, elapsed, scene, partial=scale != 1 and
                                                          not moving, lossy=held or scale > 1)) for frame in frames]
        self.shown = (snap.version, moving)

    def antialias_steps(self, snap, scene, seq):
        """The antialiased frames of ``snap`` shown as ``scene`` (``views.antialiased_steps``),
        slice by slice."""
        start = time.perf_counter()
        for frames in views.antialiased_steps(scene, packed_of(snap), snap.display):
            yield frames and [(("frame", frame.slot), frame_message(frame, seq, False, time.perf_counter() - start,
                                                                   scene)) for frame in frames]
        self.antialiased = snap.version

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

    def refine_steps(self, snap, scene, seq, held, work):
        """Refine the snapshot's picture, of its scene shown as ``scene`` (or go on with the one
        refining, when the edit left what it depends on as it was), slice by slice until it is
        done or superseded."""
        packed = packed_of(snap)
        before = self.refinement
        try:
            if before is not None and before.continues(scene, packed, snap.display):
                before.update(scene, snap.display)
            else:
                self.refinement = progressive.refinement(scene, packed, snap.display, before, held)
                note = self.refinement.note()
                if note is not None:
                    yield [("status", {"type": "status", "seq": seq, "text": note})]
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
        result = probe(views.shown_scene(snap.scene, snap.display), packed_of(snap), message.get("x"), message.get("y"),
                       message.get("shading"), self.refinement_of(snap), snap.buffers)
        return [("probe", jsonable({"type": "probe", "seq": message.get("seq"), **result}))]

    def profiled(self, snap, message):
        """The reply to a profile (I along a line, ``profile.py``) of ``snap``."""
        result = profile(views.shown_scene(snap.scene, snap.display), packed_of(snap), message.get("from"),
                         message.get("to"), snap.display.compare, self.refinement_of(snap), snap.buffers)
        return [("profile", jsonable({"type": "profile", "seq": message.get("seq"), **result}))]

    def download(self, snap, message):
        """The frame of the PNG to download: the image of ``snap`` whatever the view, at the
        scene's own size (a refining picture: traced again there, with the samples it has, in
        slices)."""
        refinement = self.refinement_of(snap)
        if refinement is not None:
            frames = yield from refinement.download(snap.scene)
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
        """Put ``message`` (a reply's dict, ready for JSON, or a frame's bytes) in the outbox; it
        replaces the one of the same ``key`` not yet sent (None: a key of its own)."""
        key = ("once", next(self.keys)) if key is None else key
        self.outbox[key] = message
        self.outbox.move_to_end(key)
        self.mail.set()

    def post_json(self, value, key=None):
        self.post(key, jsonable(value))

    def post_scene(self, seq):
        """The scene reply (the controls, the display, the lesson, the link) to message ``seq``."""
        state, display = self.state, self.state.display
        self.post_json({"type": "scene", "seq": seq, "groups": controls(state), "files": state.scene_files(),
                        "renderer": state.scene.render.renderer,
                        "terms": [{"name": term.name, "notation": term.written(state.scene.render.renderer),
                                   "local": term.notation} for term in TERMS],
                        "display": {"view": display.view, "light": display.light, "compare": display.compare,
                                    "pair": list(display.pair), "gain": display.gain},
                        "lights": len(state.scene.lights), "per_light": list(PER_LIGHT),
                        "split_by_light": list(SPLIT_BY_LIGHT), "lesson": lessons.shown(state.base),
                        "link": link.query(state)}, "scene")

    def post_link(self, seq):
        """The state's link, after message ``seq`` changed it but kept the controls (a scene
        reply has it too)."""
        self.post_json({"type": "link", "seq": seq, "link": link.query(self.state)}, "link")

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


def apply(state, message):
    """Apply an edit message (of ``parse_message``) to ``state`` (an ExplorerState), an upload's
    aside; returns True when the controls must be rebuilt."""
    op = message["op"]
    if op == "lesson":
        return lessons.open_lesson(state, message.get("name"), message.get("panel"))
    if op == "link":
        return link.restore(state, message.get("query"))
    return state.handle(message)


def frame_message(frame, seq, preview, seconds, scene, progress=None, partial=False, lossy=None):
    """The bytes of a Frame of ``scene`` (at the size shown) for the page: the header's length,
    the header, the image, a JPEG where ``lossy`` (default: a preview or a partial frame,
    which a better frame replaces soon), else a PNG (``views.encode_frame``)."""
    data, encoding = views.encode_frame(frame, preview or partial if lossy is None else lossy)
    full = [scene.render.width, scene.render.height]
    header = {"seq": seq, "slot": frame.slot, "width": frame.width, "height": frame.height, "full": full,
              "preview": preview, "partial": partial, "ms": round(seconds * 1000, 1), "format": encoding}
    if progress is not None:
        header["progress"] = progress
    if frame.antialias > 1:
        header["antialias"] = frame.antialias
    header = json.dumps(header).encode()
    return struct.pack(">I", len(header)) + header + data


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
