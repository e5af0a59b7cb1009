// Running vibration and alarm limits (in the Condition view): upload records taken with the
// machine running to a snapshot (UFF 58 type 1 or CSV), see each channel's overall RMS
// velocity and severity zone, the unbalance estimated beside the model's, the spectrum with
// the rotor orders marked and the waterfall over the snapshots; set the machine's alarm
// limits and read its status with the reasons in words.
import { api, getJSON, plot } from "./api.js";
import { fmt, guard, h, showMessage } from "./ui.js";
import { state } from "./state.js";
import { humanize, runFor } from "./notify.js";
import { annotate } from "./glossary.js";
import { chartBox, csvButton } from "./exports.js";

// The severity standards [{key, label, default, zone_limits_mm_s}], default first: the API's
// (GET /api/standards, from app/dynamics/operating.py), fetched once a page load; a failed
// read is tried again the next time.
let standardsRead = null;
export function standards() {
  standardsRead ??= getJSON("/api/standards").catch((err) => {
    standardsRead = null;
    throw err;
  });
  return standardsRead;
}

const KINDS = {
  severity: { label: "severity (overall RMS velocity)", unit: "mm/s RMS", target: "12+X, 12 or *", dir: "at or above" },
  factor: { label: "stiffness factor (identified)", unit: "× new", target: "a group (isolator) or *", dir: "at or below" },
  mode_shift: { label: "mode shift (|frequency shift|)", unit: "%", target: "a mode number or *", dir: "at or above" },
};

let root = null;

const sig = (x) => Number(x).toExponential(2);
const snapLabel = (s) => `${s.label} (${new Date(s.taken_at).toLocaleDateString()})`;

// The section's elements (two parts: running vibration, alarm limits and status);
// ``stds`` the severity standards of standards().
export function section(snaps, stds) {
  root = h("section", { id: "running", "aria-labelledby": "running-title" },
    h("h2", { id: "running-title", text: "Running vibration" }),
    h("p", { text: "Accelerometer or velocity records taken with the machine running: UFF 58 " +
                   "(function type 1) or CSV (time_s, acc(11+X) | vel(11+X) …), channels at the " +
                   "machine's measurement points." }),
    h("p", {},
      h("label", { for: "rn-snapshot", text: "Snapshot " }),
      h("select", { id: "rn-snapshot", onchange: guard(() => showStored()) }, snaps.map((s) => h("option", { value: s.id, text: snapLabel(s) }))),
      " ", h("label", { for: "rn-files", text: "running records " }),
      h("input", { id: "rn-files", type: "file", multiple: true, accept: ".uff,.unv,.csv,text/csv" }),
      " ", h("label", { for: "rn-speed", text: "speed, rpm " }),
      h("input", { id: "rn-speed", type: "number", min: "0", step: "any", placeholder: "estimated" }),
      " ", h("label", { for: "rn-standard", text: "severity standard " }),
      h("select", { id: "rn-standard" }, stds.map((s) => h("option", { value: s.key, text: s.label }))),
      " ", h("button", { type: "button", id: "rn-upload", class: "primary",
        onclick: guard((e) => runFor(e.currentTarget, ["rn-result"], upload)) }, "Upload")),
    h("div", { id: "rn-result" }),
    h("h2", { id: "limits-title", text: "Alarm limits" }),
    h("p", { id: "al-status-line" }, "Status: ", h("span", { id: "al-status", class: "status", text: "…" })),
    h("ul", { id: "al-reasons" }),
    h("div", { class: "scroll" }, h("table", { id: "al-limits" },
      h("thead", {}, h("tr", {}, ["kind", "target", "warning", "alarm", "unit", "alarms", "source", "action"]
        .map((t) => h("th", { text: t })))),
      h("tbody", {}))),
    h("p", { id: "al-form" },
      h("label", { for: "al-kind", text: "New limit: kind " }),
      h("select", { id: "al-kind", onchange: () => targetHint() },
        Object.entries(KINDS).map(([value, k]) => h("option", { value, text: k.label }))),
      " ", h("label", { for: "al-target", text: "target " }), h("input", { id: "al-target", value: "*" }),
      " ", h("label", { for: "al-warning", text: "warning " }), h("input", { id: "al-warning", type: "number", step: "any" }),
      " ", h("label", { for: "al-alarm", text: "alarm " }), h("input", { id: "al-alarm", type: "number", step: "any" }),
      " ", h("span", { id: "al-unit" }),
      " ", h("button", { type: "button", id: "al-add", onclick: guard((e) => runFor(e.currentTarget, ["al-limits"], addLimit)) }, "Add limit")));
  targetHint();
  if (snaps.length) root.querySelector("#rn-snapshot").value = String(snaps[snaps.length - 1].id);
  // a failure of these first reads is told (there is no button to tell it beside)
  Promise.all([snaps.length ? showStored() : null, limits()]).catch((err) => showMessage(humanize(err), true));
  return root;
}

function targetHint() {
  const k = KINDS[root.querySelector("#al-kind").value];
  root.querySelector("#al-target").placeholder = k.target;
  root.querySelector("#al-unit").textContent = `(${k.unit}; alarms ${k.dir})`;
}

const snapshot = () => {
  const id = root.querySelector("#rn-snapshot").value;
  if (!id) throw new Error("Create a snapshot first (Snapshots view): running records belong to one.");
  return id;
};

// The snapshot's latest running records, if it has any.
async function showStored() {
  const runs = await getJSON(`/api/snapshots/${snapshot()}/running`);
  if (runs.length) return render(runs[runs.length - 1]);
  root.querySelector("#rn-result").replaceChildren(h("p", { id: "rn-none", text: "No running records on this snapshot yet." }));
}

async function upload() {
  const id = snapshot();
  const files = root.querySelector("#rn-files").files;
  if (!files.length) throw new Error("Choose one or more running-record files (UFF or CSV) to upload.");
  const form = new FormData();
  for (const f of files) form.append("files", f, f.name);
  const speed = root.querySelector("#rn-speed").value.trim();
  if (speed) form.append("speed_rpm", speed);
  form.append("standard", root.querySelector("#rn-standard").value);
  // the browser sets the multipart boundary itself (no JSON content type)
  const { data } = await api(`/api/snapshots/${id}/running`, { method: "POST", raw: form });
  await Promise.all([render(data), limits()]);
  showMessage(`Analysed ${data.files.join(", ")}: worst zone ${data.result.worst_zone} at ${data.result.worst_channel}.`);
}

// The drive speed and where it came from; an unknown speed says what to give.
function speedText(r) {
  if (r.speed_rpm === null) return `${r.speed_message || "speed unknown: give speed_rpm"}`;
  const from = { given: "as given", tachometer: "from the tachometer", estimated: "estimated from the rotors' 1× lines" };
  const pm = r.speed_uncertainty_rpm === null || r.speed_uncertainty_rpm === undefined ? "" : `, ± ${sig(r.speed_uncertainty_rpm)} rpm`;
  return `speed ${fmt(r.speed_rpm, 1)} rpm (${from[r.speed_source] || r.speed_source}${pm})`;
}

// One running measurement: summary, severity table, unbalance, spectrum and waterfall.
async function render(run) {
  const r = run.result;
  const band = `${fmt(r.band_hz[0], 0)}–${fmt(r.band_hz[1], 0)} Hz`;
  const channels = [...r.channels].sort((a, b) => b.velocity_rms_mm_s - a.velocity_rms_mm_s);
  const table = `rn-table`;
  root.querySelector("#rn-result").replaceChildren(
    h("p", { id: "rn-summary", dataset: { running: run.id }, text:
      `Running records ${run.files.join(", ")}: ` + speedText(r) +
      `; worst severity zone ${r.worst_zone} at ${r.worst_channel} (${r.standard}: zone boundaries ` +
      `${r.zone_limits_mm_s.map((v) => fmt(v, 2)).join(" / ")} mm/s RMS).` }),
    h("p", { class: "chart-tools" }, csvButton(table, "the severity table", `running severity ${run.id}`)),
    h("div", { class: "scroll" }, h("table", { id: table },
      h("thead", {}, h("tr", {}, ["channel", "point", `overall RMS velocity ${band}, mm/s`, "zone"].map((t) => h("th", { text: t })))),
      h("tbody", {}, channels.map((c) => h("tr", { dataset: { channel: c.channel, zone: c.zone } },
        h("td", { text: c.channel }),
        h("td", { text: c.label || `${c.body} (${c.point.map((x) => fmt(x, 3)).join(", ")}) m` }),
        h("td", { text: fmt(c.velocity_rms_mm_s, 2), dataset: { csv: c.velocity_rms_mm_s } }),
        h("td", { text: c.zone })))))),
    h("h3", { text: "Unbalance" }),
    h("ul", { id: "rn-unbalance" }, r.unbalance.length ? r.unbalance.map((u) => h("li", { dataset: { rotor: u.rotor }, text:
      `${u.rotor} (1× at ${fmt(u.frequency_hz, 2)} Hz): estimated unbalance ${sig(u.unbalance_kg_m)} kg·m (${fmt(1e6 * u.unbalance_kg_m, 1)} g·mm), ` +
      `${fmt(u.ratio, 2)} × the model's ${sig(u.model_unbalance_kg_m)} kg·m; e·Ω = ${fmt(u.g_mm_s, 2)} mm/s, ` +
      `balance grade ${u.grade} (ISO 21940-11); fit residual ${fmt(100 * u.fit, 1)} %.` }))
      : [h("li", { text: "No rotor's 1× is measured: no unbalance estimate." })]),
    h("p", {},
      h("label", { for: "rn-channel", text: "Spectrum and waterfall at channel " }),
      h("select", { id: "rn-channel", onchange: guard((e) => runFor(e.currentTarget, ["rn-spectrum", "rn-waterfall"], () => charts(run.id))) },
        channels.map((c) => h("option", { value: c.channel, text: c.label ? `${c.channel} (${c.label})` : c.channel })))),
    h("div", { class: "row" }, chartBox("rn-spectrum", "velocity spectrum"), chartBox("rn-waterfall", "waterfall")));
  root.querySelector("#rn-channel").value = r.worst_channel;
  root.querySelector("#rn-standard").value = r.standard; // the next upload as this one, unless changed
  annotate(root.querySelector("#rn-summary"), ["severity zone"]);
  await charts(run.id);
}

async function charts(runId) {
  const channel = encodeURIComponent(root.querySelector("#rn-channel").value);
  await Promise.all([
    plot("rn-spectrum", `/api/running/${runId}/charts/spectrum?channel=${channel}`),
    plot("rn-waterfall", `/api/machines/${state.id}/charts/waterfall?channel=${channel}`),
  ]);
}

// ----------------------------------------------------------------------------- limits

// Where a default limit comes from, and what a stored one replaces.
const DEFAULT_SOURCE = {
  severity: "ISO default (where no stored severity limit covers a channel)",
  factor: "default (where no stored factor limit covers a group; add one to change it)",
};

// The limits table (stored ones with a delete button, then the defaults) and the status.
async function limits() {
  const [lim, status] = await Promise.all([
    getJSON(`/api/machines/${state.id}/limits`),
    getJSON(`/api/machines/${state.id}/status`),
  ]);
  const row = (l, stored) => h("tr", { dataset: { limit: stored ? l.id : "default", kind: l.kind, target: l.target } },
    h("td", { text: l.kind }), h("td", { text: l.target }),
    h("td", { text: String(l.warning) }), h("td", { text: String(l.alarm) }),
    h("td", { text: KINDS[l.kind].unit }), h("td", { text: KINDS[l.kind].dir }),
    h("td", { text: stored ? `stored${l.created_by ? ` by ${l.created_by}` : ""}` : DEFAULT_SOURCE[l.kind] }),
    h("td", {}, stored
      ? h("button", { type: "button", id: `al-delete-${l.id}`, class: "small",
          "aria-label": `Delete the ${l.kind} limit on ${l.target}`,
          onclick: guard((e) => runFor(e.currentTarget, ["al-limits"], () => removeLimit(l.id))) }, "Delete")
      : "—"));
  const rows = [...lim.limits.map((l) => row(l, true)), ...lim.defaults.map((l) => row(l, false))];
  root.querySelector("#al-limits tbody").replaceChildren(...(rows.length ? rows
    : [h("tr", {}, h("td", { colspan: 8, text: "No limits: add one below." }))]));
  const badge = root.querySelector("#al-status");
  badge.className = `status status-${status.status}`;
  badge.textContent = status.status;
  badge.dataset.status = status.status;
  root.querySelector("#al-reasons").replaceChildren(...(status.reasons.length
    ? status.reasons.map((x) => h("li", { dataset: { level: x.level, kind: x.kind }, text: x.text }))
    : [h("li", { text: "No limit is reached." })]));
}

async function addLimit() {
  const num = (id, what) => {
    const v = root.querySelector(id).value.trim();
    if (v === "" || !Number.isFinite(Number(v))) throw new Error(`Enter the ${what} threshold as a number.`);
    return Number(v);
  };
  const body = {
    kind: root.querySelector("#al-kind").value,
    target: root.querySelector("#al-target").value.trim(),
    warning: num("#al-warning", "warning"),
    alarm: num("#al-alarm", "alarm"),
  };
  if (!body.target) throw new Error("Enter the limit's target (a channel, node, group, mode number or *).");
  const { data } = await api(`/api/machines/${state.id}/limits`, { method: "POST", body });
  await limits();
  showMessage(`Added the ${data.kind} limit on ${data.target}.`);
}

async function removeLimit(id) {
  await api(`/api/machines/${state.id}/limits/${id}`, { method: "DELETE" });
  await limits();
  showMessage("Limit deleted.");
}
