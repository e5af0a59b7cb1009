// Editor: bodies and elements as tables; save makes a revision (If-Match), errors at fields.
import { api, ApiError } from "./api.js";
import { guard, h, numberInput, showMessage } from "./ui.js";
import { state, set } from "./state.js";

let renderedFor = null;
let root = null;

const INERTIA = [["Ixx", 0, 0], ["Iyy", 1, 1], ["Izz", 2, 2], ["Ixy", 0, 1], ["Ixz", 0, 2], ["Iyz", 1, 2]];
const AXES = ["x", "y", "z"];

export function show(container) {
  root = container;
  const key = `${state.id}:${state.revision}`;
  if (renderedFor === key) return;
  renderedFor = key;
  render(structuredClone(state.definition));
}

function bodyRow(body, i) {
  const p = `bodies[${i}]`;
  const inertia = body.inertia || [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
  const pos = body.position || [0, 0, 0];
  return h("tr", { dataset: { kind: "body" } },
    h("td", { class: "text" }, h("input", { class: "wide", value: body.name, "aria-label": `body ${i + 1} name`, dataset: { path: `${p}.name`, field: "name" } })),
    h("td", {}, numberInput(body.mass, `body ${i + 1} mass, kg`, `${p}.mass`)),
    INERTIA.map(([n, r, c]) => h("td", {}, numberInput(inertia[r][c], `body ${i + 1} ${n}, kg·m²`, `${p}.inertia[${r}][${c}]`))),
    AXES.map((a, j) => h("td", {}, numberInput(pos[j], `body ${i + 1} centre ${a}, m`, `${p}.position[${j}]`))),
    h("td", {}, h("button", { type: "button", class: "danger", "aria-label": `remove body ${i + 1}`, onclick: (e) => e.target.closest("tr").remove() }, "✕")),
  );
}

function bodyOptions(definition, selected, ground) {
  const names = definition.bodies.map((b) => b.name);
  const opts = (ground ? [["", "ground"]] : []).concat(names.map((n) => [n, n]));
  return opts.map(([v, t]) => h("option", { value: v, text: t, selected: v === (selected ?? "") }));
}

function elementRow(definition, el, i) {
  const p = `elements[${i}]`;
  const vec = (v, name, unit, key) => AXES.map((a, j) => h("td", {},
    numberInput(v?.[j], `element ${i + 1} ${name} ${a}, ${unit}`, `${p}.${key}[${j}]`)));
  return h("tr", { dataset: { kind: "element" } },
    h("td", { class: "text" }, h("input", { class: "wide", value: el.name, "aria-label": `element ${i + 1} name`, dataset: { path: `${p}.name` } })),
    h("td", { class: "text" }, h("select", { "aria-label": `element ${i + 1} body a`, dataset: { path: `${p}.body_a` } }, bodyOptions(definition, el.body_a, false))),
    vec(el.point_a, "point a", "m", "point_a"),
    h("td", { class: "text" }, h("select", { "aria-label": `element ${i + 1} body b`, dataset: { path: `${p}.body_b` } }, bodyOptions(definition, el.body_b, true))),
    vec(el.point_b, "point b", "m", "point_b"),
    vec(el.stiffness, "stiffness", "N/m", "stiffness"),
    vec(el.damping, "damping", "N·s/m", "damping"),
    h("td", {}, h("button", { type: "button", class: "danger", "aria-label": `remove element ${i + 1}`, onclick: (e) => e.target.closest("tr").remove() }, "✕")),
  );
}

function render(definition) {
  const bodies = h("tbody", {}, definition.bodies.map(bodyRow));
  const elements = h("tbody", {}, definition.elements.map((e, i) => elementRow(definition, e, i)));
  const axisHeads = (what, unit) => AXES.map((a) => h("th", { text: `${what} ${a}, ${unit}` }));
  root.replaceChildren(
    h("div", { id: "editor-errors", class: "errors", role: "alert" }),
    h("div", { id: "editor-conflict" }),
    h("p", {},
      h("label", { for: "machine-name", text: "Name " }),
      h("input", { id: "machine-name", class: "wide", value: definition.name, dataset: { path: "name" } }),
      " ",
      h("label", { for: "machine-description", text: "Description " }),
      h("input", { id: "machine-description", size: 60, value: definition.description || "", dataset: { path: "description" } })),
    h("h2", { text: "Bodies" }),
    h("table", { id: "bodies" },
      h("thead", {}, h("tr", {}, h("th", { class: "text", text: "name" }), h("th", { text: "mass, kg" }),
        INERTIA.map(([n]) => h("th", { text: `${n}, kg·m²` })), axisHeads("centre", "m"), h("th"))),
      bodies),
    h("button", { type: "button", id: "add-body", onclick: () => {
      const i = bodies.rows.length;
      bodies.append(bodyRow({ name: `body${i + 1}`, mass: 1, inertia: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], position: [0, 0, 0] }, i));
    } }, "+ body"),
    h("h2", { text: "Elements" }),
    h("table", { id: "elements" },
      h("thead", {}, h("tr", {}, h("th", { class: "text", text: "name" }), h("th", { class: "text", text: "body a" }),
        axisHeads("point a", "m"), h("th", { class: "text", text: "body b" }), axisHeads("point b", "m"),
        axisHeads("k", "N/m"), axisHeads("b", "N·s/m"), h("th"))),
      elements),
    h("button", { type: "button", id: "add-element", onclick: () => {
      const d = collect();
      elements.append(elementRow(d, { name: `element${elements.rows.length + 1}`, body_a: d.bodies[0]?.name, body_b: null,
        point_a: [0, 0, 0], point_b: [0, 0, 0], stiffness: [0, 0, 0], damping: [0, 0, 0] }, elements.rows.length));
    } }, "+ element"),
    h("p", {}, h("button", { type: "button", id: "save", class: "primary", onclick: guard(() => save()) }, "Save revision"),
      " ", h("button", { type: "button", id: "revert", onclick: () => { renderedFor = null; show(root); } }, "Discard edits")),
  );
}

function num(input) {
  const v = input.value.trim();
  return v === "" ? null : Number(v);
}

// The definition as the inputs hold it; rows are renumbered in table order.
export function collect() {
  const definition = {
    name: root.querySelector("#machine-name").value,
    description: root.querySelector("#machine-description").value,
    bodies: [],
    elements: [],
  };
  for (const [i, tr] of [...root.querySelectorAll("#bodies tbody tr")].entries()) {
    const inputs = tr.querySelectorAll("input");
    const [name, mass, ixx, iyy, izz, ixy, ixz, iyz, x, y, z] = [...inputs];
    const v = (el) => num(el);
    definition.bodies.push({
      name: name.value, mass: v(mass),
      inertia: [[v(ixx), v(ixy), v(ixz)], [v(ixy), v(iyy), v(iyz)], [v(ixz), v(iyz), v(izz)]],
      position: [v(x), v(y), v(z)],
    });
    relabel(tr, "bodies", i);
  }
  for (const [i, tr] of [...root.querySelectorAll("#elements tbody tr")].entries()) {
    const inputs = [...tr.querySelectorAll("input")];
    const selects = tr.querySelectorAll("select");
    const n = inputs.slice(1).map(num);
    const bodyB = selects[1].value || null;
    const element = {
      name: inputs[0].value, body_a: selects[0].value, point_a: n.slice(0, 3), body_b: bodyB,
      point_b: n.slice(3, 6), stiffness: n.slice(6, 9), damping: n.slice(9, 12),
    };
    definition.elements.push(element);
    relabel(tr, "elements", i);
  }
  return definition;
}

function relabel(tr, field, i) {
  for (const el of tr.querySelectorAll("[data-path]")) {
    el.dataset.path = el.dataset.path.replace(/^\w+\[\d+\]/, `${field}[${i}]`);
  }
}

function clearErrors() {
  for (const el of root.querySelectorAll(".field-error")) el.remove();
  for (const el of root.querySelectorAll("[aria-invalid]")) el.removeAttribute("aria-invalid");
  root.querySelector("#editor-errors").replaceChildren();
  root.querySelector("#editor-conflict").replaceChildren();
}

// Each {path, rule} next to its input (or the first input under that path).
export function showFieldErrors(detail) {
  const unplaced = [];
  for (const { path, rule } of detail) {
    const inputs = [...root.querySelectorAll("[data-path]")].filter((el) => {
      const p = el.dataset.path;
      return p === path || p.startsWith(`${path}[`) || p.startsWith(`${path}.`);
    });
    if (!inputs.length) {
      unplaced.push(path ? `${path}: ${rule}` : rule);
      continue;
    }
    for (const el of inputs) el.setAttribute("aria-invalid", "true");
    const id = `err-${Math.random().toString(36).slice(2)}`;
    inputs[0].setAttribute("aria-describedby", id);
    inputs[0].after(h("span", { class: "field-error", id, text: rule }));
  }
  const box = root.querySelector("#editor-errors");
  box.replaceChildren(h("p", { text: `Not saved: ${detail.length} problem(s) — see the marked fields.` }));
  if (unplaced.length) box.append(h("ul", {}, unplaced.map((u) => h("li", { text: u }))));
  root.querySelector("[aria-invalid]")?.focus();
}

async function save(etag = state.etag) {
  clearErrors();
  const definition = collect();
  try {
    const { data, headers } = await api(`/api/machines/${state.id}`, {
      method: "PUT", body: definition, headers: { "If-Match": etag },
    });
    renderedFor = `${data.id}:${data.revision}`;
    set(data, headers.get("ETag"));
    document.querySelector(`#machine-select option[value="${data.id}"]`).textContent = data.name;
    showMessage(`Saved revision ${data.revision}.`);
  } catch (err) {
    if (!(err instanceof ApiError)) throw err;
    if (err.status === 422 || err.status === 409) {
      showFieldErrors(err.detail);
      showMessage(err.message, true);
    } else if (err.status === 412) {
      conflict(definition);
    } else {
      throw err;
    }
  }
}

// Someone else saved first: reload theirs, or overwrite it knowingly with these edits.
async function conflict() {
  const { data, headers } = await api(`/api/machines/${state.id}`);
  const theirs = headers.get("ETag");
  showMessage(`Someone else saved revision ${data.revision} while you were editing.`, true);
  root.querySelector("#editor-conflict").replaceChildren(h("div", { class: "conflict", role: "alert" },
    h("p", { text: `Conflict: revision ${data.revision} was saved by someone else after you opened revision ${state.revision}. Your edits are not saved.` }),
    h("button", { type: "button", id: "conflict-reload", onclick: () => { renderedFor = null; set(data, theirs); showMessage(`Reloaded revision ${data.revision}; your edits were discarded.`); } }, `Reload revision ${data.revision} (discard my edits)`),
    " ",
    h("button", { type: "button", id: "conflict-overwrite", class: "danger", onclick: guard(() => save(theirs)) }, `Overwrite revision ${data.revision} with my edits`),
  ));
}
