"""The server's memory over many tabs, in headless Chromium: twenty tabs opened (each showing
its picture, radiosity's solved to the end with its form factors) and closed leave no page's
state behind, and the memory the server's process allocates (tracemalloc, NumPy's arrays
included) returns to within 10 % of where it started (see the test for what stands in for the
process's own memory)."""

import asyncio
import dataclasses
import gc
import threading
import tracemalloc

import pytest

from shadelab.explore import session as session_module
from shadelab.explore.state import ExplorerState

from explore_page import browser, close_page, needs_chromium, open_page, scene_with, serving  # noqa: F401

pytestmark = needs_chromium
TABS = 20
WINDOW = {"width": 800, "height": 600}


@pytest.fixture(scope="module", params=["raster", "radiosity"])
def server(tmp_path_factory, request):
    """A server of the spheres drawn by ``request.param``, its allocations traced from before it
    starts."""
    scene = scene_with(160, 75)
    tracemalloc.start()
    try:
        with serving(tmp_path_factory, scene=dataclasses.replace(
                scene, render=dataclasses.replace(scene.render, renderer=request.param))) as url:
            yield url
    finally:
        tracemalloc.stop()


def live_states():
    return sum(isinstance(o, ExplorerState) for o in gc.get_objects())


def test_closed_tabs_give_back_what_they_held(browser, server, monkeypatch):
    closed = threading.Semaphore(0)
    close = session_module.Session.close
    server_side = {}

    def closing(self):
        close(self)
        server_side.update(turns=self.turns, loop=asyncio.get_running_loop())
        closed.release()

    monkeypatch.setattr(session_module.Session, "close", closing)

    def drained():
        """Once the render thread has finished the slice a closed tab's work was in (its work is
        closed after that slice): an empty work, submitted last, has had its turn."""
        async def barrier():
            await server_side["turns"].submit(object(), "barrier", lambda work: None).future

        asyncio.run_coroutine_threadsafe(barrier(), server_side["loop"]).result(timeout=120)

    def one_tab():
        page = open_page(browser, server, window=WINDOW)
        page.wait_for_function("() => { const p = window.explorer.last.main.progress; return !p || p.done; }",
                               timeout=60000)
        page.evaluate("window.explorer.ctx.send({op: 'set', field: 'materials.left.ks', value: 0.5})")
        close_page(page)
        assert closed.acquire(timeout=30), "the server closed the tab's session"

    one_tab()                   # the first tab fills the caches every tab shares
    drained()
    gc.collect()
    states = live_states()
    start, _ = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    for _ in range(TABS):
        one_tab()
    drained()
    gc.collect()
    end, peak = tracemalloc.get_traced_memory()
    assert live_states() == states, "no closed tab's state is kept"
    assert peak > start + 1_000_000, "the tabs allocated while open"
    # what they leave behind: within 10 % of where the server's memory started. Traced from the
    # server's start, that is only what was allocated since (a few hundred kB, which the
    # interpreter's and the web framework's own caches, a few kB a tab, fill): 1 MB, well under
    # a tenth of the process's memory, stands in for it there, and twenty kept tabs, each of
    # which held more than that while open, would leave twenty times it.
    allowed = max(0.1 * start, 1_000_000)
    assert end - start <= allowed, (f"{start / 2**20:.2f} MB at the start, {end / 2**20:.2f} MB after {TABS} tabs "
                                    f"({peak / 2**20:.1f} MB at most while open)")
