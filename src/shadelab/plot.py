"""Plots drawn as pictures with Pillow alone: curves over axes, and polar curves in a half disk.

Each returns an (H, W, 3) float array in [0, 1], to be written as it is (``Image(..., "linear")``).
A series is (label, x (K,), y (K,), colour), colour an RGB triple of 0..255.
"""

import math

import numpy as np

BACKGROUND = (250, 250, 247)
INK = (40, 40, 40)
GRID = (215, 215, 210)
COLOURS = ((200, 60, 50), (40, 100, 200), (60, 150, 70), (200, 140, 30), (140, 70, 170), (30, 160, 160),
           (120, 120, 120))
MARGIN = (56, 18, 34, 44)          # left, right, top, bottom


def _canvas(size):
    from PIL import Image, ImageDraw, ImageFont

    picture = Image.new("RGB", size, BACKGROUND)
    return picture, ImageDraw.Draw(picture), ImageFont.load_default(size=12)


def _ticks(low, high, count=5):
    """Round tick values covering [low, high]."""
    step = (high - low) / count
    magnitude = 10.0 ** math.floor(math.log10(step))
    step = min((m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= step), default=step)
    return np.arange(math.ceil(low / step) * step, high + step * 1e-9, step)


def _legend(draw, font, series, x, y):
    for label, _, _, colour in series:
        draw.line([(x, y + 7), (x + 18, y + 7)], fill=colour, width=3)
        draw.text((x + 24, y), label, fill=INK, font=font)
        y += 16


def line_plot(series, x_range, y_range, size=(480, 320), title="", x_label="", y_label="", markers=()):
    """Curves over axes x_range, y_range ((low, high) each), with a legend at the top right and
    ``markers`` [(x, text)]: vertical lines. Returns (H, W, 3) float."""
    picture, draw, font = _canvas(size)
    left, right, top, bottom = MARGIN
    width, height = size[0] - left - right, size[1] - top - bottom
    (x0, x1), (y0, y1) = x_range, y_range

    def at(x, y):
        return left + (x - x0) / (x1 - x0) * width, top + (1 - (y - y0) / (y1 - y0)) * height

    for tick in _ticks(x0, x1):
        px, _ = at(tick, y0)
        draw.line([(px, top), (px, top + height)], fill=GRID)
        draw.text((px, top + height + 4), f"{tick:g}", fill=INK, font=font, anchor="mt")
    for tick in _ticks(y0, y1):
        _, py = at(x0, tick)
        draw.line([(left, py), (left + width, py)], fill=GRID)
        draw.text((left - 4, py), f"{tick:g}", fill=INK, font=font, anchor="rm")
    draw.rectangle([left, top, left + width, top + height], outline=INK)
    for x, text in markers:
        px, _ = at(x, y0)
        draw.line([(px, top), (px, top + height)], fill=INK, width=1)
        draw.text((px + 3, top + 3), text, fill=INK, font=font)
    for _, xs, ys, colour in series:
        points = [at(x, y) for x, y in zip(xs, np.clip(ys, y0, y1))]
        draw.line(points, fill=colour, width=2, joint="curve")
    _legend(draw, font, series, left + width - 150, top + 6)
    draw.text((left, 2), title, fill=INK, font=font)
    draw.text((4, top - 15), y_label, fill=INK, font=font)
    draw.text((left + width / 2, size[1] - 14), x_label, fill=INK, font=font, anchor="mt")
    return np.asarray(picture, dtype=np.float64) / 255.0


def polar_plot(series, radius, size=(480, 300), title="", marks=()):
    """Polar curves in the upper half disk: each series is (label, theta (K,) radians from the
    vertical N, positive to the right, r (K,), colour), ``radius`` the value at the rim;
    ``marks`` [(theta, text, colour)] are rays from the centre (N, R, V, L). Returns (H, W, 3)."""
    picture, draw, font = _canvas(size)
    cx, cy = size[0] / 2, size[1] - 26
    scale = min(size[0] / 2 - 20, size[1] - 60) / radius

    def at(theta, r):
        return cx + r * scale * np.sin(theta), cy - r * scale * np.cos(theta)

    for fraction in (0.25, 0.5, 0.75, 1.0):
        r = fraction * radius * scale
        draw.arc([cx - r, cy - r, cx + r, cy + r], 180, 360, fill=GRID if fraction < 1 else INK)
        draw.text((cx + r, cy + 4), f"{fraction * radius:.3g}", fill=INK, font=font, anchor="mt")
    draw.line([(cx - radius * scale, cy), (cx + radius * scale, cy)], fill=INK)
    for theta, text, colour in marks:
        end = at(theta, radius * 1.04)
        draw.line([(cx, cy), end], fill=colour, width=1)
        draw.text(at(theta, radius * 1.1), text, fill=colour, font=font, anchor="mm")
    for _, theta, r, colour in series:
        xs, ys = at(np.asarray(theta), np.clip(r, 0, radius))
        draw.line(list(zip(xs, ys)), fill=colour, width=2, joint="curve")
    _legend(draw, font, series, 8, 24)
    draw.text((8, 6), title, fill=INK, font=font)
    return np.asarray(picture, dtype=np.float64) / 255.0
