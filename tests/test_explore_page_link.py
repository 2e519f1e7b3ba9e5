"""The state in the address, in headless Chromium: after each change the address bar holds the
state's link (the session's token kept); a page opened at such an address shows that state; the
"copy link" button copies the address."""

from urllib.parse import parse_qsl, urlsplit

import numpy as np

import shadelab
from shadelab.explore import lessons, link
from shadelab.explore.state import ExplorerState
from shadelab.image import encode

from explore_page import (browser, server, close_page, drag, needs_chromium, open_page, record_messages,  # noqa: F401
                          messages_sent, scene_with, serving, settled, shown, shown_size, sized)

pytestmark = needs_chromium


def query_of(page):
    return parse_qsl(urlsplit(page.url).query)


def test_the_address_follows_the_state_and_keeps_the_token(browser, server):
    token = dict(parse_qsl(urlsplit(server).query))["token"]
    page = open_page(browser, server)
    settled(page)
    assert query_of(page) == [("token", token)], "the scene as started: no state in the address"
    drag(page, "materials.left.ks", [0.5, 0.3])
    page.wait_for_function("() => location.search.includes('materials.left.ks=0.3')")
    settled(page)
    state = ExplorerState(scene_with())
    state.set("materials.left.ks", 0.3)
    assert query_of(page) == [("token", token), *parse_qsl(link.query(state))]
    page.select_option("#view", "specular")
    page.wait_for_function("() => location.search.includes('view=specular')")
    close_page(page)


def test_a_page_opened_at_a_link_shows_its_state(browser, server):
    state = ExplorerState(scene_with())
    lessons.open_lesson(state, "slide14_specular")
    state.set("materials.right.n", 200.0)
    query = link.query(state)
    assert query.startswith("lesson=slide14_specular&") and "materials.right.n=200" in query
    page = open_page(browser, f"{server}&{query}")
    page.wait_for_function("() => window.explorer.lesson && window.explorer.lesson.name === 'slide14_specular'")
    settled(page)
    assert page.input_value('[data-field="materials.right.n"] input[type=number]') == "200"
    assert np.array_equal(shown(page), encode(shadelab.render(sized(state.scene, *shown_size(page)))))
    assert urlsplit(page.url).query.endswith(query), "the address still holds the state"

    record_messages(page)
    page.click("#copy-link")
    page.wait_for_function("() => window.explorer.copied")
    assert page.evaluate("window.explorer.copied") == page.url
    assert not messages_sent(page), "copying asks the server nothing"
    close_page(page)


def test_a_refused_link_says_why_and_shows_the_scene_as_started(browser, server):
    page = open_page(browser, f"{server}&materials.left.ks=5")
    page.wait_for_selector("#error:not([hidden])")
    assert page.inner_text("#error") == "materials.left.ks: must be between 0 and 1, got 5"
    settled(page)
    assert np.array_equal(shown(page), encode(shadelab.render(sized(scene_with(), *shown_size(page)))))
    page.wait_for_function("() => !window.explorer.rendering")
    assert "rendering" not in page.inner_text("#status")

    # the order that left "rendering..." on: the link refused while the picture before it is on its
    # way, a first smaller frame of that picture, then its full frame
    state = page.evaluate("""async () => {
        const {describeFrame, expectPicture, pictureSettled} = await import("/static/frames.js");
        const ctx = window.explorer.ctx, before = window.explorer.seq + 1, refused = before + 1;
        const header = (partial) => ({seq: before, slot: "main", width: partial ? 40 : 320, height: partial ? 18 : 150,
                                      full: [320, 150], preview: false, partial, ms: 10});
        expectPicture(ctx, before);
        expectPicture(ctx, refused);
        pictureSettled(ctx, refused);           // the link's error
        describeFrame(ctx, header(true));
        const during = window.explorer.rendering;
        describeFrame(ctx, header(false));
        return {during, after: window.explorer.rendering, status: document.getElementById("status").textContent,
                badge: document.getElementById("rendering").textContent};
    }""")
    assert state["during"] and not state["after"] and state["badge"] == ""
    assert state["status"].startswith("320 \u00d7 150 pixels, rendered in")
    close_page(page)
