// The state in the address: every reply with a ``link`` (the scene reply, the link reply after
// an edit) puts it in the page's address bar (keeping the session's ``token``); a page opened at
// such an address asks for that state once connected; "copy link" copies the address.

const OWN_KEYS = ["token"];         // the page's own, not the state's
const LINK_PAUSE_MS = 300;          // no link reply for this long: the edits paused, put the latest in the address

// Whether the explorer owns the address bar (the browser page, not a notebook's widget).
export const ownsAddress = (ctx) => ctx.root === document;

// The state part of the page's address (its query without the token), or "" for none.
export function stateQuery() {
  const query = new URLSearchParams(location.search);
  for (const key of OWN_KEYS) query.delete(key);
  return query.toString();
}

// Once connected: restore the state the address holds.
export function restoreLink(ctx) {
  if (!ownsAddress(ctx)) return;
  const query = stateQuery();
  if (query) ctx.send({op: "link", query});
}

// A reply's link (a query string; null: the state has none, as an uploaded scene): into the
// address, after the token, once the edits pause (LINK_PAUSE_MS after the latest link).
export function showLink(ctx, link) {
  ctx.explorer.link = link;
  if (!ownsAddress(ctx)) return;
  clearTimeout(ctx.linkTimer);
  ctx.linkTimer = setTimeout(() => putLink(ctx), LINK_PAUSE_MS);
}

// The latest link into the address now.
function putLink(ctx) {
  clearTimeout(ctx.linkTimer);
  ctx.linkTimer = null;
  const kept = new URLSearchParams(location.search);
  const query = new URLSearchParams();
  for (const key of OWN_KEYS) if (kept.has(key)) query.set(key, kept.get(key));
  const own = query.toString();
  const search = [own, ctx.explorer.link ?? ""].filter(Boolean).join("&");
  history.replaceState(history.state, "", `${location.pathname}${search ? `?${search}` : ""}${location.hash}`);
}

// The "copy link" button: the address (the page) or the state's query (a widget has no address).
export function wireLink(ctx) {
  const button = ctx.$("copy-link");
  button.addEventListener("click", async () => {
    if (ctx.linkTimer) putLink(ctx);        // the latest state, not the one before the pause
    const text = ownsAddress(ctx) ? location.href : ctx.explorer.link ?? "";
    let copied = true;
    try {
      await navigator.clipboard.writeText(text);
    } catch {
      copied = false;
    }
    ctx.explorer.copied = text;
    const note = ctx.$("link-note");
    note.textContent = copied ? "link copied" : text;
    note.hidden = false;
    setTimeout(() => { note.hidden = true; }, copied ? 2000 : 15000);
  });
}
