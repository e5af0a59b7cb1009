// New measurement (in the Condition view): one wizard from an impact test to a verdict.
//   1. The measurement: a new snapshot (label, date, note) or a chosen one, with its files
//      (UFF 58 FRFs or time records, or CSV) or its natural frequencies typed as CSV;
//   2. the modal estimate, run as a job: its stage in words ("band 2 of 3, model order
//      40") with Cancel, then the stabilisation chart and the modes for review;
//   3. identification from the estimate (or the typed frequencies), then the verdict
//      (drawn by the Condition view's report, ``render``).
// While a step runs, the other steps' buttons are disabled; what each step stored can be
// downloaded (measurements as UFF 58, the estimate and the identification as CSV or JSON).
import { api, ApiError, draw, getJSON } from "./api.js";
import { fmt, guard, h, showMessage } from "./ui.js";
import { state } from "./state.js";
import { humanize, near, runFor } from "./notify.js";
import { measurementFlow, newSnapshot, NEW } from "./measurement-flow.js";
import { chartBox } from "./exports.js";

let root = null;
let onIdentified = null;
let running = null; // the step that runs: "store" | "estimate" | "identify" | null
const estimated = new Set(); // snapshots whose measured data are an estimate made here

const snapOption = (s) => h("option", { value: s.id, text: `${s.label} (${new Date(s.taken_at).toLocaleDateString()})` });

function step(n, title, ...body) {
  return h("section", { class: "wizard-step", "aria-labelledby": `ms-step-${n}` },
    h("h3", { id: `ms-step-${n}`, text: `${n}. ${title}` }), ...body);
}

// The wizard's elements (inside the view's ``root``, whose #cmp-b it also keeps current);
// ``render(data, snapshotId)`` shows an identification report in #id-result.
export function section(snaps, render) {
  onIdentified = render;
  running = null;
  root = h("section", { id: "measure", class: "wizard", "aria-labelledby": "measure-title" },
    h("h2", { id: "measure-title", text: "New measurement: from an impact test to a verdict" }),
    step(1, "The measurement",
      h("p", {},
        h("label", { for: "id-snapshot", text: "Snapshot " }),
        h("select", { id: "id-snapshot", onchange: guard(changed) },
          h("option", { value: NEW, text: "new snapshot (label, date and note below)" }), snaps.map(snapOption)),
        " ", h("span", { id: "id-new" },
          h("label", { for: "id-new-label", text: "label " }), h("input", { id: "id-new-label", class: "wide", placeholder: "e.g. May survey" }),
          " ", h("label", { for: "id-measured-at", text: "measured on " }),
          h("input", { id: "id-measured-at", type: "date", value: new Date().toISOString().slice(0, 10) }),
          " ", h("label", { for: "id-note", text: "note " }), h("input", { id: "id-note", class: "wide", placeholder: "e.g. after a complaint of noise" }))),
      h("p", {},
        h("label", { for: "ms-files", text: "Impact-test files (UFF 58: FRFs, or force and response time records; or CSV) " }),
        h("input", { id: "ms-files", type: "file", multiple: true, accept: ".uff,.unv,.csv,text/csv" })),
      h("p", { class: "hint", text: "Or, without files, the measured natural frequencies (Hz), one mode a line; " +
                                    "optional damping ratios and mode shapes as CSV columns: " +
                                    "frequency_hz[,damping_ratio][,<DOF label>…]." }),
      h("p", {}, h("label", { for: "id-csv", text: "Measured frequencies (CSV) " }),
        h("textarea", { id: "id-csv", rows: 4, cols: 60, placeholder: "frequency_hz\n4.51\n4.53\n…", oninput: labels }),
        " ", h("label", { for: "id-file", text: "or load them from a CSV file " }),
        h("input", { id: "id-file", type: "file", accept: ".csv,text/csv", onchange: guard(loadFile) })),
      h("p", {}, h("button", { type: "button", id: "ms-upload", onclick: guard((e) => run("store", e, store)) },
        "Store the measurement")),
      h("ul", { id: "ms-list", "aria-label": "measurements of the snapshot" })),
    step(2, "Modal estimate (a job)",
      h("p", {},
        h("label", { for: "ms-f-min", text: "band from " }),
        h("input", { id: "ms-f-min", type: "number", min: "0", step: "any", class: "narrow", placeholder: "default" }),
        " ", h("label", { for: "ms-f-max", text: "to " }),
        h("input", { id: "ms-f-max", type: "number", min: "0", step: "any", class: "narrow", placeholder: "default" }),
        " Hz (empty: the default band for the data); ",
        h("label", { for: "ms-order", text: "highest model order " }),
        h("input", { id: "ms-order", type: "number", min: "4", max: "100", step: "1", class: "narrow", placeholder: "40" })),
      h("p", {},
        h("button", { type: "button", id: "ms-estimate", onclick: guard((e) => run("estimate", e, estimate)) }, "Estimate modes"),
        " ", h("span", { id: "ms-progress", class: "stage", hidden: true },
          h("progress", { id: "ms-bar", max: "1", value: "0", "aria-label": "modal estimate progress" }),
          " ", h("span", { id: "ms-stage", role: "status", "aria-live": "polite" }),
          " ", h("button", { type: "button", id: "ms-cancel", disabled: true }, "Cancel"))),
      h("div", { id: "ms-result" })),
    step(3, "Identification and verdict",
      h("p", {},
        h("label", {}, h("input", { type: "checkbox", id: "id-per-element" }), " one factor per element (default: per group)"),
        " ", h("label", { for: "id-save", text: "save the identified state as snapshot " }),
        h("input", { id: "id-save", placeholder: "label (optional)" })),
      h("p", {}, h("button", { type: "button", id: "id-run", class: "primary",
        onclick: guard((e) => run("identify", e, identify)) }, "Identify from the estimate")),
      h("div", { id: "id-result" }),
      h("p", { id: "id-downloads", class: "chart-tools", hidden: true })));
  if (snaps.length) root.querySelector("#id-snapshot").value = String(snaps[snaps.length - 1].id); // the newest
  changed().catch(guard(() => {}));
  return root;
}

// One step at a time: while one runs, every step's button and the snapshot are disabled.
function buttons() {
  for (const id of ["#ms-upload", "#ms-estimate", "#id-run", "#id-snapshot"]) root.querySelector(id).disabled = running !== null;
}

async function run(name, event, fn) {
  if (running) return;
  const button = event.currentTarget;
  running = name;
  buttons();
  try {
    const ids = { store: ["ms-list"], estimate: ["ms-result"], identify: ["id-result"] }[name];
    await runFor(button, ids, fn);
  } finally {
    running = null;
    buttons();
  }
}

const selected = () => root.querySelector("#id-snapshot").value;

function snapshot() {
  const id = selected();
  if (!id || id === NEW) throw new Error("Store the measurement first (step 1): the estimate belongs to its snapshot.");
  return id;
}

function labels() {
  const typed = root.querySelector("#id-csv").value.trim() !== "";
  root.querySelector("#id-run").textContent = typed ? "Identify from the typed frequencies" : "Identify from the estimate";
}

// The snapshot changed: the new-snapshot fields show for a new one, the list for another.
async function changed() {
  root.querySelector("#id-new").hidden = selected() !== NEW;
  root.querySelector("#ms-result").replaceChildren();
  root.querySelector("#id-downloads").hidden = true;
  labels();
  await list();
}

function download(href, text, what) {
  return h("a", { href, download: "", class: "export small", "aria-label": `Download ${what}` }, text);
}

async function list() {
  const box = root.querySelector("#ms-list");
  if (selected() === NEW) return box.replaceChildren(h("li", { text: "a new snapshot: no measurements yet" }));
  const sid = selected();
  const items = await getJSON(`/api/snapshots/${sid}/measurements`);
  box.replaceChildren(...(items.length ? items.map((m) => h("li", {},
    m.kind === "frf"
      ? `${m.filename}: ${m.summary.responses.length} responses × ${m.summary.references.length} references, ` +
        `${m.summary.lines} lines to ${fmt(m.summary.f_max_hz, 1)} Hz `
      : `${m.filename}: ${m.summary.records.length} running records` + (m.summary.speed_rpm ? ` at ${m.summary.speed_rpm} rpm ` : " "),
    download(`/api/snapshots/${sid}/measurements/${m.id}/uff`, "UFF", `${m.filename} as UFF 58`),
  )) : [h("li", { text: "no measurements uploaded to this snapshot" })]));
}

// Step 1: files (a new snapshot is created first, then they are uploaded to it) or typed
// frequencies (a new snapshot takes them in the same request).
async function store() {
  const files = [...root.querySelector("#ms-files").files]; // a copy: the input is cleared below
  const csv = root.querySelector("#id-csv").value.trim();
  if (files.length && csv) throw new Error("Give the files or the typed frequencies, not both.");
  if (!files.length && !csv) throw new Error("Choose the measurement's files, or type its frequencies.");
  if (csv) {
    const sid = await measurementFlow(root, csv);
    if (sid === null) return;
    estimated.delete(sid);
    await list();
    near(root.querySelector("#ms-upload"), "Stored the typed frequencies; next: identify (step 3).");
    return;
  }
  let sid = selected();
  const created = sid === NEW;
  if (created) sid = await newSnapshot(root);
  const form = new FormData();
  for (const f of files) form.append("files", f, f.name);
  try {
    // the browser sets the multipart boundary itself
    await api(`/api/snapshots/${sid}/measurements`, { method: "POST", raw: form });
  } catch (err) {
    await list();
    if (!created || !err.status) throw err; // a lost server has its own message
    // said in full beside the button (the status kept: an API refusal, not a page error)
    throw Object.assign(new Error("The snapshot was created, but its files were refused (nothing of them " +
      `stored): ${humanize(err)}. Choose corrected files and store them again.`), { status: err.status });
  }
  root.querySelector("#ms-files").value = "";
  await list();
  near(root.querySelector("#ms-upload"), `Stored ${files.length} file(s); next: estimate the modes (step 2).`);
}

async function loadFile(e) {
  const file = e.target.files[0];
  if (file) root.querySelector("#id-csv").value = await file.text();
  labels();
}

// Step 2: the estimate as a job (Prefer: respond-async); its stages shown in words.
async function estimate() {
  const sid = snapshot();
  const view = { bar: root.querySelector("#ms-bar"), message: root.querySelector("#ms-stage"),
                 cancel: root.querySelector("#ms-cancel") };
  const box = root.querySelector("#ms-progress");
  view.bar.value = 0;
  view.message.textContent = "starting the estimate…";
  box.hidden = false;
  const body = {};
  for (const [id, key] of [["#ms-f-min", "f_min_hz"], ["#ms-f-max", "f_max_hz"], ["#ms-order", "max_order"]]) {
    const v = root.querySelector(id).value.trim();
    if (v) body[key] = Number(v);
  }
  let data;
  try {
    ({ data } = await api(`/api/snapshots/${sid}/modal-estimate`, { method: "POST", body,
      headers: { Prefer: "respond-async" }, job: view }));
  } catch (err) {
    if (err instanceof ApiError && err.status === 499) {
      err.message = "Cancelled: the estimate stopped, and nothing of it was stored.";
    }
    throw err;
  } finally {
    box.hidden = true;
  }
  estimated.add(sid);
  const base = `/api/snapshots/${sid}/modal-estimate/download`;
  root.querySelector("#ms-result").replaceChildren(
    h("p", { id: "ms-summary", text: `${data.modes.length} modes estimated in ${fmt(data.band_hz[0], 0)}–` +
      `${fmt(data.band_hz[1], 0)} Hz; median reconstruction error ` +
      `${(100 * median(data.reconstruction_error.flat())).toFixed(1)} %. Review the stabilisation chart ` +
      "(a mode is a column of stable poles over the model orders), then identify (step 3)." }),
    ...(data.warnings || []).map((w) => h("p", { class: "warning", text: w })),
    h("p", { class: "chart-tools" }, download(`${base}?format=csv`, "CSV", "the modal estimate as CSV"), " ",
      download(`${base}?format=json`, "JSON", "the modal estimate as JSON")),
    h("div", { class: "scroll" }, h("table", { id: "ms-modes" },
      h("caption", { text: "Estimated modes against the model" }),
      h("thead", {}, h("tr", {}, ["mode", "f, Hz", "ζ, %", "model mode", "model f, Hz", "MAC", "order"]
        .map((t) => h("th", { scope: "col", text: t })))),
      h("tbody", {}, data.modes.map((m, i) => h("tr", {}, h("td", { text: i + 1 }), h("td", { text: fmt(m.frequency_hz) }),
        h("td", { text: fmt(100 * m.damping_ratio, 2) }), h("td", { text: m.model_mode }),
        h("td", { text: fmt(m.model_frequency_hz) }), h("td", { text: fmt(m.mac_model, 2) }),
        h("td", { text: m.order })))))),
    ...notMatchedTable(data.not_matched || []),
    chartBox("ms-chart", "stabilisation diagram"));
  await draw("ms-chart", data.chart);
  showMessage(`Estimated ${data.modes.length} modes; stored as the snapshot's measured data.`);
}

// Stable poles whose shape pairs with no model mode: shown apart, never as modes.
function notMatchedTable(poles) {
  if (!poles.length) return [];
  const cols = ["f, Hz", "ζ, %", "nearest model mode", "its f, Hz", "MAC with it", "best MAC"];
  return [h("div", { class: "scroll" }, h("table", { id: "ms-not-matched" },
    h("caption", { text: "Stable poles that pair with no model mode (not part of the measured data)" }),
    h("thead", {}, h("tr", {}, cols.map((t) => h("th", { scope: "col", text: t })))),
    h("tbody", {}, poles.map((q) => h("tr", {}, h("td", { text: fmt(q.frequency_hz) }),
      h("td", { text: fmt(100 * q.damping_ratio, 2) }), h("td", { text: q.nearest_model_mode }),
      h("td", { text: fmt(q.nearest_frequency_hz) }), h("td", { text: fmt(q.nearest_mac, 2) }),
      h("td", { text: fmt(q.best_mac, 2) }))))))];
}

function median(values) {
  const v = [...values].sort((a, b) => a - b);
  return v.length ? v[Math.floor(v.length / 2)] : 0;
}

// Step 3: identify from the snapshot's measured data (the estimate: frequencies only, its
// damping ratios being less certain), or from frequencies typed now (stored first).
async function identify() {
  const csv = root.querySelector("#id-csv").value.trim();
  const sid = await measurementFlow(root, csv);
  if (sid === null) return; // the user kept the stored data and stopped
  if (csv) estimated.delete(sid);
  const body = { snapshot: Number(sid), per_element: root.querySelector("#id-per-element").checked };
  if (estimated.has(sid)) body.damping = false;
  const save = root.querySelector("#id-save").value.trim();
  if (save) body.save_as = save;
  const { data } = await api(`/api/machines/${state.id}/identify`, { method: "POST", body });
  await onIdentified(data, sid);
  const base = `/api/snapshots/${sid}/identification/download`;
  root.querySelector("#id-downloads").replaceChildren("Download the identification: ",
    download(`${base}?format=csv`, "CSV", "the identification as CSV"), " ",
    download(`${base}?format=json`, "JSON", "the identification as JSON"));
  root.querySelector("#id-downloads").hidden = false;
}
