// The explorer: ``mount(root, transport)`` wires the markup in ``root`` (a Document or a
// ShadowRoot holding index.html's <div class="shadelab-explorer">) to a transport ({send(object),
// onjson(fn), onframe(fn), onstate(fn)}: a WebSocket in the browser page, the widget's comm in
// Jupyter). Controls come from the server's list; every edit goes out as a message; frames
// come back and are shown as they arrive.

import {showSnapshots, wireSnapshots} from "./ab.js";
import {attachCamera} from "./camera.js";
import {recordState, wireHistory} from "./history.js";
import {buildControls, setControl} from "./controls.js";
import {attachCurves, drawCurves} from "./curves.js";
import {vectorDiagrams} from "./diagram.js";
import {SHADING_NAME, notation, saveBlob} from "./dom.js";
import {describeFrame, expectPicture, frameBlob, pictureSettled, readFrame, showFrame} from "./frames.js";
import {sendViewport, watchLayout} from "./layout.js";
import {showLegend} from "./legend.js";
import {askLessons, showLesson, showLessons, wireLessons} from "./lessons.js";
import {restoreLink, showLink, wireLink} from "./link.js";
import {clearProbe, markPixel, pointedAt, probePixel, probeRefused, probeReplied, reprobe, showProbe, shownSample} from "./probe.js";
import {wirePlay} from "./play.js";
import {clearProfile, reprofile, showProfile, wireProfile} from "./profile.js";
import {wireUpload} from "./upload.js";

// The messages after which the picture changes, and those after which the scene is another one.
const PICTURE_OPS = ["set", "display", "add_light", "remove_light", "open", "reset", "camera", "lesson", "upload", "link"];
const SCENE_OPS = ["open", "reset", "lesson", "upload", "link"];

// Mount the explorer; returns its record (what the browser tests and the benchmark read).
export function mount(root, transport) {
  const explorer = {seq: 0, sent: {}, received: [], shown: [], last: {}, errors: [], full: [0, 0], controls: {},
                    probe: null, rendering: false};
  const ctx = {root, transport, explorer, $: (id) => root.getElementById(id),
               container: root.querySelector(".shadelab-explorer"), slots: {}, pending: null, probing: null,
               sceneChange: null, controls: {}, values: {}, unaccepted: {}, previews: new Set(), perLight: [], byLight: []};
  ctx.send = (message) => {
    message.seq = ++explorer.seq;
    if (message.preview === true) ctx.previews.add(message.seq);
    explorer.sent[message.seq] = performance.now();
    if (PICTURE_OPS.includes(message.op) && message.preview !== true) expectPicture(ctx, message.seq);   // a hand still moving: its previews come as they can
    if (SCENE_OPS.includes(message.op)) ctx.sceneChange = message.seq;
    transport.send(message);
    return message.seq;
  };
  explorer.ctx = ctx;

  transport.onstate((state) => connectionChanged(ctx, state));
  transport.onjson((message) => onMessage(ctx, message));
  transport.onframe((buffer) => onFrame(ctx, buffer));
  wire(ctx);
  return explorer;
}

function connectionChanged(ctx, state) {
  const line = ctx.$("connection");
  if (state === "open") {
    ctx.explorer.opened = true;
    line.textContent = "connected";
    sendViewport(ctx, true);
    restoreLink(ctx);           // after the viewport: a refused link's error stays until the next edit
    askLessons(ctx);
    return;
  }
  line.textContent = state === "refused" || !ctx.explorer.opened
    ? "the server refused the connection: open the address it printed (with its ?token=)"
    : "connection lost: is the server running? Reload the page to reconnect.";
  line.classList.add("lost");
}

function onMessage(ctx, message) {
  const explorer = ctx.explorer;
  if (message.type === "scene") sceneArrived(ctx, message);
  else if (message.type === "status") {
    explorer.note = message.seq;
    ctx.$("status").textContent = message.text;
    ctx.$("progress").textContent = "";
  }
  else if (message.type === "current") pictureSettled(ctx, message.seq);
  else if (message.type === "error") showError(ctx, message);
  else if (message.type === "probe") probeReplied(ctx, message, (p) => showProbeAndCurves(ctx, p));
  else if (message.type === "profile") showProfile(ctx, message);
  else if (message.type === "lessons") showLessons(ctx, message);
  else if (message.type === "link") {
    accepted(ctx, message.seq);
    showLink(ctx, message.link);
    recordState(ctx, message.link, message.seq);
  }
  else if (message.type === "toml") saveBlob(ctx.container, new Blob([message.text], {type: "application/toml"}), "scene.toml");
}

function onFrame(ctx, buffer) {
  const received = performance.now();
  const frame = readFrame(buffer);
  if (frame.header.slot === "download") {
    saveBlob(ctx.container, frameBlob(frame), `shadelab.${frame.header.format ?? "png"}`);
    return;
  }
  showFrame(ctx, frame, received, (shown, header) => {
    describeFrame(ctx, header);
    reprobe(ctx, shown);
    reprofile(ctx, shown);
    if (shown.slot === "main" && !shown.preview) showSnapshots(ctx);
  });
}

function showError(ctx, message) {
  ctx.explorer.errors.push(message);
  const box = ctx.$("error");
  box.textContent = message.message;
  box.hidden = false;
  if (message.seq !== undefined && message.seq !== null) {
    pictureSettled(ctx, message.seq);
    probeRefused(ctx, message.seq);
    if (ctx.sceneChange === message.seq) ctx.sceneChange = null;     // the scene stays as it was
  }
  if (message.seq in ctx.unaccepted) delete ctx.unaccepted[message.seq];
  if (message.value !== undefined && message.value !== null) {       // the control as it was, and its curve
    setControl(ctx, message.field, message.value);
    ctx.rows[message.field]?.classList.add("refused");
    drawCurves(ctx, message.field);
  }
}

// The server took the edits up to ``seq`` (its reply to them came): their curves follow them (a
// value is drawn on its curve only once accepted, never one the server refuses).
function accepted(ctx, seq) {
  for (const [sent, field] of Object.entries(ctx.unaccepted)) {
    if (+sent > seq) continue;
    delete ctx.unaccepted[sent];
    drawCurves(ctx, field);
  }
}

// --- the scene's controls --------------------------------------------------------------------

// The term views' labels, from the server's table of terms: each in the lecture's notation (as
// plain text, an option holds no markup: k_a as ka, a power as ^n), or under the path tracer and
// radiosity what stands for it.
function labelTerms(ctx, terms) {
  const plain = document.createElement("span");
  const text = (written) => {
    plain.innerHTML = notation(written);
    for (const power of plain.querySelectorAll("sup")) power.textContent = `^${power.textContent}`;
    return plain.textContent;
  };
  for (const term of terms) {
    const option = ctx.$("view").querySelector(`option[value="${term.name}"]`);
    if (option === null) continue;
    option.textContent = term.notation === term.local ? `${term.name}: ${text(term.notation)}` :
      `${term.name}: ${text(term.notation)}, what ${text(term.local)} stands for`;
  }
}

function sceneArrived(ctx, message) {
  const explorer = ctx.explorer;
  if (ctx.sceneChange !== null) {        // another scene: the probe was of the one before
    ctx.sceneChange = null;
    clearProbe(ctx);
    clearProfile(ctx);
  }
  explorer.renderer = message.renderer;
  labelTerms(ctx, message.terms);
  for (const equation of ctx.root.querySelectorAll(".equation")) equation.hidden = equation.dataset.renderer !== message.renderer &&
    !(equation.dataset.renderer === "local" && ["raster", "raytrace"].includes(message.renderer));
  ctx.perLight = message.per_light;
  ctx.byLight = [...message.split_by_light, ...ctx.perLight];
  ctx.unaccepted = {};
  buildControls(ctx, message, (field, value, preview) => {
    ctx.unaccepted[ctx.send({op: "set", field, value, preview})] = field;
  });
  explorer.controls = ctx.controls;
  attachCurves(ctx);
  showLesson(ctx, message.lesson ?? null);
  if ("link" in message) {
    showLink(ctx, message.link);
    recordState(ctx, message.link, message.seq);
  }
  const light = ctx.$("light");
  light.replaceChildren(new Option("all lights", "all"),
                        ...Array.from({length: message.lights}, (_, j) => new Option(`light ${j}`, j)));
  light.value = message.display.light === null ? "all" : message.display.light;
  ctx.$("view").value = message.display.view;
  showLegend(ctx);
  ctx.$("compare").checked = message.display.compare;
  ctx.$("compare").disabled = message.renderer === "pathtrace";     // the path tracer has no shading modes
  showCompare(ctx, message.display.compare);
  showLightChoice(ctx);
  ctx.$("scene-file").replaceChildren(new Option("(as opened)", ""), ...message.files.map((f) => new Option(f, f)));
}

// --- the probe -------------------------------------------------------------------------------

// The probe's panel with its vector diagrams, and the curves' marks at the probed point.
function showProbeAndCurves(ctx, p) {
  ctx.explorer.diagram = [];
  showProbe(ctx, p, () => vectorDiagrams(p, shownSample(ctx, p), (k) => {
    ctx.probeSample = k;
    showProbeAndCurves(ctx, p);
  }, ctx.explorer.diagram));
  drawCurves(ctx);
}

// --- what is shown ---------------------------------------------------------------------------

function showCompare(ctx, on) {
  on = on && ctx.explorer.renderer !== "pathtrace";
  ctx.$("single").hidden = on;
  ctx.$("compare-grid").hidden = !on;
  ctx.$("pair").hidden = !on;
  const [a, b] = [ctx.$("pair-a").value, ctx.$("pair-b").value];
  ctx.$("difference-caption").innerHTML = notation(`|${SHADING_NAME[a]} \u2212 ${SHADING_NAME[b]}| \u00d7 ${ctx.$("gain").value}`);
  markPixel(ctx);
}

// Views of one light's factor (N.L, R.V, fatt, spot) or of all lights' or one light's term: the
// server names them in its "scene" message.
function display(ctx, change) {
  showCompare(ctx, ctx.$("compare").checked);
  showLightChoice(ctx);
  if ("compare" in change) sendViewport(ctx, true, change);     // a quarter of the room for each picture, or all of it
  else ctx.send({op: "display", ...change});
}

function showLightChoice(ctx) {
  const view = ctx.$("view").value;
  ctx.$("light").disabled = !ctx.byLight.includes(view);
  ctx.$("light").options[0].textContent = ctx.perLight.includes(view) ? "light 0" : "all lights";
}

function wire(ctx) {
  const $ = ctx.$;
  $("view").addEventListener("change", () => {
    showLegend(ctx);
    display(ctx, {view: $("view").value});
  });
  $("light").addEventListener("change", () => display(ctx, {light: $("light").value === "all" ? "all" : +$("light").value}));
  $("compare").addEventListener("change", () => display(ctx, {compare: $("compare").checked}));
  for (const id of ["pair-a", "pair-b"]) $(id).addEventListener("change", () => display(ctx, {pair: [$("pair-a").value, $("pair-b").value]}));
  $("gain").addEventListener("change", () => display(ctx, {gain: +$("gain").value}));
  $("download-toml").addEventListener("click", () => ctx.send({op: "scene_toml"}));
  $("download-png").addEventListener("click", () => ctx.send({op: "png"}));
  $("reset").addEventListener("click", () => ctx.send({op: "reset"}));
  $("add-light").addEventListener("click", () => ctx.send({op: "add_light"}));
  $("scene-file").addEventListener("change", () => {
    const path = $("scene-file").value;
    ctx.send(path ? {op: "open", path} : {op: "link", query: ""});     // (as opened): the scene the explorer started with
  });
  $("reset-camera").addEventListener("click", () => ctx.send({op: "camera", reset: true}));
  for (const image of ctx.root.querySelectorAll("canvas[data-slot]")) {
    attachCamera(ctx, image, (event) => {
      ctx.probeSample = null;
      probePixel(ctx, pointedAt(event));
    });
  }
  wireLessons(ctx);
  wireProfile(ctx);
  wireSnapshots(ctx);
  wireHistory(ctx);
  wirePlay(ctx);
  wireLink(ctx);
  wireUpload(ctx);
  watchLayout(ctx);
}
