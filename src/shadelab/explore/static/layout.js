// The layout: the splitter between the picture and the parameters (the picture keeps at least
// PICTURE_SHARE of the width), and the picture's size in device pixels, which the page sends
// as the display's viewport so that frames are rendered at the size they are shown.

const PICTURE_SHARE = 0.6;          // of the explorer's width, at least, for the picture
const PANEL_MIN_PX = 240;           // the parameters' narrowest
const PICTURE_HEIGHT_SHARE = 0.68;  // of the stage's height, at most, for the picture: the probe shows below
const PICTURE_MIN_PX = 64;          // the smallest viewport side, CSS pixels
const RESIZED_MS = 200;             // the size still this long: send it

// The device pixels [w, h] the picture may take (each picture of the compare grid: a quarter).
export function viewportOf(ctx) {
  const pictures = ctx.$("pictures");
  const style = getComputedStyle(ctx.$("stage"));
  // the height on screen (of the scrolling part under the header, which the stage fills, or
  // holds with the parameters below it in a narrow explorer)
  const inner = ctx.container.querySelector("main").clientHeight - parseFloat(style.paddingTop) - parseFloat(style.paddingBottom);
  let width = pictures.clientWidth;
  let height = inner * PICTURE_HEIGHT_SHARE;
  if (ctx.$("compare").checked && !ctx.$("compare").disabled) {
    const gap = parseFloat(getComputedStyle(ctx.$("compare-grid")).columnGap) || 0;
    const caption = ctx.root.querySelector(".compare-grid figcaption")?.offsetHeight ?? 0;
    width = (width - gap) / 2;
    height = (inner - 2 * caption - gap) / 2;
  }
  const ratio = window.devicePixelRatio || 1;
  return [Math.max(PICTURE_MIN_PX, width), Math.max(PICTURE_MIN_PX, height)].map((v) => Math.floor(v * ratio));
}

// Send the viewport if it changed (``force``: in any case, as on connecting); ``change`` (a
// display message's other keys) goes in the same message.
export function sendViewport(ctx, force = false, change = {}) {
  if (!ctx.$("pictures").clientWidth) {      // not laid out yet (a widget before it is attached): later
    if (Object.keys(change).length) ctx.send({op: "display", ...change});
    return;
  }
  const viewport = viewportOf(ctx);
  const same = ctx.viewport && ctx.viewport[0] === viewport[0] && ctx.viewport[1] === viewport[1];
  if (same && !force && !Object.keys(change).length) return;
  ctx.viewport = viewport;
  ctx.explorer.viewport = viewport;
  ctx.send({op: "display", ...change, viewport});
}

// Watch the picture's room (window resizes, the splitter, a notebook cell's width) and the
// splitter.
export function watchLayout(ctx) {
  let timer = 0;
  const observer = new ResizeObserver(() => {
    clearTimeout(timer);
    timer = setTimeout(() => { if (ctx.explorer.opened) sendViewport(ctx); }, RESIZED_MS);
  });
  observer.observe(ctx.$("stage"));
  observer.observe(ctx.$("pictures"));
  const splitter = ctx.$("splitter");
  splitter.addEventListener("pointerdown", (event) => {
    event.preventDefault();
    splitter.setPointerCapture(event.pointerId);
    splitter.classList.add("dragging");
  });
  splitter.addEventListener("pointermove", (event) => {
    if (!splitter.hasPointerCapture(event.pointerId)) return;
    const box = ctx.container.getBoundingClientRect();
    const widest = box.width * (1 - PICTURE_SHARE) - splitter.offsetWidth;
    const width = Math.min(widest, Math.max(PANEL_MIN_PX, box.right - event.clientX - splitter.offsetWidth / 2));
    ctx.container.style.setProperty("--panel-width", `${Math.round(width)}px`);
  });
  const done = (event) => { splitter.releasePointerCapture(event.pointerId); splitter.classList.remove("dragging"); };
  splitter.addEventListener("pointerup", done);
  splitter.addEventListener("pointercancel", done);
}
