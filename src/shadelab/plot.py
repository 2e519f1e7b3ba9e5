"""Plots drawn as pictures with Pillow alone: curves over axes, and polar curves in a half disk.

Each returns an (H, W, 3) float array in [0, 1], to be written as it is (``Image(..., "linear")``).
A series is (label, x (K,), y (K,), colour) or (label, x, y, colour, dashed), colour an RGB
triple of 0..255. The picture is drawn at SUPERSAMPLE times its size and box-filtered down,
which smooths the lines.
"""

import math

import numpy as np

BACKGROUND = (250, 250, 247)
INK = (40, 40, 40)
GRID = (215, 215, 210)
COLOURS = ((200, 60, 50), (40, 100, 200), (60, 150, 70), (200, 140, 30), (140, 70, 170), (30, 160, 160),
           (120, 120, 120))
MARGIN = (56, 18, 34, 44)          # left, right, top, bottom, in output pixels
SUPERSAMPLE = 2
DASH = (7.0, 5.0)                  # a dashed series: pixels drawn, pixels left out
LEGEND_WIDTH = 170                 # pixels right of the frame for a legend outside it


class _Canvas:
    """A Pillow drawing at SUPERSAMPLE times ``size``, addressed in output pixels."""

    def __init__(self, size):
        from PIL import Image, ImageDraw, ImageFont

        self.size = size
        self.picture = Image.new("RGB", (size[0] * SUPERSAMPLE, size[1] * SUPERSAMPLE), BACKGROUND)
        self.draw = ImageDraw.Draw(self.picture)
        self.font = ImageFont.load_default(size=12 * SUPERSAMPLE)

    def line(self, points, colour, width=1, dashed=False):
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2) * SUPERSAMPLE
        for piece in _dashes(points, np.array(DASH) * SUPERSAMPLE) if dashed else [points]:
            if len(piece) > 1:
                self.draw.line([tuple(p) for p in piece], fill=colour, width=width * SUPERSAMPLE, joint="curve")

    def text(self, xy, text, colour=INK, anchor="la"):
        self.draw.text((xy[0] * SUPERSAMPLE, xy[1] * SUPERSAMPLE), text, fill=colour, font=self.font, anchor=anchor)

    def arc(self, box, start, end, colour):
        self.draw.arc([v * SUPERSAMPLE for v in box], start, end, fill=colour, width=SUPERSAMPLE)

    def legend(self, series, x, y):
        for label, _, _, colour, *dashed in series:
            self.line([(x, y + 7), (x + 19, y + 7)], colour, 2, bool(dashed and dashed[0]))
            self.text((x + 24, y), label)
            y += 16

    def array(self):
        from PIL import Image

        return np.asarray(self.picture.resize(self.size, Image.Resampling.BOX), dtype=np.float64) / 255.0


def _dashes(points, pattern):
    """A polyline (K, 2) cut into its dashes by arc length: [(k, 2) arrays]."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(steps)])
    period = pattern.sum()
    pieces = []
    for start in np.arange(0.0, s[-1], period):
        stops = np.linspace(start, min(start + pattern[0], s[-1]), 8)
        pieces.append(np.stack([np.interp(stops, s, points[:, 0]), np.interp(stops, s, points[:, 1])], axis=1))
    return pieces


def _ticks(low, high, count=5):
    """Round tick values covering [low, high]."""
    step = (high - low) / count
    magnitude = 10.0 ** math.floor(math.log10(step))
    step = min(m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= step)
    return np.arange(math.ceil(low / step) * step, high + step * 1e-9, step)


def line_plot(series, x_range, y_range, size=(480, 320), title="", x_label="", y_label="", x_ticks=None,
              legend_outside=False):
    """Curves over axes x_range, y_range ((low, high) each; values outside are clipped to the
    frame), a legend at the top right, inside the frame or, ``legend_outside``, beside it;
    ``x_ticks`` [(x, text)] in place of round ones. Returns (H, W, 3) float."""
    canvas = _Canvas(size)
    left, right, top, bottom = MARGIN
    right += LEGEND_WIDTH if legend_outside else 0
    width, height = size[0] - left - right, size[1] - top - bottom
    (x0, x1), (y0, y1) = x_range, y_range

    def at(x, y):
        return left + (x - x0) / (x1 - x0) * width, top + (1 - (y - y0) / (y1 - y0)) * height

    for tick, text in x_ticks or [(t, f"{t:g}") for t in _ticks(x0, x1)]:
        px, _ = at(tick, y0)
        canvas.line([(px, top), (px, top + height)], GRID)
        canvas.text((px, top + height + 4), text, anchor="mt")
    for tick in _ticks(y0, y1):
        _, py = at(x0, tick)
        canvas.line([(left, py), (left + width, py)], GRID)
        canvas.text((left - 4, py), f"{tick:g}", anchor="rm")
    canvas.line([(left, top), (left + width, top), (left + width, top + height), (left, top + height), (left, top)],
                INK)
    for _, xs, ys, colour, *dashed in series:
        canvas.line([at(x, y) for x, y in zip(xs, np.clip(ys, y0, y1))], colour, 2, bool(dashed and dashed[0]))
    canvas.legend(series, left + width + 10 if legend_outside else left + width - LEGEND_WIDTH, top + 6)
    canvas.text((left, 2), title)
    canvas.text((4, top - 15), y_label)
    canvas.text((left + width / 2, size[1] - 14), x_label, anchor="mt")
    return canvas.array()


def polar_plot(series, radius, size=(480, 300), title="", marks=(), rings=None):
    """Polar curves in the upper half disk: each series is (label, theta (K,) radians from the
    vertical N, positive to the right, r (K,), colour[, dashed]), ``radius`` the value at the
    rim; ``marks`` [(theta, text, colour)] are rays from the centre (N, R, V, L); ``rings``
    [(r, text)] the circles drawn (default: quarters of the radius, labelled by value).
    Returns (H, W, 3) float."""
    canvas = _Canvas(size)
    cx, cy = size[0] / 2, size[1] - 26
    scale = min(size[0] / 2 - 20, size[1] - 60) / radius

    def at(theta, r):
        return cx + r * scale * np.sin(theta), cy - r * scale * np.cos(theta)

    for value, text in rings or [(f * radius, f"{f * radius:.3g}") for f in (0.25, 0.5, 0.75, 1.0)]:
        r = value * scale
        canvas.arc([cx - r, cy - r, cx + r, cy + r], 180, 360, GRID if value < radius else INK)
        canvas.text((cx + r, cy + 4), text, anchor="mt")
    canvas.line([(cx - radius * scale, cy), (cx + radius * scale, cy)], INK)
    for theta, text, colour in marks:
        canvas.line([(cx, cy), at(theta, radius * 1.04)], colour)
        canvas.text(at(theta, radius * 1.1), text, colour, anchor="mm")
    for _, theta, r, colour, *dashed in series:
        xs, ys = at(np.asarray(theta), np.clip(r, 0, radius))
        canvas.line(list(zip(xs, ys)), colour, 2, bool(dashed and dashed[0]))
    canvas.legend(series, 8, 24)
    canvas.text((8, 6), title)
    return canvas.array()
