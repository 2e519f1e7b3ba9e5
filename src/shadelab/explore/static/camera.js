// The camera by hand, on the pictures: drag to orbit (the left button, or one finger), drag with
// the right button or with shift to pan, the wheel or two fingers' pinch to zoom (two fingers
// also pan). While the hand moves, {"op": "camera", ..., "preview": true} goes out once per
// animation frame with what moved since the last one; the release sends the rest with
// "preview": false. A click that does not move is a probe.

const MOVED_PX = 4;                 // a press that moves less than this is a click
const DEGREES_PER_WIDTH = 180;      // orbit: a drag across the picture's width turns it by this
const WHEEL_PX = 500;               // the wheel's pixels that zoom by a factor e
const WHEEL_DONE_MS = 250;          // the wheel still this long: the zoom is let go
const CLICK_AFTER_MS = 300;         // a click this soon after a drag is the drag's own

// The moves of a gesture, summed until they are sent.
const noMove = () => ({yaw: 0, pitch: 0, dx: 0, dy: 0, zoom: 1});

// The camera message of moves ``m`` (what the gesture of ``kind`` changes).
function cameraMessage(kind, m, preview) {
  const message = {op: "camera", preview};
  if (kind === "orbit") message.orbit = [m.yaw, m.pitch];
  if (kind === "pan" || kind === "pinch") message.pan = [m.dx, m.dy];
  if (kind === "pinch" || kind === "zoom") message.zoom = m.zoom;
  return message;
}

// Handle the camera gestures on ``image`` (a slot's <canvas>); ``probe(event)`` for a click.
export function attachCamera(ctx, image, probe) {
  const pointers = new Map();         // pointerId -> [x, y], the pointers down on the image
  let gesture = null;                 // {kind, moved, pending, start: [x, y], distance, middle}
  let frame = 0;
  let wheelTimer = 0;
  let clickAfterMove = -Infinity;     // when a gesture that moved was let go

  const flush = (preview) => {
    cancelAnimationFrame(frame);
    frame = 0;
    if (!gesture) return;
    ctx.send(cameraMessage(gesture.kind, gesture.pending, preview));
    gesture.pending = noMove();
  };
  const schedule = () => { if (!frame) frame = requestAnimationFrame(() => { frame = 0; flush(true); }); };
  const size = () => { const box = image.getBoundingClientRect(); return [box.width || 1, box.height || 1]; };
  const middle = () => { const [a, b] = [...pointers.values()]; return [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2]; };
  const spread = () => { const [a, b] = [...pointers.values()]; return Math.hypot(a[0] - b[0], a[1] - b[1]) || 1; };

  image.addEventListener("contextmenu", (event) => event.preventDefault());
  image.addEventListener("pointerdown", (event) => {
    if (event.pointerType === "mouse" && event.button !== 0 && event.button !== 2) return;
    event.preventDefault();
    try {
      image.setPointerCapture(event.pointerId);     // the moves and the release, even off the picture
    } catch {
      // a pointer the browser no longer has: its moves come to the picture alone
    }
    pointers.set(event.pointerId, [event.clientX, event.clientY]);
    if (pointers.size === 2 && gesture && event.pointerType === "touch") {
      if (gesture.moved) flush(false);          // one finger's orbit ends; two fingers pinch
      gesture = {kind: "pinch", moved: true, pending: noMove(), distance: spread(), middle: middle()};
      return;
    }
    if (pointers.size > 1) return;
    const pan = event.button === 2 || event.shiftKey;
    gesture = {kind: pan ? "pan" : "orbit", moved: false, pending: noMove(), start: [event.clientX, event.clientY],
               last: [event.clientX, event.clientY]};
  });
  image.addEventListener("pointermove", (event) => {
    if (!gesture || gesture.kind === "none" || !pointers.has(event.pointerId)) return;
    pointers.set(event.pointerId, [event.clientX, event.clientY]);
    const [width, height] = size();
    if (gesture.kind === "pinch") {
      if (pointers.size < 2) return;
      const [distance, centre] = [spread(), middle()];
      gesture.pending.zoom *= distance / gesture.distance;
      gesture.pending.dx += (centre[0] - gesture.middle[0]) / height;
      gesture.pending.dy -= (centre[1] - gesture.middle[1]) / height;
      Object.assign(gesture, {distance, middle: centre});
      schedule();
      return;
    }
    const [x, y] = [event.clientX, event.clientY];
    if (!gesture.moved && Math.hypot(x - gesture.start[0], y - gesture.start[1]) < MOVED_PX) return;
    gesture.moved = true;
    image.classList.add("moving");
    const [dx, dy] = [x - gesture.last[0], y - gesture.last[1]];
    gesture.last = [x, y];
    if (gesture.kind === "orbit") {
      // the scene turns with the hand: the camera goes the other way round (Camera.orbit's yaw is
      // counter-clockwise seen from above, its pitch positive upwards)
      gesture.pending.yaw -= (dx / width) * DEGREES_PER_WIDTH;
      gesture.pending.pitch += (dy / width) * DEGREES_PER_WIDTH;
    } else {
      gesture.pending.dx += dx / height;          // fractions of the picture's height, the scene following the hand
      gesture.pending.dy -= dy / height;
    }
    schedule();
  });
  const release = (event) => {
    if (!pointers.delete(event.pointerId) || !gesture) return;
    if (gesture.moved && gesture.kind !== "none") {
      flush(false);
      clickAfterMove = performance.now();         // the click this release makes is not a probe
    }
    if (pointers.size) gesture = {kind: "none", moved: false, pending: noMove()};   // a finger left of a pinch moves nothing
    else {
      gesture = null;
      image.classList.remove("moving");
    }
  };
  image.addEventListener("pointerup", release);
  image.addEventListener("pointercancel", release);
  image.addEventListener("click", (event) => {
    if (performance.now() - clickAfterMove > CLICK_AFTER_MS) probe(event);
  });
  image.addEventListener("wheel", (event) => {
    event.preventDefault();
    if (!gesture || gesture.kind !== "zoom") gesture = {kind: "zoom", moved: true, pending: noMove()};
    gesture.pending.zoom *= Math.exp(-event.deltaY / WHEEL_PX);
    schedule();
    clearTimeout(wheelTimer);
    wheelTimer = setTimeout(() => { if (gesture && gesture.kind === "zoom") { flush(false); gesture = null; } }, WHEEL_DONE_MS);
  }, {passive: false});
}
