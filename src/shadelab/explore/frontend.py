"""The browser page's front end as one ES module, for the notebook's widget (an anywidget).

The page's code is ES modules in ``static/`` whose only imports are single-line
``import {a, b} from "./file.js";`` and whose top-level names are unique across the files, so
they join into one module: each file after those it imports, its imports dropped and its
``export`` keywords too. ``page.js``, the browser page's entry (its WebSocket), is left out;
instead the bundle ends in anywidget's ``export default {render({model, el})}``, which puts
the page's styles and markup (``index.html``'s ``<div class="shadelab-explorer">``) in a shadow
root of ``el`` and mounts the explorer there over a transport of the widget's messages:
``model.send(message)`` to Python, ``msg:custom`` back, a frame as ``{"frame": true}`` with its
bytes in the one buffer.
"""

import json
import re
from pathlib import Path

STATIC = Path(__file__).parent / "static"
ENTRY = "page.js"           # the browser page's own start, not bundled

_IMPORT = re.compile(r'^import \{[\w ,]*\} from "\./([\w.-]+\.js)";[ \t]*\n', re.MULTILINE)
_EXPORT = re.compile(r"^export (?=(?:async )?function\b|const\b|let\b|class\b)", re.MULTILINE)
_MODULE_SYNTAX = re.compile(r"^[ \t]*(?:import|export)\b.*$", re.MULTILINE)
_BODY = re.compile(r"<body[^>]*>(.*)</body>", re.DOTALL | re.IGNORECASE)
_SCRIPT = re.compile(r"<script\b.*?</script>\s*", re.DOTALL | re.IGNORECASE)

RENDER = """
// --- the widget: the explorer in a shadow root, over the widget's messages
const WIDGET_STYLE = %(style)s;
const WIDGET_MARKUP = %(markup)s;

function widgetTransport(model) {
  const listeners = {json: [], frame: [], state: []};
  const received = (message, buffers) => {
    if (message && message.frame === true && buffers && buffers.length) {
      const view = buffers[0];     // a DataView (or an ArrayBuffer) over the frame's bytes
      const bytes = ArrayBuffer.isView(view) ? new Uint8Array(view.buffer, view.byteOffset, view.byteLength).slice()
        : new Uint8Array(view).slice();
      for (const fn of listeners.frame) fn(bytes.buffer);
    } else for (const fn of listeners.json) fn(message);
  };
  model.on("msg:custom", received);
  return {
    send(message) { model.send(message); },
    onjson(fn) { listeners.json.push(fn); },
    onframe(fn) { listeners.frame.push(fn); },
    onstate(fn) { listeners.state.push(fn); },
    changed(state) { for (const fn of listeners.state) fn(state); },
    close() { model.off("msg:custom", received); this.changed("closed"); },
  };
}

export default {
  render({model, el}) {
    const root = el.shadowRoot ?? el.attachShadow({mode: "open"});
    const style = document.createElement("style");
    style.textContent = WIDGET_STYLE;
    const markup = document.createElement("template");
    markup.innerHTML = WIDGET_MARKUP;
    root.replaceChildren(style, markup.content);
    const transport = widgetTransport(model);
    el.explorer = mount(root, transport);
    transport.changed("open");
    model.send({op: "hello"});
    return () => transport.close();
  },
};
"""


def bundle(static=STATIC):
    """The ES module text of the widget: the modules of ``static`` (but ENTRY) in dependency
    order, then the widget's ``render``. A ValueError names a file that breaks the rules."""
    sources = {path.name: path.read_text(encoding="utf-8") for path in sorted(Path(static).glob("*.js"))
               if path.name != ENTRY}
    parts = [f"// --- {name}\n{_stripped(name, sources[name])}" for name in _ordered(sources)]
    style = (Path(static) / "style.css").read_text(encoding="utf-8")
    return "\n".join(parts) + RENDER % {"style": json.dumps(style), "markup": json.dumps(markup(static))}


def markup(static=STATIC):
    """The explorer's markup: what ``index.html``'s ``<body>`` holds, without its scripts."""
    page = (Path(static) / "index.html").read_text(encoding="utf-8")
    body = _BODY.search(page)
    if body is None:
        raise ValueError("index.html: no <body>")
    return _SCRIPT.sub("", body.group(1)).strip()


def _ordered(sources):
    """The file names of ``sources``, each after the files it imports."""
    order, visiting = [], set()

    def visit(name, importer):
        if name in order:
            return
        if name not in sources:
            raise ValueError(f"{importer}: imports {name}, which is not a module of the page")
        if name in visiting:
            raise ValueError(f"{name}: imported in a cycle")
        visiting.add(name)
        for imported in _IMPORT.findall(sources[name]):
            visit(imported, name)
        order.append(name)

    for name in sources:
        visit(name, name)
    return order


def _stripped(name, text):
    """A module's text without its imports and ``export`` keywords; a ValueError for any other
    module syntax left (a multi-line import, an ``export default``), which one module cannot hold."""
    text = _EXPORT.sub("", _IMPORT.sub("", text))
    left = _MODULE_SYNTAX.search(text)
    if left is not None:
        raise ValueError(f"{name}: cannot be bundled: {left.group().strip()[:80]!r} (imports must be single lines "
                         'as import {a, b} from "./file.js"; no default exports)')
    return text
