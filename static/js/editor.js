// Editor: the whole definition — bodies, elements, rotors — as tables whose columns come
// from the format's one definition (its JSON Schema, GET /api/schema/machine: labels, units).
// It edits the loaded definition in place: a deep copy is taken on load, each input changes
// the field it shows and nothing else, and that object is sent back on save. Fields the
// editor does not show survive untouched.
import { api, ApiError, getJSON } from "./api.js";
import { ask, engineering, fitWidth, guard, h, showMessage } from "./ui.js";
import { detailInWords, near } from "./notify.js";
import { state, set, onChange } from "./state.js";
import { fillSags, sagCell, sagHeader, staticNote } from "./statics.js";
import { bodyHelpers } from "./bodies.js";

const AXES = ["x", "y", "z"];
const LISTS = [
  // list key, what a row is called, its model in the schema, the field naming a row
  { key: "bodies", noun: "body", model: "BodyDefinition", id: "name" },
  { key: "elements", noun: "element", model: "ElementDefinition", id: "name" },
  { key: "rotors", noun: "rotor", model: "RotorDefinition", id: "body" },
  { key: "measurement_points", noun: "measurement point", model: "MeasurementPointDefinition", id: "node" },
];
// significant digits kept when scaling (a factor of 0.7 on 350000 gives 245000, not
// 244999.99999999997): 12 digits change a value by at most 5e-13 of itself
const SCALE_DIGITS = 12;

let schema = null;
let root = null;
let renderedFor = null;
let original = null; // the definition as loaded
let draft = null; // the same, edited in place
const selected = Object.fromEntries(LISTS.map((l) => [l.key, new Set()]));
const stash = new WeakMap(); // rotor → the speed alternative it had before a switch

// A new revision (or machine) replaces the draft; unsaved edits were confirmed away before.
onChange((s) => {
  if (`${s.id}:${s.revision}` !== renderedFor) reset();
});

function reset() {
  renderedFor = state.id ? `${state.id}:${state.revision}` : null;
  original = state.definition ? structuredClone(state.definition) : null;
  draft = state.definition ? structuredClone(state.definition) : null;
  for (const s of Object.values(selected)) s.clear();
  if (root && draft && schema) render();
}

export function isDirty() {
  return draft !== null && JSON.stringify(draft) !== JSON.stringify(original);
}

// Before an action that would lose unsaved edits: true if there are none or the user agrees.
export function confirmDiscard(action = "continue") {
  return !isDirty() || window.confirm(`The editor has unsaved edits; they will be lost if you ${action}. Continue?`);
}

export async function show(container) {
  root = container;
  schema ??= await getJSON("/api/schema/machine");
  const key = `${state.id}:${state.revision}`;
  if (renderedFor !== key || !draft) reset();
  else if (!root.querySelector("#bodies")) render();
}

// ----------------------------------------------------------------------------- schema

function model(name) {
  return schema.$defs[name];
}

function refOf(prop) {
  for (const o of [prop, ...(prop.anyOf || [])]) if (o.$ref) return o.$ref.split("/").pop();
  return null;
}

function kindOf(prop) {
  const options = (prop.anyOf || [prop]).filter((o) => o.type !== "null");
  const o = options[0] || {};
  if (o.$ref) return "object";
  if (o.type === "array") {
    if (o.minItems === 3 && o.items?.type === "array") return "matrix";
    if (o.minItems === 3) return "vector";
    return "list";
  }
  return o.type;
}

const nullable = (prop) => (prop.anyOf || []).some((o) => o.type === "null");

// The columns of a model: one per number (vectors by axis, a symmetric matrix by its six
// entries), with its path inside a row, its label and unit.
function columns(name, prefix = [], labelPrefix = "", group = null) {
  const m = model(name);
  const out = [];
  for (const [key, prop] of Object.entries(m.properties)) {
    const label = labelPrefix + (prop.label || key);
    const unit = prop.unit || "";
    const path = [...prefix, key];
    const kind = kindOf(prop);
    const base = { unit, prop, group };
    if ((m.alternatives || [])[0] === key) {
      out.push({ ...base, unit: "", kind: "alternative", path: [], label: "speed", options: m.alternatives });
    }
    if (kind === "object") {
      out.push(...columns(refOf(prop), path, `${label} `, key));
    } else if (kind === "vector") {
      AXES.forEach((a, j) => out.push({ ...base, kind: "number", path: [...path, j], label: `${label} ${a}`, vector: path }));
    } else if (kind === "matrix") {
      const entries = prop.symmetric ? [[0, 0], [1, 1], [2, 2], [0, 1], [0, 2], [1, 2]]
        : [0, 1, 2].flatMap((r) => [0, 1, 2].map((c) => [r, c]));
      for (const [r, c] of entries) {
        out.push({ ...base, kind: "number", path: [...path, r, c], label: `I${AXES[r]}${AXES[c]}`,
                   mirror: prop.symmetric && r !== c ? [...path, c, r] : null });
      }
    } else {
      out.push({ ...base, kind: kind === "integer" ? "number" : kind, path, label });
    }
  }
  return out;
}

// ----------------------------------------------------------------------------- values

function getAt(obj, path) {
  return path.reduce((o, k) => (o === undefined || o === null ? undefined : o[k]), obj);
}

// Set obj[path] = value, creating what is missing on the way (a vector from its default).
function setAt(obj, path, value, col) {
  let o = obj;
  for (let i = 0; i < path.length - 1; i++) {
    const k = path[i];
    if (o[k] === undefined || o[k] === null) {
      const sub = col?.vector && i === col.vector.length - 1 ? col.prop.default : null;
      o[k] = Array.isArray(sub) ? structuredClone(sub) : typeof path[i + 1] === "number" ? [null, null, null] : {};
    }
    o = o[k];
  }
  o[path[path.length - 1]] = value;
}

function num(text) {
  const v = String(text).trim();
  return v === "" ? null : Number(v);
}

const pathText = (listKey, i, path) =>
  `${listKey}[${i}]` + path.map((k) => (typeof k === "number" ? `[${k}]` : `.${k}`)).join("");

function uniqueName(base, taken) {
  let name = base;
  for (let n = 2; taken.includes(name); n++) name = `${base} ${n}`;
  return name;
}

// ----------------------------------------------------------------------------- rendering

function render() {
  root.replaceChildren(
    h("p", {},
      h("label", { for: "machine-name", text: "Name " }),
      h("input", { id: "machine-name", class: "wide", value: draft.name ?? "", dataset: { path: "name" },
                   oninput: (e) => { draft.name = e.target.value; } }),
      " ",
      h("label", { for: "machine-description", text: "Description " }),
      h("input", { id: "machine-description", size: 60, value: draft.description ?? "", dataset: { path: "description" },
                   oninput: (e) => { draft.description = e.target.value; } })),
    ...LISTS.flatMap((list) => section(list)),
    h("p", {},
      h("label", { for: "revision-comment", text: "Comment on this revision " }),
      h("input", { id: "revision-comment", size: 50, maxlength: 500, placeholder: "e.g. replaced isolators after inspection" }),
      " ", h("button", { type: "button", id: "save", class: "primary", onclick: guard(() => save()) }, "Save revision"),
      " ", h("button", { type: "button", id: "revert", onclick: () => { reset(); showMessage("Edits discarded."); } }, "Discard edits")),
    // the outcome of a save, where the Save button is: problems by row, or the conflict
    h("div", { id: "editor-errors", class: "errors", role: "alert" }),
    h("div", { id: "editor-conflict" }),
  );
  void fillSags(root, draft.elements);
}

// The static sag sits beside an element's stiffness: after its z column.
const sagAfter = (list, c) => list.key === "elements" && c.path[0] === "stiffness" && c.path[1] === 2;

function section(list) {
  const cols = columns(list.model);
  const rows = draft[list.key] || [];
  const head = h("tr", {}, h("th", { text: "" }),
    cols.flatMap((c) => [h("th", { class: c.kind === "number" ? "" : "text", text: c.unit ? `${c.label}, ${c.unit}` : c.label }),
      ...(sagAfter(list, c) ? [sagHeader()] : [])]),
    h("th"));
  const table = h("table", { id: list.key },
    h("thead", {}, head),
    h("tbody", {}, rows.map((item, i) => row(list, cols, item, i))));
  const title = { bodies: "Bodies", elements: "Elements", rotors: "Rotors", measurement_points: "Measurement points" }[list.key];
  const addId = `add-${list.noun.replaceAll(" ", "-")}`;
  const out = [h("h2", { text: title }), ...(list.key === "elements" ? [elementsNote()] : []), table,
    h("p", {}, h("button", { type: "button", id: addId, onclick: () => addRow(list) }, `+ ${list.noun}`))];
  if (list.key === "elements") out.push(staticNote(), bulkBar());
  return out;
}

// What an element is, since its table suggests more: a translational spring-damper.
function elementsNote() {
  return h("p", { id: "elements-note", class: "caption" },
    "Each element is a translational spring-damper between two points (stiffness along x, y, z): " +
    "it resists a body's rotation only through its distance from the body's centre, unless it has " +
    "a rotational stiffness (N·m/rad, a bushing or a coupling). A body held at one point, or at " +
    "points on one line, turns freely about it: the Modes view names each such free motion.");
}

function row(list, cols, item, i) {
  const n = i + 1;
  const aria = (c) => `${list.noun} ${n} ${c.label}${c.unit ? `, ${c.unit}` : ""}`;
  const cells = cols.flatMap((c) => [h("td", { class: c.kind === "number" ? "nowrap" : "text" }, cell(list, item, i, c, aria(c))),
    ...(sagAfter(list, c) ? [sagCell(i)] : [])]);
  const rowActions = h("td", { class: "text nowrap" },
    h("button", { type: "button", "aria-label": `move ${list.noun} ${n} up`, disabled: i === 0, onclick: () => move(list, i, -1) }, "↑"),
    h("button", { type: "button", "aria-label": `move ${list.noun} ${n} down`, disabled: i === draft[list.key].length - 1, onclick: () => move(list, i, +1) }, "↓"),
    h("button", { type: "button", "aria-label": `copy ${list.noun} ${n}`, onclick: () => copyRow(list, i) }, "copy"),
    h("button", { type: "button", class: "danger", "aria-label": `remove ${list.noun} ${n}`, onclick: () => removeRow(list, i) }, "✕"));
  const pick = h("td", {}, h("input", { type: "checkbox", "aria-label": `select ${list.noun} ${n}`, checked: selected[list.key].has(i),
    onchange: (e) => { if (e.target.checked) selected[list.key].add(i); else selected[list.key].delete(i); } }));
  return h("tr", { dataset: { kind: list.noun } }, pick, cells, rowActions);
}

function cell(list, item, i, c, label) {
  const path = pathText(list.key, i, c.path);
  if (c.kind === "alternative") return alternativeSelect(list, item, i, c, label);
  const off = c.group && (item[c.group] === undefined || item[c.group] === null);
  if (c.kind === "number") {
    const value = getAt(item, c.path);
    const fallback = c.vector && getAt(item, c.vector) === undefined ? c.prop.default?.[c.path[c.path.length - 1]] : undefined;
    const input = h("input", { type: "number", step: "any", value: engineering(value), placeholder: engineering(fallback), "aria-label": label,
      disabled: off, dataset: { path }, oninput: (e) => {
        fitWidth(e.target);
        const v = num(e.target.value);
        setAt(item, c.path, v, c);
        if (c.mirror) setAt(item, c.mirror, v, c);
      } });
    fitWidth(input);
    if (list.key === "rotors" && c.path[0] === "unbalance_kg_m") {
      return [input, h("button", { type: "button", class: "small", "aria-label": `${list.noun} ${i + 1} unbalance from balance grade G…`,
        title: "from an ISO 21940-11 balance grade G", onclick: guard(() => fromGrade(item, i)) }, "G…")];
    }
    if (list.key === "bodies" && c.path[0] === "mass") return [input, ...bodyHelpers(item, i, helperContext)];
    return input;
  }
  if (c.kind === "list") {
    const value = getAt(item, c.path);
    return h("input", { class: "wide", value: Array.isArray(value) ? value.join(", ") : "", placeholder: (c.prop.default || []).join(", "),
      "aria-label": label, dataset: { path }, oninput: (e) => {
        const text = e.target.value.trim();
        setAt(item, c.path, text === "" ? [] : text.split(",").map((v) => num(v)));
      } });
  }
  const refers = c.prop.refers;
  if (refers) {
    const names = (draft[refers] || []).map((x) => (refers === "rotors" ? x.body : x.name))
      .filter((name) => !(refers === "rotors" && name === item.body));
    const current = getAt(item, c.path);
    const options = (nullable(c.prop) ? [["", "ground"]] : []).concat(names.map((x) => [x, x]));
    if (current && !names.includes(current)) options.push([current, `${current} (unknown)`]);
    return h("select", { "aria-label": label, dataset: { path }, disabled: off, onchange: (e) => {
      const v = e.target.value;
      setAt(item, c.path, v === "" && nullable(c.prop) ? null : v);
      if (list.key === "rotors" && c.path[0] === "body") renderList("rotors");
    } }, options.map(([v, t]) => h("option", { value: v, text: t, selected: v === (current ?? "") })));
  }
  const value = getAt(item, c.path);
  return h("input", { class: "wide", value: value ?? "", "aria-label": label, dataset: { path }, disabled: off,
    oninput: (e) => { setAt(item, c.path, e.target.value); },
    onchange: list.key === "bodies" && c.path[0] === "name" ? (e) => renameBody(e.target.defaultValue, e.target.value) : undefined });
}

// A rotor runs at its own speed range or at a ratio of another rotor's: one select.
function alternativeSelect(list, item, i, c, label) {
  const labels = { speed_rpm: "own range", tied_to: "tied to" };
  const current = c.options.find((k) => item[k] !== undefined && item[k] !== null) ?? "";
  return h("select", { "aria-label": label, dataset: { path: pathText(list.key, i, []) }, onchange: (e) => {
    const want = e.target.value;
    const saved = stash.get(item) || {};
    for (const k of c.options) {
      if (k !== want && item[k] !== undefined && item[k] !== null) saved[k] = item[k];
      if (k !== want) delete item[k];
    }
    stash.set(item, saved);
    if (want === "speed_rpm") item.speed_rpm = saved.speed_rpm ?? { min: 0, nominal: 0, max: 0 };
    if (want === "tied_to") {
      const driver = (draft.rotors || []).find((r) => r !== item && r.speed_rpm);
      item.tied_to = saved.tied_to ?? { body: driver?.body ?? "", ratio: 1 };
    }
    renderList("rotors");
  } }, c.options.map((k) => h("option", { value: k, text: labels[k] || k, selected: k === current })));
}

// What the body helpers (bodies.js) may read and redraw of the draft.
const helperContext = {
  elements: () => draft.elements || [],
  selected: () => selected.elements,
  rerender: (key) => renderList(key),
  fail: (path, rule) => showFieldErrorsLocal([{ path, rule }]),
};

function renderList(key) {
  const list = LISTS.find((l) => l.key === key);
  const cols = columns(list.model);
  root.querySelector(`#${key} tbody`).replaceChildren(...(draft[key] || []).map((item, i) => row(list, cols, item, i)));
  if (key === "elements") void fillSags(root, draft.elements);
}

function renderTables() {
  for (const list of LISTS) renderList(list.key);
}

// ----------------------------------------------------------------------------- row actions

function move(list, i, step) {
  const rows = draft[list.key];
  const j = i + step;
  [rows[i], rows[j]] = [rows[j], rows[i]];
  const sel = selected[list.key];
  const [a, b] = [sel.has(i), sel.has(j)];
  sel.delete(i); sel.delete(j);
  if (a) sel.add(j);
  if (b) sel.add(i);
  renderList(list.key);
}

function copyRow(list, i) {
  const rows = draft[list.key];
  const copy = structuredClone(rows[i]);
  if (list.key === "rotors") {
    const free = draft.bodies.map((b) => b.name).find((name) => !rows.some((r) => r.body === name));
    copy.body = free ?? copy.body;
  } else if (list.key === "measurement_points") {
    copy.node = nextNode(rows);
  } else {
    copy.name = uniqueName(`${copy.name} copy`, rows.map((r) => r.name));
  }
  rows.splice(i + 1, 0, copy);
  selected[list.key].clear();
  renderList(list.key);
}

function removeRow(list, i) {
  draft[list.key].splice(i, 1);
  selected[list.key].clear();
  renderTables();
}

function addRow(list) {
  draft[list.key] ??= [];
  const rows = draft[list.key];
  const bodies = draft.bodies.map((b) => b.name);
  if (list.key === "bodies") {
    rows.push({ name: uniqueName(`body${rows.length + 1}`, bodies), mass: 1, inertia: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], position: [0, 0, 0] });
  } else if (list.key === "elements") {
    rows.push({ name: uniqueName(`element${rows.length + 1}`, rows.map((e) => e.name)), body_a: bodies[0], point_a: [0, 0, 0],
                body_b: null, point_b: [0, 0, 0], stiffness: [0, 0, 0], damping: [0, 0, 0] });
  } else if (list.key === "measurement_points") {
    rows.push({ node: nextNode(rows), body: bodies[0], point: [0, 0, 0] });
  } else {
    const body = bodies.find((name) => !rows.some((r) => r.body === name)) ?? bodies[0];
    const driver = rows.find((r) => r.speed_rpm);
    const rotor = { body, axis: [0, 0, 1] };
    if (driver) rotor.tied_to = { body: driver.body, ratio: 1 };
    else rotor.speed_rpm = { min: 0, nominal: 0, max: 0 };
    rows.push(Object.assign(rotor, { unbalance_kg_m: 0, unbalance_point: [0, 0, 0], orders: [1] }));
  }
  renderTables();
  root.querySelector(`#${list.key} tbody tr:last-child input, #${list.key} tbody tr:last-child select`)?.focus();
}

// A free node number for a new measurement point: one above the highest.
const nextNode = (rows) => Math.max(0, ...rows.map((r) => Number(r.node) || 0)) + 1;

// A body renamed: the elements, rotors and measurement points that name it follow.
function renameBody(from, to) {
  if (!from || from === to) return;
  for (const list of LISTS) {
    for (const c of columns(list.model).filter((x) => x.prop.refers)) {
      for (const item of draft[list.key] || []) {
        if (getAt(item, c.path) === from) setAt(item, c.path, to);
      }
    }
  }
  renderTables();
}

// ----------------------------------------------------------------------------- bulk edit

function bulkBar() {
  return h("fieldset", { id: "bulk" }, h("legend", { text: "Selected elements" }),
    h("label", {}, h("input", { type: "checkbox", id: "bulk-all", onchange: (e) => {
      selected.elements.clear();
      if (e.target.checked) (draft.elements || []).forEach((_, i) => selected.elements.add(i));
      renderList("elements");
    } }), " all"), " · scale ",
    h("label", {}, h("input", { type: "checkbox", id: "bulk-stiffness", checked: true }), " stiffness"), " ",
    h("label", {}, h("input", { type: "checkbox", id: "bulk-damping" }), " damping"),
    h("label", { for: "bulk-percent", text: " to " }),
    h("input", { type: "number", id: "bulk-percent", min: "0", step: "any", value: "100", "aria-label": "scale to, % of the current value" }), " % ",
    h("button", { type: "button", id: "bulk-apply", onclick: guard(bulkScale) }, "Apply"));
}

function bulkScale() {
  const pct = Number(root.querySelector("#bulk-percent").value);
  if (!Number.isFinite(pct) || pct < 0) throw new Error("Scale: a percentage ≥ 0, please.");
  const keys = ["stiffness", "damping"].filter((k) => root.querySelector(`#bulk-${k}`).checked);
  const rows = [...selected.elements].sort((a, b) => a - b);
  if (!rows.length || !keys.length) throw new Error("Scale: select rows and stiffness and/or damping first.");
  const f = pct / 100;
  for (const i of rows) {
    const e = draft.elements[i];
    // a bushing's rotational stiffness and damping scale with them (as a condition factor does)
    for (const k of keys.flatMap((x) => [x, `rotational_${x}`])) {
      if (Array.isArray(e[k])) e[k] = e[k].map((v) => (v === null ? v : Number((v * f).toPrecision(SCALE_DIGITS))));
    }
  }
  renderList("elements");
  showMessage(`Scaled ${keys.join(" and ")} of ${rows.length} element(s) to ${pct} % (not saved yet).`);
}

// ----------------------------------------------------------------------------- balance grade

// ISO 21940-11: grade G is e·Ω in mm/s, so the unbalance U = m·e = G·m/Ω at the nominal
// speed Ω (rad/s), m the rotor body's mass (kg); G is converted from mm/s to m/s.
async function fromGrade(rotor, i) {
  const body = draft.bodies.find((b) => b.name === rotor.body);
  const driver = rotor.tied_to ? (draft.rotors || []).find((r) => r.body === rotor.tied_to.body) : rotor;
  const rpm = rotor.tied_to ? (driver?.speed_rpm?.nominal ?? NaN) * rotor.tied_to.ratio : rotor.speed_rpm?.nominal;
  const field = `rotors[${i}].unbalance_kg_m`;
  const fail = (rule) => showFieldErrorsLocal([{ path: field, rule }]);
  if (!body || !(body.mass > 0)) return fail("balance grade: the rotor's body needs a mass > 0");
  if (!(rpm > 0)) return fail("balance grade: needs a nominal speed > 0");
  const answer = await ask("Unbalance from a balance grade",
    `ISO 21940-11: U = G·m/Ω with m = ${body.mass} kg (body '${body.name}') at ${rpm} rpm nominal.`,
    [{ name: "grade", label: "G, mm/s", value: "6.3", type: "number" }], "Set unbalance");
  if (!answer) return;
  const grade = Number(answer.grade);
  if (!(grade > 0)) return fail("balance grade: G must be > 0 mm/s");
  const omega = (2 * Math.PI * rpm) / 60;
  rotor.unbalance_kg_m = ((grade / 1000) * body.mass) / omega;
  renderList("rotors");
}

function showFieldErrorsLocal(detail) {
  clearErrors();
  showFieldErrors(detail);
}

// ----------------------------------------------------------------------------- save

function clearErrors() {
  for (const el of root.querySelectorAll(".field-error")) el.remove();
  for (const el of root.querySelectorAll("[aria-invalid]")) el.removeAttribute("aria-invalid");
  root.querySelector("#editor-errors").replaceChildren();
  root.querySelector("#editor-conflict").replaceChildren();
}

// Each {path, rule} next to its input (or the first input under that path).
export function showFieldErrors(detail) {
  const unplaced = [];
  for (const { path, rule, hint } of detail) {
    const inputs = [...root.querySelectorAll("[data-path]")].filter((el) => {
      const p = el.dataset.path;
      return p === path || p.startsWith(`${path}[`) || p.startsWith(`${path}.`);
    });
    if (!inputs.length) {
      unplaced.push({ path, rule, hint });
      continue;
    }
    for (const el of inputs) el.setAttribute("aria-invalid", "true");
    const id = `err-${Math.random().toString(36).slice(2)}`;
    inputs[0].setAttribute("aria-describedby", hint ? `${id} ${id}-hint` : id);
    inputs[0].after(h("span", { class: "field-error", id, text: rule }),
      hint ? h("span", { class: "field-hint", id: `${id}-hint`, text: hint }) : null);
  }
  const box = root.querySelector("#editor-errors");
  box.replaceChildren(h("p", { text: `Not saved: ${detail.length} problem(s) — see the marked fields.` }));
  // every problem by row and column, as the tables number them (path kept for API clients)
  box.append(h("ul", { id: "editor-problems" }, detail.map((d) => h("li", { dataset: { path: d.path } },
    h("button", { type: "button", class: "link", text: detailInWords(d),
      onclick: () => findInput(d.path)?.focus() })))));
  root.querySelector("[aria-invalid]")?.focus();
}

function findInput(path) {
  return [...root.querySelectorAll("[data-path]")].find((el) => {
    const p = el.dataset.path;
    return p === path || p.startsWith(`${path}[`) || p.startsWith(`${path}.`);
  });
}

async function save(etag = state.etag) {
  clearErrors();
  const comment = root.querySelector("#revision-comment").value.trim();
  const query = comment ? `?comment=${encodeURIComponent(comment)}` : "";
  try {
    const { data, headers } = await api(`/api/machines/${state.id}${query}`, {
      method: "PUT", body: draft, headers: { "If-Match": etag },
    });
    set(data, headers.get("ETag"));
    document.querySelector(`#machine-select option[value="${data.id}"]`).textContent = data.name;
    showMessage(`Saved revision ${data.revision}.`);
    near(root.querySelector("#save"), `Saved revision ${data.revision}.`);
  } catch (err) {
    if (err instanceof TypeError) {
      near(root.querySelector("#save"), "Not saved: the server cannot be reached. Your edits are kept; save again when it is back.", "error");
      return;
    }
    if (!(err instanceof ApiError)) throw err;
    if (err.status === 422 || err.status === 409) {
      showFieldErrors(err.detail);
      near(root.querySelector("#save"), `Not saved: ${err.detail.length} problem(s), listed below.`, "error");
    } else if (err.status === 412) {
      await conflict();
    } else {
      throw err;
    }
  }
}

// Someone else saved first: reload theirs, or overwrite it knowingly with these edits.
// The panel lists what the other save changed (the revision diff, in words, old → new).
async function conflict() {
  const { data, headers } = await api(`/api/machines/${state.id}`);
  const theirs = headers.get("ETag");
  const mine = state.revision;
  near(root.querySelector("#save"), `Not saved: revision ${data.revision} was saved meanwhile (see below).`, "error");
  const diff = await api(`/api/machines/${state.id}/revisions/${mine}/diff/${data.revision}`)
    .then((r) => r.data).catch(() => null);
  const changes = diff
    ? (diff.changes.length
      ? h("ul", { id: "conflict-changes" }, diff.changes.map((c) => h("li", { dataset: { path: c.path, kind: c.kind }, text: c.text })))
      : h("p", { id: "conflict-changes", text: "Their save changed no field (only the revision number)." }))
    : h("p", { id: "conflict-changes", text: "What they changed could not be read; see the History view." });
  root.querySelector("#editor-conflict").replaceChildren(h("div", { class: "conflict", role: "alert" },
    h("p", { text: `Conflict: revision ${data.revision} was saved by someone else after you opened revision ${mine}. Your edits are not saved.` }),
    h("p", { text: `What revision ${data.revision} changed against revision ${mine}` +
      (diff?.b.comment ? ` (comment: “${diff.b.comment}”)` : "") + ":" }),
    changes,
    h("button", { type: "button", id: "conflict-reload", onclick: () => { set(data, theirs); showMessage(`Reloaded revision ${data.revision}; your edits were discarded.`); } }, `Reload revision ${data.revision} (discard my edits)`),
    " ",
    h("button", { type: "button", id: "conflict-overwrite", class: "danger", onclick: guard(() => save(theirs)) }, `Overwrite revision ${data.revision} with my edits`),
  ));
}
