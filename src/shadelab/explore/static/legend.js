// The colour bar under a view of one term or factor, so that a grey level reads as a number:
// each channel of a term, and a factor (N.L, R.V, fatt, spot), is drawn as value x 255, from 0
// (black) to 1 (white), clipped above; depth from the nearest point (white) to the farthest
// (0.2, dark grey); a normal's x, y, z as the red, green and blue of (N + 1) / 2. The image
// itself and the clipped view have no bar (the probe reads their pixels).

import {element, notation} from "./dom.js";

const TICKS = [0, 0.25, 0.5, 0.75, 1];
const DEPTH_FAR = 0.2;              // the grey of the farthest point (image.aov_picture)
const NO_BAR = ["image", "clipped"];

// The bar of the view chosen in ``ctx.$("view")`` (its option's text names the quantity).
export function showLegend(ctx) {
  const choose = ctx.$("view");
  const view = choose.value;
  const box = ctx.$("legend");
  box.hidden = NO_BAR.includes(view);
  ctx.explorer.legend = box.hidden ? null : view;
  if (box.hidden) return;
  const name = element("span", {className: "legend-name", innerHTML: notation(choose.selectedOptions[0].textContent)});
  if (view === "normal") {
    box.replaceChildren(name, element("span", {className: "legend-note", innerHTML: notation(
      "red = (Nx + 1) / 2, green = (Ny + 1) / 2, blue = (Nz + 1) / 2: each from \u22121 (0) to 1 (255), in world space")}));
    return;
  }
  const depth = view === "depth";
  const bar = element("div", {className: "legend-bar"});
  bar.style.background = depth ? `linear-gradient(to right, #fff, rgb(${Array(3).fill(Math.round(DEPTH_FAR * 255)).join(",")}))`
    : "linear-gradient(to right, #000, #fff)";
  const ticks = element("div", {className: "legend-ticks"}, ...(depth
    ? [element("span", {textContent: "nearest"}), element("span", {textContent: "farthest"})]
    : TICKS.map((t) => element("span", {textContent: String(t), title: `${t} is drawn as ${Math.round(t * 255)} of 255`}))));
  box.replaceChildren(name, element("div", {className: "legend-scale"}, bar, ticks),
                      element("span", {className: "legend-note", textContent: depth ? "linear in the distance along the view"
                        : "value \u00d7 255 in each channel; 1 and above are white"}));
}
