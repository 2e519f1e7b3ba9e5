// The controls, built from the server's list (controls.py ``controls``): one row per field, its
// widget by kind, in groups (a light, a material, an object, the camera) that fold away.

import {element, format, notation} from "./dom.js";

const LOG_STEPS = 1000;             // positions of a logarithmic slider's track

// A slider's track: linear from min to max, or (``log``) logarithmic, position t in [0, 1] at
// v = (1 + max)^t - 1, so that n = 5 sits at 34 % of a 0 to 200 track, not 2.5 % (whole
// numbers from 10 up, tenths below).
function track(min, max, step, log) {
  if (!log) return {min, max, step, position: (v) => v, value: (t) => t};
  const top = Math.log1p(max);
  return {min: 0, max: LOG_STEPS, step: 1, position: (v) => Math.round((Math.log1p(Math.max(v, 0)) / top) * LOG_STEPS),
          value: (t) => { const v = Math.expm1((t / LOG_STEPS) * top); return v < 10 ? +v.toFixed(1) : Math.round(v); }};
}

function slider(min, max, step, value, onValue, integer, log = false) {
  if (min === undefined || max === undefined) return numberBox(step, value, onValue, integer);
  let scale = track(min, Math.max(max, value), step, log);
  const range = element("input", {type: "range", min: scale.min, max: scale.max, step: scale.step, value: scale.position(value)});
  if (log) range.dataset.scale = "log";
  const number = element("input", {type: "number", step, value: format(value)});
  const parse = (text) => (integer ? parseInt(text, 10) : parseFloat(text));
  const fromRange = () => scale.value(parse(range.value));
  const widen = (v) => {          // a typed value beyond the track's end becomes its end
    if (!(Number.isFinite(v) && v > scale.value(+range.max))) return;
    scale = track(min, v, step, log);
    range.max = scale.max;
  };
  range.addEventListener("input", () => { number.value = format(fromRange()); onValue(fromRange(), true); });
  range.addEventListener("change", () => onValue(fromRange(), false));
  number.addEventListener("change", () => {
    const v = parse(number.value);
    widen(v);
    if (Number.isFinite(v)) range.value = scale.position(v);
    onValue(Number.isFinite(v) ? v : number.value, false);
  });
  const set = (v) => { scale = track(min, Math.max(max, v), step, log); range.max = scale.max; range.value = scale.position(v);
                       number.value = format(v); };
  return {node: element("span", {className: "widget"}, range, number), set, range, number, position: (v) => scale.position(v)};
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

// Each widget kind: (control, send(value, preview)) -> {node, set(value), ...its inputs}.
const WIDGETS = {
  number: (c, send) => slider(c.min, c.max, c.step, c.value, send, false),
  log: (c, send) => slider(c.min, c.max, c.step, c.value, send, false, true),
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

// The groups of the scene message in ``ctx.$("groups")``: ctx.controls maps each field to its
// widget, ctx.values to its value (as last sent or set), ctx.rows to its row. ``onValue(field,
// value, preview)`` is called for every change a hand makes.
export function buildControls(ctx, message, onValue) {
  const open = {};
  for (const details of ctx.$("groups").querySelectorAll("details")) open[details.dataset.title] = details.open;
  const groups = ctx.$("groups");
  groups.replaceChildren();
  ctx.controls = {};
  ctx.values = {};
  ctx.rows = {};
  ctx.groups = [];
  for (const group of message.groups) {
    const summary = element("summary", {innerHTML: notation(group.title)});
    if (group.light !== undefined) {
      const remove = element("button", {type: "button", className: "remove", textContent: "remove"});
      remove.addEventListener("click", (event) => { event.preventDefault(); ctx.send({op: "remove_light", index: group.light}); });
      summary.append(remove);
    }
    const rows = element("div", {className: "rows"});
    for (const control of group.controls) {
      const row = element("div", {className: "row"});
      const widget = WIDGETS[control.widget](control, (value, preview) => {
        row.classList.remove("refused");
        ctx.values[control.field] = value;
        onValue(control.field, value, preview);
      });
      widget.node.dataset.field = control.field;
      const label = element("label", {innerHTML: notation(control.label)});
      if (control.short) label.append(" ", element("small", {textContent: control.short}));
      if (control.unit) {           // after the number box; a vector's, after its name
        const unit = element("span", {className: "unit", textContent: control.unit});
        if (widget.node.classList.contains("components")) label.append(" ", unit);
        else widget.node.append(unit);
      }
      row.title = control.hint || "";
      row.dataset.row = control.field;
      row.append(label, widget.node);
      rows.append(row);
      ctx.controls[control.field] = widget;
      ctx.values[control.field] = control.value;
      ctx.rows[control.field] = row;
    }
    const details = element("details", {open: open[group.title] ?? !group.closed}, summary, rows);
    details.dataset.title = group.title;
    groups.append(details);
    ctx.groups.push({group, details, rows});
  }
}

// Put a control back to ``value`` (the server refused an edit): its widget and its value.
export function setControl(ctx, field, value) {
  const control = ctx.controls[field];
  if (!control) return;
  control.set(value);
  ctx.values[field] = value;
}
