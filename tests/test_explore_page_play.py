"""Play and large type on the explorer's page, in headless Chromium: play sweeps the slider last
under the pointer over its track as a hand would (its previews, in order), then lets it go where
it was; large type sets the explorer in a projector's size and the parameters still fit."""

from explore_page import (browser, server, page, close_page, messages_sent, needs_chromium, record_messages,  # noqa: F401
                          settled, shown)

pytestmark = needs_chromium


def test_play_sweeps_the_slider_under_the_pointer_and_lets_it_go_where_it_was(page):
    settled(page)
    assert page.is_disabled("#play")
    field = "materials.left.ks"
    page.hover(f'[data-field="{field}"] input[type=range]')
    assert page.evaluate(f"""document.querySelector('[data-row="{field}"]').classList.contains('play-target')""")
    record_messages(page)
    page.click("#play")
    page.wait_for_function("() => window.explorer.playing === false", timeout=30000)
    sets = [m for m in messages_sent(page, "set") if m["field"] == field]
    *sweep, back = [m["value"] for m in sets if m.get("preview")]
    assert len(sweep) >= 5 and sweep == sorted(sweep), "swept from one end to the other, in order"
    assert sweep[0] < 0.2 and sweep[-1] == 1 and back == 0.8
    assert not sets[-1]["preview"] and sets[-1]["value"] == 0.8, "let go where it was"
    shown(page, after=sets[-1]["seq"])
    assert page.input_value(f'[data-field="{field}"] input[type=number]') == "0.8"


def test_large_type_grows_the_explorer_and_the_parameters_still_fit(page):
    settled(page)
    page.click("#large-type")
    assert page.get_attribute("#large-type", "aria-pressed") == "true"
    sizes = page.evaluate("""() => [getComputedStyle(document.querySelector('.shadelab-explorer')).fontSize,
        getComputedStyle(document.querySelector('[data-row="materials.left.ka"] label')).fontSize]""")
    assert sizes[0] == "20px" and float(sizes[1].removesuffix("px")) >= 20
    assert page.evaluate("(() => { const a = document.getElementById('controls'); return a.scrollWidth <= a.clientWidth; })()")
    page.click("#large-type")
    assert page.evaluate("getComputedStyle(document.querySelector('.shadelab-explorer')).fontSize") == "14px"
