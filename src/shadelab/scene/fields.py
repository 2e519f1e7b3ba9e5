"""SceneError and the field checks every scene part runs on its arguments.

A check names the field it rejects; the scene-file reader adds the file and the table
(``scene.toml: lights[1].direction: ...``), so one message serves the Python API and the CLI.
"""

import math
from numbers import Real

import numpy as np


class SceneError(ValueError):
    """A scene that cannot be rendered: ``source: field: reason`` on one line.

    ``field`` is the path of the offending key (``lights[1].direction``), ``source`` the scene
    file it came from; either may be absent.
    """

    def __init__(self, reason, field=None, source=None):
        self.reason, self.field, self.source = reason, field, source
        super().__init__(": ".join(str(part) for part in (source, field, reason) if part))

    def within(self, prefix):
        """The same error with its field put inside the table ``prefix`` (``lights[1]``)."""
        if not self.field:
            return SceneError(self.reason, prefix, self.source)
        joiner = "" if self.field.startswith("[") else "."
        return SceneError(self.reason, f"{prefix}{joiner}{self.field}", self.source)

    def in_file(self, source):
        """The same error, naming the file it came from."""
        return SceneError(self.reason, self.field, str(source))


def _is_number(value):
    return isinstance(value, Real) and not isinstance(value, bool)


def number(value, field, low=None, high=None, low_open=False):
    """A finite real number in [low, high] (or (low, high] with ``low_open``)."""
    if not _is_number(value) and not (isinstance(value, np.ndarray) and value.shape == ()):
        raise SceneError(f"expected a number, got {_describe(value)}", field)
    value = float(value)
    if not math.isfinite(value):
        raise SceneError(f"expected a finite number, got {value}", field)
    if low is not None and (value < low or (low_open and value == low)):
        raise SceneError(_range_text(value, low, high, low_open), field)
    if high is not None and value > high:
        raise SceneError(_range_text(value, low, high, low_open), field)
    return value


def integer(value, field, low=None, high=None):
    """A whole number in [low, high]."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise SceneError(f"expected a whole number, got {_describe(value)}", field)
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise SceneError(_range_text(value, low, high, False), field)
    return value


def vector3(value, field, nonzero=False):
    """Three finite numbers as a (3,) float array; ``nonzero`` also rejects the zero vector."""
    if isinstance(value, (list, tuple, np.ndarray)) and len(value) == 3 and all(
        _is_number(v) or isinstance(v, np.floating) for v in np.asarray(value, dtype=object).ravel()
    ):
        array = np.asarray(value, dtype=np.float64)
        if not np.all(np.isfinite(array)):
            raise SceneError(f"expected finite numbers, got {_describe(value)}", field)
        if nonzero and not np.any(array):
            raise SceneError("must not be the zero vector (it has no direction)", field)
        return array
    raise SceneError(f"expected a list of 3 numbers, got {_describe(value)}", field)


def rgb(value, field, low=0.0, high=None):
    """A colour or intensity: a scalar (the same in all three channels) or [r, g, b]."""
    if _is_number(value):
        array = np.full(3, number(value, field), dtype=np.float64)
    else:
        try:
            array = vector3(value, field)
        except SceneError:
            raise SceneError(
                f"expected a number or a list of 3 numbers [r, g, b], got {_describe(value)}", field
            ) from None
    if np.any(array < low) or (high is not None and np.any(array > high)):
        bounds = f"between {low:g} and {high:g}" if high is not None else f"at least {low:g}"
        raise SceneError(f"each channel must be {bounds}, got {_describe(value)}", field)
    return array


def choice(value, field, options):
    """One of a fixed set of names."""
    if not isinstance(value, str) or value not in options:
        listed = " | ".join(f'"{o}"' for o in options)
        raise SceneError(f"expected one of {listed}, got {_describe(value)}", field)
    return value


def boolean(value, field):
    """true or false."""
    if not isinstance(value, (bool, np.bool_)):
        raise SceneError(f"expected true or false, got {_describe(value)}", field)
    return bool(value)


def _range_text(value, low, high, low_open):
    value, low, high = _plain(value), _plain(low), _plain(high)
    if low is not None and high is not None:
        return f"must be between {low} and {high}, got {value}"
    if low is not None:
        return f"must be {'greater than' if low_open else 'at least'} {low}, got {value}"
    return f"must be at most {high}, got {value}"


def _plain(number):
    """A bound or value as a person writes it: 16384, 0.5, 1e-09."""
    if number is None or isinstance(number, (int, np.integer)):
        return number
    return int(number) if float(number).is_integer() and abs(number) < 1e15 else f"{number:g}"


def _describe(value):
    if isinstance(value, str):
        return f'the string "{value}"'
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, (list, tuple, np.ndarray)):
        items = ", ".join(_short(v) for v in list(value)[:6])
        return f"[{items}{', ...' if len(value) > 6 else ''}]"
    return _short(value)


def _short(value):
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)
