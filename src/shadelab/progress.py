"""Progress bars for long renders: pixels done and the time left, on the terminal only.

A bar appears once a render has run for ``DELAY`` seconds, so quick renders print nothing; it
never appears when stderr is not a terminal (a pipe, a log file, a notebook) or when the caller
asks for quiet.
"""

import sys
from contextlib import contextmanager

DELAY = 1.0   # seconds a render runs before its bar appears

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

    return tqdm(total=total, desc=description, unit=unit, unit_scale=True, file=stream, delay=delay,
                leave=False, dynamic_ncols=True)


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
