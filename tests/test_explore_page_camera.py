"""The camera by hand on the explorer's page, in headless Chromium: a drag orbits (left button)
or pans (right button, or shift), the wheel zooms, two fingers pinch and pan; previews while the
hand moves, then one message with "preview": false; a click that does not move is a probe; the
picture shown is the scene under the camera the messages made."""

import numpy as np
import pytest

import shadelab
from shadelab.explore.state import ExplorerState
from shadelab.image import encode

from explore_page import (browser, server, close_page, messages_sent, needs_chromium, open_page, record_messages,  # noqa: F401
                          scene_with, serving, settled, shown, shown_size, sized)

pytestmark = needs_chromium


@pytest.fixture
def page(browser, server):
    page = open_page(browser, server)
    settled(page)
    record_messages(page)
    yield page
    close_page(page)


def centre(page):
    box = page.locator("#image-main").bounding_box()
    return box, box["x"] + box["width"] / 2, box["y"] + box["height"] / 2


def camera_after(messages):
    """The scene after the page's camera messages, applied as the server applies them."""
    state = ExplorerState(scene_with())
    for message in messages:
        state.handle(message)
    return state.scene


def shows_camera_of(page, messages):
    """The page's picture, once the last message's is shown, is the scene under those messages' camera."""
    picture = shown(page, after=messages[-1]["seq"])
    expected = encode(shadelab.render(sized(camera_after(messages), *shown_size(page))))
    return np.array_equal(picture, expected)


def test_a_drag_orbits_with_previews_then_one_final_message(page):
    box, x, y = centre(page)
    page.mouse.move(x, y)
    page.mouse.down()
    for step in range(1, 11):
        page.mouse.move(x + 12 * step, y + 3 * step)
        page.wait_for_timeout(20)
    page.mouse.up()
    settled(page)
    moves = messages_sent(page, "camera")
    assert len(moves) >= 2 and all(m["preview"] for m in moves[:-1]) and moves[-1]["preview"] is False
    assert set(moves[-1]) == {"op", "seq", "orbit", "preview"}
    yaw = sum(m["orbit"][0] for m in moves)
    pitch = sum(m["orbit"][1] for m in moves)
    assert yaw == pytest.approx(-120 / box["width"] * 180) and pitch == pytest.approx(30 / box["width"] * 180)
    assert not messages_sent(page, "probe"), "a drag is not a probe"
    assert shows_camera_of(page, moves)

    page.click("#reset-camera")
    settled(page)
    reset = messages_sent(page, "camera")[-1]
    assert reset == {"op": "camera", "reset": True, "seq": reset["seq"]}
    assert np.array_equal(shown(page, after=reset["seq"]), encode(shadelab.render(sized(scene_with(), *shown_size(page)))))


def test_a_click_that_does_not_move_is_a_probe(page):
    box, x, y = centre(page)
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 2, y + 1)          # a hand's tremor, below the move that starts a drag
    page.mouse.up()
    page.wait_for_function("() => window.explorer.probe")
    assert not messages_sent(page, "camera") and len(messages_sent(page, "probe")) == 1


@pytest.mark.parametrize("how", ["right", "shift"])
def test_a_right_or_shift_drag_pans(page, how):
    box, x, y = centre(page)
    page.mouse.move(x, y)
    if how == "shift":
        page.keyboard.down("Shift")
    page.mouse.down(button="right" if how == "right" else "left")
    for step in range(1, 6):
        page.mouse.move(x + 10 * step, y - 6 * step)
        page.wait_for_timeout(20)
    page.mouse.up(button="right" if how == "right" else "left")
    if how == "shift":
        page.keyboard.up("Shift")
    settled(page)
    moves = messages_sent(page, "camera")
    assert moves[-1]["preview"] is False and all("pan" in m and "orbit" not in m for m in moves)
    dx, dy = (sum(m["pan"][i] for m in moves) for i in (0, 1))
    assert dx == pytest.approx(50 / box["height"]) and dy == pytest.approx(30 / box["height"]), "the scene follows the hand"
    assert shows_camera_of(page, moves)


def test_the_wheel_zooms(page):
    box, x, y = centre(page)
    page.mouse.move(x, y)
    for _ in range(3):
        page.mouse.wheel(0, -100)
        page.wait_for_timeout(30)
    page.wait_for_function("() => window.sentMessages.some((m) => m.op === 'camera' && m.preview === false)")
    settled(page)
    moves = messages_sent(page, "camera")
    assert moves[-1]["preview"] is False and all(set(m) == {"op", "seq", "zoom", "preview"} for m in moves)
    assert np.prod([m["zoom"] for m in moves]) == pytest.approx(np.exp(300 / 500)), "wheel up magnifies"
    assert shows_camera_of(page, moves)


def test_two_fingers_pinch_and_pan(page):
    """Touch as pointer events (two pointers of type touch): their spread zooms, their middle pans."""
    box, x, y = centre(page)
    page.evaluate("""([x, y]) => {
        const image = document.querySelector("#image-main");
        const touch = (type, id, cx, cy) => image.dispatchEvent(new PointerEvent(type,
            {pointerId: id, pointerType: "touch", isPrimary: id === 1, clientX: cx, clientY: cy, bubbles: true, button: 0}));
        touch("pointerdown", 1, x - 20, y);
        touch("pointerdown", 2, x + 20, y);
        touch("pointermove", 1, x - 40 + 10, y - 10);     // the fingers 80 apart, their middle 10 right and up
        touch("pointermove", 2, x + 40 + 10, y - 10);
        return new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(() => {
            touch("pointerup", 1, x - 30, y - 10);
            touch("pointerup", 2, x + 50, y - 10);
            done();
        })));
    }""", [x, y])
    settled(page)
    moves = messages_sent(page, "camera")
    assert moves and moves[-1]["preview"] is False
    assert np.prod([m["zoom"] for m in moves]) == pytest.approx(2.0)
    assert sum(m["pan"][0] for m in moves) == pytest.approx(10 / box["height"])
    assert sum(m["pan"][1] for m in moves) == pytest.approx(10 / box["height"])
    assert not messages_sent(page, "probe")
    assert shows_camera_of(page, moves)
