"""The page's term views are labelled from the server's table of terms (``model.TERMS``), in
the lecture's notation, and under the path tracer by what stands for the ambient term."""

from explore_page import browser, server, close_page, needs_chromium, open_page, settled, unfold  # noqa: F401

pytestmark = needs_chromium

LABELS = "() => Object.fromEntries([...document.querySelectorAll('#view option')].map((o) => [o.value, o.textContent]))"


def test_the_term_views_are_labelled_from_the_table_of_terms(browser, server):
    page = open_page(browser, server)
    try:
        settled(page)
        labels = page.evaluate(LABELS)
        assert labels["ambient"] == "ambient: Ia ka Od"
        assert labels["diffuse"] == "diffuse: fatt spot IL kd Od (N\u00b7L)"
        assert labels["specular"] == "specular: fatt spot IL ks Os (R\u00b7V)^n"
        unfold(page, "render.renderer")
        page.select_option('[data-field="render.renderer"] select', label="pathtrace")
        page.wait_for_function("() => document.querySelector('#view option[value=\"ambient\"]').textContent"
                               ".includes('stands for')", timeout=30000)
        assert page.evaluate(LABELS)["ambient"] == ("ambient: kd Od (1/\u03c0) \u222b I(w) (N\u00b7w) dw, "
                                                    "what Ia ka Od stands for")
    finally:
        close_page(page)
