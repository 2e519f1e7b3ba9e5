"""The render thread all pages share (``explore/turns.py``): only the latest request of each kind
is kept, pages take turns a slice each, a steady request waits for the steady work in progress,
idle work lets a request in after one step, and a page that goes takes its work with it.

The tests decide when the thread's steps run: a ``Gate`` holds a step until the event loop has
made its requests, and the slices are timed by a ``Clock`` that moves only as the steps say, so
the order of the steps is exact however loaded the machine is."""

import asyncio
import threading

import pytest

from shadelab.explore.turns import SLICE_S, Turns

WAIT_S = 60     # how long a gate waits before it fails the test: nothing is timed by it


class Gate:
    """A step that holds the render thread (``hold``) until the event loop opens it (``open``);
    ``held()`` waits, in the event loop, until the step has begun."""

    def __init__(self):
        self.reached, self.opened = threading.Event(), threading.Event()

    def hold(self):
        self.reached.set()
        assert self.opened.wait(WAIT_S), "the gate was never opened"

    async def held(self):
        assert await asyncio.to_thread(self.reached.wait, WAIT_S), "the step never began"

    def open(self):
        self.opened.set()


class Clock:
    """The seconds the steps say they took (``take``): the slices' clock."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now

    def take(self, seconds):
        self.now += seconds


def run_turns(scenario, clock=None):
    """``scenario(turns)`` (a coroutine function) with a render thread of its own, its slices
    timed by ``clock`` (default: one that stands still, so a slice ends only with its work)."""

    async def main():
        return await scenario(Turns(clock or Clock()))

    return asyncio.run(main())


def test_only_the_latest_request_of_each_kind_is_kept():
    ran, closed, gate = [], [], Gate()

    def first(work):
        try:
            ran.append("first")
            gate.hold()                 # the other requests come while this step runs
            yield
            ran.append("first again")
            yield
        finally:
            closed.append("first")

    def latest(work):
        try:
            for _ in range(2):
                ran.append("latest")
                yield
        finally:
            closed.append("latest")

    async def scenario(turns):
        old = turns.submit("page", "frames", first)
        await gate.held()
        new = turns.submit("page", "frames", latest)
        probes = [turns.submit("page", "probe", lambda work, k=k: ran.append(k) or k) for k in range(300)]
        gate.open()
        assert await new.future is None and await probes[-1].future == 299
        return old, probes

    old, probes = run_turns(scenario)
    assert old.future.cancelled() and all(p.future.cancelled() for p in probes[:-1])
    assert ran == ["first", "latest", "latest", 299], "the superseded work stopped at its next step"
    assert closed == ["first", "latest"], "each generator closed once"


def test_pages_take_turns_a_slice_each():
    clock, gate, order = Clock(), Gate(), []

    def steps(name, count, seconds, gate=None):
        def function(work):
            for k in range(count):
                if k == 0 and gate is not None:
                    gate.hold()
                clock.take(seconds)
                order.append(name)
                yield
            return name
        return function

    async def scenario(turns):
        heavy = turns.submit("heavy", "frames", steps("heavy", 8, 1.2 * SLICE_S, gate))     # a step longer than a slice
        await gate.held()
        light = turns.submit("light", "frames", steps("light", 10, SLICE_S / 50))        # ten steps: a fifth of a slice
        gate.open()
        assert await light.future == "light" and await heavy.future == "heavy"

    run_turns(scenario, clock)
    assert order == ["heavy"] + ["light"] * 10 + ["heavy"] * 7, \
        "the light page waits one slice of the heavy one, and its short steps go in one slice"


def test_a_slice_runs_steps_until_it_has_taken_slice_s():
    clock, gate, order = Clock(), Gate(), []

    def steps(name, gate=None):
        def function(work):
            for k in range(6):
                if k == 0 and gate is not None:
                    gate.hold()
                clock.take(0.4 * SLICE_S)
                order.append(name)
                yield
        return function

    async def scenario(turns):
        a = turns.submit("a", "frames", steps("a", gate))
        await gate.held()
        b = turns.submit("b", "frames", steps("b"))
        gate.open()
        await a.future
        await b.future

    run_turns(scenario, clock)
    assert "".join(order) == "aaabbbaaabbb", "three steps of 0.4 SLICE_S make a slice"


def test_a_steady_request_waits_for_the_steady_work_in_progress():
    done, begun, going = [], Gate(), Gate()

    def steps(name, count, gate=None):
        def function(work):
            for k in range(count):
                if k == 0 and gate is not None:
                    gate.hold()
                yield
            done.append(name)
            return name
        return function

    async def scenario(turns):
        first = turns.submit("page", "frames", steps("first", 10, begun), steady=True)
        await begun.held()
        waiting = turns.submit("page", "frames", steps("waiting", 2), steady=True)
        latest = turns.submit("page", "frames", steps("latest", 2), steady=True)
        begun.open()
        assert await first.future == "first" and await latest.future == "latest"
        assert waiting.future.cancelled(), "a later steady request took its place"
        steady = turns.submit("page", "frames", steps("steady", 50, going), steady=True)
        await going.held()
        plain = turns.submit("page", "frames", steps("plain", 1))
        going.open()
        assert await plain.future == "plain" and steady.future.cancelled(), "a request that is not steady drops it"

    run_turns(scenario)
    assert done == ["first", "latest", "plain"]


def test_a_steady_request_replaces_a_steady_work_that_has_not_begun():
    gate = Gate()

    def busy(work):
        gate.hold()
        yield

    async def scenario(turns):
        other = turns.submit("other", "frames", busy)
        await gate.held()               # the thread is busy: the page's first request cannot begin
        first = turns.submit("page", "frames", lambda work: "first", steady=True)
        latest = turns.submit("page", "frames", lambda work: "latest", steady=True)
        gate.open()
        assert await latest.future == "latest" and first.future.cancelled()
        await other.future

    run_turns(scenario)


def test_idle_work_lets_a_request_in_after_one_step():
    order, gate = [], Gate()

    def steps(work):
        for k in range(8):
            if k == 1:
                gate.hold()
            order.append(k)
            yield
        return "idle"

    async def scenario(turns):
        idle = turns.submit("page", "frames", steps, idle=True)
        await gate.held()
        probe = turns.submit("page", "probe", lambda work: order.append("probe") or "probe")
        gate.open()
        assert await probe.future == "probe" and await idle.future == "idle"

    run_turns(scenario)
    assert order == [0, 1, "probe", 2, 3, 4, 5, 6, 7]


def test_a_page_that_goes_takes_its_work_and_the_others_go_on():
    closed, gate = [], Gate()

    def gone(work):
        try:
            gate.hold()
            yield
            yield
        finally:
            closed.append("gone")

    async def scenario(turns):
        frames = turns.submit("gone", "frames", gone)
        probe = turns.submit("gone", "probe", lambda work: pytest.fail("the page has gone"))
        await gate.held()
        other = turns.submit("other", "frames", lambda work: "other")
        turns.forget("gone")
        gate.open()
        assert await other.future == "other"
        return frames, probe

    frames, probe = run_turns(scenario)
    assert frames.future.cancelled() and probe.future.cancelled()
    assert closed == ["gone"], "the running work is closed once its step is done"


def test_what_the_steps_yield_is_shown_in_the_event_loop_and_an_error_reaches_the_future():
    shown = []

    def steps(work):
        yield "a"
        yield None                      # a pause with nothing to show
        yield "b"
        return "done"

    def broken(work):
        yield "c"
        raise ValueError("no picture")

    async def scenario(turns):
        loop = threading.get_ident()

        def show(value):
            shown.append((value, threading.get_ident() == loop))

        assert await turns.submit("page", "frames", steps, shown=show).future == "done"
        with pytest.raises(ValueError, match="no picture"):
            await turns.submit("page", "frames", broken, shown=show).future

    run_turns(scenario)
    assert shown == [("a", True), ("b", True), ("c", True)]
