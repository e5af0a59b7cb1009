// Snapshots: create one with per-element factors, list by date, open, compare two.
import { api, getJSON, plot } from "./api.js";
import { fmt, guard, h, showMessage } from "./ui.js";
import { state } from "./state.js";
import { shiftTable } from "./shift.js";
import { chartBox, csvButton } from "./exports.js";

let root = null;
let renderedFor = null;

export async function show(container) {
  root = container;
  const key = `${state.id}:${state.revision}`;
  if (renderedFor !== key) {
    renderedFor = key;
    render();
  }
  await refresh();
}

function localNow() {
  const d = new Date();
  d.setMinutes(d.getMinutes() - d.getTimezoneOffset());
  return d.toISOString().slice(0, 16);
}

function render() {
  const factors = h("tbody", {}, state.definition.elements.map((e) => h("tr", { dataset: { element: e.name } },
    h("td", { class: "text", text: e.name }),
    h("td", {}, h("input", { type: "number", min: "0", step: "any", value: "100", "aria-label": `${e.name} stiffness, %` })),
    h("td", {}, h("input", { type: "number", min: "0", step: "any", value: "100", "aria-label": `${e.name} damping, %` })))));
  root.replaceChildren(
    h("h2", { text: "New snapshot of revision " + state.revision }),
    h("p", {},
      h("label", { for: "snap-label", text: "Label " }), h("input", { id: "snap-label", class: "wide", required: true }),
      " ", h("label", { for: "snap-taken", text: "taken at " }), h("input", { id: "snap-taken", type: "datetime-local", value: localNow() }),
      " ", h("label", { for: "snap-notes", text: "notes " }), h("input", { id: "snap-notes", size: 40 })),
    h("table", { id: "snap-factors" }, h("thead", {}, h("tr", {}, h("th", { class: "text", text: "element" }),
      h("th", { text: "stiffness, % of the revision" }), h("th", { text: "damping, % of the revision" }))), factors),
    h("p", {}, h("button", { type: "button", id: "snap-create", class: "primary", onclick: guard(create) }, "Create snapshot")),
    h("h2", { text: "Snapshots" }),
    h("table", { id: "snap-list" }, h("thead", {}, h("tr", {}, h("th", { text: "compare" }), h("th", { class: "text", text: "taken at" }),
      h("th", { class: "text", text: "label" }), h("th", { text: "revision" }), h("th", { class: "text", text: "notes" }),
      h("th", { class: "text", text: "stored by" }), h("th"))), h("tbody")),
    h("p", {}, h("button", { type: "button", id: "snap-compare", onclick: guard(compare) }, "Compare the two selected")),
    h("div", { id: "snap-detail" }),
  );
}

async function refresh() {
  const list = await getJSON(`/api/machines/${state.id}/snapshots`);
  root.querySelector("#snap-list tbody").replaceChildren(...list.map((s) => h("tr", { dataset: { id: s.id } },
    h("td", {}, h("input", { type: "checkbox", value: s.id, "aria-label": `select ${s.label} for comparison` })),
    h("td", { class: "text", text: new Date(s.taken_at).toLocaleString() }),
    h("td", { class: "text", text: s.label }), h("td", { text: s.revision }), h("td", { class: "text", text: s.notes }),
    h("td", { class: "text by", text: s.created_by || "" }),
    h("td", {}, h("button", { type: "button", onclick: guard(() => open(s.id)) }, "Open"), " ",
      h("button", { type: "button", class: "danger", onclick: guard(() => remove(s)) }, "Delete")))));
}

async function create() {
  const label = root.querySelector("#snap-label").value.trim();
  if (!label) {
    showMessage("A snapshot needs a label.", true);
    root.querySelector("#snap-label").focus();
    return;
  }
  const condition = {};
  for (const tr of root.querySelectorAll("#snap-factors tbody tr")) {
    const [k, b] = [...tr.querySelectorAll("input")].map((i) => Number(i.value) / 100);
    if (k !== 1 || b !== 1) condition[tr.dataset.element] = { stiffness: k, damping: b };
  }
  const taken = root.querySelector("#snap-taken").value;
  const { data } = await api(`/api/machines/${state.id}/snapshots`, {
    method: "POST",
    body: { label, taken_at: taken ? new Date(taken).toISOString() : null, revision: state.revision, condition,
            notes: root.querySelector("#snap-notes").value },
  });
  showMessage(`Snapshot '${data.label}' stored with its modal results.`);
  await refresh();
}

function modesTable(results) {
  return h("table", { class: "snap-modes", id: "snap-modes" }, h("thead", {}, h("tr", {}, ["mode", "f_n, Hz", "ζ, %", "t(1 %), s"].map((t) => h("th", { text: t })),
    h("th", { class: "text", text: "dominant DOF" }))),
    h("tbody", {}, results.damped_modes.map((d) => h("tr", {}, h("td", { text: d.number }), h("td", { text: fmt(d.natural_frequency_hz) }),
      h("td", { text: fmt(d.damping_ratio * 100, 2) }), h("td", { text: fmt(d.settling_time_s) }), h("td", { class: "text", text: d.dominant_dof })))));
}

async function open(id) {
  const s = await getJSON(`/api/snapshots/${id}`);
  const factors = Object.entries(s.condition).map(([k, v]) => `${k}: ${JSON.stringify(v)}`).join("; ") || "as the revision";
  root.querySelector("#snap-detail").replaceChildren(h("h2", { text: `Snapshot '${s.label}'` }),
    h("p", { text: `Revision ${s.revision}, condition ${factors}; ${s.results.rigid_body_modes} rigid-body modes.` }),
    h("p", { class: "audit", text: [`Stored by ${s.created_by || "unknown"}`,
      s.measured_by ? `measured data by ${s.measured_by}` : null,
      s.identified_by ? `identified by ${s.identified_by}` : null].filter(Boolean).join("; ") + "." }),
    h("p", { class: "chart-tools" }, csvButton("snap-modes", "the damped modes table", `damped modes ${s.label}`)),
    modesTable(s.results),
    h("p", {}, h("a", { href: `/snapshots/${s.id}/report`, target: "_blank", rel: "noopener" }, "Printable report of this snapshot")));
}

async function remove(s) {
  await api(`/api/snapshots/${s.id}`, { method: "DELETE" });
  showMessage(`Deleted snapshot '${s.label}'.`);
  await refresh();
}

async function compare() {
  const ids = [...root.querySelectorAll("#snap-list input:checked")].map((c) => Number(c.value));
  if (ids.length !== 2) {
    showMessage("Select exactly two snapshots to compare.", true);
    return;
  }
  // the older one first; modes paired by MAC (the API), as on the chart and in Condition
  const q = `a=${ids[0]}&b=${ids[1]}`;
  const cmp = await getJSON(`/api/machines/${state.id}/snapshots/compare?${q}`);
  root.querySelector("#snap-detail").replaceChildren(
    h("h2", { text: `'${cmp.b.label}' against '${cmp.a.label}'` }),
    h("p", { class: "chart-tools" }, csvButton("shift-table", "the comparison table", `comparison ${cmp.a.label} ${cmp.b.label}`)),
    shiftTable(cmp.pairs, "shift-table"),
    chartBox("compare-chart", "frequency shift"));
  await plot("compare-chart", `/api/machines/${state.id}/charts/compare?${q}`);
}
