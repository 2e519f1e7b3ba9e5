"""The notebook's explorer widget in Chromium: its bundled front end rendered by a stand-in
for the notebook's model that relays the widget's messages to a real session over the server's
WebSocket, then used as a hand would: the probe by a click with its vector diagram, a light
added, the compare pair, the downloads."""

import pytest

from shadelab.explore import frontend

from explore_page import CHROMIUM, CHROMIUM_ARGS, needs_chromium, serving, sync_api

pytestmark = needs_chromium

# The notebook, as far as the widget sees it: a model whose messages a WebSocket to the server's
# session carries. Run in the server's own page (its origin), whose own explorer is closed and
# hidden.
HOST = """async ([bundle, websocket]) => {
  window.explorer.socket.onclose = null;
  window.explorer.socket.close();
  document.querySelector(".shadelab-explorer").style.display = "none";
  const el = document.createElement("div");
  el.id = "widget";
  document.body.append(el);
  const socket = new WebSocket(websocket);
  socket.binaryType = "arraybuffer";
  const handlers = new Set();
  const model = {
    send(message) { socket.send(JSON.stringify(message)); },
    on(name, fn) { if (name === "msg:custom") handlers.add(fn); },
    off(name, fn) { handlers.delete(fn); },
  };
  socket.onmessage = (event) => {
    for (const fn of handlers) {
      if (typeof event.data === "string") fn(JSON.parse(event.data), []);
      else fn({frame: true}, [new DataView(event.data)]);
    }
  };
  await new Promise((opened) => { socket.onopen = opened; });
  const url = URL.createObjectURL(new Blob([bundle], {type: "text/javascript"}));
  const widget = (await import(url)).default;
  widget.render({model, el});
  window.explorer = el.explorer;
}"""


def test_the_widget_s_front_end_in_chromium(tmp_path_factory):
    pytest.importorskip("anywidget", reason="the notebook's explorer needs the explore extra (pip install .[explore])")
    bundle = frontend.bundle()
    with serving(tmp_path_factory) as url, sync_api.sync_playwright() as playwright:
        origin, token = url.split("/?")[0], url.split("token=")[1]
        websocket = "ws" + origin[len("http"):] + "/ws?token=" + token
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            context = browser.new_context(bypass_csp=True, accept_downloads=True,
                                          viewport={"width": 1400, "height": 900})
            page = context.new_page()
            errors = []
            page.on("pageerror", lambda error: errors.append(str(error)))
            page.goto(url)
            page.wait_for_function("() => window.explorer && window.explorer.last.main", timeout=30000)
            page.evaluate(HOST, [bundle, websocket])
            shown = "(after) => window.explorer && window.explorer.last.main && window.explorer.last.main.seq >= after"
            page.wait_for_function(shown, arg=0, timeout=30000)
            assert page.evaluate("document.getElementById('widget').shadowRoot.querySelector('.shadelab-explorer') "
                                 "!== null"), "the explorer lives in the widget's shadow root"
            assert page.evaluate("document.getElementById('widget').shadowRoot.getElementById('image-main') "
                                 "!== null")

            image = page.locator("#widget #image-main")      # Playwright's CSS selectors pierce shadow roots
            box = image.bounding_box()
            page.mouse.click(box["x"] + box["width"] * 0.25, box["y"] + box["height"] * 0.45)
            page.wait_for_function("() => window.explorer.probe && window.explorer.probe.hit", timeout=30000)
            assert page.locator("#widget #probe svg").count() >= 1, "the vector diagram"

            page.locator("#widget #add-light").click()
            page.wait_for_function("() => window.explorer.ctx.$('groups').textContent.includes('Light 1')",
                                   timeout=30000)
            page.locator("#widget #compare").check()
            page.wait_for_function("() => ['flat', 'gouraud', 'phong', 'difference'].every((s) => "
                                   "window.explorer.last[s])", timeout=30000)

            with page.expect_download(timeout=30000) as png:
                page.locator("#widget #download-png").click()
            assert png.value.suggested_filename.endswith(".png")
            with page.expect_download(timeout=30000) as toml:
                page.locator("#widget #download-toml").click()
            assert toml.value.suggested_filename.endswith(".toml")
            assert "[[lights]]" in open(toml.value.path()).read()
            assert not errors, errors
        finally:
            browser.close()
