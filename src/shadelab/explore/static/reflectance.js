// The Reflectance panel: the reflected intensity I / IL against the view angle in the plane of
// incidence (a polar plot, N, R, L and the probed V marked) and the albedo against theta_i, for
// the probed pixel's material, N, L (its first light) and V; the theta_L and phi_L sliders set L
// when no pixel is probed. Every number is the server's (reflection.py, by shadelab.reflectance):
// the page only draws them. Showing, hiding or soloing a model or the log scale redraws, no message.

import {element, format} from "./dom.js";

const POLAR = [340, 190];           // the canvases' CSS sizes
const ALBEDO = [340, 190];
const LOG_DECADES = 3;              // the log scale: the top three decades of I / IL
const MARKS = {N: "#1d1f21", R: "#1a5fb4", L: "#d97706", V: "#2e7d32"};

export function wireReflectance(ctx) {
  const panel = ctx.$("reflectance");
  ctx.reflectance = {reply: null, visible: null, solo: null, log: false, asked: 0, probeSeq: null};
  ctx.explorer.reflectance = null;
  for (const id of ["reflectance-theta", "reflectance-phi"]) ctx.$(id).addEventListener("input", () => askReflectance(ctx));
  ctx.$("reflectance-log").addEventListener("change", () => {
    ctx.reflectance.log = ctx.$("reflectance-log").checked;
    drawReflectance(ctx);
  });
  for (const [canvas, [w, h]] of [[ctx.$("reflectance-polar"), POLAR], [ctx.$("reflectance-albedo"), ALBEDO]]) {
    canvas.style.width = `${w}px`;
    canvas.style.height = `${h}px`;
  }
  panel.hidden = false;
}

// Ask for the curves: of the probed sample's N, L (light 0) and V when a pixel is probed, else of
// the sliders' theta_L and phi_L. The messages count on their own, as seq -1, -2, ...: they are
// no edits, and the page's count (explorer.seq, the pictures' and the probe's) stays as it was.
export function askReflectance(ctx, probe = ctx.explorer.probe, sample = null) {
  const state = ctx.reflectance;
  const s = probe && probe.samples && probe.samples[sample ?? 0];
  const probed = Boolean(s && s.lights && s.lights.length && probe.material && probe.material.name);
  for (const id of ["reflectance-theta", "reflectance-phi"]) ctx.$(id).disabled = probed;
  const message = probed
    ? {op: "reflectance", material: probe.material.name, N: s.N, L: s.lights[0].L, V: s.V}
    : {op: "reflectance", material: state.reply && !state.reply.view ? state.reply.material : null,
       theta_l: +ctx.$("reflectance-theta").value, phi_l: +ctx.$("reflectance-phi").value};
  state.asked += 1;
  state.probeSeq = probed ? probe.seq : null;
  ctx.transport.send({...message, seq: -state.asked});
}

export function reflectanceReplied(ctx, reply) {
  const state = ctx.reflectance;
  if (-reply.seq !== state.asked) return;           // a later one is on its way
  state.reply = reply;
  if (state.visible === null || !reply.models.every((m) => m in state.visible)) {
    state.visible = Object.fromEntries(reply.models.map((m) => [m, m === reply.model]));
  }
  ctx.$("reflectance-theta").value = reply.theta_l;       // the probed pixel's theta_L, where the sliders start from
  ctx.$("reflectance-phi").value = reply.phi_l;
  ctx.$("reflectance-theta-value").textContent = `${reply.theta_l.toFixed(1)}\u00b0`;
  ctx.$("reflectance-phi-value").textContent = `${reply.phi_l.toFixed(0)}\u00b0`;
  showModels(ctx);
  drawReflectance(ctx);
}

// The models' rows: a colour, visible, solo.
function showModels(ctx) {
  const state = ctx.reflectance, reply = state.reply;
  ctx.$("reflectance-models").replaceChildren(...reply.models.map((model) => {
    const box = element("input", {type: "checkbox", checked: state.visible[model]});
    box.dataset.model = model;
    box.addEventListener("change", () => { state.visible[model] = box.checked; drawReflectance(ctx); });
    const solo = element("button", {type: "button", textContent: "solo", className: state.solo === model ? "on" : "",
                                    title: "show this model alone (again: all the visible ones)"});
    solo.dataset.solo = model;
    solo.setAttribute("aria-pressed", String(state.solo === model));
    solo.addEventListener("click", () => {
      state.solo = state.solo === model ? null : model;
      showModels(ctx);
      drawReflectance(ctx);
    });
    const swatch = element("span", {className: "swatch"});
    swatch.style.background = reply.colours[model];
    const name = model === reply.model ? `${model} (the material's)` : model;
    return element("li", {}, element("label", {className: "check"}, box, swatch, name), solo);
  }));
}

const shownModels = (state) => state.reply.models.filter((m) => (state.solo === null ? state.visible[m] : m === state.solo));

// Draw both plots from the last reply (what a toggle or the log scale redraws); its time in ms is
// explorer.reflectance.drawMs.
export function drawReflectance(ctx) {
  const start = performance.now();
  const state = ctx.reflectance, reply = state.reply;
  if (reply === null) return;
  const models = shownModels(state);
  const marker = drawPolar(ctx, reply, models, state.log);
  drawAlbedo(ctx, reply, models);
  const view = reply.view;
  const caption = view
    ? `material ${reply.material}: the probed pixel's N, L (light 0), V; \u03b8L = ${reply.theta_l.toFixed(1)}\u00b0, ` +
      `V at ${view.theta.toFixed(1)}\u00b0${Math.abs(view.out) > 0.5 ? ` (${view.out.toFixed(1)}\u00b0 out of the plane)` : ""}, ` +
      `I/IL at V = ${format(view.value[reply.model])} (${reply.model})`
    : `material ${reply.material}: \u03b8L and \u03c6L from the sliders (click a pixel to follow it)`;
  ctx.$("reflectance-caption").textContent = caption;
  ctx.explorer.reflectance = {count: -reply.seq, probeSeq: state.probeSeq, material: reply.material, model: reply.model, models, log: state.log,
                              probed: Boolean(view), theta_l: reply.theta_l, marker, drawMs: performance.now() - start};
}

function sized(canvas, [w, h]) {
  const scale = window.devicePixelRatio || 1;
  if (canvas.width !== Math.round(w * scale)) { canvas.width = Math.round(w * scale); canvas.height = Math.round(h * scale); }
  const g = canvas.getContext("2d");
  g.setTransform(scale, 0, 0, scale, 0, 0);
  g.clearRect(0, 0, w, h);
  g.font = "12px system-ui, sans-serif";
  return g;
}

// The polar plot; returns the V marker {model, theta, value, x, y} (canvas CSS pixels), or null.
function drawPolar(ctx, reply, models, log) {
  const g = sized(ctx.$("reflectance-polar"), POLAR);
  const [w, h] = POLAR;
  const [cx, cy, radius] = [w / 2, h - 18, Math.min(w / 2 - 24, h - 36)];
  let top = 1e-6;
  for (const m of models) for (const v of reply.polar[m]) top = Math.max(top, v);
  if (reply.view) for (const m of models) top = Math.max(top, reply.view.value[m]);
  const floor = top * 10 ** -LOG_DECADES;
  const r = (v) => radius * (log ? Math.log10(Math.max(v, floor) / floor) / LOG_DECADES : v / top);
  const at = (deg, rr) => [cx + rr * Math.sin(deg * Math.PI / 180), cy - rr * Math.cos(deg * Math.PI / 180)];
  g.strokeStyle = "#d7d7d2";
  g.fillStyle = "#5f6368";
  g.lineWidth = 1;
  for (let k = 1; k <= (log ? LOG_DECADES : 4); k++) {
    const rr = radius * k / (log ? LOG_DECADES : 4);
    g.beginPath();
    g.arc(cx, cy, rr, Math.PI, 2 * Math.PI);
    g.stroke();
    g.fillText(format(log ? +(floor * 10 ** k).toPrecision(2) : +(top * k / 4).toPrecision(2)), cx + rr + 2, cy + 12);
  }
  g.beginPath();
  g.moveTo(cx - radius - 8, cy);
  g.lineTo(cx + radius + 8, cy);
  g.strokeStyle = "#1d1f21";
  g.stroke();
  const ray = (deg, name, dashed) => {
    const [x, y] = at(deg, radius + 6);
    g.beginPath();
    g.setLineDash(dashed ? [4, 3] : []);
    g.moveTo(cx, cy);
    g.lineTo(x, y);
    g.strokeStyle = MARKS[name];
    g.stroke();
    g.setLineDash([]);
    g.fillStyle = MARKS[name];
    g.fillText(name, ...at(deg, radius + 14).map((v, i) => v - (i === 0 ? 4 : -4)));
  };
  ray(0, "N", false);
  ray(-reply.theta_l, "R", true);
  ray(reply.theta_l, "L", true);
  g.lineWidth = 2;
  for (const m of models) {
    g.beginPath();
    reply.theta_v.forEach((deg, i) => {
      const [x, y] = at(deg, r(reply.polar[m][i]));
      if (i === 0) g.moveTo(x, y); else g.lineTo(x, y);
    });
    g.strokeStyle = reply.colours[m];
    g.stroke();
  }
  g.lineWidth = 1;
  if (!reply.view) return null;
  ray(reply.view.theta, "V", Math.abs(reply.view.out) > 0.5);
  const model = models.includes(reply.model) ? reply.model : models[0] ?? reply.model;
  const value = reply.view.value[model];
  const [x, y] = at(reply.view.theta, r(value));
  g.beginPath();
  g.arc(x, y, 4.5, 0, 2 * Math.PI);
  g.fillStyle = MARKS.V;
  g.fill();
  return {model, theta: reply.view.theta, value, x, y};
}

// The albedo against theta_i: each model's total (solid) and its specular part (dashed); the
// axis reaches 1.5 times the largest total below 60 degrees.
function drawAlbedo(ctx, reply, models) {
  const g = sized(ctx.$("reflectance-albedo"), ALBEDO);
  const [w, h] = ALBEDO;
  const [left, right, topEdge, bottom] = [40, w - 10, 14, h - 28];
  const angles = reply.albedo.theta_i;
  const total = (m) => reply.albedo[m].diffuse.map((d, i) => d + reply.albedo[m].specular[i]);
  let top = 0;
  for (const m of models) total(m).forEach((v, i) => { if (angles[i] <= 60) top = Math.max(top, 1.5 * v); });
  top = top || 1;
  const X = (deg) => left + (right - left) * deg / 90;
  const Y = (v) => bottom - (bottom - topEdge) * Math.min(v / top, 1.05);
  g.strokeStyle = "#d7d7d2";
  g.fillStyle = "#5f6368";
  for (let k = 0; k <= 4; k++) {
    g.beginPath(); g.moveTo(left, Y(top * k / 4)); g.lineTo(right, Y(top * k / 4)); g.stroke();
    g.fillText(format(+(top * k / 4).toPrecision(2)), 2, Y(top * k / 4) + 4);
  }
  for (let deg = 0; deg <= 90; deg += 30) g.fillText(`${deg}\u00b0`, X(deg) - 8, bottom + 14);
  g.fillText("albedo against \u03b8i (solid: total, dashed: specular)", left, h - 2);
  g.lineWidth = 2;
  for (const m of models) {
    for (const [values, dash] of [[total(m), []], [reply.albedo[m].specular, [5, 3]]]) {
      g.beginPath();
      g.setLineDash(dash);
      values.forEach((v, i) => (i === 0 ? g.moveTo(X(angles[i]), Y(v)) : g.lineTo(X(angles[i]), Y(v))));
      g.strokeStyle = reply.colours[m];
      g.stroke();
    }
  }
  g.setLineDash([]);
  g.lineWidth = 1;
}
