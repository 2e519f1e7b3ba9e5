// A/B snapshots: "keep as A" keeps the picture on screen and the controls' values; with
// "compare with A" on, A, the picture now (B) and |A - B| x AB_GAIN (of the 8-bit pixels, each
// channel) show side by side under the picture, with the fields whose values differ listed,
// kept up to date as B changes.

import {element, formatValue} from "./dom.js";

const AB_GAIN = 4;                  // the difference's gain, as the compare view's default

// The buttons.
export function wireSnapshots(ctx) {
  ctx.$("keep-a").addEventListener("click", () => keepA(ctx));
  ctx.$("compare-a").addEventListener("change", () => showSnapshots(ctx));
}

// Keep what is shown now as A.
function keepA(ctx) {
  const main = ctx.$("image-main");
  if (!main.width) return;
  const canvas = element("canvas", {width: main.width, height: main.height});
  canvas.getContext("2d").drawImage(main, 0, 0);
  ctx.snapshotA = {canvas, values: structuredClone(ctx.values), view: ctx.$("view").value};
  ctx.$("compare-a").disabled = false;
  ctx.$("compare-a").checked = true;
  showSnapshots(ctx);
}

// A, B, their difference and the changed fields (or nothing, with "compare with A" off).
export function showSnapshots(ctx) {
  const box = ctx.$("ab");
  const a = ctx.snapshotA;
  box.hidden = !a || !ctx.$("compare-a").checked;
  if (box.hidden) return;
  const main = ctx.$("image-main");
  const [width, height] = [a.canvas.width, a.canvas.height];
  const copy = (source) => {
    const canvas = element("canvas", {width, height});
    canvas.getContext("2d").drawImage(source, 0, 0, width, height);
    return canvas;
  };
  const b = copy(main);
  const difference = element("canvas", {width, height});
  const [pa, pb] = [a.canvas, b].map((c) => c.getContext("2d").getImageData(0, 0, width, height).data);
  const out = new ImageData(width, height);
  for (let i = 0; i < pa.length; i += 4) {
    for (let c = 0; c < 3; c++) out.data[i + c] = Math.min(255, AB_GAIN * Math.abs(pa[i + c] - pb[i + c]));
    out.data[i + 3] = 255;
  }
  difference.getContext("2d").putImageData(out, 0, 0);
  const changed = Object.keys({...a.values, ...ctx.values}).filter((field) =>
    JSON.stringify(a.values[field]) !== JSON.stringify(ctx.values[field]));
  const lines = changed.map((field) => `${field}: ${field in a.values ? formatValue(a.values[field]) : "(none)"} \u2192 ` +
                                       `${field in ctx.values ? formatValue(ctx.values[field]) : "(none)"}`);
  if (a.view !== ctx.$("view").value) lines.push(`view: ${a.view} \u2192 ${ctx.$("view").value}`);
  const resized = main.width !== width || main.height !== height;
  ctx.explorer.snapshots = {changed: lines, resized};
  const figure = (canvas, caption) => element("figure", {}, canvas, element("figcaption", {textContent: caption}));
  box.replaceChildren(element("div", {className: "ab-pictures"}, figure(a.canvas, "A, as kept"), figure(b, "B, now"),
                                      figure(difference, `|A \u2212 B| \u00d7 ${AB_GAIN}`)),
    element("p", {className: "note", textContent: resized ? "B is of another size than A: scaled to A's for the difference." :
      lines.length ? "" : "No field differs from A."}),
    ...(lines.length ? [element("ul", {className: "ab-changed"}, ...lines.map((text) => element("li", {textContent: text})))] : []));
}
