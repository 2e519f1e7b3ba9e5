"""Undo and redo on the explorer's page, in headless Chromium: each edit is a step (a drag one
step however many previews it sends), undo and redo walk back and forth through the states,
with their buttons and with Ctrl+Z and Ctrl+Shift+Z, and the picture follows."""

import numpy as np

import shadelab
from shadelab.image import encode

from explore_page import (browser, server, page, close_page, drag, needs_chromium, scene_with, settled,  # noqa: F401
                          shown, shown_size, sized, type_value)

pytestmark = needs_chromium
BOX = '[data-field="materials.left.ks"] input[type=number]'


def rendered(page, **left):
    return encode(shadelab.render(sized(scene_with(left=left) if left else scene_with(), *shown_size(page))))


def stepped(page, button):
    before = page.evaluate("window.explorer.seq")
    if button.startswith("#"):
        page.click(button)
    else:
        page.locator("#stage").click(position={"x": 5, "y": 5})
        page.keyboard.press(button)
    page.wait_for_function("(s) => window.explorer.seq > s", arg=before)
    settled(page)
    return page.evaluate("window.explorer.seq")


def test_undo_and_redo_walk_through_the_edits(page):
    settled(page)
    assert page.is_disabled("#undo") and page.is_disabled("#redo")
    type_value(page, "materials.left.ks", 0.1)
    settled(page)
    seq = drag(page, "materials.left.ks", [0.2, 0.25, 0.3])
    page.wait_for_function("() => location.search.includes('materials.left.ks=0.3')")
    settled(page)
    assert page.evaluate("window.explorer.history")["past"] == 2, "the drag is one step"

    seq = stepped(page, "#undo")
    assert page.input_value(BOX) == "0.1"
    assert np.array_equal(shown(page, after=seq), rendered(page, ks=0.1))
    seq = stepped(page, "Control+z")
    assert page.input_value(BOX) == "0.8" and page.is_disabled("#undo")
    assert np.array_equal(shown(page, after=seq), rendered(page))
    seq = stepped(page, "#redo")
    assert page.input_value(BOX) == "0.1"
    seq = stepped(page, "Control+Shift+z")
    assert page.input_value(BOX) == "0.3" and page.is_disabled("#redo")
    assert np.array_equal(shown(page, after=seq), rendered(page, ks=0.3))

    stepped(page, "#undo")
    type_value(page, "materials.left.ks", 0.5)          # a new edit after an undo: no redo past it
    settled(page)
    page.wait_for_function("() => window.explorer.history.future === 0")
    assert page.is_disabled("#redo")
