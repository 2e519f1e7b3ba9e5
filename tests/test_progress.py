"""The progress bar: shown only on a terminal, after a second, and redrawn while a long tile runs."""

import threading

import pytest

from shadelab.progress import progress_bar


class _Terminal:
    def __init__(self, tty):
        self.tty, self.text = tty, []
        self.written = threading.Condition()

    def isatty(self):
        return self.tty

    def write(self, text):
        with self.written:
            self.text.append(text)
            self.written.notify_all()

    def wait_for(self, count, timeout=60):
        """Whether ``count`` writes have come (the bar draws from its own thread)."""
        with self.written:
            return self.written.wait_for(lambda: len(self.text) >= count, timeout)

    def flush(self):
        pass


@pytest.mark.parametrize("tty, quiet, shown", [(True, False, True), (True, True, False), (False, False, False)])
def test_progress_shows_only_on_a_terminal_and_not_when_quiet(tty, quiet, shown):
    stream = _Terminal(tty)
    with progress_bar(100, "ray tracing", quiet=quiet, stream=stream, delay=0) as bar:
        bar.update(50)
        bar.update(50)
    assert ("ray tracing" in "".join(stream.text)) is shown


def test_progress_waits_a_second_before_drawing():
    stream = _Terminal(True)
    with progress_bar(10, "ray tracing", stream=stream) as bar:
        bar.update(10)
    assert "ray tracing" not in "".join(stream.text)


def test_a_shown_bar_is_drawn_again_every_half_second_while_a_tile_runs(monkeypatch):
    """One tile may take seconds: the bar still reports, every REFRESH seconds, without an update."""
    import shadelab.progress as progress

    monkeypatch.setattr(progress, "REFRESH", 0.05)
    stream = _Terminal(True)
    with progress_bar(10, "ray tracing", stream=stream, delay=0) as bar:
        bar.update(1)
        drawn = len(stream.text)
        # a long tile: no update meanwhile, and the bar is drawn again, from its own thread
        assert stream.wait_for(drawn + 4)
        bar.update(9)
    assert not bar.thread.is_alive()


def test_a_long_renders_bar_shows_its_elapsed_and_remaining_time(monkeypatch):
    """A render of hours (a sphere light's 4096 samples at 1024 rays per pixel): a quarter done
    in an hour, the bar says 1:00:00 elapsed and 3:00:00 to go (tqdm's clock injected)."""
    import tqdm.std

    now = [1000.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: now[0])
    stream = _Terminal(True)
    total = 64 * 48 * 1024
    with progress_bar(total, "ray tracing", stream=stream, delay=0) as bar:
        now[0] += 3600.0
        bar.update(total // 4)
        drawn = stream.text[-1]
        now[0] += 3600.0
        bar.update(total // 4)
        later = stream.text[-1]
    assert "ray tracing:  25%" in drawn and "786k/3.15M [1:00:00<3:00:00, 218px/s]" in drawn, drawn
    assert "ray tracing:  50%" in later and "1.57M/3.15M [2:00:00<2:00:00, 218px/s]" in later, later
