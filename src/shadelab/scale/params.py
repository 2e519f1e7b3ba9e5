"""The values ``--set KEY=VALUES`` gives one field of a scene, KEY its path as errors name fields
(``materials.left.n``, ``lights[0].intensity``, ``camera.position``, ``render.shading``).

Each value is written as in a scene file (``0.5``, ``[0, 0, 6]``, ``"a, b"``, ``true``) or as a
bare word (``phong``). VALUES is one of

- ``a,b,c``: those values, for a sweep (one value: the field set once);
- ``a:b:k``: k evenly spaced values from a to b inclusive (numbers, or vectors of one length,
  component by component), to 12 significant digits, whole numbers where a and b are and the
  value is;
- ``a..b``: for an animation, a at its first frame and b at its last, linearly in between
  (vectors component by component); a field that holds a whole number takes the nearest one.
"""

import tomllib
from dataclasses import dataclass
from numbers import Real

from ..scene.fields import SceneError, quoted
from ..scene.file import _check_nesting

RANGE = "a:b:k, k evenly spaced values from a to b"
DIGITS = 12      # significant digits of a range's values
MAX_FRAMES = 1_000_000      # the most frames of a sweep (values combined) or an animation


@dataclass(frozen=True)
class Span:
    """A field's value going from ``start`` at an animation's first frame to ``end`` at its last."""

    start: object
    end: object

    def at(self, t, whole=False):
        """The value at t in [0, 1]: (1 - t) start + t end (exactly start at 0 and end at 1),
        rounded to the nearest whole number when ``whole``."""
        value = _map(lambda a, b: (1 - t) * a + t * b, self.start, self.end)
        return _map(lambda v, _: int(round(v)), value, value) if whole else value


@dataclass(frozen=True)
class Setting:
    """One ``--set``: the field's path, and its values (a list) or its Span."""

    key: str
    values: list = None
    span: Span = None


def parse_setting(text):
    """``KEY=VALUES`` as a Setting; a SceneError names the key (or ``--set``) otherwise."""
    key, equals, written = text.partition("=")
    key = key.strip()
    if not equals or not key:
        raise SceneError(f"expected KEY=VALUES (as materials.left.n=1,5,20), got {quoted(text)}", "--set")
    span = _span(written, key)
    if span is not None:
        return Setting(key, span=span)
    items = _split(written, ",")
    if any(not item.strip() for item in items):
        raise SceneError(f"a value of {quoted(written)} is empty (values are separated by commas)", key)
    values = []
    for item in items:
        values.extend(_range(item, key) if _split(item, ":")[1:] else [_value(item, key)])
        if len(values) > MAX_FRAMES:
            raise SceneError(f"more than {MAX_FRAMES:,} values", key)
    return Setting(key, values=values)


def sweep_values(settings):
    """{key: [values]} of a sweep's Settings, in their order; a Span or a key given twice is
    refused."""
    values = {}
    for setting in _once(settings):
        if setting.span is not None:
            raise SceneError("a..b goes from a to b over an animation's frames (shadelab animate); a sweep takes "
                             f"a list a,b,c or a range {RANGE}", setting.key)
        values[setting.key] = setting.values
    return values


def animation_values(settings):
    """{key: Span or value} of an animation's Settings: a Span, or one value that every frame
    has; a list or a key given twice is refused."""
    values = {}
    for setting in _once(settings):
        if setting.span is None and len(setting.values) != 1:
            raise SceneError(f"an animation takes one value or a..b (from a at the first frame to b at the last), "
                             f"got {len(setting.values)} values", setting.key)
        values[setting.key] = setting.span if setting.span is not None else setting.values[0]
    return values


def label(value):
    """A value as a label or a CSV cell shows it: ``20``, ``0.25``, ``[0, 0, 6]``, ``phong``."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, Real):
        return str(value) if isinstance(value, int) or not float(value).is_integer() else str(int(value))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(label(v) for v in value) + "]"
    return str(value)


def plain(value):
    """``value`` as a scene file would hold it: NumPy's arrays as lists, its scalars as Python's."""
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def _once(settings):
    seen = set()
    for setting in settings:
        if setting.key in seen:
            raise SceneError("given twice (one --set per key)", setting.key)
        seen.add(setting.key)
        yield setting


def _split(text, separator):
    """``text`` split at each ``separator`` outside strings and brackets."""
    parts, depth, quote, start, i = [], 0, None, 0, 0
    while i < len(text):
        char = text[i]
        if quote:
            if char == "\\" and quote == '"':
                i += 1
            elif char == quote:
                quote = None
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif depth == 0 and text.startswith(separator, i):
            parts.append(text[start:i])
            start = i + len(separator)
            i = start
            continue
        i += 1
    return parts + [text[start:]]


def _toml(text, key):
    """The TOML value ``text``, its nesting bounded as a scene file's is (tomllib recurses
    once per level); a SceneError naming ``key`` where it nests too deep."""
    try:
        _check_nesting(f"value = {text}")
    except SceneError as error:
        raise SceneError(error.reason, key) from None
    return tomllib.loads(f"value = {text}")["value"]



def _value(text, key):
    """One value: TOML's, else a bare word (a string)."""
    text = text.strip()
    try:
        return _toml(text, key)
    except SceneError:
        raise
    except ValueError:       # TOMLDecodeError, or an integer of more digits than Python converts
        if text[:1] in "[{\"'":
            raise SceneError(f"malformed value {quoted(text)} (expected a value as a scene file writes it)",
                             key) from None
        return text


def _numeric(value):
    """Whether ``value`` is a number or a list of numbers (not booleans)."""
    if isinstance(value, list):
        return bool(value) and all(_numeric(v) and not isinstance(v, list) for v in value)
    return isinstance(value, Real) and not isinstance(value, bool)


def _range(text, key):
    """The values of ``a:b:k``."""
    parts = _split(text, ":")
    malformed = SceneError(f"malformed range {quoted(text.strip())} (expected {RANGE})", key)
    if len(parts) != 3:
        raise malformed
    start, end, count = (_value(part, key) for part in parts)
    if not (_numeric(start) and _numeric(end) and _same_shape(start, end)):
        raise malformed
    if isinstance(count, bool) or not isinstance(count, int) or not 2 <= count <= MAX_FRAMES:
        raise SceneError(f"malformed range {quoted(text.strip())} (k, the number of values, must be a whole number "
                         f"from 2 to {MAX_FRAMES:,})", key)
    return [_map(lambda a, b, i=i: _even(a, b, i, count), start, end) for i in range(count)]


def _even(a, b, i, count):
    """Value i of ``count`` evenly spaced from a to b, to DIGITS significant digits (an int
    where a and b are and the value is whole)."""
    value = float(f"{((count - 1 - i) * a + i * b) / (count - 1):.{DIGITS}g}")
    return int(value) if isinstance(a, int) and isinstance(b, int) and value.is_integer() else value


def _span(text, key):
    """The Span of ``a..b``, or None where ``text`` is not one (a path such as ``../a.obj``)."""
    parts = _split(text, "..")
    if len(parts) == 1:
        return None
    first = _quiet_value(parts[0], key)
    if not _numeric(first):
        return None
    return span(first, _quiet_value("..".join(parts[1:]), key) if len(parts) == 2 else None, key, text.strip())


def span(start, end, key, text=None):
    """The Span from ``start`` to ``end`` of the field ``key``, numbers or vectors of one length;
    else a SceneError (naming the span as ``text`` wrote it)."""
    if not (_numeric(start) and _numeric(end) and _same_shape(start, end)):
        shown = quoted(text) if text is not None else f"({label(start)}, {label(end)})"
        raise SceneError(f"malformed interpolation {shown} (expected a..b, from a at the first frame to b at the "
                         "last: numbers, or vectors of one length)", key)
    return Span(start, end)


def _quiet_value(text, key):
    try:
        return _toml(text.strip(), key)
    except SceneError:
        raise
    except ValueError:       # TOMLDecodeError, or an integer of more digits than Python converts
        return None


def _same_shape(a, b):
    return isinstance(a, list) == isinstance(b, list) and (not isinstance(a, list) or len(a) == len(b))


def _map(function, a, b):
    """function(a, b), component by component where they are vectors."""
    if isinstance(a, list):
        return [function(x, y) for x, y in zip(a, b)]
    return function(a, b)


def is_whole(value):
    """Whether a field's current ``value`` is a whole number (a Span gives it whole numbers)."""
    return isinstance(value, int) and not isinstance(value, bool)
