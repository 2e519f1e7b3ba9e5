"""The lessons on the explorer's page, in headless Chromium: the lecture's figures in a list,
each opening its scene with its caption and the fields its panels vary highlighted; next and
previous walk through the panels and the lessons in the lecture's order."""

import re

import numpy as np
import pytest

import shadelab
from shadelab.explore import lessons
from shadelab.explore.state import ExplorerState
from shadelab.figures import FIGURES
from shadelab.image import encode

from explore_page import (browser, server, close_page, messages_sent, needs_chromium, open_page, record_messages,  # noqa: F401
                          scene_with, serving, settled, shown, shown_size, sized)

pytestmark = needs_chromium


@pytest.fixture
def page(browser, server):
    page = open_page(browser, server)
    page.wait_for_function("() => window.explorer.lessons")
    settled(page)
    record_messages(page)
    yield page
    close_page(page)


def lesson_scene(name, panel=0):
    state = ExplorerState(scene_with())
    lessons.open_lesson(state, name, panel)
    return state


def highlighted(page):
    return page.evaluate("() => [...document.querySelectorAll('.row.lesson-field')].map((r) => r.dataset.row)")


def test_the_list_is_the_lecture_s_figures_in_order(page):
    assert page.evaluate("window.explorer.lessons") == list(FIGURES)
    options = page.evaluate("() => [...document.querySelectorAll('#lesson option')].map((o) => o.value)")
    assert options == ["", *FIGURES]
    assert page.is_hidden("#lesson-caption") and page.is_disabled("#lesson-previous") and page.is_enabled("#lesson-next")


def test_a_lesson_opens_its_scene_with_its_caption_and_fields(page):
    name = "slide14_specular"
    listed = next(item for item in lessons.listing() if item["name"] == name)
    page.select_option("#lesson", name)
    page.wait_for_function("(name) => window.explorer.lesson && window.explorer.lesson.name === name", arg=name)
    sent = messages_sent(page, "lesson")
    assert sent == [{"op": "lesson", "name": name, "seq": sent[0]["seq"]}]
    settled(page)
    caption = page.inner_text("#lesson-caption")
    assert caption.startswith(f"{listed['title']}: ") and f"panel 1 of {len(listed['panels'])}" in caption
    fields = [f for f in listed["fields"] if page.locator(f'[data-row="{f}"]').count()]
    assert fields and sorted(highlighted(page)) == sorted(fields), "the controls of the fields the slide varies"
    state = lesson_scene(name)
    assert state.display.view == "image"
    assert np.array_equal(shown(page, after=sent[0]["seq"]),
                          encode(shadelab.render(sized(state.scene, *shown_size(page)))))

    page.click("#lesson-next")
    page.wait_for_function("() => window.explorer.lesson.panel === 1")
    assert messages_sent(page, "lesson")[-1] == {"op": "lesson", "name": name, "panel": 1,
                                                 "seq": messages_sent(page, "lesson")[-1]["seq"]}
    assert f"panel 2 of {len(listed['panels'])}" in page.inner_text("#lesson-caption")
    page.click("#lesson-previous")
    page.wait_for_function("() => window.explorer.lesson.panel === 0")


def test_next_walks_past_a_lesson_s_last_panel_to_the_next_lesson(page):
    names = list(FIGURES)
    first = next(item for item in lessons.listing() if item["name"] == names[0])
    last_panel = len(first["panels"]) - 1
    page.evaluate("([name, panel]) => window.explorer.ctx.send({op: 'lesson', name, panel})", [names[0], last_panel])
    page.wait_for_function("(p) => window.explorer.lesson && window.explorer.lesson.panel === p", arg=last_panel)
    page.click("#lesson-next")
    page.wait_for_function("(name) => window.explorer.lesson.name === name", arg=names[1])
    assert messages_sent(page, "lesson")[-1]["panel"] == 0
    page.click("#lesson-previous")
    page.wait_for_function("([name, p]) => window.explorer.lesson.name === name && window.explorer.lesson.panel === p",
                           arg=[names[0], last_panel])
    page.click("#reset")                        # the lesson's scene without its edits: still the lesson
    settled(page)
    assert page.evaluate("window.explorer.lesson.name") == names[0] and page.is_visible("#lesson-caption")
    page.select_option("#lesson", "")
    page.wait_for_function("() => window.explorer.lesson === null")
    assert messages_sent(page)[-1] == {"op": "link", "query": "", "seq": messages_sent(page)[-1]["seq"]}
    assert page.is_hidden("#lesson-caption") and not highlighted(page)
    assert np.array_equal(shown(page, after=messages_sent(page)[-1]["seq"]),
                          encode(shadelab.render(sized(scene_with(), *shown_size(page))))), "the scene it started with"


def open_lesson(page, name, panel=0):
    page.evaluate("([name, panel]) => window.explorer.ctx.send({op: 'lesson', name, panel})", [name, panel])
    page.wait_for_function("([name, panel]) => window.explorer.lesson && window.explorer.lesson.name === name"
                           " && window.explorer.lesson.panel === panel", arg=[name, panel])


def test_the_caption_shows_the_values_as_the_controls_do(page):
    open_lesson(page, "attenuation")
    varies = page.inner_text("#lesson-caption .varies")
    listed = next(item for item in lessons.listing() if item["name"] == "attenuation")
    position = listed["values"][listed["fields"].index("lights[0].position")][0]
    assert "lights[0].attenuation ([1, 0, 0], [1, 0.25, 0], [1, 0.5, 0]" in varies, "vectors in brackets"
    assert f"lights[0].position ([{', '.join(str(round(v, 4)) for v in position)}]" in varies, "four decimals at most"
    assert not re.search(r"\d\.\d{5}", varies)


def in_sight(page, selector):
    """Whether the element is inside the box of the scrolling parameters (or the stage) on screen."""
    return page.evaluate("""(s) => {
        const e = document.querySelector(s), r = e.getBoundingClientRect();
        const box = (e.closest("aside") ?? document.getElementById("stage")).getBoundingClientRect();
        return r.top >= box.top && r.bottom <= box.bottom && r.top < innerHeight && e.closest("details")?.open !== false;
    }""", selector)


def test_what_a_lesson_highlights_is_opened_and_scrolled_to(page):
    page.evaluate("document.getElementById('controls').scrollTop = 0")
    open_lesson(page, "slide14_specular")
    rows = highlighted(page)
    assert len(rows) == 6 and in_sight(page, f'[data-row="{rows[0]}"]'), "the first highlighted row in sight"

    open_lesson(page, "terms")
    assert page.evaluate("document.getElementById('view').closest('label').classList.contains('lesson-field')"), \
        "the view chooser, which the lesson varies"

    open_lesson(page, "section95_shading")
    assert highlighted(page) == ["render.shading", "objects[*].subdivisions"], \
        "the tessellation beside the shading switch, not the first object's, folded away"
    assert in_sight(page, '[data-row="objects[*].subdivisions"]')
