// Response: initial displacements/velocities by DOF label, time span, DOFs to plot.
import { plot } from "./api.js";
import { guard, h } from "./ui.js";
import { state } from "./state.js";
import { runFor } from "./notify.js";

let root = null;
let renderedFor = null;

export function show(container) {
  root = container;
  const key = `${state.id}:${state.revision}`;
  if (renderedFor === key) return;
  renderedFor = key;
  const labels = state.dofLabels;
  const frame = state.definition.bodies[0]?.name;
  const rows = h("tbody");
  const addRow = (label = labels[0], q = "", v = "") => {
    const i = rows.rows.length + 1;
    rows.append(h("tr", {},
      h("td", { class: "text" }, h("select", { "aria-label": `initial condition ${i} DOF` },
        labels.map((l) => h("option", { value: l, text: l, selected: l === label })))),
      h("td", {}, h("input", { type: "number", step: "any", value: q, "aria-label": `initial condition ${i} displacement` })),
      h("td", {}, h("input", { type: "number", step: "any", value: v, "aria-label": `initial condition ${i} velocity` })),
      h("td", {}, h("button", { type: "button", class: "danger", "aria-label": `remove initial condition ${i}`,
        onclick: (e) => e.target.closest("tr").remove() }, "✕"))));
  };
  addRow(labels[0], "0.001", "");  // the first body's x: the server builds every label
  const checks = h("div", { class: "checks", id: "response-dofs" },
    labels.map((l) => h("label", {}, h("input", { type: "checkbox", value: l, checked: l.startsWith(`${frame}.`) }), ` ${l}`)));
  root.replaceChildren(
    h("h2", { text: "Initial conditions" }),
    h("table", { id: "initial-table" }, h("thead", {}, h("tr", {}, h("th", { class: "text", text: "DOF" }),
      h("th", { text: "q(0), m or rad" }), h("th", { text: "q̇(0), m/s or rad/s" }), h("th"))), rows),
    h("button", { type: "button", id: "add-initial", onclick: () => addRow() }, "+ initial condition"),
    h("p", {},
      h("label", { for: "t-end", text: "t_end, s " }), h("input", { id: "t-end", type: "number", step: "any", min: "0", value: "2" }),
      " ", h("label", { for: "samples", text: "samples " }), h("input", { id: "samples", type: "number", step: "1", min: "2", value: "2001" }),
      " ", h("label", {}, h("input", { type: "checkbox", id: "envelope", checked: true }), " decay envelope of the dominant mode")),
    h("fieldset", {}, h("legend", { text: "DOFs to plot" }), checks),
    h("p", {}, h("button", { type: "button", id: "run-response", class: "primary", onclick: guard((e) => runFor(e.currentTarget, ["response-chart"], run, "Chart updated.")) }, "Run response")),
    h("div", { id: "response-chart", class: "chart tall" }),
  );
}

async function run() {
  const q = new URLSearchParams();
  for (const tr of root.querySelectorAll("#initial-table tbody tr")) {
    const label = tr.querySelector("select").value;
    const [q0, v0] = [...tr.querySelectorAll("input")].map((i) => i.value.trim());
    if (q0) q.append("initial", `${label}=${q0}`);
    if (v0) q.append("initial_velocity", `${label}=${v0}`);
  }
  q.set("t_end", root.querySelector("#t-end").value);
  q.set("samples", root.querySelector("#samples").value);
  for (const c of root.querySelectorAll("#response-dofs input:checked")) q.append("dofs", c.value);
  if (root.querySelector("#envelope").checked) q.set("envelope", "true");
  await plot("response-chart", `/api/machines/${state.id}/charts/response?${q}`);
}
