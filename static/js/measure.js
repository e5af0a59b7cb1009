// Measurements (in the Condition view): upload impact-test files to a snapshot, estimate its
// modes (EMA: stabilisation chart, modes with their MAC against the model), and identify
// the worn parts from them (the verdicts are drawn by the Condition view's identification).
import { api, draw, getJSON } from "./api.js";
import { fmt, guard, h, showMessage } from "./ui.js";
import { state } from "./state.js";

let root = null;
let onIdentified = null;

// The section's elements; ``render(data, snapshotId)`` shows an identification report.
export function section(snaps, render) {
  onIdentified = render;
  root = h("section", { id: "measure", "aria-labelledby": "measure-title" },
    h("h2", { id: "measure-title", text: "Measurements: impact test to diagnosis" }),
    h("p", { text: "Universal files (UFF 58: FRFs, or force and response time records) or CSV, " +
                   "with channels at the machine's measurement points." }),
    h("p", {},
      h("label", { for: "ms-snapshot", text: "Snapshot " }),
      h("select", { id: "ms-snapshot", onchange: guard(() => list()) },
        snaps.map((s) => h("option", { value: s.id, text: `${s.label} (${new Date(s.taken_at).toLocaleDateString()})` }))),
      " ", h("label", { for: "ms-files", text: "files " }),
      h("input", { id: "ms-files", type: "file", multiple: true, accept: ".uff,.unv,.csv,text/csv" }),
      " ", h("button", { type: "button", id: "ms-upload", onclick: guard(upload) }, "Upload")),
    h("ul", { id: "ms-list" }),
    h("p", {},
      h("button", { type: "button", id: "ms-estimate", onclick: guard(estimate) }, "Estimate modes"),
      " ", h("button", { type: "button", id: "ms-identify", class: "primary", onclick: guard(identify) },
        "Identify from the estimate")),
    h("div", { id: "ms-result" }));
  if (snaps.length) {
    root.querySelector("#ms-snapshot").value = String(snaps[snaps.length - 1].id);
    list().catch(guard(() => {}));
  }
  return root;
}

const snapshot = () => {
  const id = root.querySelector("#ms-snapshot").value;
  if (!id) throw new Error("Create a snapshot first (Snapshots view): measurements belong to one.");
  return id;
};

async function list() {
  const items = await getJSON(`/api/snapshots/${snapshot()}/measurements`);
  root.querySelector("#ms-list").replaceChildren(...(items.length ? items.map((m) => h("li", {
    text: m.kind === "frf"
      ? `${m.filename}: ${m.summary.responses.length} responses × ${m.summary.references.length} references, ` +
        `${m.summary.lines} lines to ${fmt(m.summary.f_max_hz, 1)} Hz`
      : `${m.filename}: ${m.summary.records.length} running records` +
        (m.summary.speed_rpm ? ` at ${m.summary.speed_rpm} rpm` : ""),
  })) : [h("li", { text: "no measurements uploaded to this snapshot" })]));
}

async function upload() {
  const files = root.querySelector("#ms-files").files;
  if (!files.length) throw new Error("Choose one or more files to upload.");
  const form = new FormData();
  for (const f of files) form.append("files", f, f.name);
  // the browser sets the multipart boundary itself
  await api(`/api/snapshots/${snapshot()}/measurements`, { method: "POST", raw: form });
  await list();
  showMessage(`Uploaded ${files.length} file(s).`);
}

async function estimate() {
  const { data } = await api(`/api/snapshots/${snapshot()}/modal-estimate`, { method: "POST", body: {} });
  root.querySelector("#ms-result").replaceChildren(
    h("p", { id: "ms-summary", text: `${data.modes.length} modes estimated in ${fmt(data.band_hz[0], 0)}–` +
      `${fmt(data.band_hz[1], 0)} Hz; median reconstruction error ` +
      `${(100 * median(data.reconstruction_error.flat())).toFixed(1)} %.` }),
    h("div", { class: "scroll" }, h("table", { id: "ms-modes" },
      h("thead", {}, h("tr", {}, ["mode", "f, Hz", "ζ, %", "model mode", "model f, Hz", "MAC", "order"]
        .map((t) => h("th", { text: t })))),
      h("tbody", {}, data.modes.map((m, i) => h("tr", {}, h("td", { text: i + 1 }), h("td", { text: fmt(m.frequency_hz) }),
        h("td", { text: fmt(100 * m.damping_ratio, 2) }), h("td", { text: m.model_mode }),
        h("td", { text: fmt(m.model_frequency_hz) }), h("td", { text: fmt(m.mac_model, 2) }),
        h("td", { text: m.order })))))),
    h("div", { id: "ms-chart", class: "chart" }));
  await draw("ms-chart", data.chart);
  showMessage(`Estimated ${data.modes.length} modes; stored as the snapshot's measured data.`);
}

function median(values) {
  const v = [...values].sort((a, b) => a - b);
  return v.length ? v[Math.floor(v.length / 2)] : 0;
}

async function identify() {
  const id = snapshot();
  // frequencies only: the estimate's damping ratios are less certain than its frequencies
  const { data } = await api(`/api/machines/${state.id}/identify`, { method: "POST",
    body: { snapshot: Number(id), damping: false } });
  await onIdentified(data, id);
}
