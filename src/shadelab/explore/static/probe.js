// The probe: what the model used at one pixel (the server's probe.py reply), kept up to date. The
// page asks again for the same pixel after every edit, once the edit's picture is on screen, and
// forgets it when another scene comes (open, lesson, upload, reset, a link).

import {SHADING_NAME, element, format, notation} from "./dom.js";


// Which of probe ``p``'s samples the diagrams and the curves' marks show: the one the reader
// picked (ctx.probeSample), else the one of the largest weight (of Gouraud's corners, the one
// nearest the pixel; the pixel itself under Phong, the centroid under flat shading).
export function shownSample(ctx, p) {
  const samples = p.samples ?? [];
  if (ctx.probeSample !== null && ctx.probeSample !== undefined && ctx.probeSample < samples.length) return ctx.probeSample;
  return samples.reduce((best, s, k) => (s.weight > samples[best].weight ? k : best), 0);
}

// The pixel under a pointer event on an image, as fractions of the image's box.
export function pointedAt(event) {
  const image = event.currentTarget;
  const box = image.getBoundingClientRect();
  return {fx: (event.clientX - box.left) / box.width, fy: (event.clientY - box.top) / box.height, slot: image.dataset.slot};
}

// Probe the pixel at ``where`` ({fx, fy, slot}) of the latest full frame.
export function probePixel(ctx, where) {
  const latest = ctx.explorer.last[where.slot];
  ctx.probing = {...where, basis: ctx.explorer.seq, asked: null, inFlight: false,
                 done: latest && latest.progress && latest.progress.done ? latest.seq : null};
  askProbe(ctx);
}

function askProbe(ctx) {
  const p = ctx.probing;
  const [width, height] = ctx.explorer.full;
  const x = Math.min(width - 1, Math.max(0, Math.floor(p.fx * width)));
  const y = Math.min(height - 1, Math.max(0, Math.floor(p.fy * height)));
  p.basis = ctx.explorer.seq;
  p.inFlight = true;
  p.asked = ctx.send({op: "probe", x, y, shading: p.slot in SHADING_NAME ? p.slot : null});
}

// A picture of a later state than the probe's is on screen, or a refining picture is done:
// probe the same pixel again (one request at a time: a reply that finds a still later picture
// asks once more).
export function reprobe(ctx, shown) {
  showOnScreen(ctx);
  const p = ctx.probing;
  if (!p || p.inFlight || shown.preview) return;
  const done = shown.progress && shown.progress.done && p.done !== shown.seq;
  if (shown.seq > p.basis || done) {
    if (shown.progress && shown.progress.done) p.done = shown.seq;      // its terms are of the finished picture
    askProbe(ctx);
  }
}

// The probe's reply: show it unless the scene changed since it was asked.
export function probeReplied(ctx, reply, show) {
  const p = ctx.probing;
  if (!p || (reply.seq !== undefined && reply.seq !== null && reply.seq < (p.asked ?? 0))) return;
  p.inFlight = false;
  ctx.explorer.probe = reply;
  show(reply);
  markPixel(ctx);

  const latest = ctx.explorer.last[p.slot] ?? ctx.explorer.last.main;
  if (latest) reprobe(ctx, latest);
}

// The probe was refused (a pixel outside the picture): stop asking.
export function probeRefused(ctx, seq) {
  if (ctx.probing && ctx.probing.asked === seq) clearProbe(ctx);
}

// Another scene: no probe, no panel, no marker.
export function clearProbe(ctx) {
  ctx.probing = null;
  ctx.explorer.probe = null;
  const panel = ctx.$("probe");
  panel.replaceChildren();
  panel.hidden = true;
  markPixel(ctx);
}

// The marker on the image where the probed pixel is (on the probed slot only).
export function markPixel(ctx) {
  for (const marker of ctx.root.querySelectorAll(".marker")) {
    const slot = marker.parentElement.querySelector("canvas").dataset.slot;
    const p = ctx.probing;
    marker.hidden = !p || !ctx.explorer.probe || p.slot !== slot;
    if (!marker.hidden) {
      marker.style.left = `${p.fx * 100}%`;
      marker.style.top = `${p.fy * 100}%`;
    }
  }
}

// The probe's row of what the screen shows at the pixel (0 to 255): the stored value of the
// sharp picture the terms explain, or, once the antialiased frames are in, the mean of their
// samples, which the terms do not explain.
function showOnScreen(ctx) {
  const row = ctx.$("probe").querySelector("tr.on-screen");
  const p = ctx.explorer.probe;
  const canvas = ctx.probing && ctx.root.querySelector(`canvas[data-slot="${ctx.probing.slot}"]`);
  if (!row || !p || !canvas || p.x >= canvas.width || p.y >= canvas.height) return;
  const shown = [...canvas.getContext("2d").getImageData(p.x, p.y, 1, 1).data.slice(0, 3)];
  const samples = ctx.explorer.last[ctx.probing.slot]?.antialias ?? 1;
  row.replaceChildren(element("td", {textContent: "shown (0 to 255)"}),
                      element("td", {className: "formula", textContent: samples > 1 ? `antialiased: the mean of ${samples} samples` : ""}),
                      ...cells(shown));
  ctx.$("probe").querySelector("p.on-screen").textContent = samples > 1
    ? `The terms are of one sample at the pixel's centre, the sharp picture; the pixel on screen is the mean of ${samples} ` +
      "samples within it (antialiased), which may differ."
    : "The terms are of one sample at the pixel's centre, the picture on screen.";
  ctx.explorer.onScreen = {pixel: shown, samples};
}

const rgb = (v) => v.map(format).join(", ");
const cells = (v) => v.map((x) => element("td", {textContent: format(x)}));
// A vector as a table shows it: its components, which may wrap between them.
const vec = (v) => element("span", {className: "vec"}, ...v.map((x, i) =>
  element("span", {textContent: (typeof x === "number" ? x.toFixed(3) : x) + (i < v.length - 1 ? "," : "")})));

// The panel of a probe reply; ``diagrams(p)``: the vector diagrams' element (or null).
export function showProbe(ctx, p, diagrams) {
  const panel = ctx.$("probe");
  panel.hidden = false;
  const how = {raytrace: () => "ray traced",
               pathtrace: () => `path traced, ${p.refined.samples} sample${p.refined.samples === 1 ? "" : "s"}`,
               radiosity: () => `radiosity after ${p.refined.shots.toLocaleString("en")} shots, ${SHADING_NAME[p.shading]} display`,
               raster: () => `${SHADING_NAME[p.shading]} shading`}[p.renderer];
  panel.replaceChildren(element("h2", {textContent: `Pixel (${p.x}, ${p.y})${how ? `, ${how()}` : ""}`}));
  if (!p.hit) {
    panel.append(element("p", {textContent: `No surface here: the background, [${rgb(p.background)}].`}));
    return;
  }
  const m = p.material;
  panel.append(element("p", {className: "material", innerHTML: notation(
    `material ${m.name ? `\u201c${m.name}\u201d` : ""}: ka = ${format(m.ka)}, kd = ${format(m.kd)}, ks = ${format(m.ks)}, ` +
    `n = ${format(m.n)}, Od = [${rgb(m.Od)}], Os = [${rgb(m.Os)}], ki = ${format(m.ki)}` +
    `${m.specular === "blinn" ? " (Blinn: (N\u00b7H)^n in place of (R\u00b7V)^n)" : ""}; Ia = [${rgb(p.Ia)}]`)}));

  const terms = element("table", {className: "terms"},
                        element("tr", {}, ...["term", "", "R", "G", "B"].map((t) => element("th", {textContent: t}))));
  for (const term of p.terms) {
    const who = term.light === null ? "" : `light ${term.light}: `;
    terms.append(element("tr", {}, element("td", {textContent: who + term.aov.replace(/_\d+$/, "")}),
                         element("td", {className: "formula", innerHTML: notation(term.name)}), ...cells(term.value)));
  }
  terms.append(element("tr", {className: "total"}, element("td", {textContent: "sum I"}), element("td"), ...cells(p.sum)));
  terms.append(element("tr", {}, element("td", {textContent: "the pixel's I"}), element("td"), ...cells(p.pixel)));
  terms.append(element("tr", {}, element("td", {textContent: "stored (0 to 255)"}),
                       element("td", {className: "formula", textContent: p.clipped ? "clipped above 1" : ""}), ...cells(p.encoded)));
  terms.append(element("tr", {className: "on-screen"}));
  const figure = diagrams(p);
  panel.append(element("div", {className: "probe-top"}, element("div", {},
    element("h3", {textContent: "Terms of the model at this pixel"}), terms,
    element("p", {className: "note on-screen"})), ...(figure ? [figure] : [])));
  showOnScreen(ctx);
  if (p.renderer === "radiosity") {
    panel.append(element("p", {className: "note", textContent: "Radiosity: B = E + \u03c1 \u03a3 F B of the patches, " +
      "spread over the pixels, plus the lights' highlight per pixel; its ambient term is the light of the other patches " +
      "and the environment (B \u2212 E), its diffuse term E the lights' own."}));
    return;
  }

  const factors = element("table", {className: "factors"}, element("tr", {}, ...["light", "kind", "IL", "N\u00b7L", "R\u00b7V", "fatt", "spot"]
    .map((t) => element("th", {innerHTML: notation(t)}))));
  for (const l of p.lights) {
    factors.append(element("tr", {}, element("td", {textContent: l.light}), element("td", {textContent: l.kind}),
                           element("td", {textContent: `[${rgb(l.IL)}]`}), ...cells([l.n_dot_l, l.r_dot_v, l.fatt, l.spot])));
  }
  panel.append(element("h3", {innerHTML: notation("Factors (max(N\u00b7L, 0), max(R\u00b7V, 0), fatt, spot)")}), factors);

  // the weights and each point's I only where the pixel mixes several points (Gouraud's corners)
  const several = p.samples.length > 1;
  const geometry = element("table", {className: "geometry"}, element("tr", {},
    ...["where", ...(several ? ["weight"] : []), "p", "N", "V", "light", "L", "R", "d", ...(several ? ["I there"] : [])]
      .map((t) => element("th", {textContent: t}))));
  const blank = () => element("td");
  for (const s of p.samples) {
    const rows = s.lights.length ? s.lights : [null];
    rows.forEach((l, i) => {
      const first = i === 0;
      const point = (cell) => (first ? cell : blank());
      geometry.append(element("tr", {},
        point(element("td", {textContent: s.where})), ...(several ? [point(element("td", {textContent: format(s.weight)}))] : []),
        point(element("td", {}, vec(s.point))), point(element("td", {}, vec(s.N))), point(element("td", {}, vec(s.V))),
        ...(l ? [element("td", {textContent: l.samples > 1 ? `${l.light} (mean of ${l.samples})` : l.light}),
                 element("td", {}, vec(l.L)), element("td", {}, vec(l.R)), element("td", {textContent: format(l.d)})]
          : [blank(), blank(), blank(), blank()]),
        ...(several ? [point(element("td", {textContent: `[${rgb(s.I)}]`}))] : [])));
    });
  }
  const where = {raytrace: "Ray traced: the model is evaluated where the pixel's primary ray hits, with shadow rays; kr I(R) and kt I(T) add what the mirror and refracted rays bring.",
                 pathtrace: "Path traced: the lights' terms are evaluated where the pixel's primary rays hit, with shadow rays (shown here for the hit through the pixel's centre); the ambient term is what the paths brought from other surfaces and the environment, the integral Ia ka Od stands for; kr I(R) and kt I(T) what the mirror and refracted paths brought.",
                 phong: "Phong: the model is evaluated at this pixel, with the interpolated normal.",
                 flat: "Flat: the model is evaluated once, at the triangle's centroid with its face normal.",
                 gouraud: "Gouraud: the model is evaluated at the triangle's corners; the pixel is weight \u00d7 I summed over them."};
  panel.append(element("h3", {textContent: "Where the model was evaluated"}),
               element("p", {className: "note", textContent: (where[p.renderer] || where[p.shading]) + " Directions point away from the surface: L towards the light, V towards the eye, R = 2 (N\u00b7L) N \u2212 L."}),
               element("div", {className: "scroll"}, geometry));
}
