"""The page's messages as the explorer reads them (``explore/protocol.py``): malformed ones and
unknown operations refused naming their field, and replies ready for JSON."""

import json
from pathlib import Path

import numpy as np
import pytest

import shadelab
from shadelab.explore.protocol import jsonable, parse_message

from explore_scene import state  # noqa: F401


@pytest.mark.parametrize("text, message", [
    ("{not json", "message: malformed JSON"), ("[1, 2]", 'expected a JSON object with an "op"'),
    ('{"field": "x"}', 'with an "op"'), (b"\x89PNG", "expected a text message"),
    ("{" + " " * 70000 + "}", "too long"),
])


def test_malformed_messages_are_refused(text, message):
    with pytest.raises(shadelab.SceneError, match=message):
        parse_message(text)


def test_unknown_operations_are_refused(state):
    with pytest.raises(shadelab.SceneError, match='op: unknown operation "explode"'):
        state.handle({"op": "explode"})
    with pytest.raises(shadelab.SceneError, match="field: missing"):
        state.handle({"op": "set", "value": 1})


def test_a_reply_holds_numpy_s_numbers_paths_and_infinities_as_json_does():
    value = jsonable({"d": np.float32(np.inf), "n": np.int64(3), "lit": np.bool_(True), "v": np.array([0.5, -np.inf]),
                      "nan": float("nan"), "path": Path("a/b.toml"), "pair": (1, 2)})
    assert value == {"d": "inf", "n": 3, "lit": True, "v": [0.5, "-inf"], "nan": "nan", "path": "a/b.toml",
                     "pair": [1, 2]}
    assert type(value["n"]) is int and type(value["v"][0]) is float and type(value["lit"]) is bool
    json.dumps(value, allow_nan=False)
