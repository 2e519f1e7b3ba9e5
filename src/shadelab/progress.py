"""Progress bars for long renders: pixels done and the time left, on the terminal only.

A bar appears once a render has run for ``DELAY`` seconds, so quick renders print nothing; it
never appears when stderr is not a terminal (a pipe, a log file, a notebook) or when the caller
asks for quiet. Once shown, it is drawn again every ``REFRESH`` seconds, with the elapsed time
and the rate, even while one tile of work takes longer than that.
"""

import sys
import threading
from contextlib import contextmanager

DELAY = 1.0     # seconds a render runs before its bar appears
REFRESH = 0.5   # seconds between two drawings of a shown bar, at most
WHOLE = ("frame", "tile")   # units counted one by one (others as 1.2M px)

_silenced = False


class _Silent:
    """What a hidden bar is: it counts nothing and prints nothing."""

    def update(self, n=1):
        pass

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def progress_bar(total, description, unit="px", quiet=False, stream=None, delay=DELAY):
    """A bar counting up to ``total`` ``unit``s on ``stream`` (default stderr), shown after
    ``delay`` seconds, only when ``stream`` is a terminal and not ``quiet``. Use it as a context
    manager and call ``update(n)`` as work is done."""
    stream = sys.stderr if stream is None else stream
    if quiet or _silenced or not getattr(stream, "isatty", lambda: False)():
        return _Silent()
    from tqdm import tqdm

    return _Ticking(tqdm(total=total, desc=description, unit=unit, unit_scale=unit not in WHOLE, file=stream,
                         delay=delay, leave=False, dynamic_ncols=True, mininterval=REFRESH / 5))


class _Ticking:
    """A tqdm bar and a thread that draws it again every REFRESH seconds once its delay has
    passed (tqdm itself draws only when ``update`` is called)."""

    def __init__(self, bar):
        self.bar, self.done = bar, threading.Event()
        self.thread = threading.Thread(target=self._tick, name="shadelab-progress", daemon=True)
        self.thread.start()

    def _tick(self):
        while not self.done.wait(REFRESH):
            if self.bar._time() >= self.bar.start_t + self.bar.delay:
                self.bar.refresh()

    def update(self, n=1):
        self.bar.update(n)

    def close(self):
        self.done.set()
        self.thread.join()
        self.bar.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


@contextmanager
def silenced():
    """No bar appears while this is open (for callers, such as ``shadelab figures --quiet``,
    that render through functions which do not pass ``quiet`` on)."""
    global _silenced
    previous, _silenced = _silenced, True
    try:
        yield
    finally:
        _silenced = previous
