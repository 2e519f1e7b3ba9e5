"""The page's messages, as the explorer reads them and writes its replies.

A message is one JSON object, ``{"op": ..., "seq": ..., ...}``, with the keys of its operation
(``MESSAGES``); ``seq`` is the page's count of its messages, given back in the replies. It is
read as JSON with its numbers within what a float holds, nested at most MAX_NESTING deep and at
most MAX_MESSAGE characters long (an upload, which carries its files, MAX_UPLOAD_MESSAGE); any
other is refused with a SceneError naming its field. Replies are ``jsonable``.
"""

import json
import math
import sys
from pathlib import Path

import numpy as np

from ..scene.edit import field_name
from ..scene.fields import SceneError, quoted
from ..scene.scene import SHADING_MODES
from .display import DISPLAY_KEYS

MAX_MESSAGE = 64 * 1024      # characters of a message
MAX_UPLOAD = 16 * 1024 * 1024      # bytes of the files of one upload, together (and so of each)
MAX_UPLOAD_FILES = 16              # files in one upload
MAX_UPLOAD_MESSAGE = 4 * MAX_UPLOAD // 3 + MAX_MESSAGE     # characters of an upload's message (base64)
MAX_NESTING = 3              # levels of lists and objects in a message, the message itself the first
MAX_WHOLE = 2 ** 53          # the largest whole number of a message (every one up to it is exact as a float)
# The keys each operation's message may hold, besides "op" and "seq".
MESSAGES = {"set": ("field", "value", "preview"), "display": DISPLAY_KEYS, "add_light": (),
            "remove_light": ("index",), "open": ("path",), "reset": (), "probe": ("x", "y", "shading"), "profile": ("from", "to"),
            "scene_toml": (), "png": (), "camera": ("orbit", "pan", "zoom", "reset", "preview"),
            "lessons": (), "lesson": ("name", "panel"), "upload": ("files",), "link": ("query",), "hello": ()}


def parse_message(text):
    """One text message of the page -> a dict with an "op" and only the keys of that operation
    (``MESSAGES``), its numbers within what a float holds (a whole number within 2^53), nested
    at most MAX_NESTING deep, at most MAX_MESSAGE characters long (an upload MAX_UPLOAD_MESSAGE);
    a SceneError naming the field otherwise."""
    if not isinstance(text, str):
        raise SceneError("expected a text message holding a JSON object", "message")
    if len(text) > MAX_UPLOAD_MESSAGE:
        raise SceneError(f"too long ({len(text)} characters, at most {MAX_MESSAGE}, an upload at most "
                         f"{MAX_UPLOAD_MESSAGE})", "message")
    try:
        message = parse_json(text)
    except json.JSONDecodeError as error:
        raise SceneError(f"malformed JSON: {error}", "message") from None
    except RecursionError:
        raise SceneError(f"nested too deeply (at most {MAX_NESTING} levels)", "message") from None
    if len(text) > MAX_MESSAGE and not (isinstance(message, dict) and message.get("op") == "upload"):
        raise SceneError(f"too long ({len(text)} characters, at most {MAX_MESSAGE})", "message")
    if not isinstance(message, dict) or not isinstance(message.get("op"), str):
        raise SceneError('expected a JSON object with an "op", as {"op": "set", "field": ..., "value": ...}',
                         "message")
    op = message["op"]
    if op not in MESSAGES:
        raise unknown_operation(op)
    for key, value in message.items():
        field = field_name(message["field"] if key == "value" and isinstance(message.get("field"), str) else key)
        if key not in MESSAGES[op] and key not in ("op", "seq"):
            raise SceneError(f"unknown key (expected one of {', '.join(('op', 'seq', *MESSAGES[op]))})", field)
        check_json(value, field)
    for key, kind in (("seq", int), ("preview", bool)):
        if message.get(key) is not None and (not isinstance(message[key], kind) or
                                              (kind is int and isinstance(message[key], bool))):
            raise SceneError(f"expected {'a whole number' if kind is int else 'true or false'}, got "
                             f"{shown_value(message[key])}", key)
    if message.get("shading") is not None:
        choice(message["shading"], "shading", SHADING_MODES)
    return message


def parse_json(text):
    """The value of JSON ``text``, a number that no float holds left as an _Unrepresentable (its
    text) for ``check_json`` to refuse; json.JSONDecodeError or RecursionError otherwise."""
    return json.loads(text, parse_int=_whole, parse_float=_real, parse_constant=_Unrepresentable)


class _Unrepresentable(str):
    """A number of a message that no float holds (its text), which ``check_json`` refuses."""


def _whole(text):
    digits = len(text.lstrip("-"))
    return int(text) if digits <= 16 and abs(int(text)) <= MAX_WHOLE else _Unrepresentable(text)


def _real(text):
    value = float(text)
    return value if math.isfinite(value) else _Unrepresentable(text)


def check_json(value, field):
    """SceneError naming ``field`` for a number in ``value`` that no float holds, or for
    lists and objects nested deeper than MAX_NESTING (the message itself the first level)."""
    stack = [(value, 2)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, _Unrepresentable):
            digits = len(value.lstrip("-"))
            if value.lstrip("-").isdigit():
                raise SceneError(f"a whole number of {digits} digits is too large to compute with "
                                 f"(at most 2^53 = {MAX_WHOLE})", field)
            if value[-1:].isdigit():
                raise SceneError(f"{shown_value(str(value))} is too large a number (at most {sys.float_info.max:g})",
                                 field)
            raise SceneError(f"expected a finite number, got {value}", field)
        if isinstance(value, (list, dict)):
            if depth > MAX_NESTING:
                raise SceneError(f"nested too deeply (at most {MAX_NESTING} levels)", field)
            stack.extend((item, depth + 1) for item in (value.values() if isinstance(value, dict) else value))


def unknown_operation(op):
    """The SceneError of an operation ``op`` that no message has."""
    return SceneError(f"unknown operation {shown_value(op)} (expected one of {', '.join(MESSAGES)})", "op")


def shown_value(value):
    """A value of a message as an error shows it, on one line: as JSON writes it (a string
    quoted and escaped), at most 60 characters of it."""
    text = value if isinstance(value, str) else json.dumps(value)
    text = text[:60] + ("..." if len(text) > 60 else "")
    return quoted(text) if isinstance(value, str) else text


def required(message, key, kind):
    """``message[key]``, refused when missing or not of ``kind`` (int: a whole number, not a bool)."""
    if key not in message:
        raise SceneError("missing", key)
    if not isinstance(message[key], kind) or (kind is int and isinstance(message[key], bool)):
        raise SceneError(f"expected {'a whole number' if kind is int else 'a string'}, got "
                         f"{shown_value(message[key])}", key)
    return message[key]


def choice(value, field, options):
    """``value``, refused naming ``field`` unless it is one of the strings ``options``."""
    if not isinstance(value, str) or value not in options:
        raise SceneError(f"expected one of {' | '.join(options)}, got {shown_value(value)}", field)
    return value


def jsonable(value):
    """``value`` with numpy arrays and numbers as lists and floats, ready for JSON; a number
    that is not finite (a directional light's distance) becomes the string "inf" or "nan"."""
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in list(value)]
    if isinstance(value, (np.integer, np.bool_)):
        return value.item()
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else ("nan" if value != value else "inf" if value > 0 else "-inf")
    if isinstance(value, Path):
        return str(value)
    return value
