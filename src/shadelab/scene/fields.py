"""SceneError and the field checks every scene part runs on its arguments.

A check names the field it rejects; the scene-file reader adds the file and the table
(``scene.toml: lights[1].direction: ...``), so one message serves the Python API and the CLI.
A message is always one line of printable text: a string from the input is shown quoted and
escaped (``quoted``), and any character that is not printable is escaped as it is written.

Numbers are bounded so that what a renderer computes from them stays finite in the float32
image and in Embree's float32 geometry: a coordinate, length or size is at most ``LENGTH``
(its square and the product of three stay far below float32's 3.4e38), an intensity,
radiance or ki at most ``RADIANCE`` (products with the ka, kd, ks, fatt and sums over
lights and samples of a render stay finite), an exponent at most ``EXPONENT``.
"""

import math
import re
from numbers import Real

import numpy as np

LENGTH = 1e9      # the largest coordinate or length (scene units); 1 / LENGTH the shortest one
RADIANCE = 1e6    # the largest intensity IL, Ia, background or emission ki
EXPONENT = 1e6    # the largest specular or spot exponent: x^n of an x rounded a few ulps above 1 stays near 1


class SceneError(ValueError):
    """A scene that cannot be rendered: ``source: field: reason`` on one line.

    ``field`` is the path of the offending key (``lights[1].direction``), ``source`` the scene
    file it came from; either may be absent.
    """

    def __init__(self, reason, field=None, source=None):
        self.reason, self.field, self.source = reason, field, source
        super().__init__(_printable(": ".join(str(part) for part in (source, field, reason) if part)))

    def within(self, prefix):
        """The same error with its field put inside the table ``prefix`` (``lights[1]``)."""
        if not self.field:
            return SceneError(self.reason, prefix, self.source)
        joiner = "" if self.field.startswith("[") else "."
        return SceneError(self.reason, f"{prefix}{joiner}{self.field}", self.source)

    def in_file(self, source):
        """The same error, naming the file it came from."""
        return SceneError(self.reason, self.field, str(source))


_ESCAPES = {"\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r", '"': '\\"', "\\": "\\\\"}


def _escape(char):
    code = ord(char)
    return _ESCAPES.get(char) or (f"\\u{code:04X}" if code <= 0xFFFF else f"\\U{code:08X}")


def _printable(text):
    """``text`` with each character that is not printable (line breaks, escape sequences,
    bidirectional controls) escaped."""
    return "".join(c if c.isprintable() else _escape(c) for c in text)


def quoted(text):
    """``text`` as a TOML basic string: in double quotes, with the quote, the backslash and
    every character that is not printable escaped (``"a\\nb"``), so that it reads on one line
    as it was written."""
    return '"' + "".join(c if c.isprintable() and c not in '"\\' else _escape(c) for c in str(text)) + '"'


def key(name):
    """A table key as TOML writes it: bare (``left``) where it may be, else quoted."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else quoted(name)


def _is_number(value):
    return isinstance(value, Real) and not isinstance(value, bool)


def _float(value, field):
    """float(value), or SceneError for an integer too large for a float."""
    try:
        return float(value)
    except OverflowError:
        raise SceneError(f"expected a finite number, got {_plain(value)}", field) from None


def number(value, field, low=None, high=None, low_open=False):
    """A finite real number in [low, high] (or (low, high] with ``low_open``)."""
    if not _is_number(value) and not (isinstance(value, np.ndarray) and value.shape == ()):
        raise SceneError(f"expected a number, got {describe(value)}", field)
    value = _float(value, field)
    if not math.isfinite(value):
        raise SceneError(f"expected a finite number, got {value}", field)
    if low is not None and (value < low or (low_open and value == low)):
        raise SceneError(_range_text(value, low, high, low_open), field)
    if high is not None and value > high:
        raise SceneError(_range_text(value, low, high, low_open), field)
    return value


def length(value, field, zero=False):
    """A length or size: a number in [1 / LENGTH, LENGTH], or also 0 with ``zero``."""
    value = number(value, field, 0.0, low_open=not zero)
    if value > LENGTH:
        raise SceneError(f"must be at most {_plain(LENGTH)}, got {_plain(value)}", field)
    if 0 < value < 1 / LENGTH:
        raise SceneError(f"must be {'0 or ' if zero else ''}at least {1 / LENGTH:g}, got {_plain(value)}", field)
    return value


def integer(value, field, low=None, high=None):
    """A whole number in [low, high]."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise SceneError(f"expected a whole number, got {describe(value)}", field)
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise SceneError(_range_text(value, low, high, False), field)
    return value


def _triple(value, field, expected):
    """Three finite numbers as a (3,) float array; ``expected`` names what else was wanted."""
    if not ((isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim == 1))
            and len(value) == 3 and all(_is_number(v) for v in value)):
        raise SceneError(f"expected {expected}, got {describe(value)}", field)
    array = np.array([_float(v, field) for v in value])
    if not np.all(np.isfinite(array)):
        raise SceneError(f"expected finite numbers, got {describe(value)}", field)
    return array


def vector3(value, field, nonzero=False):
    """Three numbers within [-LENGTH, LENGTH] as a (3,) float array; ``nonzero`` (a direction)
    also rejects the zero vector and one too short to give a direction in floating point."""
    array = _triple(value, field, "a list of 3 numbers")
    if np.any(np.abs(array) > LENGTH):
        raise SceneError(f"each coordinate must be between -{_plain(LENGTH)} and {_plain(LENGTH)}, "
                         f"got {describe(value)}", field)
    if nonzero and not np.any(array):
        raise SceneError("must not be the zero vector (it has no direction)", field)
    if nonzero and np.max(np.abs(array)) < 1 / LENGTH:
        raise SceneError(f"is too short to give a direction (some coordinate must be at least {1 / LENGTH:g} "
                         f"in size), got {describe(value)}", field)
    return array


def rgb(value, field, low=0.0, high=None):
    """A colour or intensity: a scalar (the same in all three channels) or [r, g, b], each in
    [low, high] (``high`` None: an intensity, at most RADIANCE)."""
    if _is_number(value):
        array = np.full(3, number(value, field), dtype=np.float64)
    else:
        array = _triple(value, field, "a number or a list of 3 numbers [r, g, b]")
    top = RADIANCE if high is None else high
    if np.any(array < low) or np.any(array > top):
        if high is not None:
            bounds = f"between {_plain(low)} and {_plain(high)}"
        else:
            bounds = f"at least {_plain(low)}" if np.any(array < low) else f"at most {_plain(RADIANCE)}"
        raise SceneError(f"each channel must be {bounds}, got {describe(value)}", field)
    return array


def choice(value, field, options):
    """One of a fixed set of names."""
    if not isinstance(value, str) or value not in options:
        listed = " | ".join(f'"{o}"' for o in options)
        raise SceneError(f"expected one of {listed}, got {describe(value)}", field)
    return value


def boolean(value, field):
    """true or false."""
    if not isinstance(value, (bool, np.bool_)):
        raise SceneError(f"expected true or false, got {describe(value)}", field)
    return bool(value)


def _range_text(value, low, high, low_open):
    value, low, high = _plain(value), _plain(low), _plain(high)
    if low is not None and high is not None:
        if low_open:
            return f"must be greater than {low} and at most {high}, got {value}"
        return f"must be between {low} and {high}, got {value}"
    if low is not None:
        return f"must be {'greater than' if low_open else 'at least'} {low}, got {value}"
    return f"must be at most {high}, got {value}"


def _plain(number):
    """A bound or value as a person writes it: 16384, 0.5, 1e-09; an integer of more than 15
    digits by its size."""
    if number is None:
        return number
    if isinstance(number, (int, np.integer)):
        if abs(number) < 10 ** 15:
            return number
        return f"an integer of about {round(int(number).bit_length() * math.log10(2))} digits"
    return int(number) if float(number).is_integer() and abs(number) < 1e15 else f"{number:g}"


def describe(value):
    """A value from the input as a message shows it: ``the string "big"``, ``[0, 1]``; strings
    quoted, lists by their first items, nothing nested written out."""
    if isinstance(value, str):
        return f"the string {quoted(value)}"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (list, tuple)) or (isinstance(value, np.ndarray) and value.ndim > 0):
        items = ", ".join(_short(v) for v in list(value)[:6])
        return f"[{items}{', ...' if len(value) > 6 else ''}]"
    return _short(value)


def _short(value):
    if isinstance(value, str):
        return quoted(value)
    if isinstance(value, (float, np.floating)):
        return f"{value:g}"
    if isinstance(value, (bool, np.bool_)):
        return str(value).lower()
    if isinstance(value, (int, np.integer)):
        return str(_plain(value))
    if isinstance(value, dict):
        return "{...}"
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[...]"
    return _printable(str(value))[:40]
