// Small helpers every part of the explorer's page uses: making elements, the lecture's notation,
// numbers as the controls show them, saving a file.

const SVG_NS = "http://www.w3.org/2000/svg";

// The shading modes (render.shading's options), by their names in the text.
export const SHADING_NAME = {flat: "flat", gouraud: "Gouraud", phong: "Phong"};

// An element with properties and children: element("td", {textContent: "1"}).
export function element(tag, props = {}, ...children) {
  const node = Object.assign(document.createElement(tag), props);
  node.append(...children);
  return node;
}

// An SVG element with attributes and children: svgElement("line", {x1: 0, y1: 0, x2: 1, y2: 1}).
export function svgElement(tag, attributes = {}, ...children) {
  const node = document.createElementNS(SVG_NS, tag);
  for (const [name, value] of Object.entries(attributes)) node.setAttribute(name, value);
  node.append(...children);
  return node;
}

// Lecture symbols with subscripts: ka -> k<sub>a</sub>, IL -> I<sub>L</sub>, c1 -> c<sub>1</sub>.
export function notation(text) {
  const escaped = text.replace(/[&<>]/g, (c) => ({"&": "&amp;", "<": "&lt;", ">": "&gt;"}[c]));
  return escaped.replace(/\b([kIOc])([adsiLrt123])\b/g, "$1<sub>$2</sub>").replace(/\bfatt\b/g, "f<sub>att</sub>")
    .replace(/\b([NRLVH])\.([NRLVH])\b/g, "$1\u00b7$2").replace(/\^n\b/g, "<sup>n</sup>");
}

// A number as the page shows it: at most 4 decimals, no trailing zeros.
export const format = (v) => (typeof v === "number" ? String(+v.toFixed(4)) : String(v));

// A value as the controls show it: a number by ``format``, a vector (or a list of them) in brackets.
export const formatValue = (v) => (Array.isArray(v) ? `[${v.map(formatValue).join(", ")}]` : format(v));

export const seconds = (ms) => (ms < 1000 ? `${Math.round(ms)} ms` : `${(ms / 1000).toFixed(1)} s`);

// Offer ``blob`` as a download named ``name`` (the link lives in ``container`` for the click).
export function saveBlob(container, blob, name) {
  const link = document.createElement("a");
  link.href = URL.createObjectURL(blob);
  link.download = name;
  container.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 60000);
}
