"""Ctrl-C: a render the signal interrupts ends at once with status 130, one line and no file."""

import os
import signal
import subprocess
import sys
import time

import pytest

# a render far too long to finish before the signal: 1920 x 1080, 64 samples, a 64-sample light
SLOW = """
[render]
width = 1920
height = 1080
samples = 64
renderer = "raytrace"
[[lights]]
type = "sphere"
radius = 0.5
samples = 64
position = [2, 2, 2]
[[objects]]
type = "sphere"
radius = 0.8
"""


@pytest.mark.parametrize("renderer, label", [("raytrace", b"ray tracing"), ("pathtrace", b"path tracing")])
def test_ctrl_c_stops_a_render_promptly_and_leaves_no_file(tmp_path, renderer, label):
    """The signal comes once the render is under way (its progress bar is drawn on a terminal),
    into a render far too long to finish first; it must end with status 130, no traceback and
    no file. The limits only bound a hang: they do not time the machine."""
    import fcntl
    import pty
    import select
    import struct
    import termios

    path = tmp_path / "slow.toml"
    path.write_text(SLOW)
    output = tmp_path / "slow.png"
    terminal, side = pty.openpty()
    fcntl.ioctl(side, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))    # a terminal 80 columns wide
    process = subprocess.Popen([sys.executable, "-m", "shadelab.cli", "render", str(path), "-o", str(output),
                                "--renderer", renderer], stdout=subprocess.DEVNULL, stderr=side)
    os.close(side)
    shown = b""
    try:
        deadline = time.monotonic() + 300
        while label not in shown:
            ready, _, _ = select.select([terminal], [], [], max(0.0, deadline - time.monotonic()))
            assert ready and process.poll() is None, shown.decode(errors="replace")
            shown += os.read(terminal, 4096)
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=120) == 130
        while select.select([terminal], [], [], 1.0)[0]:
            try:
                shown += os.read(terminal, 4096)
            except OSError:         # the other side has closed
                break
    finally:
        process.kill()
        os.close(terminal)
    text = shown.decode(errors="replace")
    assert text.rstrip().endswith("shadelab: interrupted") and "Traceback" not in text
    assert os.listdir(tmp_path) == ["slow.toml"]
