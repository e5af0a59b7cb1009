// Condition: compare snapshots (MAC pairing), trend, identify worn parts from measurements.
import { api, getJSON, plot } from "./api.js";
import { fmt, guard, h, showMessage } from "./ui.js";
import { state } from "./state.js";
import { shiftTable } from "./shift.js";

let root = null;

export async function show(container) {
  root = container;
  const snaps = await getJSON(`/api/machines/${state.id}/snapshots`);
  const options = (withBaseline) => (withBaseline ? [h("option", { value: "", text: "baseline (no condition)" })] : [])
    .concat(snaps.map((s) => h("option", { value: s.id, text: `${s.label} (${new Date(s.taken_at).toLocaleDateString()})` })));
  root.replaceChildren(...[
    h("h2", { text: "Compare" }),
    snaps.length ? null : h("p", { text: "No snapshots yet: create them in the Snapshots view." }),
    h("p", {},
      h("label", { for: "cmp-a", text: "From " }), h("select", { id: "cmp-a" }, options(true)),
      " ", h("label", { for: "cmp-b", text: " to " }), h("select", { id: "cmp-b" }, options(false)),
      " ", h("button", { type: "button", id: "cmp-run", onclick: guard(compare) }, "Compare")),
    h("div", { id: "cmp-result" }),
    h("h2", { text: "Trend" }),
    h("div", { id: "trend-chart", class: "chart" }),
    h("h2", { text: "Identify the technical state" }),
    h("p", { text: "Measured natural frequencies (Hz), one mode a line; optional damping ratios and " +
                   "mode shapes as CSV columns: frequency_hz[,damping_ratio][,<DOF label>…]." }),
    h("p", {},
      h("label", { for: "id-snapshot", text: "Store with snapshot " }), h("select", { id: "id-snapshot" }, options(false)),
      " ", h("label", { for: "id-file", text: "or load a CSV file " }),
      h("input", { id: "id-file", type: "file", accept: ".csv,text/csv", onchange: guard(loadFile) })),
    h("p", {}, h("label", { for: "id-csv", text: "Measured data (CSV) " }),
      h("textarea", { id: "id-csv", rows: 6, cols: 60, placeholder: "frequency_hz\n4.51\n4.53\n…" })),
    h("p", {},
      h("label", {}, h("input", { type: "checkbox", id: "id-per-element" }), " one factor per element (default: per group)"),
      " ", h("label", { for: "id-save", text: "save the identified state as snapshot " }),
      h("input", { id: "id-save", placeholder: "label (optional)" }),
      " ", h("button", { type: "button", id: "id-run", class: "primary", onclick: guard(identify) }, "Identify")),
    h("div", { id: "id-result" }),
  ].filter(Boolean));
  if (snaps.length) {
    root.querySelector("#cmp-b").value = String(snaps[snaps.length - 1].id);
    await plot("trend-chart", `/api/machines/${state.id}/charts/trend`);
  }
}

async function compare() {
  const a = root.querySelector("#cmp-a").value;
  const b = root.querySelector("#cmp-b").value;
  if (!b) throw new Error("Pick a snapshot to compare.");
  // the API compares a with b, or b with its baseline when a is omitted
  const q = a ? `a=${a}&b=${b}` : `a=${b}`;
  const cmp = await getJSON(`/api/machines/${state.id}/snapshots/compare?${q}`);
  root.querySelector("#cmp-result").replaceChildren(
    shiftTable(cmp.pairs, "cmp-table"),
    h("div", { class: "row" }, h("div", { id: "shift-chart", class: "chart" }), h("div", { id: "mac-chart", class: "chart" })));
  await Promise.all([
    plot("shift-chart", `/api/machines/${state.id}/charts/compare?${q}`),
    plot("mac-chart", `/api/machines/${state.id}/charts/mac?${q}`),
  ]);
}

async function loadFile(e) {
  const file = e.target.files[0];
  if (file) root.querySelector("#id-csv").value = await file.text();
}

async function identify() {
  const snapshot = root.querySelector("#id-snapshot").value;
  const csv = root.querySelector("#id-csv").value.trim();
  if (!snapshot) throw new Error("Pick the snapshot the measurement belongs to.");
  if (csv) {
    await api(`/api/snapshots/${snapshot}/measured`, { method: "PUT", body: undefined,
      headers: { "Content-Type": "text/csv" }, raw: csv });
  }
  const body = { snapshot: Number(snapshot), per_element: root.querySelector("#id-per-element").checked };
  const save = root.querySelector("#id-save").value.trim();
  if (save) body.save_as = save;
  const { data } = await api(`/api/machines/${state.id}/identify`, { method: "POST", body });
  root.querySelector("#id-result").replaceChildren(
    h("p", { id: "id-summary", text: data.identifiable
      ? `Identified from ${data.residuals.length} frequencies (RMS residual ${data.rms_residual_percent.toFixed(2)} %).`
      : "Not a confident answer for every group (see the verdicts)" +
        (data.confounded.length ? "; confounded: " + data.confounded.map((c) => c.join(" ~ ")).join("; ") : "") + "." }),
    h("ul", { id: "id-verdicts" }, data.groups.map((g) => h("li", { text: g.verdict }))),
    h("p", { id: "id-fit", text: `Goodness of fit: ${data.goodness_of_fit.text}.` }),
    h("ul", { id: "id-next" }, data.measure_next.map((a) => h("li", { text: a }))),
    h("table", { id: "id-residuals" }, h("thead", {}, h("tr", {},
      ["measured mode", "mode", "measured, Hz", "model, Hz", "baseline, Hz", "residual, %"].map((t) => h("th", { text: t })))),
      h("tbody", {}, data.residuals.map((r, i) => h("tr", {}, h("td", { text: i + 1 }), h("td", { text: r.number }),
        h("td", { text: fmt(r.measured_hz) }), h("td", { text: fmt(r.model_hz) }), h("td", { text: fmt(r.baseline_hz) }),
        h("td", { text: r.residual_percent.toFixed(2) }))))),
    h("div", { id: "id-chart", class: "chart" }));
  await plot("id-chart", `/api/machines/${state.id}/charts/identification?a=${snapshot}`);
  showMessage(data.saved_snapshot
    ? `Identified; saved as snapshot ${data.saved_snapshot}${data.saved_flagged ? " (flagged: not a confident answer)" : ""}.`
    : "Identified.");
}
