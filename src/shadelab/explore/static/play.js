// Play: sweep the slider last under the pointer over its whole track, in PLAY_MS, as a hand
// would drag it (its previews), then put it back where it was (let go: the full picture). A
// second press stops the sweep there. "Large type" sets the explorer in a projector's type size.

const PLAY_MS = 4000;

// The buttons, and which slider the pointer was last on.
export function wirePlay(ctx) {
  const button = ctx.$("play");
  ctx.$("groups").addEventListener("pointerover", (event) => {
    const range = event.target.closest(".widget")?.querySelector("input[type=range]");
    if (!range || range === ctx.playTarget) return;
    ctx.playTarget?.closest(".row")?.classList.remove("play-target");
    ctx.playTarget = range;
    range.closest(".row")?.classList.add("play-target");
    button.disabled = false;
    button.title = `sweep ${range.closest("[data-field]").dataset.field} over its range`;
  });
  button.addEventListener("click", () => (ctx.playing ? stop(ctx) : play(ctx)));
  const large = ctx.$("large-type");
  large.addEventListener("click", () => {
    const on = ctx.container.classList.toggle("presenting");
    large.setAttribute("aria-pressed", String(on));
  });
}

function play(ctx) {
  const range = ctx.playTarget;
  if (!range || !range.isConnected) return;
  const [low, high, start] = [+range.min, +range.max, range.value];
  let began = null;
  const step = (now) => {
    if (ctx.playing !== sweep) return;
    began ??= now;
    const t = Math.min(1, (now - began) / PLAY_MS);
    range.value = low + t * (high - low);
    range.dispatchEvent(new Event("input"));
    if (t < 1) requestAnimationFrame(step);
    else finish(ctx, range, start);
  };
  const sweep = {range, start};
  ctx.playing = sweep;
  ctx.explorer.playing = true;
  ctx.$("play").textContent = "\u25a0 stop";
  requestAnimationFrame(step);
}

function stop(ctx) {
  const {range} = ctx.playing;
  finish(ctx, range, range.value);
}

// The sweep is over: the slider at ``value``, let go.
function finish(ctx, range, value) {
  ctx.playing = null;
  range.value = value;
  range.dispatchEvent(new Event("input"));
  range.dispatchEvent(new Event("change"));
  ctx.explorer.playing = false;
  ctx.$("play").textContent = "\u25b6 play";
}
