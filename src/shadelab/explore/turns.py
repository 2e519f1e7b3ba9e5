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

A stream of requests (the frames while a hand moves a control or the camera, each ``steady``)
would never show a picture if each dropped the one in progress whenever pictures take longer
than the hand's events come: a steady request replaces a steady work that has begun only once
that work is done (it waits in the slot's ``next``, itself replaced by a later request), so
the pictures come as fast as they can be made, each of a recent state. Work done while nothing
else is asked for (``idle``: the antialiased frames) takes slices of one step each, so that a
request that comes meanwhile (a probe) waits one step at most.
"""

import asyncio
import collections
import inspect
import time
from concurrent.futures import ThreadPoolExecutor

from ..process import set_threads

SLICE_S = 0.05      # a slice runs the steps of its work until it has taken this long


class Work:
    """One request's work in a slot: ``function(work)``, ``shown(value)`` called in the event
    loop with each value its generator yields, and ``future``, its value (or exception),
    cancelled when the work is dropped. ``threads``: the cores its slices use (None: all)."""

    def __init__(self, function, shown, threads, steady=False, idle=False):
        self.function, self.shown, self.threads, self.steady, self.idle = function, shown, threads, steady, idle
        self.future = asyncio.get_running_loop().create_future()
        self.superseded = False
        self.steps = None           # its generator, once its first slice has made one
        self.next = None            # the steady Work that follows it, once it is done

    def close(self):
        if self.steps is not None:
            self.steps.close()


class Turns:
    """The render thread and every owner's slots (see the module); ``clock()``: the seconds a
    slice is timed by."""

    def __init__(self, clock=time.perf_counter):
        self.clock = clock
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="shadelab-render")
        self.slots = {}                         # owner -> {kind: Work}, in the order the kinds take turns
        self.order = collections.deque()        # owners with work, in the order they take turns
        self.running = None                     # the Work whose slice runs in the thread
        self.wake = asyncio.Event()
        self.task = None

    def submit(self, owner, kind, function, shown=None, threads=None, steady=False, idle=False):
        """Put the work ``function(work)`` in ``owner``'s slot ``kind``, dropping the work there
        (a ``steady`` work after a steady one that has begun: once that is done; ``idle``: in
        slices of one step; see the module); returns the Work."""
        slots = self.slots.setdefault(owner, {})
        work = Work(function, shown, threads, steady, idle)
        old = slots.get(kind)
        if old is not None and steady and old.steady and old.steps is not None and not old.superseded:
            if old.next is not None:
                old.next.future.cancel()
            old.next = work
            return work
        slots.pop(kind, None)
        if old is not None:
            self._drop(old)
        slots[kind] = work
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
                finished, value = await loop.run_in_executor(self.pool, _advance, work, loop, self.clock)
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
                if work.next is not None and not work.next.future.cancelled():
                    self._follow(owner, kind, work.next)

    def _next(self):
        """(owner, kind, work) of the next slice: the first owner's next kind (idle work only
        when it has no other), which then goes last (the owner goes last once its slice is
        done, after those that came meanwhile)."""
        if not self.order:
            return None
        owner = self.order[0]
        slots = self.slots[owner]
        kind, work = next((item for item in slots.items() if not item[1].idle), next(iter(slots.items())))
        del slots[kind]
        slots[kind] = work
        return owner, kind, work

    def _follow(self, owner, kind, work):
        """Put ``work`` (the steady Work that waited) in ``owner``'s slot ``kind``."""
        self.slots.setdefault(owner, {})[kind] = work
        if owner not in self.order:
            self.order.append(owner)

    def _remove(self, owner, kind):
        slots = self.slots[owner]
        del slots[kind]
        if not slots:
            self.order.remove(owner)

    def _drop(self, work):
        """Mark ``work`` superseded and close it (after its slice, when one is running), and
        the steady work that waited on it."""
        if work.next is not None:
            work.next.future.cancel()
        work.superseded = True
        work.future.cancel()
        if work is not self.running:
            work.close()


def _advance(work, loop, clock):
    """One slice of ``work``, in the render thread, timed by ``clock``: (True, its value) once
    it is done, else (False, None). What its steps yield goes to ``work.shown`` in the event loop
    ``loop``, even when the work is superseded meanwhile (it shows an older request)."""
    set_threads(work.threads)
    start = clock()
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
        if work.superseded or work.idle or clock() - start >= SLICE_S:
            return False, None
