// Operating speeds: resonance zones with a verdict on a nominal speed the user can move,
// unbalance response against speed, the Campbell diagram, and an FRF.
import { api, draw } from "./api.js";
import { fmt, guard, h } from "./ui.js";
import { state } from "./state.js";
import { runFor } from "./notify.js";
import { annotate, term } from "./glossary.js";
import { numbersTable, verdictBlock } from "./verdict.js";
import { csvButton } from "./exports.js";
import { floorSection, showFloor } from "./statics.js";
import { designPanel } from "./design.js";
import { standards } from "./running.js";

let root = null;
let renderedFor = null;
let zones = null;

async function figure(div, kind, body) {
  const { data } = await api(`/api/machines/${state.id}/charts/${kind}`, { method: "POST", body });
  await draw(div, data);
}

export async function show(container) {
  root = container;
  const key = `${state.id}:${state.revision}`;
  if (renderedFor === key) return;
  renderedFor = key;
  const rotors = state.definition.rotors || [];
  const drive = rotors.find((r) => r.speed_rpm);
  if (!drive) {
    root.replaceChildren(h("p", { id: "op-none", text: "This machine has no rotors with a speed range: add 'rotors' to its definition (see the API docs) to analyse operating speeds." }));
    return;
  }
  const sp = drive.speed_rpm;
  const stds = await standards();
  const bodies = state.definition.bodies.map((b) => b.name);
  const pointInputs = (prefix, body, point, dir) => [
    h("label", { for: `${prefix}-body`, text: " body " }),
    h("select", { id: `${prefix}-body` }, bodies.map((b) => h("option", { value: b, text: b, selected: b === body }))),
    h("label", { for: `${prefix}-point`, text: " point x,y,z (m) " }),
    h("input", { id: `${prefix}-point`, value: point.join(", "), size: 14 }),
    h("label", { for: `${prefix}-dir`, text: " direction " }),
    h("select", { id: `${prefix}-dir` }, ["x", "y", "z"].map((d) => h("option", { value: d, text: d, selected: d === dir }))),
  ];
  root.replaceChildren(
    h("p", {},
      h("label", { for: "op-nominal", text: `Nominal speed of the ${drive.body} (rpm) ` }),
      h("input", { id: "op-nominal", type: "range", min: sp.min, max: sp.max, step: 10, value: sp.nominal,
                   oninput: () => marker(), onchange: guard(() => judge()) }),
      " ", h("output", { id: "op-nominal-value", for: "op-nominal", text: `${sp.nominal}` }),
      " ", h("label", { for: "op-margin", text: " zone criterion: margin % (blank: half-power band) " }),
      h("input", { id: "op-margin", type: "number", min: "0", max: "99", step: "any", size: 4 }),
      " ", h("label", { for: "op-standard", text: " severity standard " }),
      // a new standard judges the severity again (the Analyse button's run)
      h("select", { id: "op-standard", onchange: () => root.querySelector("#op-run").click() },
        stds.map((s) => h("option", { value: s.key, text: s.label }))),
      " ", h("button", { type: "button", id: "op-run", class: "primary",
        onclick: guard((e) => runFor(e.currentTarget, ["op-zones", "op-unbalance", "op-campbell", "op-transmitted"], run, "Analysed.")) }, "Analyse")),
    h("div", { id: "op-server-verdict", role: "status" }),
    h("h2", {}, term("resonance zone", "Resonance zones"), ", nearest the speed first"),
    h("p", { class: "chart-tools" }, csvButton("op-zones", "the resonance zones", `zones ${state.definition?.name || state.id}`)),
    h("table", { id: "op-zones" }, annotate(h("thead", {}, h("tr", {}, ["rotor", "order", "mode", "f_n, Hz", "ζ, %",
      `${drive.body} rpm from`, "to", "rotor's own rpm from", "to", "distance, rpm"].map((t) => h("th", { text: t })))), ["ζ"]), h("tbody")),
    h("h2", {}, "Vibration ", term("severity zone", "severity"), " at the nominal speed"),
    h("div", { id: "op-severity" }),
    h("div", { id: "op-unbalance", class: "chart" }),
    h("p", { class: "caption" }, "Campbell diagram: solid lines forward ", term("whirl"), ", dotted backward; the legend groups the modes by the body that moves most."),
    h("div", { id: "op-campbell", class: "chart" }),
    ...floorSection(),
    designPanel(),
    h("h2", { text: "Frequency response" }),
    h("p", {}, "Input", ...pointInputs("frf-in", "spindle", [0, 0, 0.15], "x")),
    h("p", {}, "Output", ...pointInputs("frf-out", "frame", [0, 0, 0], "x"),
      " ", h("button", { type: "button", id: "frf-run", onclick: guard((e) => runFor(e.currentTarget, ["op-frf"], runFrf, "FRF updated.")) }, "FRF")),
    h("div", { id: "op-frf", class: "chart" }),
  );
  await run();
}

function point(prefix) {
  const nums = root.querySelector(`#${prefix}-point`).value.split(",").map((v) => Number(v.trim()));
  if (nums.length !== 3 || nums.some((v) => !Number.isFinite(v))) throw new Error(`${prefix}: point needs three numbers x, y, z`);
  return { body: root.querySelector(`#${prefix}-body`).value, point: nums, direction: root.querySelector(`#${prefix}-dir`).value };
}

function zonesBody(nominal) {
  const margin = root.querySelector("#op-margin").value;
  const body = margin ? { margin_percent: Number(margin) } : {};
  if (nominal !== undefined) body.nominal_rpm = nominal;
  return body;
}

// The unbalance response's request: 200 speeds, judged by the chosen severity standard.
function unbalanceBody() {
  return { speeds: 200, standard: root.querySelector("#op-standard").value };
}

async function run() {
  const [{ data }, { data: unb }] = await Promise.all([
    api(`/api/machines/${state.id}/resonance-zones`, { method: "POST", body: zonesBody() }),
    api(`/api/machines/${state.id}/unbalance`, { method: "POST", body: unbalanceBody() }),
  ]);
  zones = data;
  root.querySelector("#op-severity").replaceChildren(verdictBlock("op-severity-verdict", unb, numbersTable([
    ...unb.points.map((p) => [p.label, `${fmt(p.nominal_velocity_rms_mm_s, 2)} mm/s RMS, zone ${p.nominal_zone}`]),
    ["standard", unb.standard],
    ...Object.entries(unb.zone_limits_mm_s).map(([k, v]) => [`limit ${k}`, `${v} mm/s`]),
  ]), unb.points.some((p) => p.nominal_zone === "C" || p.nominal_zone === "D") ? "bad" : ""));
  const rpm = Number(root.querySelector("#op-nominal").value);
  zoneRows(rpm);
  if (rpm === data.nominal_rpm) showVerdict(data);
  else await judge();
  await Promise.all([figure("op-unbalance", "unbalance", unbalanceBody()), figure("op-campbell", "campbell", { speeds: 60 }),
    showFloor(root), runFrf()]);
  marker();
}

function drive() {
  return (state.definition.rotors || []).find((r) => r.speed_rpm);
}

const distance = (z, rpm) => Math.max(z.drive_rpm[0] - rpm, rpm - z.drive_rpm[1], 0);

// The zones ranked by their distance from the speed ``rpm`` (the slider's).
function zoneRows(rpm) {
  const ranked = [...zones.zones].sort((a, b) => distance(a, rpm) - distance(b, rpm) || a.index - b.index);
  root.querySelector("#op-zones tbody").replaceChildren(...ranked.map((z) => h("tr", { class: distance(z, rpm) === 0 ? "hit" : "" },
    h("td", { text: z.rotor }), h("td", { text: z.order }), h("td", { text: z.number }),
    h("td", { text: fmt(z.frequency_hz, 2) }), h("td", { text: fmt(z.damping_ratio * 100, 2) }),
    h("td", { text: z.drive_rpm[0].toFixed(0) }), h("td", { text: z.drive_rpm[1].toFixed(0) }),
    h("td", { text: z.rotor_rpm[0].toFixed(0) }), h("td", { text: z.rotor_rpm[1].toFixed(0) }),
    h("td", { text: distance(z, rpm).toFixed(0) }))));
}

// The verdict is the server's (one source of its words): judged again at the chosen speed.
async function judge() {
  const rpm = Number(root.querySelector("#op-nominal").value);
  const { data } = await api(`/api/machines/${state.id}/resonance-zones`, { method: "POST", body: zonesBody(rpm) });
  if (Number(root.querySelector("#op-nominal").value) === rpm) showVerdict(data);
}

// The one verdict of the zones, at the slider's speed: its words, what to do, the numbers.
function showVerdict(data) {
  const sp = drive().speed_rpm;
  root.querySelector("#op-server-verdict").replaceChildren(verdictBlock("op-zones-verdict", data, numbersTable([
    [`nominal speed of the ${drive().body}`, `${fmt(data.nominal.drive_rpm, 0)} rpm`],
    ...Object.entries(data.nominal.rotor_rpm).map(([b, v]) => [`the ${b} then turns at`, `${fmt(v, 0)} rpm`]),
    ["operating range", `${sp.min}–${sp.max} rpm`],
    ["zone criterion", data.criterion],
    ["zones in the range", String(data.zones.length)],
  ]), data.nominal.inside ? "bad" : ""));
}

// Move the nominal-speed marker on the charts (the verdict follows from the server on change).
function marker() {
  if (!zones) return;
  const rpm = Number(root.querySelector("#op-nominal").value);
  root.querySelector("#op-nominal-value").textContent = `${rpm}`;
  zoneRows(rpm);
  for (const id of ["op-unbalance", "op-campbell", "op-transmitted"]) {
    const div = root.querySelector(`#${id}`);
    if (!div.layout) continue;
    const others = (div.layout.shapes || []).filter((s) => s.name !== "nominal");
    Plotly.relayout(div, { shapes: [...others, { type: "line", name: "nominal", xref: "x", yref: "paper",
      x0: rpm, x1: rpm, y0: 0, y1: 1, line: { color: "#f58518", width: 2 } }] });
  }
}

async function runFrf() {
  await figure("op-frf", "frf", { input: point("frf-in"), outputs: [point("frf-out")], f_min_hz: 1, f_max_hz: 200, points: 1500 });
}
