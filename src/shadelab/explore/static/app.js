// The explorer page: controls built from the server's list, edits sent over one WebSocket,
// frames (a 4-byte header length, a JSON header, a PNG) shown as they arrive.
"use strict";

const explorer = {socket: null, seq: 0, sent: {}, received: [], shown: [], last: {}, errors: [], full: [0, 0],
                  controls: {}};
window.explorer = explorer;   // what the browser tests and the benchmark read

const $ = (id) => document.getElementById(id);
const MODES = ["flat", "gouraud", "phong"];
const MODE_NAMES = {flat: "flat", gouraud: "Gouraud", phong: "Phong"};

// --- the connection ---------------------------------------------------------------------

// The session's token comes in the page's address (as the server printed it) and goes on to
// the WebSocket: the server refuses a connection without it.
function connect() {
  const token = new URLSearchParams(location.search).get("token") ?? "";
  const socket = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws?token=${encodeURIComponent(token)}`);
  socket.binaryType = "arraybuffer";
  socket.onopen = () => { explorer.opened = true; $("connection").textContent = "connected"; };
  socket.onclose = () => {
    $("connection").textContent = explorer.opened
      ? "connection lost: is the server running? Reload the page to reconnect."
      : "the server refused the connection: open the address it printed (with its ?token=)";
    $("connection").classList.add("lost");
  };
  socket.onmessage = (event) => {
    if (typeof event.data === "string") onMessage(JSON.parse(event.data));
    else onFrame(event.data);
  };
  explorer.socket = socket;
}

function send(message) {
  message.seq = ++explorer.seq;
  explorer.sent[message.seq] = performance.now();
  if (explorer.socket.readyState === WebSocket.OPEN) explorer.socket.send(JSON.stringify(message));
  return message.seq;
}

function edit(field, value, preview) {
  return send({op: "set", field, value, preview});
}

function onMessage(message) {
  if (message.type === "scene") buildControls(message);
  else if (message.type === "status") {
    explorer.note = message.seq;
    $("status").textContent = message.text;
    $("progress").textContent = "";
  }
  else if (message.type === "error") showError(message);
  else if (message.type === "probe") showProbe(message);
  else if (message.type === "toml") save(new Blob([message.text], {type: "application/toml"}), "scene.toml");
}

function onFrame(buffer) {
  const received = performance.now();
  const length = new DataView(buffer).getUint32(0);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, length)));
  explorer.received.push(header);
  if (explorer.received.length > 1000) explorer.received.splice(0, 500);
  const blob = new Blob([new Uint8Array(buffer, 4 + length)], {type: "image/png"});
  if (header.slot === "download") { save(blob, "shadelab.png"); return; }
  const image = document.querySelector(`img[data-slot="${header.slot}"]`);
  const url = URL.createObjectURL(blob);
  const previous = image.dataset.url;
  image.dataset.url = url;
  image.src = url;
  explorer.full = header.full;
  image.width = header.full[0];
  image.height = header.full[1];
  image.style.maxWidth = `${2 * header.full[0]}px`;
  image.decode().then(() => requestAnimationFrame(() => {
    const shown = {seq: header.seq, slot: header.slot, preview: header.preview, ms: header.ms, url, received,
                   at: performance.now(), width: header.width, height: header.height, progress: header.progress};
    explorer.shown.push(shown);
    if (explorer.shown.length > 1000) explorer.shown.splice(0, 500);
    explorer.last[header.slot] = shown;
    window.dispatchEvent(new CustomEvent("explorer:shown", {detail: shown}));
    if (previous) URL.revokeObjectURL(previous);
    const error = explorer.errors[explorer.errors.length - 1];
    if (error && header.seq > error.seq) $("error").hidden = true;
    if (header.seq < (explorer.note ?? -1)) return;     // a picture from before the long step the status tells of
    $("progress").textContent = header.progress ? progressText(header.progress) : "";
    if (header.progress) {
      $("status").textContent = `${header.full[0]} \u00d7 ${header.full[1]} pixels` +
        (header.preview ? `, a first pass at ${header.width} \u00d7 ${header.height}` : "") +
        (header.progress.done ? `, done in ${seconds(header.ms)}` : `, refining: ${seconds(header.ms)} since the change`) +
        ". Click a pixel to see how its intensity is made.";
    } else {
      $("status").textContent = `${header.full[0]} \u00d7 ${header.full[1]} pixels` +
        (header.partial ? `, a first picture at ${header.width} \u00d7 ${header.height} while the full one renders`
         : header.preview ? `, shown at half resolution while the control moves` : "") +
        `, rendered in ${header.ms} ms. Click a pixel to see how its intensity is made.`;
    }
  }), () => {});
}

// A refining picture's state: "64 samples" (of the path tracer), "1,200 shots" (of radiosity).
function progressText(p) {
  if (p.renderer === "pathtrace") {
    return `${p.samples.toLocaleString("en")} sample${p.samples === 1 ? "" : "s"}` + (p.done ? "" : ` of ${p.of.toLocaleString("en")}`);
  }
  return `${p.shots.toLocaleString("en")} shot${p.shots === 1 ? "" : "s"} on ${p.patches.toLocaleString("en")} patches` +
    (p.converged ? ", converged" : p.done ? "" : ", converging");
}

const seconds = (ms) => (ms < 1000 ? `${Math.round(ms)} ms` : `${(ms / 1000).toFixed(1)} s`);

function showError(message) {
  explorer.errors.push(message);
  const box = $("error");
  box.textContent = message.message;
  box.hidden = false;
  const control = explorer.controls[message.field];
  if (control && message.value !== undefined && message.value !== null) control.set(message.value);
}

function save(blob, name) {
  const link = document.createElement("a");
  link.href = URL.createObjectURL(blob);
  link.download = name;
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 60000);
}

// --- the controls -----------------------------------------------------------------------

// Lecture symbols with subscripts: ka -> k<sub>a</sub>, IL -> I<sub>L</sub>, c1 -> c<sub>1</sub>.
function notation(text) {
  const escaped = text.replace(/[&<>]/g, (c) => ({"&": "&amp;", "<": "&lt;", ">": "&gt;"}[c]));
  return escaped.replace(/\b([kIOc])([adsiLrt123])\b/g, "$1<sub>$2</sub>").replace(/\bfatt\b/g, "f<sub>att</sub>")
    .replace(/\b([NRLVH])\.([NRLVH])\b/g, "$1\u00b7$2").replace(/\^n\b/g, "<sup>n</sup>");
}

const format = (v) => (typeof v === "number" ? String(+v.toFixed(4)) : String(v));
const element = (tag, props = {}, ...children) => {
  const node = Object.assign(document.createElement(tag), props);
  node.append(...children);
  return node;
};

function slider(min, max, step, value, onValue, integer) {
  if (min === undefined || max === undefined) return numberBox(step, value, onValue, integer);
  const range = element("input", {type: "range", min, max: Math.max(max, value), step, value});
  const number = element("input", {type: "number", step, value: format(value)});
  const parse = (text) => (integer ? parseInt(text, 10) : parseFloat(text));
  range.addEventListener("input", () => { number.value = format(parse(range.value)); onValue(parse(range.value), true); });
  range.addEventListener("change", () => onValue(parse(range.value), false));
  number.addEventListener("change", () => {
    const v = parse(number.value);
    if (Number.isFinite(v) && v > +range.max) range.max = v;
    range.value = number.value;
    onValue(Number.isFinite(v) ? v : number.value, false);
  });
  const set = (v) => { range.max = Math.max(max, v); range.value = v; number.value = format(v); };
  return {node: element("span", {className: "widget"}, range, number), set, range, number};
}

function numberBox(step, value, onValue, integer) {
  const number = element("input", {type: "number", step: step ?? "any", value: format(value)});
  number.addEventListener("change", () => {
    const v = integer ? parseInt(number.value, 10) : parseFloat(number.value);
    onValue(Number.isFinite(v) ? v : number.value, false);
  });
  return {node: element("span", {className: "widget"}, number), set: (v) => { number.value = format(v); }, number};
}

const hex = (rgb) => "#" + rgb.map((c) => Math.round(Math.min(Math.max(c, 0), 1) * 255).toString(16).padStart(2, "0")).join("");
const unhex = (text) => [1, 3, 5].map((i) => parseInt(text.slice(i, i + 2), 16) / 255);

const WIDGETS = {
  number: (c, send) => slider(c.min, c.max, c.step, c.value, send, false),
  // A number that may be left out (null): an empty box, which shows "auto".
  optional(c, send) {
    const number = element("input", {type: "number", step: c.step ?? "any", placeholder: "auto", value: c.value ?? ""});
    number.addEventListener("change", () => {
      if (number.value.trim() === "") { send(null, false); return; }
      const v = c.integer ? parseInt(number.value, 10) : parseFloat(number.value);
      send(Number.isFinite(v) ? v : number.value, false);
    });
    return {node: element("span", {className: "widget"}, number), set: (v) => { number.value = v ?? ""; }, number};
  },
  int: (c, send) => slider(c.min, c.max, 1, c.value, send, true),
  choice(c, send) {
    const labels = c.labels || c.options.map(String);
    const select = element("select", {}, ...c.options.map((o, i) => element("option", {value: i, textContent: labels[i]})));
    const set = (v) => { select.value = String(c.options.findIndex((o) => o === v)); };
    set(c.value);
    select.addEventListener("change", () => send(c.options[+select.value], false));
    return {node: element("span", {className: "widget"}, select), set, select};
  },
  bool(c, send) {
    const box = element("input", {type: "checkbox", checked: c.value});
    box.addEventListener("change", () => send(box.checked, false));
    return {node: element("span", {className: "widget"}, box), set: (v) => { box.checked = v; }};
  },
  text(c, send) {
    const input = element("input", {type: "text", value: c.value ?? ""});
    input.addEventListener("change", () => send(input.value, false));
    return {node: element("span", {className: "widget"}, input), set: (v) => { input.value = v; }};
  },
  colour(c, send) {
    const picker = element("input", {type: "color", value: hex(c.value)});
    picker.addEventListener("input", () => send(unhex(picker.value), true));
    picker.addEventListener("change", () => send(unhex(picker.value), false));
    return {node: element("span", {className: "widget"}, picker), set: (v) => { picker.value = hex(v); }};
  },
  // An RGB light: its level (the largest channel) on a slider, its colour (value / level) beside.
  intensity(c, send) {
    let colour = [1, 1, 1];
    let level = 0;
    const split = (v) => { level = Math.max(...v); if (level > 0) colour = v.map((x) => x / level); };
    split(c.value);
    const value = () => colour.map((x) => x * level);
    const bar = slider(c.min, c.max, c.step, level, (v, preview) => { level = v; send(value(), preview); }, false);
    const picker = element("input", {type: "color", value: hex(colour), title: "colour of the light"});
    const pick = (preview) => { colour = unhex(picker.value); send(value(), preview); };
    picker.addEventListener("input", () => pick(true));
    picker.addEventListener("change", () => pick(false));
    bar.node.append(picker);
    return {node: bar.node, range: bar.range, set: (v) => { split(v); bar.set(level); picker.value = hex(colour); }};
  },
  vector(c, send) {
    const names = c.names || (c.value.length === 3 ? ["x", "y", "z"] : c.value.map((_, i) => String(i)));
    const value = [...c.value];
    const parts = value.map((v, i) => {
      const bar = slider(c.min ?? -10, c.max ?? 10, c.step ?? 0.1, v, (x, preview) => { value[i] = x; send([...value], preview); }, false);
      bar.node.prepend(element("span", {innerHTML: notation(names[i])}));
      return bar;
    });
    const set = (v) => v.forEach((x, i) => { value[i] = x; parts[i].set(x); });
    return {node: element("div", {className: "components"}, ...parts.map((p) => p.node)), set, parts};
  },
};
WIDGETS.triple = WIDGETS.vector;

// What the ambient view shows: the lecture's constant term, or what it stands for.
const AMBIENT_VIEW = {pathtrace: "ambient: kd Od (1/\u03c0) \u222b I (N\u00b7w) dw, what Ia ka Od stands for",
                      radiosity: "ambient: \u03c1 \u03a3 F B, what Ia ka Od stands for"};

function buildControls(message) {
  explorer.renderer = message.renderer;
  $("view").querySelector('option[value="ambient"]').textContent = AMBIENT_VIEW[message.renderer] || "ambient: Ia ka Od";
  for (const equation of document.querySelectorAll(".equation")) equation.hidden = equation.dataset.renderer !== message.renderer &&
    !(equation.dataset.renderer === "local" && ["raster", "raytrace"].includes(message.renderer));
  PER_LIGHT = message.per_light;
  BY_LIGHT = [...message.split_by_light, ...PER_LIGHT];
  const open = {};
  for (const details of document.querySelectorAll("#groups details")) open[details.dataset.title] = details.open;
  const groups = $("groups");
  groups.replaceChildren();
  explorer.controls = {};
  for (const group of message.groups) {
    const summary = element("summary", {innerHTML: notation(group.title)});
    if (group.light !== undefined) {
      const remove = element("button", {type: "button", className: "remove", textContent: "remove"});
      remove.addEventListener("click", (event) => { event.preventDefault(); send({op: "remove_light", index: group.light}); });
      summary.append(remove);
    }
    const rows = element("div", {className: "rows"});
    for (const control of group.controls) {
      const row = element("div", {className: "row"});
      const widget = WIDGETS[control.widget](control, (value, preview) => {
        row.classList.remove("refused");
        edit(control.field, value, preview);
      });
      widget.node.dataset.field = control.field;
      const label = element("label", {innerHTML: notation(control.label)});
      if (control.short) label.append(" ", element("small", {textContent: control.short}));
      row.title = control.hint || "";
      row.append(label, widget.node);
      rows.append(row);
      explorer.controls[control.field] = widget;
    }
    const details = element("details", {open: open[group.title] ?? !group.closed}, summary, rows);
    details.dataset.title = group.title;
    groups.append(details);
  }
  const light = $("light");
  light.replaceChildren(element("option", {value: "all", textContent: "all lights"}),
                        ...Array.from({length: message.lights}, (_, j) => element("option", {value: j, textContent: `light ${j}`})));
  light.value = message.display.light === null ? "all" : message.display.light;
  $("view").value = message.display.view;
  $("compare").checked = message.display.compare;
  $("compare").disabled = message.renderer === "pathtrace";     // the path tracer has no shading modes
  showCompare(message.display.compare);
  showLightChoice();
  const files = $("scene-file");
  files.replaceChildren(element("option", {value: "", textContent: "(as opened)"}),
                        ...message.files.map((f) => element("option", {value: f, textContent: f})));
}

// --- what is shown ----------------------------------------------------------------------

function showCompare(on) {
  on = on && explorer.renderer !== "pathtrace";
  $("single").hidden = on;
  $("compare-grid").hidden = !on;
  $("pair").hidden = !on;
  const [a, b] = [$("pair-a").value, $("pair-b").value];
  $("difference-caption").textContent = `|${MODE_NAMES[a]} \u2212 ${MODE_NAMES[b]}| \u00d7 ${$("gain").value}`;
}

// Views of one light's factor (N.L, R.V, fatt, spot) or of all lights' or one light's term:
// the server names them in its "scene" message.
let PER_LIGHT = [];
let BY_LIGHT = [];

function display(change) {
  send({op: "display", ...change});
  showCompare($("compare").checked);
  showLightChoice();
}

function showLightChoice() {
  const view = $("view").value;
  $("light").disabled = !BY_LIGHT.includes(view);
  $("light").options[0].textContent = PER_LIGHT.includes(view) ? "light 0" : "all lights";
}

function probeAt(event) {
  const image = event.currentTarget;
  const box = image.getBoundingClientRect();
  const x = Math.floor(((event.clientX - box.left) / box.width) * explorer.full[0]);
  const y = Math.floor(((event.clientY - box.top) / box.height) * explorer.full[1]);
  const slot = image.dataset.slot;
  send({op: "probe", x, y, shading: MODES.includes(slot) ? slot : null});
}

const rgb = (v) => v.map(format).join(", ");
const cells = (v) => v.map((x) => element("td", {textContent: format(x)}));
const vec = (v) => `(${v.map((x) => (typeof x === "number" ? x.toFixed(3) : x)).join(", ")})`;

function showProbe(p) {
  const panel = $("probe");
  explorer.probe = p;
  panel.hidden = false;
  const how = {raytrace: () => "ray traced",
               pathtrace: () => `path traced, ${p.refined.samples} sample${p.refined.samples === 1 ? "" : "s"}`,
               radiosity: () => `radiosity after ${p.refined.shots.toLocaleString("en")} shots, ${MODE_NAMES[p.shading]} display`,
               raster: () => `${MODE_NAMES[p.shading]} shading`}[p.renderer]();
  panel.replaceChildren(element("h2", {textContent: `Pixel (${p.x}, ${p.y}), ${how}`}));
  if (!p.hit) {
    panel.append(element("p", {textContent: `No surface here: the background, [${rgb(p.background)}].`}));
    return;
  }
  const m = p.material;
  panel.append(element("p", {innerHTML: notation(
    `material ${m.name ? `\u201c${m.name}\u201d` : ""}: ka = ${format(m.ka)}, kd = ${format(m.kd)}, ks = ${format(m.ks)}, ` +
    `n = ${format(m.n)}, Od = [${rgb(m.Od)}], Os = [${rgb(m.Os)}], ki = ${format(m.ki)}` +
    `${m.specular === "blinn" ? " (Blinn: (N\u00b7H)^n in place of (R\u00b7V)^n)" : ""}; Ia = [${rgb(p.Ia)}]`)}));

  const terms = element("table", {}, element("tr", {}, ...["term", "", "R", "G", "B"].map((t) => element("th", {textContent: t}))));
  for (const term of p.terms) {
    const who = term.light === null ? "" : `light ${term.light}: `;
    terms.append(element("tr", {}, element("td", {textContent: who + term.aov.replace(/_\d+$/, "")}),
                         element("td", {className: "formula", innerHTML: notation(term.name)}), ...cells(term.value)));
  }
  terms.append(element("tr", {className: "total"}, element("td", {textContent: "sum I"}), element("td"), ...cells(p.sum)));
  terms.append(element("tr", {}, element("td", {textContent: "the pixel's I"}), element("td"), ...cells(p.pixel)));
  terms.append(element("tr", {}, element("td", {textContent: "stored (0 to 255)"}),
                       element("td", {className: "formula", textContent: p.clipped ? "clipped above 1" : ""}), ...cells(p.encoded)));
  panel.append(element("h3", {textContent: "Terms of the model at this pixel"}), terms);
  if (p.renderer === "radiosity") {
    panel.append(element("p", {className: "note", textContent: "Radiosity: B = E + \u03c1 \u03a3 F B of the patches, " +
      "spread over the pixels, plus the lights' highlight per pixel; its ambient term is the light of the other patches " +
      "and the environment (B \u2212 E), its diffuse term E the lights' own."}));
    return;
  }

  const factors = element("table", {}, element("tr", {}, ...["light", "kind", "IL", "N\u00b7L", "R\u00b7V", "fatt", "spot"]
    .map((t) => element("th", {innerHTML: notation(t)}))));
  for (const l of p.lights) {
    factors.append(element("tr", {}, element("td", {textContent: l.light}), element("td", {textContent: l.kind}),
                           element("td", {textContent: `[${rgb(l.IL)}]`}), ...cells([l.n_dot_l, l.r_dot_v, l.fatt, l.spot])));
  }
  panel.append(element("h3", {innerHTML: notation("Factors (max(N\u00b7L, 0), max(R\u00b7V, 0), fatt, spot)")}), factors);

  const geometry = element("table", {}, element("tr", {}, ...["where", "weight", "p", "N", "V", "light", "L", "R", "d", "I there"]
    .map((t) => element("th", {textContent: t}))));
  for (const s of p.samples) {
    s.lights.forEach((l, i) => {
      const first = i === 0;
      geometry.append(element("tr", {},
        element("td", {textContent: first ? s.where : ""}), element("td", {textContent: first ? format(s.weight) : ""}),
        element("td", {textContent: first ? vec(s.point) : ""}), element("td", {textContent: first ? vec(s.N) : ""}),
        element("td", {textContent: first ? vec(s.V) : ""}),
        element("td", {textContent: l.samples > 1 ? `${l.light} (mean of ${l.samples})` : l.light}),
        element("td", {textContent: vec(l.L)}), element("td", {textContent: vec(l.R)}),
        element("td", {textContent: format(l.d)}), element("td", {textContent: first ? `[${rgb(s.I)}]` : ""})));
    });
    if (!s.lights.length) {
      geometry.append(element("tr", {}, element("td", {textContent: s.where}), element("td", {textContent: format(s.weight)}),
        element("td", {textContent: vec(s.point)}), element("td", {textContent: vec(s.N)}), element("td", {textContent: vec(s.V)}),
        element("td"), element("td"), element("td"), element("td"), element("td", {textContent: `[${rgb(s.I)}]`})));
    }
  }
  const where = {raytrace: "Ray traced: the model is evaluated where the pixel's primary ray hits, with shadow rays; kr I(R) and kt I(T) add what the mirror and refracted rays bring.",
                 pathtrace: "Path traced: the lights' terms are evaluated where the pixel's primary rays hit, with shadow rays (shown here for the hit through the pixel's centre); the ambient term is what the paths brought from other surfaces and the environment, the integral Ia ka Od stands for; kr I(R) and kt I(T) what the mirror and refracted paths brought.",
                 phong: "Phong: the model is evaluated at this pixel, with the interpolated normal.",
                 flat: "Flat: the model is evaluated once, at the triangle's centroid with its face normal.",
                 gouraud: "Gouraud: the model is evaluated at the triangle's corners; the pixel is weight \u00d7 I summed over them."};
  panel.append(element("h3", {textContent: "Where the model was evaluated"}),
               element("p", {className: "note", textContent: (where[p.renderer] || where[p.shading]) + " Directions point away from the surface: L towards the light, V towards the eye, R = 2 (N\u00b7L) N \u2212 L."}),
               geometry);
}

// --- start ------------------------------------------------------------------------------

function start() {
  $("view").addEventListener("change", () => display({view: $("view").value}));
  $("light").addEventListener("change", () => display({light: $("light").value === "all" ? "all" : +$("light").value}));
  $("compare").addEventListener("change", () => display({compare: $("compare").checked}));
  for (const id of ["pair-a", "pair-b"]) $(id).addEventListener("change", () => display({pair: [$("pair-a").value, $("pair-b").value]}));
  $("gain").addEventListener("change", () => display({gain: +$("gain").value}));
  $("download-toml").addEventListener("click", () => send({op: "scene_toml"}));
  $("download-png").addEventListener("click", () => send({op: "png"}));
  $("reset").addEventListener("click", () => send({op: "reset"}));
  $("add-light").addEventListener("click", () => send({op: "add_light"}));
  $("scene-file").addEventListener("change", () => { if ($("scene-file").value) send({op: "open", path: $("scene-file").value}); });
  for (const image of document.querySelectorAll("img[data-slot]")) image.addEventListener("click", probeAt);
  connect();
}

start();
