// Statics in the editor and the forces into the floor in the Operating view. The editor
// shows each element's static sag under gravity (POST /static of the saved revision) beside
// its stiffness, flagged against its max_static_deflection_m (or the server's 10 mm
// default); the Operating view charts the floor forces against speed (POST /transmitted).
import { api, draw } from "./api.js";
import { fmt, h } from "./ui.js";
import { state } from "./state.js";
import { numbersTable } from "./verdict.js";

let sags = null; // { key: "id:revision", data | error }

// ----------------------------------------------------------------------------- editor

// The header cell after the stiffness columns of the elements table.
export function sagHeader() {
  return h("th", { class: "sag", text: "static sag, mm", title: "under gravity, of the saved revision, against the element's limit" });
}

// The (empty) cell of element row i; fillSags writes it.
export function sagCell(i) {
  return h("td", { class: "sag nowrap", dataset: { sagFor: String(i) } });
}

async function staticResult() {
  const key = `${state.id}:${state.revision}`;
  if (sags?.key !== key) {
    sags = { key, pending: api(`/api/machines/${state.id}/static`, { method: "POST" })
      .then(({ data }) => ({ data }), (err) => ({ error: err.message })) };
  }
  return sags.pending;
}

// Fill the sag cells of the editor's elements table (root: the editor; rows: its draft's
// elements, matched to the saved revision's by name), and the note under the table.
export async function fillSags(root, rows) {
  const key = `${state.id}:${state.revision}`;
  const result = await staticResult();
  if (`${state.id}:${state.revision}` !== key) return; // another revision meanwhile
  const note = root.querySelector("#static-note");
  const cells = root.querySelectorAll("[data-sag-for]");
  if (result.error) {
    for (const td of cells) td.textContent = "—";
    note?.replaceChildren(h("span", { class: "errors", text: `Static deflection: ${result.error}` }));
    return;
  }
  const saved = new Map(result.data.elements.map((e) => [e.name, e]));
  const draftNames = (rows || []).map((e) => e.name);
  const mm = (m) => (m * 1e3).toPrecision(3);
  for (const td of cells) {
    const e = saved.get(draftNames[Number(td.dataset.sagFor)]);
    td.classList.toggle("over", Boolean(e?.over_limit));
    td.textContent = e ? `${mm(e.sag_m)}${e.over_limit ? " ⚠" : ""}` : "—";
    td.title = e ? `limit ${mm(e.limit_m)} mm; force ${e.force_n.map((v) => v.toFixed(1)).join(", ")} N` : "not in the saved revision";
    if (e) td.setAttribute("aria-label", `${e.name} static sag ${mm(e.sag_m)} mm, limit ${mm(e.limit_m)} mm${e.over_limit ? ", over the limit" : ""}`);
  }
  note?.replaceChildren(h("span", { class: result.data.over_limit.length ? "errors" : "", text: result.data.verdict }));
}

// The paragraph under the elements table that fillSags writes.
export function staticNote() {
  return h("p", { id: "static-note", role: "status" });
}

// ----------------------------------------------------------------------------- operating view

// The section of the Operating view: its title, the numbers at the nominal speed, the chart.
export function floorSection() {
  return [
    h("h2", { text: "Forces into the floor" }),
    h("div", { id: "op-floor" }),
    h("div", { id: "op-transmitted", class: "chart" }),
  ];
}

export async function showFloor(root, speeds = 200) {
  const body = { speeds };
  const [{ data }, { data: chart }] = await Promise.all([
    api(`/api/machines/${state.id}/transmitted`, { method: "POST", body }),
    api(`/api/machines/${state.id}/charts/transmitted`, { method: "POST", body }),
  ]);
  const at = data.speed_rpm.indexOf(data.nominal_rpm);
  const sig = (v) => Number(v).toPrecision(3);
  const rows = at < 0
    ? [["at the nominal speed", "unbounded (an undamped resonance)"]]
    : [
        ["total force into the floor (peak)", `${sig(data.nominal_floor_total_n)} N`],
        ["transmissibility", sig(data.nominal_transmissibility)],
        ...data.elements.map((e) => [e.name, `${["x", "y", "z"].map((a) => sig(e.force_n[a][at])).join(", ")} N (x, y, z)`]),
      ];
  root.querySelector("#op-floor").replaceChildren(
    h("p", { id: "op-floor-summary", text: `At the nominal ${fmt(data.nominal_rpm, 0)} rpm:` }),
    numbersTable(rows));
  await draw("op-transmitted", chart);
}
