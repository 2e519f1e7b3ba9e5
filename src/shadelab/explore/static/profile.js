// The scan-line profile: with "profile a line" pressed, a drag across a picture draws a line
// (the camera stays), and the server's reply (profile.py) is plotted below the picture: I along
// the line in its brightest channel, the model's terms stacked under it (ki Od, ambient, each
// light's diffuse and specular), the clip level 1 dashed; in the compare view flat, Gouraud and
// Phong's I on the same plot. The line is read again after every edit, once its picture is shown.

import {SHADING_NAME, element, format, svgElement} from "./dom.js";

const PROFILE_PLOT = {width: 640, height: 220, left: 40, right: 10, top: 10, bottom: 26};
const CLIP_LEVEL = 1;               // encoded intensities clip here
const TERM_COLOURS = {intrinsic: "#8e24aa", ambient: "#9aa0a6", diffuse: ["#f0a04b", "#e07b39", "#c2571a", "#9c3d0f"],
                      specular: ["#7fb3e6", "#4a8fd4", "#1a5fb4", "#0d3d7a"], reflected: "#2e7d32", transmitted: "#00897b"};
const MODE_COLOURS = {flat: "#b3261e", gouraud: "#2e7d32", phong: "#1d1f21"};

// The mode button and the drawing of the line on every picture.
export function wireProfile(ctx) {
  const button = ctx.$("profile-mode");
  button.addEventListener("click", () => {
    ctx.profileMode = !ctx.profileMode;
    button.setAttribute("aria-pressed", String(ctx.profileMode));
  });
  for (const frame of ctx.root.querySelectorAll(".frame")) {
    const canvas = frame.querySelector("canvas");
    const overlay = svgElement("svg", {class: "scan-overlay", viewBox: "0 0 1 1", preserveAspectRatio: "none"},
                               svgElement("line", {"vector-effect": "non-scaling-stroke"}));
    frame.append(overlay);
    const at = (event) => {
      const box = canvas.getBoundingClientRect();
      return [Math.min(1, Math.max(0, (event.clientX - box.left) / box.width)),
              Math.min(1, Math.max(0, (event.clientY - box.top) / box.height))];
    };
    let start = null;
    frame.addEventListener("pointerdown", (event) => {         // before the camera's, on the canvas
      if (!ctx.profileMode || event.button !== 0) return;
      event.stopPropagation();
      event.preventDefault();
      frame.setPointerCapture(event.pointerId);
      start = at(event);
      ctx.profileLine = {slot: canvas.dataset.slot, from: start, to: start};
      markLine(ctx);
    }, {capture: true});
    frame.addEventListener("pointermove", (event) => {
      if (!start) return;
      event.stopPropagation();
      ctx.profileLine.to = at(event);
      markLine(ctx);
    }, {capture: true});
    const done = (event) => {
      if (!start) return;
      event.stopPropagation();
      start = null;
      ctx.profileLine.to = at(event);
      markLine(ctx);
      askProfile(ctx);
    };
    frame.addEventListener("pointerup", done, {capture: true});
    frame.addEventListener("pointercancel", done, {capture: true});
  }
}

// The line on its picture (the others show none).
function markLine(ctx) {
  const line = ctx.profileLine;
  for (const overlay of ctx.root.querySelectorAll(".scan-overlay")) {
    const slot = overlay.parentElement.querySelector("canvas").dataset.slot;
    const shown = line && line.slot === slot;
    overlay.classList.toggle("shown", Boolean(shown));
    if (shown) {
      const [[x1, y1], [x2, y2]] = [line.from, line.to];
      for (const [name, value] of Object.entries({x1, y1, x2, y2})) overlay.firstChild.setAttribute(name, value);
    }
  }
}

// Ask for the profile of the line on the latest picture.
function askProfile(ctx) {
  const line = ctx.profileLine;
  const [width, height] = ctx.explorer.full;
  const pixel = ([fx, fy]) => [Math.min(width - 1, Math.floor(fx * width)), Math.min(height - 1, Math.floor(fy * height))];
  line.basis = ctx.explorer.seq;
  line.asked = ctx.send({op: "profile", from: pixel(line.from), to: pixel(line.to)});
}

// A picture of a later state is on screen: read the line again.
export function reprofile(ctx, shown) {
  const line = ctx.profileLine;
  if (!line || line.asked === undefined || shown.preview || shown.partial || shown.seq <= line.basis) return;
  askProfile(ctx);
}

// Another scene: no line, no plot.
export function clearProfile(ctx) {
  ctx.profileLine = null;
  ctx.explorer.profile = null;
  ctx.$("profile").hidden = true;
  markLine(ctx);
}

// The profile reply: the plot (``ctx.explorer.profilePlot`` records what it drew).
export function showProfile(ctx, reply) {
  if (!ctx.profileLine || reply.seq < (ctx.profileLine.asked ?? 0)) return;
  ctx.explorer.profile = reply;
  const count = reply.points.length;
  const channel = [0, 1, 2].reduce((best, c) => (Math.max(...reply.pixel.map((p) => p[c])) >
                                                 Math.max(...reply.pixel.map((p) => p[best])) ? c : best), 0);
  const modes = Object.entries(reply.modes ?? {});
  const top = Math.max(1.1, ...reply.pixel.map((p) => p[channel]), ...modes.flatMap(([, v]) => v.map((p) => p[channel]))) * 1.05;
  const {width, height, left, right, top: pad, bottom} = PROFILE_PLOT;
  const w = width - left - right;
  const h = height - pad - bottom;
  const X = (k) => left + (count > 1 ? (k / (count - 1)) * w : w / 2);
  const Y = (v) => pad + (1 - v / top) * h;
  const svg = svgElement("svg", {class: "profile-plot", width, height, viewBox: `0 0 ${width} ${height}`, role: "img",
                                 "aria-label": "I along the line, its terms stacked"},
    svgElement("rect", {x: left, y: pad, width: w, height: h, fill: "#fff", stroke: "#d9dce0"}));
  for (let t = 0; t <= top; t += top > 2.5 ? 1 : 0.25) {
    svg.append(svgElement("text", {x: left - 4, y: Y(t) + 4, "text-anchor": "end", class: "tick"}, format(t)));
  }
  const record = {channel, stacks: [], clip: Y(CLIP_LEVEL), top, modes: {}};
  let below = new Array(count).fill(0);
  const legend = [];
  for (const term of reply.terms) {
    const above = below.map((b, k) => b + term.values[k][channel]);
    const colours = TERM_COLOURS[term.aov];
    const colour = Array.isArray(colours) ? colours[(term.light ?? 0) % colours.length] : colours;
    const outline = [...above.map((v, k) => [X(k), Y(v)]), ...below.map((v, k) => [X(k), Y(v)]).reverse()];
    svg.append(svgElement("polygon", {class: "stack", "data-aov": term.aov, points: outline.map((p) => p.map((c) => c.toFixed(2)).join(",")).join(" "),
                                      fill: colour, "fill-opacity": 0.85}));
    const name = `${term.light === null ? "" : `light ${term.light} `}${term.aov}`;
    record.stacks.push({name, top: above});
    legend.push([name, colour]);
    below = above;
  }
  const polyline = (values, colour, dashed) => svgElement("polyline", {points: values.map((v, k) => `${X(k).toFixed(2)},${Y(v).toFixed(2)}`).join(" "),
    fill: "none", stroke: colour, "stroke-width": 1.6, ...(dashed ? {"stroke-dasharray": "5 3"} : {})});
  const total = reply.pixel.map((p) => p[channel]);
  svg.append(polyline(total, "#1d1f21", false));
  for (const [mode, values] of modes) {
    svg.append(polyline(values.map((p) => p[channel]), MODE_COLOURS[mode], mode !== reply.shading));
    record.modes[mode] = values.map((p) => p[channel]);
    legend.push([`I, ${SHADING_NAME[mode]}`, MODE_COLOURS[mode]]);
  }
  svg.append(svgElement("line", {class: "clip-level", x1: left, x2: left + w, y1: Y(CLIP_LEVEL), y2: Y(CLIP_LEVEL), stroke: "#ff3df5", "stroke-dasharray": "4 3"}),
             svgElement("text", {x: left + w - 4, y: Y(CLIP_LEVEL) - 4, "text-anchor": "end", class: "tick"}, "clip level 1"),
             svgElement("text", {x: left, y: height - 8, class: "tick"}, `(${reply.points[0].join(", ")})`),
             svgElement("text", {x: left + w, y: height - 8, "text-anchor": "end", class: "tick"}, `(${reply.points[count - 1].join(", ")})`));
  record.total = total;
  ctx.explorer.profilePlot = record;
  const box = ctx.$("profile");
  box.hidden = false;
  box.replaceChildren(element("h3", {textContent: `I along the line, ${count} pixels, channel ${"RGB"[channel]} (the brightest), ` +
                                     "the terms stacked under it"}), svg,
    element("div", {className: "profile-legend"}, ...legend.map(([name, colour]) => element("span", {},
      element("i", {style: `background: ${colour}`}), name)), element("span", {}, element("i", {style: "background: #1d1f21"}), "I")));
}
