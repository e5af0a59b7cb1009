// Condition: compare snapshots (MAC pairing), trend, and the New measurement wizard (measure.js:
// from an impact test or typed frequencies to the identification, drawn here by render()).
import { getJSON, plot } from "./api.js";
import { fmt, guard, h, showMessage } from "./ui.js";
import { state } from "./state.js";
import { shiftTable } from "./shift.js";
import { runFor } from "./notify.js";
import { annotate } from "./glossary.js";
import { numbersTable, verdictBlock } from "./verdict.js";
import { chartBox, csvButton, download, slug, toCSV } from "./exports.js";
import * as measure from "./measure.js";
import * as running from "./running.js";

let root = null;

export async function show(container) {
  root = container;
  const [snaps, standards] = await Promise.all([getJSON(`/api/machines/${state.id}/snapshots`), running.standards()]);
  const options = (withBaseline) => (withBaseline ? [h("option", { value: "", text: "baseline (no condition)" })] : [])
    .concat(snaps.map((s) => h("option", { value: s.id, text: `${s.label} (${new Date(s.taken_at).toLocaleDateString()})` })));
  root.replaceChildren(...[
    h("h2", { text: "Compare" }),
    snaps.length ? null : h("p", { text: "No snapshots yet: create them in the Snapshots view." }),
    h("p", {},
      h("label", { for: "cmp-a", text: "From " }), h("select", { id: "cmp-a" }, options(true)),
      " ", h("label", { for: "cmp-b", text: " to " }), h("select", { id: "cmp-b" }, options(false)),
      " ", h("button", { type: "button", id: "cmp-run", onclick: guard((e) => runFor(e.currentTarget, ["cmp-result"], compare)) }, "Compare")),
    h("div", { id: "cmp-result" }),
    h("h2", { text: "Trend" }),
    h("p", { class: "chart-tools" }, h("button", { type: "button", class: "export small", id: "trend-csv",
      "aria-label": "Download the trend as CSV", onclick: guard(trendCSV) }, "CSV")),
    chartBox("trend-chart", "trend", "chart tall"),
    measure.section(snaps, render),
    running.section(snaps, standards),
  ].filter(Boolean));
  if (snaps.length) {
    // the newest snapshot by default (the list is by date, oldest first)
    root.querySelector("#cmp-b").value = String(snaps[snaps.length - 1].id);
    await plot("trend-chart", `/api/machines/${state.id}/charts/trend`);
  }
}

// The trend's numbers: one row per snapshot and tracked mode (the API's /trend).
async function trendCSV() {
  const trend = await getJSON(`/api/machines/${state.id}/trend`);
  const rows = [];
  for (const s of trend.snapshots) {
    for (const m of s.modes) {
      rows.push([s.id, s.label, s.taken_at, m.baseline_mode, m.frequency_hz, m.shift_percent,
        m.damping_ratio === null ? "" : m.damping_ratio * 100, m.mac]);
    }
  }
  download(`${slug(`trend ${state.definition?.name || state.id}`)}.csv`, toCSV(
    ["snapshot", "label", "taken at (UTC)", "baseline mode", "f_n, Hz", "shift, %", "ζ, %", "MAC"], rows));
}

async function compare() {
  const a = root.querySelector("#cmp-a").value;
  const b = root.querySelector("#cmp-b").value;
  if (!b) throw new Error("Pick a snapshot to compare.");
  // the API compares a with b, or b with its baseline when a is omitted
  const q = a ? `a=${a}&b=${b}` : `a=${b}`;
  const cmp = await getJSON(`/api/machines/${state.id}/snapshots/compare?${q}`);
  const top = cmp.pairs.reduce((a, p) => (!a || Math.abs(p.shift_percent) > Math.abs(a.shift_percent) ? p : a), null);
  root.querySelector("#cmp-result").replaceChildren(
    verdictBlock("cmp-verdict", cmp, numbersTable([
      ["modes paired (by MAC)", String(cmp.pairs.length)],
      ["largest shift", top ? `mode ${top.mode_a} → ${top.mode_b}: ${top.shift_percent.toFixed(2)} % (MAC ${fmt(top.mac, 3)})` : "—"],
      ["pairs with MAC below 0.8", String(cmp.pairs.filter((p) => p.mac < 0.8).length)],
    ])),
    h("p", { class: "chart-tools" }, csvButton("cmp-table", "the comparison table", `comparison ${cmp.a.label} ${cmp.b.label}`)),
    shiftTable(cmp.pairs, "cmp-table"),
    h("div", { class: "row" }, chartBox("shift-chart", "frequency shift"), chartBox("mac-chart", "MAC matrix")));
  await Promise.all([
    plot("shift-chart", `/api/machines/${state.id}/charts/compare?${q}`),
    plot("mac-chart", `/api/machines/${state.id}/charts/mac?${q}`),
  ]);
}

// An identification report: summary, verdicts, fit, advice, residuals and chart.
async function render(data, snapshot) {
  root.querySelector("#id-result").replaceChildren(
    verdictBlock("id-verdict", data, [
      h("ul", { id: "id-plain" }, data.groups.map((g) => h("li", { text: `${g.plain} ${g.action}` }))),
      numbersTable(data.groups.map((g) => [g.group, g.verdict])),
    ], /lost|stiffer|not match/.test(data.verdict) ? "bad" : ""),
    h("p", { id: "id-summary", text: data.identifiable
      ? `Identified from ${data.residuals.length} frequencies (RMS residual ${data.rms_residual_percent.toFixed(2)} %).`
      : "Not a confident answer for every group (see the verdicts)" +
        (data.confounded.length ? "; confounded: " + data.confounded.map((c) => c.join(" ~ ")).join("; ") : "") + "." }),
    h("ul", { id: "id-verdicts" }, data.groups.map((g) => h("li", { text: g.verdict }))),
    h("p", { id: "id-fit", text: `Goodness of fit: ${data.goodness_of_fit.text}.` }),
    h("ul", { id: "id-next" }, data.measure_next.map((a) => h("li", { text: a }))),
    // technical terms of the report explained where they appear
    h("p", { class: "chart-tools" }, csvButton("id-residuals", "the identification residuals", `identification residuals ${snapshot}`)),
    h("table", { id: "id-residuals" }, h("thead", {}, h("tr", {},
      ["measured mode", "mode", "measured, Hz", "model, Hz", "baseline, Hz", "residual, %"].map((t) => h("th", { text: t })))),
      h("tbody", {}, data.residuals.map((r, i) => h("tr", {}, h("td", { text: i + 1 }), h("td", { text: r.number }),
        h("td", { text: fmt(r.measured_hz) }), h("td", { text: fmt(r.model_hz) }), h("td", { text: fmt(r.baseline_hz) }),
        h("td", { text: r.residual_percent.toFixed(2) }))))),
    chartBox("id-chart", "measured and identified frequencies"));
  annotate(root.querySelector("#id-summary"), ["confounded"]);
  await plot("id-chart", `/api/machines/${state.id}/charts/identification?a=${snapshot}`);
  if (root.querySelector("#trend-chart")) await plot("trend-chart", `/api/machines/${state.id}/charts/trend`);
  showMessage(data.saved_snapshot
    ? `Identified; saved as snapshot ${data.saved_snapshot}${data.saved_flagged ? " (flagged: not a confident answer)" : ""}.`
    : "Identified.");
}
