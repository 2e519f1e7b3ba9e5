"""The one render thread that all pages of the server share: work in slices, pages in turn.

Rendering runs outside the event loop, in one thread (the compiled kernels already use every
core). Each page (an ``owner``) has one slot per kind of work (its frames, a probe, the PNG to
download, a packing): a new request of a kind takes the slot, and the work it replaces is
dropped, so only the latest request of each kind is kept however many a page sends.

A piece of work is ``function(work)``, called in the thread: it returns the work's value, or
a generator whose steps end where the work can stop (between the rasterizer's steps, after a
tile of the path or ray tracer, a batch of radiosity's form factors or shots); what a step yields is handed to the
page in the event loop at once, what the generator returns is the work's value. A slice runs
steps until it has taken SLICE_S (or the work is done), and the thread takes the owners in
turn (round robin), one slice each, and the kinds of one owner in turn, so a page's long
render gets one slice between every other page's slices, and a short request gets in within
one slice of each other page. ``Work.superseded`` tells the work that it has been replaced:
it stops at its next tile, and its generator is closed.
"""

import asyncio
import collections
import inspect
import time
from concurrent.futures import ThreadPoolExecutor

from ..threads import set_threads

SLICE_S = 0.05      # a slice runs the steps of its work until it has taken this long


class Work:
    """One request's work in a slot: ``function(work)``, ``shown(value)`` called in the event
    loop with each value its generator yields, and ``future``, its value (or exception),
    cancelled when the work is dropped. ``threads``: the cores its slices use (None: all)."""

    def __init__(self, function, shown, threads):
        self.function, self.shown, self.threads = function, shown, threads
        self.future = asyncio.get_running_loop().create_future()
        self.superseded = False
        self.steps = None           # its generator, once its first slice has made one

    def close(self):
        if self.steps is not None:
            self.steps.close()


class Turns:
    """The render thread and every owner's slots (see the module)."""

    def __init__(self):
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="shadelab-render")
        self.slots = {}                         # owner -> {kind: Work}, in the order the kinds take turns
        self.order = collections.deque()        # owners with work, in the order they take turns
        self.running = None                     # the Work whose slice runs in the thread
        self.wake = asyncio.Event()
        self.task = None

    def submit(self, owner, kind, function, shown=None, threads=None):
        """Put the work ``function(work)`` in ``owner``'s slot ``kind``, dropping the work there;
        returns the Work."""
        slots = self.slots.setdefault(owner, {})
        old = slots.pop(kind, None)
        if old is not None:
            self._drop(old)
        work = slots[kind] = Work(function, shown, threads)
        if owner not in self.order:
            self.order.append(owner)
        self.wake.set()
        if self.task is None:
            self.task = asyncio.get_running_loop().create_task(self.run())
        return work

    def forget(self, owner):
        """Drop all of ``owner``'s work (its page has gone)."""
        for work in self.slots.pop(owner, {}).values():
            self._drop(work)
        if owner in self.order:
            self.order.remove(owner)

    async def run(self):
        loop = asyncio.get_running_loop()
        while True:
            picked = self._next()
            if picked is None:
                self.wake.clear()
                await self.wake.wait()
                continue
            owner, kind, work = picked
            self.running = work
            try:
                finished, value = await loop.run_in_executor(self.pool, _advance, work, loop)
            except Exception as error:
                finished, value = True, error
            finally:
                self.running = None
            if owner in self.order:
                self.order.remove(owner)
                self.order.append(owner)
            if work.superseded:
                work.close()
            elif finished:
                self._remove(owner, kind)
                if isinstance(value, Exception):
                    work.future.set_exception(value)
                else:
                    work.future.set_result(value)

    def _next(self):
        """(owner, kind, work) of the next slice: the first owner's next kind, which then goes
        last (the owner goes last once its slice is done, after those that came meanwhile)."""
        if not self.order:
            return None
        owner = self.order[0]
        slots = self.slots[owner]
        kind, work = next(iter(slots.items()))
        del slots[kind]
        slots[kind] = work
        return owner, kind, work

    def _remove(self, owner, kind):
        slots = self.slots[owner]
        del slots[kind]
        if not slots:
            self.order.remove(owner)

    def _drop(self, work):
        """Mark ``work`` superseded and close it (after its slice, when one is running)."""
        work.superseded = True
        work.future.cancel()
        if work is not self.running:
            work.close()


def _advance(work, loop):
    """One slice of ``work``, in the render thread: (True, its value) once it is done, else
    (False, None). What its steps yield goes to ``work.shown`` in the event loop ``loop``, even
    when the work is superseded meanwhile (it shows an older request)."""
    set_threads(work.threads)
    start = time.perf_counter()
    if work.steps is None:
        value = work.function(work)
        if not inspect.isgenerator(value):
            return True, value
        work.steps = value
    while True:
        try:
            value = next(work.steps)
        except StopIteration as stop:
            return True, stop.value
        if value is not None and work.shown is not None:
            loop.call_soon_threadsafe(work.shown, value)
        if work.superseded or time.perf_counter() - start >= SLICE_S:
            return False, None
