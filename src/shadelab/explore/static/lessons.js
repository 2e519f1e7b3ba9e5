// The lessons: the lecture's figures (``shadelab figures``) as scenes to open, each with its
// caption, the fields its panels vary highlighted among the controls, and buttons that step
// through the panels and the lessons in the lecture's order.

import {element, formatValue, notation} from "./dom.js";

// The view a lesson varies has its control in the chooser above the picture.
const VIEW_FIELD = "view";

// Ask for the list (once connected).
export function askLessons(ctx) {
  ctx.send({op: "lessons"});
}

// The list arrived: fill the chooser.
export function showLessons(ctx, reply) {
  ctx.lessons = reply.lessons;
  ctx.explorer.lessons = reply.lessons.map((l) => l.name);
  ctx.$("lesson").replaceChildren(new Option("(none)", ""),
                                  ...reply.lessons.map((l) => new Option(`${l.title}: ${l.caption}`, l.name)));
  showLesson(ctx, ctx.lesson ?? null);
}

// The lesson open (the scene reply's ``lesson``, or null): the chooser, the caption, the
// highlighted controls, the stepping buttons.
export function showLesson(ctx, lesson) {
  ctx.lesson = lesson;
  ctx.explorer.lesson = lesson;
  const choose = ctx.$("lesson");
  choose.value = lesson ? lesson.name : "";
  const box = ctx.$("lesson-caption");
  const listed = lesson && (ctx.lessons ?? []).find((l) => l.name === lesson.name);
  if (!lesson) {
    box.hidden = true;
    box.replaceChildren();
  } else {
    box.hidden = false;
    const panel = listed && listed.panels[lesson.panel];
    box.replaceChildren(element("strong", {textContent: `${lesson.title}: `}), element("span", {innerHTML: notation(lesson.caption)}),
      ...(lesson.panels > 1 ? [element("span", {className: "panel", textContent:
        ` \u2014 panel ${lesson.panel + 1} of ${lesson.panels}${panel ? `: ${panel}` : ""}`})] : []),
      ...(lesson.fields.length ? [element("div", {className: "varies", textContent: `the slide varies ${lesson.fields.map((f, i) =>
        f + (listed && listed.values[i] ? ` (${listed.values[i].map(formatValue).join(", ")})` : "")).join("; ")}`})] : []));
  }
  for (const row of ctx.root.querySelectorAll(".lesson-field")) row.classList.remove("lesson-field");
  const rows = (lesson ? lesson.fields : []).map((field) => controlOf(ctx, field)).filter(Boolean);
  for (const row of rows) {
    row.classList.add("lesson-field");
    const group = row.closest("details");
    if (group) group.open = true;
  }
  const inPanel = [...ctx.root.querySelectorAll("aside .lesson-field")];     // the parameters scroll to theirs: all, or the first ones
  for (const row of [inPanel.at(-1), inPanel[0]]) row?.scrollIntoView({block: "nearest"});
  const [previous, next] = [step(ctx, -1), step(ctx, 1)];
  ctx.$("lesson-previous").disabled = !previous;
  ctx.$("lesson-next").disabled = !next;
}

// The element that holds the control of ``field``: the row of a field of every part at once
// where there is one ("objects[*].subdivisions", beside the shading switch, for
// "objects[0].subdivisions"), else its own row of the parameters, or the view chooser's label;
// null where it has none.
function controlOf(ctx, field) {
  if (field === VIEW_FIELD) return ctx.$("view").closest("label");
  const rows = ctx.rows ?? {};
  const index = field.match(/\[\d+\]/)?.[0];
  const every = index && Object.keys(rows).find((f) => f.includes("[*]") && field === f.replace("[*]", index));
  return rows[every] ?? rows[field] ?? null;
}

// The lesson and panel one step before (-1) or after (+1) the one open, or null; with no lesson
// open the first lesson is the next.
function step(ctx, by) {
  const list = ctx.lessons ?? [];
  if (!list.length) return null;
  const lesson = ctx.lesson;
  const at = lesson ? list.findIndex((l) => l.name === lesson.name) : -1;
  if (at < 0) return by > 0 ? {name: list[0].name, panel: 0} : null;
  const panel = lesson.panel + by;
  if (panel >= 0 && panel < list[at].panels.length) return {name: lesson.name, panel};
  const other = list[at + by];
  if (!other) return null;
  return {name: other.name, panel: by > 0 ? 0 : other.panels.length - 1};
}

// The chooser and the stepping buttons.
export function wireLessons(ctx) {
  ctx.$("lesson").addEventListener("change", () => {
    const name = ctx.$("lesson").value;
    ctx.send(name ? {op: "lesson", name} : {op: "link", query: ""});     // (none): the scene the explorer started with
  });
  for (const [id, by] of [["lesson-previous", -1], ["lesson-next", 1]]) {
    ctx.$(id).addEventListener("click", () => {
      const target = step(ctx, by);
      if (target) ctx.send({op: "lesson", ...target});
    });
  }
}
