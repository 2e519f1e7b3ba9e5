// The curves behind the sliders (slides 11 to 14), small SVG plots under their controls: beside n
// the highlight's fall-off cos^n(alpha), beside kd Lambert's kd cos(theta), beside c1 c2 c3
// fatt(d), beside a spot's cutoff and exponent its factor against the angle off its axis. Each
// draws one function of the model (model.py; the formulas of its docstring, plotted here for the
// reader, never used to make a pixel), with the probed point's angle or distance marked.

import {element, format, svgElement} from "./dom.js";
import {lightGeometry, spotAngle} from "./geometry.js";
import {shownSample} from "./probe.js";

const PLOT = {width: 260, height: 96, left: 30, right: 8, top: 8, bottom: 22};
const POINTS = 91;                      // samples of each curve
const cosDegrees = (a) => Math.cos((a * Math.PI) / 180);

// model.shade_point, the specular factor: max(R.V, 0)^n, alpha the angle between R and V (with
// "blinn", max(N.H, 0)^n, alpha between N and H); 0^0 = 1 as in model.power's caller.
export const specularFactor = (alpha, n) => Math.pow(Math.max(cosDegrees(alpha), 0), n);
// model.shade_point, the diffuse factor times kd: kd max(N.L, 0), theta the angle between N and L.
export const lambertFactor = (theta, kd) => kd * Math.max(cosDegrees(theta), 0);
// model.incident, the attenuation: fatt = min(1, 1 / (c1 + c2 d + c3 d^2)) (1 where the sum is
// at most 1, so also where it is 0).
export function attenuationFactor(d, [c1, c2, c3]) {
  const sum = c1 + c2 * d + c3 * d * d;
  return sum <= 1 ? 1 : 1 / sum;
}
// model.incident, Warn's spot: (-L.D)^p inside the cone (cos of the angle at least cos(cutoff),
// and above 0), 0 outside; gamma the angle between the spot's axis D and the ray to the point.
export function spotFactor(gamma, cutoff, p) {
  const cosine = cosDegrees(gamma);
  return cosine >= cosDegrees(cutoff) && cosine > 0 ? Math.pow(cosine, p) : 0;
}

// What the probe says about material ``name`` and light ``j``, at the sample the diagram shows:
// {alpha, theta} where the probed point is of that material, {d, L} for the light.
function probed(ctx, name, j) {
  const p = ctx.explorer.probe;
  if (!p || !p.hit || !p.samples || !p.samples.length) return {};
  const s = p.samples[shownSample(ctx, p)];
  const found = {};
  if (j !== undefined) {
    const l = s.lights.find((x) => x.light === j);
    if (l) Object.assign(found, {d: l.d, L: l.L});
  }
  if (name !== undefined && p.material && (p.material.part ?? p.material.name) === name && s.lights.length) {
    const g = lightGeometry(s, s.lights[0], p.material.specular);
    Object.assign(found, {alpha: g.alpha, theta: g.theta, light: s.lights[0].light});
  }
  return found;
}

// The curves: which control they sit under (a field name's last part), the fields they read,
// and what they draw: {x: [from, to], unit, label, f(x), mark (x or undefined), note}.
const CURVES = [
  {key: "n", reads: ["n", "specular"], of: "material",
   draw(v, at) {
     const blinn = v.specular === "blinn";
     return {x: [0, 90], unit: "\u00b0", xLabel: blinn ? "\u03b1 (N to H)" : "\u03b1 (R to V)",
             label: blinn ? `cos\u207f \u03b1 = (N\u00b7H)^${format(v.n)}` : `cos\u207f \u03b1 = (R\u00b7V)^${format(v.n)}`,
             f: (a) => specularFactor(a, v.n), mark: at.alpha, markName: "\u03b1", light: at.light};
   }},
  {key: "kd", reads: ["kd"], of: "material",
   draw(v, at) {
     return {x: [0, 90], unit: "\u00b0", xLabel: "\u03b8 (N to L)", label: `kd cos \u03b8, kd = ${format(v.kd)}`,
             f: (t) => lambertFactor(t, v.kd), mark: at.theta, markName: "\u03b8", light: at.light};
   }},
  {key: "attenuation", reads: ["attenuation"], of: "light",
   draw(v, at) {
     const finite = typeof at.d === "number" && Number.isFinite(at.d);
     const top = Math.max(5, Math.ceil(1.5 * (finite ? at.d : 0)));
     const [c1, c2, c3] = v.attenuation;
     return {x: [0, top], unit: "", xLabel: "d", label: `fatt = min(1, 1 / (${format(c1)} + ${format(c2)} d + ${format(c3)} d\u00b2))`,
             f: (d) => attenuationFactor(d, v.attenuation), mark: finite ? at.d : undefined, markName: "d"};
   }},
  {key: ["cutoff", "exponent"], reads: ["cutoff", "exponent", "direction"], of: "light",
   draw(v, at) {
     const gamma = at.L && v.direction ? spotAngle(at.L, v.direction) : undefined;
     return {x: [0, 90], unit: "\u00b0", xLabel: "angle off the axis", label: `spot = cos^${format(v.exponent)} inside ${format(v.cutoff)}\u00b0`,
             f: (g) => spotFactor(g, v.cutoff, v.exponent), mark: gamma, markName: "\u03b3"};
   }},
];

// A field's parts: "materials.left.n" -> {of: "material", name: "left", key: "n"}; a mesh's own
// material "objects[0].materials[1].n" -> {of: "material", name: "objects[0].materials[1]", key: "n"};
// "lights[0].cutoff" -> {of: "light", j: 0, key: "cutoff"}.
function fieldParts(field) {
  let m = /^(objects\[\d+\]\.materials\[\d+\])\.(\w+)$/.exec(field);
  if (m) return {of: "material", name: m[1], key: m[2], prefix: `${m[1]}.`};
  m = /^materials\.(.+)\.(\w+)$/.exec(field);
  if (m) return {of: "material", name: m[1], key: m[2], prefix: `materials.${m[1]}.`};
  m = /^lights\[(\d+)\]\.(\w+)$/.exec(field);
  if (m) return {of: "light", j: +m[1], key: m[2], prefix: `lights[${m[1]}].`};
  return null;
}

// Put the curves under their controls (after ``buildControls``); ctx.curves lists them.
export function attachCurves(ctx) {
  ctx.curves = [];
  for (const field of Object.keys(ctx.rows)) {
    const parts = fieldParts(field);
    if (!parts) continue;
    for (const curve of CURVES) {
      const keys = [curve.key].flat();
      if (curve.of !== parts.of || parts.key !== keys[keys.length - 1]) continue;
      if (!keys.every((k) => `${parts.prefix}${k}` in ctx.rows)) continue;
      const holder = element("div", {className: "curve"});
      holder.dataset.curve = field;
      ctx.rows[field].after(holder);
      ctx.curves.push({curve, field, parts, holder});
    }
  }
  drawCurves(ctx);
}

// Draw the curves again (all, or those reading ``field``).
export function drawCurves(ctx, field) {
  ctx.explorer.curves = ctx.explorer.curves ?? {};
  for (const c of ctx.curves ?? []) {
    if (field && !c.curve.reads.some((k) => field === `${c.parts.prefix}${k}`)) continue;
    const values = Object.fromEntries(c.curve.reads.map((k) => [k, ctx.values[`${c.parts.prefix}${k}`]]));
    const at = probed(ctx, c.parts.name, c.parts.j);
    const plot = c.curve.draw(values, at);
    c.holder.replaceChildren(...plotted(plot, c.field, ctx.explorer.curves));
  }
}

// The SVG of ``plot`` and a line under it; ``record[field]`` receives its points and marker.
function plotted(plot, field, record) {
  const {width, height, left, right, top, bottom} = PLOT;
  const [x0, x1] = plot.x;
  const [y0, y1] = [0, 1];
  const w = width - left - right;
  const h = height - top - bottom;
  const X = (x) => left + ((x - x0) / (x1 - x0)) * w;
  const Y = (y) => top + (1 - (y - y0) / (y1 - y0)) * h;
  const xs = Array.from({length: POINTS}, (_, i) => x0 + ((x1 - x0) * i) / (POINTS - 1));
  const ys = xs.map(plot.f);
  const svg = svgElement("svg", {class: "plot", width, height, viewBox: `0 0 ${width} ${height}`, role: "img",
                                 "aria-label": plot.label, "data-x0": x0, "data-x1": x1, "data-y0": y0, "data-y1": y1,
                                 "data-left": left, "data-top": top, "data-width": w, "data-height": h},
    svgElement("rect", {x: left, y: top, width: w, height: h, fill: "#fff", stroke: "#d9dce0"}),
    ...[0, 0.5, 1].map((t) => svgElement("text", {x: left - 4, y: Y(t) + 4, "text-anchor": "end", class: "tick"}, String(t))),
    ...[x0, (x0 + x1) / 2, x1].map((t) => svgElement("text", {x: X(t), y: height - 8, "text-anchor": "middle", class: "tick"},
                                                     `${format(t)}${plot.unit}`)),
    svgElement("polyline", {class: "curve-line", points: xs.map((x, i) => `${X(x).toFixed(2)},${Y(ys[i]).toFixed(2)}`).join(" "),
                            fill: "none", stroke: "#1a5fb4", "stroke-width": 1.6}));
  const marked = plot.mark !== undefined && plot.mark >= x0 && plot.mark <= x1;
  let caption = `${plot.label}, against ${plot.xLabel}`;
  if (marked) {
    const y = plot.f(plot.mark);
    svg.append(svgElement("line", {x1: X(plot.mark), y1: top, x2: X(plot.mark), y2: top + h, stroke: "#ff3df5", "stroke-dasharray": "3 2"}),
               svgElement("circle", {class: "mark", cx: X(plot.mark), cy: Y(y), r: 4, fill: "#ff3df5", stroke: "#000", "stroke-width": 0.8}));
    caption += `; at the probed pixel ${plot.markName} = ${format(+plot.mark.toFixed(2))}${plot.unit}: ${format(y)}` +
      (plot.light !== undefined ? ` (light ${plot.light})` : "");
  } else if (plot.mark !== undefined) caption += `; the probed ${plot.markName} = ${format(+plot.mark.toFixed(2))}${plot.unit} is off the plot`;
  record[field] = {x: xs, y: ys, mark: marked ? {x: plot.mark, y: plot.f(plot.mark)} : null, label: plot.label};
  return [svg, element("div", {className: "curve-caption", textContent: caption})];
}
