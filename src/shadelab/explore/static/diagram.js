// The vector diagram at the probed point (SVG), one per light: N, L and R in the plane of N and
// L, with the surface; V (and Blinn's H) as their projections onto that plane, dashed where they
// leave it; the angles theta (N to L) and alpha (R to V, or N to H) marked, with their cosines.

import {element, format, svgElement} from "./dom.js";
import {lightGeometry} from "./geometry.js";

const SIZE = [250, 200];            // the drawing's width and height, CSS pixels
const ORIGIN = [125, 118];          // where the point is
const SCALE = 82;                   // a unit vector's length
const COLOURS = {N: "#1d1f21", L: "#d97706", R: "#1a5fb4", V: "#2e7d32", H: "#8e24aa"};
const OUT_OF_PLANE = 0.5;           // degrees: a vector further out of the plane is drawn dashed

// [x, y] in the drawing of a point [right, up] of the plane.
const drawn = ([u, v], r = SCALE) => [ORIGIN[0] + r * u, ORIGIN[1] - r * v];
const atAngle = (a, r) => drawn([Math.cos(a), Math.sin(a)], r);

function arrow(name, end, dashed) {
  const [x, y] = drawn(end);
  const [x0, y0] = ORIGIN;
  const length = Math.hypot(x - x0, y - y0) || 1;
  const [ux, uy] = [(x - x0) / length, (y - y0) / length];
  const head = [[x, y], [x - 9 * ux - 4 * uy, y - 9 * uy + 4 * ux], [x - 9 * ux + 4 * uy, y - 9 * uy - 4 * ux]];
  const [lx, ly] = [x + 11 * ux, y + 11 * uy];
  return svgElement("g", {class: `vector vector-${name}`, "data-vector": name, "data-end": `${x.toFixed(2)},${y.toFixed(2)}`},
    svgElement("line", {x1: x0, y1: y0, x2: x, y2: y, stroke: COLOURS[name], "stroke-width": 2,
                        ...(dashed ? {"stroke-dasharray": "5 3"} : {})}),
    svgElement("polygon", {points: head.map((p) => p.join(",")).join(" "), fill: COLOURS[name]}),
    svgElement("text", {x: lx, y: ly + 4, "text-anchor": "middle", fill: COLOURS[name], "font-weight": 600}, name));
}

// An arc between the directions of a and b (plane coordinates), radius r, labelled.
function arc(a, b, r, label, colour) {
  let [from, to] = [Math.atan2(a[1], a[0]), Math.atan2(b[1], b[0])];
  if (to - from > Math.PI) to -= 2 * Math.PI;
  if (from - to > Math.PI) to += 2 * Math.PI;
  const [x0, y0] = atAngle(from, r);
  const [x1, y1] = atAngle(to, r);
  const sweep = to > from ? 0 : 1;             // the drawing's y points down
  const [lx, ly] = atAngle((from + to) / 2, r + 12);
  return svgElement("g", {class: "angle"},
    svgElement("path", {d: `M ${x0} ${y0} A ${r} ${r} 0 0 ${sweep} ${x1} ${y1}`, fill: "none", stroke: colour, "stroke-width": 1.2}),
    svgElement("text", {x: lx, y: ly + 4, "text-anchor": "middle", fill: colour, "font-style": "italic"}, label));
}

const fixed = (x, k = 3) => x.toFixed(k);

// The diagram of one light at probe sample ``s``; ``record`` receives what it drew.
function lightDiagram(s, l, specular, record) {
  const g = lightGeometry(s, l, specular);
  const dashedV = g.vOut > OUT_OF_PLANE;
  const dashedH = g.hOut > OUT_OF_PLANE;
  const [width, height] = SIZE;
  const svg = svgElement("svg", {class: "diagram", width, height, viewBox: `0 0 ${width} ${height}`, role: "img",
                                 "aria-label": `N, L, R and V at the point, light ${l.light}`},
    svgElement("rect", {x: 10, y: ORIGIN[1], width: width - 20, height: height - ORIGIN[1] - 4, fill: "#eceef0"}),
    svgElement("line", {x1: 10, y1: ORIGIN[1], x2: width - 10, y2: ORIGIN[1], stroke: "#5f6368", "stroke-width": 1.5}),
    arc(g.N, g.L, 30, "\u03b8", COLOURS.L),
    g.blinn ? arc(g.N, g.H, 46, "\u03b1", COLOURS.H) : arc(g.R, g.V, 46, "\u03b1", COLOURS.V),
    arrow("N", g.N, false), arrow("L", g.L, false), arrow("R", g.R, false), arrow("V", g.V, dashedV),
    ...(g.blinn ? [arrow("H", g.H, dashedH)] : []));
  const lines = [
    `\u03b8 = ${g.theta.toFixed(1)}\u00b0, cos \u03b8 = N\u00b7L = ${fixed(g.cosTheta)}` +
      (g.cosTheta <= 0 ? ": the light is behind the surface (no diffuse or specular term)" : ""),
    g.blinn ? `\u03b1 (N to H) = ${g.alpha.toFixed(1)}\u00b0, cos \u03b1 = N\u00b7H = ${fixed(g.cosAlpha)} (Blinn)`
      : `\u03b1 (R to V) = ${g.alpha.toFixed(1)}\u00b0, cos \u03b1 = R\u00b7V = ${fixed(g.cosAlpha)}`,
  ];
  if (dashedV) lines.push(`V is ${g.vOut.toFixed(1)}\u00b0 out of the plane of N and L: drawn dashed is its projection; \u03b1 is the true angle`);
  if (g.blinn && dashedH) lines.push(`H is ${g.hOut.toFixed(1)}\u00b0 out of the plane: drawn dashed is its projection`);
  record.push({light: l.light, ...g, vDashed: dashedV, origin: ORIGIN, scale: SCALE});
  return element("figure", {className: "diagram-light"}, svg,
                 element("figcaption", {}, element("strong", {textContent: `light ${l.light}`}),
                         ...lines.map((text) => element("div", {textContent: text}))));
}

// The diagrams of probe reply ``p`` at its sample ``index`` (the pixel, the centroid, or a
// corner), or null where there is no point to draw (the background, radiosity); ``choose(k)``
// is called when the reader picks another sample. ``record`` (an array) receives each light's
// drawn geometry.
export function vectorDiagrams(p, index, choose, record) {
  if (!p.hit || !p.samples || !p.samples.length) return null;
  const s = p.samples[Math.min(index, p.samples.length - 1)];
  const box = element("div", {className: "diagrams"});
  const title = element("h3", {textContent: `The vectors at ${s.where}`});
  box.append(title);
  if (p.samples.length > 1) {       // Gouraud's corners: the pixel is their I, weighted
    const pick = element("select", {title: "where the model was evaluated"},
                         ...p.samples.map((t, k) => new Option(`${t.where} (weight ${format(t.weight)})`, k)));
    pick.value = String(p.samples.indexOf(s));
    pick.addEventListener("change", () => choose(+pick.value));
    title.replaceChildren("The vectors at ", pick);
    const heaviest = Math.max(...p.samples.map((t) => t.weight));
    box.append(element("p", {className: "note", textContent: `${s.weight === heaviest ? "The corner of the largest weight, " +
      "nearest the pixel" : `A corner of weight ${format(s.weight)}`}; the table of factors (N\u00b7L, R\u00b7V, fatt, spot) ` +
      "gives the pixel's, interpolated from the three corners with their weights, as its I is."}));
  }
  if (!s.lights.length) box.append(element("p", {className: "note", textContent: "No lights: only N and V."}));
  const row = element("div", {className: "diagram-row"}, ...s.lights.map((l) => lightDiagram(s, l, p.material.specular, record)));
  box.append(row);
  return box;
}
