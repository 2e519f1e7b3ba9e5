// Undo and redo of edits: the states the page went through, as their links (link.py); undo
// restores the one before (a "link" message), redo the one after. A drag is one step: the states
// its previews pass through replace each other. Ctrl+Z undoes, Ctrl+Shift+Z (or Ctrl+Y) redoes,
// outside text boxes.

const EDITABLE = ["INPUT", "TEXTAREA", "SELECT"];

// The buttons and the keys.
export function wireHistory(ctx) {
  ctx.history = {past: [], future: [], current: null, moving: false, restoring: null};
  ctx.$("undo").addEventListener("click", () => travel(ctx, -1));
  ctx.$("redo").addEventListener("click", () => travel(ctx, 1));
  ctx.root.addEventListener("keydown", (event) => {
    if (!(event.ctrlKey || event.metaKey) || (EDITABLE.includes(event.target.tagName) && event.target.type !== "range")) return;
    const key = event.key.toLowerCase();
    if (key !== "z" && key !== "y") return;
    event.preventDefault();
    travel(ctx, key === "y" || event.shiftKey ? 1 : -1);
  });
  showHistory(ctx);
}

// The state after message ``seq`` has the link ``link`` (null: an uploaded scene, none to go back to);
// the replies to messages sent before an undo or redo, and its own, change no step.
export function recordState(ctx, link, seq) {
  const h = ctx.history;
  const preview = ctx.previews.delete(seq);
  if (seq !== undefined && seq !== null && h.restoring !== null && seq <= h.restoring) {
    if (seq === h.restoring) h.restoring = null;        // the state gone back to; a reply before it is stale
  } else if (link === null) {
    Object.assign(h, {past: [], future: [], current: null, moving: false});
  } else if (link !== h.current) {
    if (h.current !== null && !h.moving) h.past.push(h.current);
    if (h.current !== null) h.future = [];
    h.current = link;
  }
  h.moving = preview;
  showHistory(ctx);
}

function travel(ctx, by) {
  const h = ctx.history;
  const [from, to] = by < 0 ? [h.past, h.future] : [h.future, h.past];
  if (!from.length) return;
  to.push(h.current);
  h.current = from.pop();
  h.moving = false;
  h.restoring = ctx.send({op: "link", query: h.current});
  showHistory(ctx);
}

function showHistory(ctx) {
  const h = ctx.history;
  ctx.$("undo").disabled = !h.past.length;
  ctx.$("redo").disabled = !h.future.length;
  ctx.explorer.history = {past: h.past.length, future: h.future.length, current: h.current};
}
