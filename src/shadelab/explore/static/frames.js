// The pictures: binary frames (a 4-byte big-endian header length, a JSON header, the image's
// bytes) shown in their slot at their own size (device pixels / devicePixelRatio), and what the
// page says while a picture is on its way ("rendering..." with the header's progress).

import {seconds} from "./dom.js";

const RENDERING_AFTER_MS = 150;     // an edit's picture not shown by then: say that it is rendering

// A frame's header and image bytes.
export function readFrame(buffer) {
  const length = new DataView(buffer).getUint32(0);
  const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 4, length)));
  return {header, bytes: new Uint8Array(buffer, 4 + length)};
}

// The image of a frame as a Blob of its format (the header's "format", png if none).
export const frameBlob = (frame) => new Blob([frame.bytes], {type: `image/${frame.header.format ?? "png"}`});

// A refining picture's state: "64 samples of 256, about 12 s to go" (the path tracer, its time
// to the rest at the rate so far, ``ms`` the time since it began), "1,200 shots on 3,000 patches,
// converging" (radiosity), "3 tiles of 16" (a picture made tile by tile).
export function progressText(p, ms) {
  const count = (k, one) => `${k.toLocaleString("en")} ${one}${k === 1 ? "" : "s"}`;
  if (p.samples !== undefined) return count(p.samples, "sample") + (p.done ? "" : ` of ${p.of.toLocaleString("en")}`) +
    (p.done || !p.samples || ms === undefined ? "" : `, about ${seconds((ms * (p.of - p.samples)) / p.samples)} to go`);
  if (p.shots !== undefined) {
    return `${count(p.shots, "shot")} on ${p.patches.toLocaleString("en")} patches` +
      (p.converged ? ", converged" : p.done ? "" : ", converging");
  }
  if (p.tiles !== undefined) return count(p.tiles, "tile") + (p.done ? "" : ` of ${p.of.toLocaleString("en")}`);
  return "";
}

// The CSS width a picture of ``full`` device pixels is shown at: its own size (a smaller first
// picture is stretched to it), unless it fills neither side of the ``viewport`` the page asked for
// (a picture the server caps, or of the scene's own size before the first viewport's): then as
// large as fits.
export function shownWidth(full, viewport) {
  const ratio = window.devicePixelRatio || 1;
  const fits = viewport ? Math.min(viewport[0] / full[0], viewport[1] / full[1]) : 1;
  return (full[0] * Math.max(1, fits)) / ratio;
}

// Show a frame; ``onShown(shown, header)`` is called once it is on screen. A slot shows one frame
// at a time: while one decodes and waits for the screen, only the newest frame that arrives is
// kept (those between are dropped), and it starts once the current one is on screen.
export function showFrame(ctx, frame, received, onShown) {
  const {header} = frame;
  const explorer = ctx.explorer;
  explorer.received.push(header);
  if (explorer.received.length > 1000) explorer.received.splice(0, 500);
  const canvas = ctx.root.querySelector(`canvas[data-slot="${header.slot}"]`);
  if (!canvas) return;
  const slot = ctx.slots[header.slot] ??= {busy: false, next: null};
  if (slot.busy) slot.next = {frame, received, onShown};
  else drawFrame(ctx, slot, canvas, frame, received, onShown);
}

// Decode ``frame`` off the main thread and draw it on ``canvas`` at its full size (a smaller
// first picture stretched to it), shown at full / devicePixelRatio CSS pixels; then the slot's
// next frame, if one came meanwhile.
function drawFrame(ctx, slot, canvas, frame, received, onShown) {
  const {header} = frame;
  const explorer = ctx.explorer;
  const blob = frameBlob(frame);
  slot.busy = true;
  const next = () => {
    slot.busy = false;
    const waiting = slot.next;
    slot.next = null;
    if (waiting) drawFrame(ctx, slot, canvas, waiting.frame, waiting.received, waiting.onShown);
  };
  createImageBitmap(blob).then((bitmap) => {
    try {
      const [width, height] = header.full;
      if (canvas.width !== width) canvas.width = width;
      if (canvas.height !== height) canvas.height = height;
      canvas.style.width = `${shownWidth(header.full, ctx.viewport)}px`;
      canvas.getContext("2d").drawImage(bitmap, 0, 0, width, height);
    } catch (error) {
      next();
      throw error;
    } finally {
      bitmap.close();
    }
    explorer.full = header.full;
    requestAnimationFrame(() => {       // drawn before this paint: on screen with it
      const shown = {seq: header.seq, slot: header.slot, preview: header.preview, ms: header.ms, blob, received,
                     at: performance.now(), width: header.width, height: header.height, progress: header.progress,
                     partial: header.partial, format: header.format ?? "png", type: blob.type, antialias: header.antialias};
      explorer.shown.push(shown);
      if (explorer.shown.length > 1000) explorer.shown.splice(0, 500);
      explorer.last[header.slot] = shown;
      try {
        ctx.container.dispatchEvent(new CustomEvent("explorer:shown", {detail: shown, bubbles: true, composed: true}));
        onShown(shown, header);
      } finally {
        next();
      }
    });
  }, next);         // bytes that do not decode: the slot's next frame
}

// --- rendering or not -------------------------------------------------------------------------

// The page has asked for a new picture (message ``seq``): once it takes longer than
// RENDERING_AFTER_MS, say so.
export function expectPicture(ctx, seq) {
  ctx.pending = seq;
  clearTimeout(ctx.renderingTimer);
  ctx.renderingTimer = setTimeout(() => { if (ctx.pending === seq) showRendering(ctx, null); }, RENDERING_AFTER_MS);
}

// Nothing more is coming for the messages up to ``seq`` (its picture is shown, or the server
// said it was current, or refused it). With nothing pending (the latest request was refused),
// a finished picture of an earlier one ends the "rendering..." its partial frames began.
export function pictureSettled(ctx, seq) {
  if (ctx.pending === null || seq >= ctx.pending) {
    ctx.pending = null;
    clearTimeout(ctx.renderingTimer);
    showRendering(ctx, false);
  }
}

// "rendering..." on the image and in the status line, with ``progress`` (a frame header's) when
// known; ``false`` ends it.
export function showRendering(ctx, progress, ms) {
  const on = progress !== false;
  ctx.container.classList.toggle("rendering", on);
  ctx.explorer.rendering = on;
  const text = on ? `rendering\u2026${progress ? ` ${progressText(progress, ms)}` : ""}` : "";
  ctx.$("rendering").textContent = text;
  if (on) ctx.$("status").textContent = text;
}

// The status line and the progress once a frame is on screen.
export function describeFrame(ctx, header) {
  const explorer = ctx.explorer;
  const error = explorer.errors[explorer.errors.length - 1];
  if (error && header.seq > error.seq) ctx.$("error").hidden = true;
  if (header.seq < (explorer.note ?? -1)) return;     // a picture from before the long step the status tells of
  const progress = header.progress;
  ctx.$("progress").textContent = progress ? progressText(progress, header.ms) : "";
  const size = `${header.full[0]} \u00d7 ${header.full[1]} pixels`;
  const finished = progress ? progress.done : !header.partial && !header.preview;
  if (header.seq >= (ctx.pending ?? -1) && finished) pictureSettled(ctx, header.seq);
  if (!finished && (progress || header.partial)) {
    clearTimeout(ctx.renderingTimer);
    showRendering(ctx, progress ?? null, header.ms);
    ctx.$("status").textContent = `${ctx.$("rendering").textContent}: ${size}` +
      (header.width !== header.full[0] ? `, a first picture at ${header.width} \u00d7 ${header.height}` : "") +
      `, ${seconds(header.ms)} so far`;
    return;
  }
  if (!finished) {
    ctx.$("status").textContent = `${size}, shown at ${header.width} \u00d7 ${header.height} while the control moves`;
    return;
  }
  if (explorer.rendering) return;         // a picture of an earlier request, while a later one renders
  ctx.$("status").textContent = `${size}, ${progress ? "done" : "rendered"} in ${seconds(header.ms)}` +
    (header.antialias ? `, ${header.antialias} samples per pixel` : "") + enlarged(ctx, header) +
    ". Click a pixel to see how its intensity is made.";
}

// Where a picture capped in size is shown larger than its pixels (a 4K screen): say by how much.
function enlarged(ctx, header) {
  const scale = (shownWidth(header.full, ctx.viewport) * (window.devicePixelRatio || 1)) / header.full[0];
  ctx.explorer.enlarged = scale;
  return scale > 1.01 ? `, enlarged ${scale.toFixed(1)}\u00d7 on screen (the largest picture the explorer renders)` : "";
}
