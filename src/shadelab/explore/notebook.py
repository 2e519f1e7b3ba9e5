"""The explorer in a Jupyter notebook: the browser page itself, in one widget.

    import shadelab
    shadelab.explore()                       # the lecture's slide-14 spheres
    shadelab.explore(shadelab.load_scene("scene.toml"))

``Explorer`` is an anywidget whose front end is the page's own code (``frontend.py`` bundles
``static/``), mounted in a shadow root of the notebook's output, and whose Python side is the
page's own ``Session`` (``session.py``): every control, the lights added and removed, the probe
by clicking the image with its vector diagram, the compare pair, the lessons, the camera's drag,
the downloads and the previews while a control moves, are the page's. The page's messages
arrive as the widget's custom messages; the session's replies go back as custom messages, and
its frames as ``{"frame": true}`` with the frame's bytes in one buffer. A redraw is a message,
never a new widget.

The sessions of all widgets of a kernel run in one event loop of their own, in a thread
(``SessionLoop``), with the one render thread they share (``turns.py``), so the notebook stays
free while a picture renders or refines.
"""

import asyncio
import atexit
import contextlib
import json
import threading

import anywidget

from ..scene.fields import SceneError
from .frontend import bundle
from .session import Session
from .lessons import default_scene
from .state import ExplorerState
from .turns import Turns

MAX_WAITING = 256       # messages of a widget's page waiting for its session before more are refused
STOP_S = 5              # seconds the loop's tasks have to end as the interpreter exits


class SessionLoop:
    """The event loop, in a daemon thread, where the widgets' sessions and their render
    thread (``turns``) live; made with the first widget."""

    _lock = threading.Lock()
    _running = None

    def __init__(self):
        self.loop = asyncio.new_event_loop()
        threading.Thread(target=self.loop.run_forever, name="shadelab-explorer", daemon=True).start()
        self.turns = self.call(Turns)
        atexit.register(self.stop)

    def stop(self):
        """End every task of the loop, then the loop (as the interpreter exits)."""
        async def ended():
            tasks = [task for task in asyncio.all_tasks() if task is not asyncio.current_task()]
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)

        if self.loop.is_running():
            with contextlib.suppress(TimeoutError):
                asyncio.run_coroutine_threadsafe(ended(), self.loop).result(STOP_S)
            self.loop.call_soon_threadsafe(self.loop.stop)

    @classmethod
    def running(cls):
        with cls._lock:
            if cls._running is None:
                cls._running = cls()
            return cls._running

    def call(self, function, *args):
        """``function(*args)`` run in the loop (where asyncio objects may be made); its value."""
        async def called():
            return function(*args)

        return asyncio.run_coroutine_threadsafe(called(), self.loop).result()

    def soon(self, function, *args):
        """Run ``function(*args)`` in the loop, without waiting."""
        self.loop.call_soon_threadsafe(function, *args)


class Explorer(anywidget.AnyWidget):
    """The widget ``shadelab.explore`` returns: the explorer's page over ``session`` (a
    Session of ``state``, an ExplorerState of ``scene`` whose only folder is ``root``)."""

    _esm = bundle()

    def __init__(self, scene=None, root="."):
        super().__init__()
        self.state = ExplorerState(scene if scene is not None else default_scene(), root)
        self.loop = SessionLoop.running()
        self.session, self.waiting = self.loop.call(self._start_session)
        self.on_msg(self._from_page)

    def _start_session(self):
        """In the loop: the session, and the queue of the page's messages it takes one by one."""
        session, waiting = Session(self.state, self.loop.turns, self._deliver), asyncio.Queue()

        async def take():
            while True:
                await session.receive(await waiting.get())

        self.taker = asyncio.get_running_loop().create_task(take())
        return session, waiting

    async def _deliver(self, message):
        if isinstance(message, bytes):
            self.send({"frame": True}, buffers=[message])
        else:
            self.send(message)

    def _from_page(self, widget, content, buffers):
        """A message of the page (in the kernel's thread): to the session, in its loop, as
        the text a WebSocket would carry, so it meets the same checks."""
        try:
            text = json.dumps(content)
        except (TypeError, ValueError, RecursionError):
            text = None             # refused by the session's parser, with its message
        self.loop.soon(self._enqueue, text)

    def _enqueue(self, text):
        if self.waiting.qsize() >= MAX_WAITING:
            self.session.post_error(SceneError(f"refused: {MAX_WAITING} messages wait already (the explorer is "
                                               "busy)", "message"), None, None)
            return
        self.waiting.put_nowait(text)

    def close(self):
        """Close the widget: its session's work is dropped and its uploaded files deleted."""
        if getattr(self, "session", None) is not None:
            session, taker, self.session = self.session, self.taker, None
            self.loop.soon(lambda: (taker.cancel(), session.close()))
        super().close()
